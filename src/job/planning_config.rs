//! The settings of the planner in the actor loop (Alg. 1, App. F.2).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::bodies::BodyKind;
use crate::planners::{Key, PlannerKind, SettingValue, Settings};
use crate::tasks::TaskKind;

/// The planner inside the actor loop (SMC, App. F.2's settings as defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanningConfig {
    /// Particles S and horizon H.
    pub samples: usize,
    pub horizon: usize,
    /// SMC's temperature τ.
    pub temperature: f64,
    /// Add the critic's `V(s)` to SMC's advantages.
    pub value_bootstrap: bool,
    /// Policy actions per state whose mean Q is `V(s)`.
    pub value_actions: usize,
    /// The planner: SMC where unset (App. F.2), or another registered one,
    /// which takes S, H and τ from above and the rest of its keys from
    /// `settings`. Both stay out of the hash when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planner: Option<PlannerKind>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub settings: BTreeMap<String, SettingValue>,
}

impl PlanningConfig {
    /// The paper's settings for a column (App. F.2): S = 250, H = 10; τ = 0.1
    /// on Ant walking and 0.01 elsewhere; value bootstrapping on walking, not
    /// on go-to-target-pose; V from 10 policy actions.
    pub fn paper(body: BodyKind, task: TaskKind) -> Self {
        let walking = task != TaskKind::Gttp;
        Self {
            samples: 250,
            horizon: 10,
            temperature: if walking && body == BodyKind::Ant { 0.1 } else { 0.01 },
            value_bootstrap: walking,
            value_actions: 10,
            planner: None,
            settings: BTreeMap::new(),
        }
    }

    /// The planner and its resolved settings: S, H and τ where it takes
    /// them, then the named ones; every key the planner needs set.
    pub fn planner_settings(&self) -> Result<(PlannerKind, Settings), String> {
        let kind = self.planner.unwrap_or(PlannerKind::named("smc").expect("SMC is registered"));
        let base = [(Key::Horizon, SettingValue::Count(self.horizon)), (Key::Samples, SettingValue::Count(self.samples)), (Key::Temperature, SettingValue::Number(self.temperature))];
        let mut settings = base.into_iter().filter(|(k, _)| kind.takes(*k)).fold(Settings::default(), |s, (k, v)| s.with(k, v));
        for (name, value) in &self.settings {
            if ["horizon", "samples", "temperature"].contains(&name.as_str()) {
                return Err(format!("settings.{name}: set `{name}` beside the planner, not among its other settings"));
            }
            settings = settings.set_named(kind, name, *value)?;
        }
        let info = kind.info().ok_or_else(|| format!("planner: `none` cannot plan (fix: one of {})", crate::planners::registry::planner_names()[1..].join(", ")))?;
        if let Some(key) = info.keys.iter().find(|k| settings.get(**k).is_none()) {
            return Err(format!("settings.{}: {kind} needs it (fix: set it in the planner's settings)", key.name()));
        }
        Ok((kind, settings))
    }

    /// This configuration as the job holds and hashes it: SMC named or not
    /// is one planner, and `1` is `1.0` for a key that takes a number.
    pub fn normalized(mut self) -> Result<Self, String> {
        let (_, settings) = self.planner_settings()?;
        self.planner = self.planner.filter(|k| k.name() != "smc");
        for (name, value) in self.settings.iter_mut() {
            let key = Key::named(name).ok_or_else(|| format!("settings.{name}: no such setting"))?;
            *value = settings.get(key).ok_or_else(|| format!("settings.{name}: unset"))?;
        }
        Ok(self)
    }
}
