//! Learning entries: series, the paper's settings, and budgets (`plan`
//! expands them into training jobs: one per series, column, β, M and seed).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::bodies::BodyKind;
use crate::job::{LearnerConfig, ModelConfig, ModelTransfer, PlannerKind, PlanningConfig, SettingValue, TaskKind};
use crate::learning::curve::Metric;
use crate::nets::ComputeDevice;
use crate::text::known_names;
use crate::models::learned::weights::ModelData;

/// Series, axes and settings of a learning-curve entry, as the paper gives them.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningSpec {
    /// The x axis (environment steps) and the metrics plotted against it.
    pub x: String,
    pub metrics: Vec<Metric>,
    /// Seeds per curve in the paper.
    pub seeds: u32,
    pub series: Vec<LearningSeries>,
    /// The paper's settings of every run (planner, learner, replay), by name:
    /// documentation; what runs is the budget's resolved `learner`.
    #[serde(default)]
    pub settings: BTreeMap<String, serde_yaml::Value>,
    /// Budgets a training run can be made at.
    #[serde(default)]
    pub budgets: BTreeMap<String, LearningBudget>,
    /// The paper's reference lines per column (e.g. the near-optimal return), drawn dashed.
    #[serde(default)]
    pub reference: BTreeMap<String, f64>,
}

impl LearningSpec {
    /// The reference lines a budget's figure draws: its own, else the entry's.
    pub fn reference_at<'a>(&'a self, budget: &'a LearningBudget) -> &'a BTreeMap<String, f64> {
        budget.reference.as_ref().unwrap_or(&self.reference)
    }
}

/// `c`, a key of a budget's per-column `field`, as a column of the entry.
fn column_key(at: &str, field: &str, c: &str, column_ids: &[&str]) -> Result<(), String> {
    if column_ids.contains(&c) {
        Ok(())
    } else {
        Err(format!("{at}.{field}.{c}: no such column {}", known_names(c, "columns", column_ids)))
    }
}

/// A budget's per-column counts (env steps, episode lengths): every key a
/// column of the entry, every value at least 1.
fn per_column_counts<'a>(at: &str, field: &str, counts: impl Iterator<Item = (&'a String, u64)>, column_ids: &[&str]) -> Result<(), String> {
    for (c, n) in counts {
        column_key(at, field, c, column_ids)?;
        if n == 0 {
            return Err(format!("{at}.{field}.{c}: must be at least 1 (fix: a positive number)"));
        }
    }
    Ok(())
}

/// One agent variant of a learning-curve figure.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningSeries {
    pub id: String,
    pub label: String,
    #[serde(default)]
    pub settings: SeriesSettings,
}

/// A budget of a learning entry: run length, seeds, and the learner's settings.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningBudget {
    pub description: String,
    pub seeds: u64,
    pub env_steps: u64,
    pub episode_length: usize,
    pub eval_every: u64,
    #[serde(default = "two")]
    pub eval_episodes: usize,
    pub checkpoint_every: u64,
    #[serde(default = "yes")]
    pub checkpoint_replay: bool,
    /// Actors stepping in lockstep beside the learner (1: one actor and the
    /// learner interleaved, as the small budgets run).
    #[serde(default = "one_actor")]
    pub actors: usize,
    /// Where the learner's networks live (`cpu`, or `cuda` with the CUDA
    /// build); `mbrl run --device` overrides it.
    #[serde(default)]
    pub device: ComputeDevice,
    /// Column ids to run (all when absent).
    pub columns: Option<Vec<String>>,
    /// Series ids to run (all when absent).
    pub series: Option<Vec<String>>,
    /// Replaces every BC series' list of β.
    pub bc_weight: Option<Vec<f64>>,
    /// Per column id: a different number of environment steps (e.g. more
    /// for the columns that need it most).
    #[serde(default)]
    pub env_steps_per_column: BTreeMap<String, u64>,
    /// Per column id: a different episode length (the paper's go-to-target-pose
    /// episodes are half as long as its walking ones).
    #[serde(default)]
    pub episode_length_per_column: BTreeMap<String, usize>,
    /// Proposal transfer: per column id, the values of M (learner steps over
    /// which the reloaded proposal's weight anneals 1 → 0) to sweep.
    #[serde(default)]
    pub anneal_steps: BTreeMap<String, Vec<u64>>,
    /// Learner settings by name (see `learning::LearnerConfig`); the rest keep
    /// the paper's defaults, and the rate limit defaults to 8 actor steps per
    /// learner step on walking, 16 on go-to-target-pose.
    #[serde(default)]
    pub learner: serde_yaml::Mapping,
    /// Per column id: learner settings over `learner`'s for that column
    /// alone (e.g. a policy head that starts small on the OP3).
    #[serde(default)]
    pub learner_per_column: BTreeMap<String, serde_yaml::Mapping>,
    /// Planner settings of the series that plan (see `learning::PlanningConfig`):
    /// the paper's per-column defaults, then these, then the series' own.
    #[serde(default)]
    pub planner: PlannerOverrides,
    /// The learned model trained alongside in the series that plan (layer
    /// sizes, learning rate, and its batch, drawn from replay apart from the
    /// learner's; its sequence length is replay's T).
    #[serde(default)]
    pub learned_model: Option<ModelConfig>,
    /// Train that model alongside every series' learner, whether it plans
    /// or not (the paper's pre-trained model: "trained on data from a
    /// successful agent", updated by the agent's learner in tandem, App. E).
    #[serde(default)]
    pub model_in_tandem: bool,
    /// The paper's reference lines at this budget's episode lengths,
    /// replacing the entry's `reference`.
    #[serde(default)]
    pub reference: Option<BTreeMap<String, f64>>,
    /// The pre-trained learned model (`make pretrain` on `pretrain.yaml`):
    /// trained on data of each column's trained agent.
    #[serde(default)]
    pub model: Option<ModelPretraining>,
    /// Data aggregation for those models (`mbrl aggregate`): refit on the
    /// planner's own episodes over them.
    #[serde(default)]
    pub aggregate: Option<super::aggregation::Aggregation>,
}

/// How `make pretrain` trains each column's learned model: data from the
/// column's trained policy, then the multi-step loss, then an open-loop
/// evaluation on held-out episodes.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelPretraining {
    /// Where the model's data comes from; the default, the exported policy's
    /// fresh episodes, is absent from the hash so those models keep theirs.
    #[serde(default, skip_serializing_if = "ModelData::is_policy_episodes")]
    pub data: ModelData,
    /// Episodes of data per column, of which `held_out` are kept for
    /// evaluation (with `data: agent_replay`, only the held-out ones are drawn).
    pub episodes: usize,
    pub held_out: usize,
    pub episode_length: usize,
    /// Gaussian noise added to the policy's sampled actions, one std per
    /// episode in turn (0 = the policy's own samples).
    pub action_noise: Vec<f64>,
    /// Learner steps.
    pub steps: u64,
    /// Open-loop evaluation: prediction error at 1..=`eval_horizon` steps.
    pub eval_horizon: usize,
    #[serde(default)]
    pub learner: crate::learning::ModelConfig,
    /// More episodes, until the training episodes hold this many steps
    /// (for a body whose episodes end early when it falls).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_steps: Option<usize>,
    /// Per column id: other values of `held_out`, `eval_horizon`, `min_steps`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub per_column: BTreeMap<String, ModelColumnSettings>,
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelColumnSettings {
    pub held_out: Option<usize>,
    pub eval_horizon: Option<usize>,
    pub min_steps: Option<usize>,
}

impl ModelPretraining {
    /// The settings of column `id`, its overrides applied (and no others
    /// left, so a column's settings, and their hash, name only what it runs).
    pub fn for_column(&self, id: &str) -> Self {
        let mut c = self.clone();
        c.per_column.clear();
        if let Some(o) = self.per_column.get(id) {
            c.held_out = o.held_out.unwrap_or(c.held_out);
            c.eval_horizon = o.eval_horizon.unwrap_or(c.eval_horizon);
            c.min_steps = o.min_steps.or(c.min_steps);
        }
        c
    }
}

fn two() -> usize {
    2
}

fn yes() -> bool {
    true
}

fn one_actor() -> usize {
    1
}

/// What a series asks of the agent, read by serde: a key this does not
/// list is an error naming the series and the keys it takes.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesSettings {
    /// α, the MPO term's weight (1 when absent).
    #[serde(default = "one")]
    pub alpha: f64,
    /// β, the BC weight: a number, or a list to sweep (0 when absent).
    #[serde(default)]
    pub beta: Option<BcWeights>,
    /// Probability of acting with the planner (Alg. 1).
    #[serde(default)]
    pub p_plan: f64,
    /// Transfer from the column's source task: the model (`fine_tuned` or
    /// `frozen`), and the proposal (`transferred`).
    pub model: Option<ModelTransfer>,
    pub proposal: Option<ProposalTransfer>,
    /// The learned model's kind, over the budget's `learned_model`: PETS-style
    /// stochastic heads, and the ensemble's size.
    pub stochastic_model: Option<bool>,
    pub ensemble: Option<usize>,
    /// The planner's settings (see `learning::PlanningConfig`), over the budget's.
    pub samples: Option<usize>,
    pub horizon: Option<usize>,
    pub temperature: Option<f64>,
    pub value_bootstrap: Option<bool>,
    pub value_actions: Option<usize>,
    /// Another registered planner than SMC, and its keys beyond S, H and τ.
    pub planner: Option<PlannerKind>,
    #[serde(default)]
    pub planner_settings: BTreeMap<String, SettingValue>,
}

/// β as the catalogue gives it.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged, expecting = "β: a number, or a list of numbers to sweep")]
pub enum BcWeights {
    One(f64),
    Sweep(Vec<f64>),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProposalTransfer {
    /// The source's task-agnostic proposal, mixed into the policy and annealed away.
    Transferred,
}

/// Planner settings a budget or a series gives; the rest keep the paper's.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerOverrides {
    pub samples: Option<usize>,
    pub horizon: Option<usize>,
    pub temperature: Option<f64>,
    pub value_bootstrap: Option<bool>,
    pub value_actions: Option<usize>,
    /// A registered planner other than SMC (`mppi`, `cem`).
    pub kind: Option<PlannerKind>,
    /// That planner's keys beyond S, H and τ (`iterations: 2`).
    #[serde(default)]
    pub settings: BTreeMap<String, SettingValue>,
}

impl PlannerOverrides {
    fn apply(&self, c: &mut PlanningConfig) {
        c.samples = self.samples.unwrap_or(c.samples);
        c.horizon = self.horizon.unwrap_or(c.horizon);
        c.temperature = self.temperature.unwrap_or(c.temperature);
        c.value_bootstrap = self.value_bootstrap.unwrap_or(c.value_bootstrap);
        c.value_actions = self.value_actions.unwrap_or(c.value_actions);
        c.planner = self.kind.or(c.planner);
        c.settings.extend(self.settings.iter().map(|(k, v)| (k.clone(), *v)));
    }
}

fn one() -> f64 {
    1.0
}

impl Default for SeriesSettings {
    /// A series without settings: α = 1, β = 0, no planning, no transfer.
    fn default() -> Self {
        Self {
            alpha: one(),
            beta: None,
            p_plan: 0.0,
            model: None,
            proposal: None,
            stochastic_model: None,
            ensemble: None,
            samples: None,
            horizon: None,
            temperature: None,
            value_bootstrap: None,
            value_actions: None,
            planner: None,
            planner_settings: BTreeMap::new(),
        }
    }
}

impl SeriesSettings {
    /// The β values the series runs.
    pub fn bc_weights(&self) -> Vec<f64> {
        match &self.beta {
            None => vec![0.0],
            Some(BcWeights::One(b)) => vec![*b],
            Some(BcWeights::Sweep(bs)) => bs.clone(),
        }
    }

    pub fn proposal_transfer(&self) -> bool {
        self.proposal.is_some()
    }

    pub fn planner(&self) -> PlannerOverrides {
        PlannerOverrides {
            samples: self.samples,
            horizon: self.horizon,
            temperature: self.temperature,
            value_bootstrap: self.value_bootstrap,
            value_actions: self.value_actions,
            kind: self.planner,
            settings: self.planner_settings.clone(),
        }
    }

    /// What serde cannot check: a probability, and settings that only a series that plans has.
    fn check(&self) -> Result<(), String> {
        if !(0.0..=1.0).contains(&self.p_plan) {
            return Err(format!("settings.p_plan: {} is not a probability (fix: a number in [0, 1])", self.p_plan));
        }
        if (self.planner.is_some() || !self.planner_settings.is_empty()) && self.p_plan == 0.0 {
            return Err("settings.planner / planner_settings: only a series that plans has a planner (fix: set p_plan above 0)".into());
        }
        if self.model.is_some() && self.p_plan == 0.0 {
            return Err("settings.model: a transferred model needs a planner (fix: set p_plan above 0)".into());
        }
        if self.ensemble == Some(0) {
            return Err("settings.ensemble: expected a model count of at least 1, got 0".into());
        }
        if (self.stochastic_model.is_some() || self.ensemble.is_some()) && self.p_plan == 0.0 {
            return Err("settings.stochastic_model / ensemble: only a series that plans has a model (fix: set p_plan above 0)".into());
        }
        if matches!(&self.beta, Some(BcWeights::Sweep(bs)) if bs.is_empty()) {
            return Err("settings.beta: an empty list (fix: a number, or a list of at least one)".into());
        }
        super::limits::check_weights("settings.beta", &self.bc_weights())?;
        if !self.alpha.is_finite() {
            return Err(format!("settings.alpha: must be a finite weight, got {} (fix: e.g. 1)", self.alpha));
        }
        Ok(())
    }
}

impl LearningSpec {
    /// Checks budgets and series; messages name the field.
    pub fn validate(&self, column_ids: &[&str]) -> Result<(), String> {
        let series_ids: Vec<&str> = self.series.iter().map(|s| s.id.as_str()).collect();
        super::limits::check_unique("learning.series", series_ids.iter().copied())?;
        for s in &self.series {
            s.settings.check().map_err(|e| format!("learning.series `{}`: {e}", s.id))?;
        }
        for (name, b) in &self.budgets {
            let at = format!("learning.budgets.{name}");
            b.check_counts(&at)?;
            super::limits::check_unique(&format!("{at}.columns"), b.columns.iter().flatten().map(String::as_str))?;
            super::limits::check_unique(&format!("{at}.series"), b.series.iter().flatten().map(String::as_str))?;
            for c in b.columns.iter().flatten() {
                if !column_ids.contains(&c.as_str()) {
                    return Err(format!("{at}.columns: no column `{c}` {}", known_names(c, "columns", column_ids)));
                }
            }
            let steps = b.env_steps_per_column.iter().map(|(c, v)| (c, *v));
            per_column_counts(&at, "env_steps_per_column", steps, column_ids)?;
            let lengths = b.episode_length_per_column.iter().map(|(c, v)| (c, *v as u64));
            per_column_counts(&at, "episode_length_per_column", lengths, column_ids)?;
            if let Some(agg) = &b.aggregate {
                agg.validate(column_ids).map_err(|e| format!("{at}.{e}"))?;
            }
            for c in b.reference.iter().flat_map(BTreeMap::keys) {
                column_key(&at, "reference", c, column_ids)?;
            }
            for c in b.learner_per_column.keys() {
                column_key(&at, "learner_per_column", c, column_ids)?;
            }
            for (c, ms) in &b.anneal_steps {
                column_key(&at, "anneal_steps", c, column_ids)?;
                if ms.is_empty() || ms.contains(&0) {
                    return Err(format!("{at}.anneal_steps.{c}: expected a non-empty list of positive learner-step counts, got {ms:?}"));
                }
            }
            for s in b.series.iter().flatten() {
                if !series_ids.contains(&s.as_str()) {
                    return Err(format!("{at}.series: no series `{s}` {}", known_names(s, "series", &series_ids)));
                }
            }
            learner_config(&b.learner, TaskKind::WalkForward).map_err(|e| format!("{at}.learner: {e}"))?;
            if let Some(m) = &b.learned_model {
                if m.batch == 0 || m.ensemble == 0 || m.hidden.is_empty() || m.kinematics_hidden.is_empty() || m.hidden.contains(&0) || !(m.learning_rate > 0.0 && m.learning_rate.is_finite()) {
                    return Err(format!(
                        "{at}.learned_model: batch and ensemble must be at least 1, hidden and kinematics_hidden non-empty lists of positive widths, learning_rate positive (got {m:?})"
                    ));
                }
            }
            if b.model.as_ref().is_some_and(|m| m.data == ModelData::AgentReplay) && !b.model_in_tandem {
                return Err(format!(
                    "{at}.model.data: `agent_replay` takes the model the agent's learner trained in tandem, and this budget trains none (fix: `model_in_tandem: true`, or `data: policy_episodes`)"
                ));
            }
            self.check_job_count(&at, b, column_ids)?;
            for series in &self.series {
                planning_config(&b.planner, &series.settings.planner(), BodyKind::Ant, TaskKind::WalkForward)
                    .map_err(|e| format!("{at}.planner (with series `{}`): {e}", series.id))?;
            }
        }
        Ok(())
    }
}

/// The learner's settings: the paper's defaults, the task's rate limit, then `overrides`.
pub fn learner_config(overrides: &serde_yaml::Mapping, task: TaskKind) -> Result<LearnerConfig, String> {
    let mut config: LearnerConfig = super::wording::from_value(serde_yaml::Value::Mapping(overrides.clone()))
        .map_err(|e| format!("{e} (the learner's settings: experiments/README.md)"))?;
    if !overrides.contains_key("actor_steps_per_learner_step") {
        config.actor_steps_per_learner_step = if task == TaskKind::Gttp { 16.0 } else { 8.0 };
    }
    super::limits::check_learner(&config)?;
    Ok(config)
}

/// A planning series' planner: the paper's settings for the column, then
/// the budget's, then the series' own.
pub fn planning_config(budget: &PlannerOverrides, series: &PlannerOverrides, body: BodyKind, task: TaskKind) -> Result<PlanningConfig, String> {
    let mut config = PlanningConfig::paper(body, task);
    budget.apply(&mut config);
    series.apply(&mut config);
    use super::limits::{MAX_HORIZON, MAX_SAMPLES};
    // `value_actions` may be 0 where no value is bootstrapped.
    let counts = [("samples", config.samples, 1, MAX_SAMPLES), ("horizon", config.horizon, 1, MAX_HORIZON), ("value_actions", config.value_actions, 0, MAX_SAMPLES)];
    if let Some((key, v, min, max)) = counts.into_iter().find(|(_, v, min, max)| *v < *min || *v as u64 > *max) {
        return Err(format!("{key}: must be at least {min} and at most {max}, got {v} (fix: a count in that range)"));
    }
    if !(config.temperature > 0.0 && config.temperature.is_finite()) {
        return Err(format!("temperature: must be a positive finite number, got {} (fix: e.g. 0.01)", config.temperature));
    }
    if config.planner.and_then(|k| k.info()).is_some_and(|i| !i.uses_value) {
        // Only a planner that adds a value to its advantages (SMC, App. F)
        // bootstraps: the paper's default is dropped, and asking for it is an error.
        if budget.value_bootstrap == Some(true) || series.value_bootstrap == Some(true) {
            return Err("value_bootstrap: this planner takes no value function, only SMC does (fix: leave it out with this planner)".into());
        }
        config.value_bootstrap = false;
    }
    config.normalized()
}
