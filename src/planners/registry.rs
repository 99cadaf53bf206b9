//! The planners a catalogue row may name: [`PLANNERS`], each declared in
//! its own file as a [`PlannerInfo`]. A new planner is its file and one
//! line of that list.

use std::fmt;
use std::sync::LazyLock;

use serde::{Deserialize, Serialize};

use super::info::{PlannerInfo, COMMON_OPTIONS};
use super::settings::{Key, Settings};

/// Every planner, by name.
pub static PLANNERS: [&PlannerInfo; 3] = [&super::smc::INFO, &super::cem::INFO, &super::mppi::INFO];

/// A row's planner: none (the proposal acts alone) or a registered one.
#[derive(Clone, Copy)]
pub struct PlannerKind(Option<&'static PlannerInfo>);

impl PlannerKind {
    pub const NONE: PlannerKind = PlannerKind(None);

    /// The registered planner `name` (`none` is [`PlannerKind::NONE`]).
    pub fn named(name: &str) -> Option<PlannerKind> {
        match name {
            "none" => Some(Self::NONE),
            _ => PLANNERS.iter().find(|p| p.name == name).map(|p| PlannerKind(Some(p))),
        }
    }

    pub fn info(self) -> Option<&'static PlannerInfo> {
        self.0
    }

    pub fn is_none(self) -> bool {
        self.0.is_none()
    }

    pub fn name(self) -> &'static str {
        self.0.map_or("none", |p| p.name)
    }

    pub fn label(self) -> &'static str {
        self.0.map_or("–", |p| p.label)
    }

    /// The keys a sweep combines for this planner, in its grid's order: its
    /// own, then its options, then the common options.
    pub fn grid_keys(self) -> Vec<Key> {
        match self.0 {
            None => vec![],
            Some(p) => p.keys.iter().chain(p.options).chain(&COMMON_OPTIONS).copied().collect(),
        }
    }

    /// Model steps per action at `settings`, as the planner declares them;
    /// `None` for no planner or settings it cannot run with.
    pub fn model_steps(self, settings: &Settings) -> Option<u64> {
        self.0.and_then(|p| (p.model_steps)(settings).ok())
    }

    /// Whether `key` may be set for this planner.
    pub fn takes(self, key: Key) -> bool {
        self.grid_keys().contains(&key)
    }
}

/// Every name a row's `planner` may take, for messages.
pub fn planner_names() -> &'static [&'static str] {
    static NAMES: LazyLock<Vec<&'static str>> = LazyLock::new(|| std::iter::once("none").chain(PLANNERS.iter().map(|p| p.name)).collect());
    &NAMES
}

impl PartialEq for PlannerKind {
    fn eq(&self, other: &Self) -> bool {
        self.name() == other.name()
    }
}

impl Eq for PlannerKind {}

impl fmt::Debug for PlannerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for PlannerKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for PlannerKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        // A visitor, so that a bad name is reported at its field's path.
        struct Name;
        impl serde::de::Visitor<'_> for Name {
            type Value = PlannerKind;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "one of {}", planner_names().join(", "))
            }
            fn visit_str<E: serde::de::Error>(self, name: &str) -> Result<PlannerKind, E> {
                PlannerKind::named(name).ok_or_else(|| E::unknown_variant(name, planner_names()))
            }
        }
        d.deserialize_str(Name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_round_trip() {
        let names = planner_names();
        for (i, n) in names.iter().enumerate() {
            assert!(!names[..i].contains(n), "{n} registered twice");
            assert_eq!(PlannerKind::named(n).unwrap().name(), *n);
        }
        assert_eq!(serde_json::to_string(&PlannerKind::named("smc").unwrap()).unwrap(), "\"smc\"");
        let e = serde_yaml::from_str::<PlannerKind>("smcc").unwrap_err().to_string();
        assert!(e.contains("smcc") && e.contains("`mppi`"), "{e}");
    }

    #[test]
    fn every_planner_takes_horizon_and_samples_first_and_fall_termination_last() {
        for p in PLANNERS {
            let keys = PlannerKind::named(p.name).unwrap().grid_keys();
            assert_eq!(keys[..2], [Key::Horizon, Key::Samples], "{}", p.name);
            assert_eq!(keys.last(), Some(&Key::FallTermination), "{}", p.name);
        }
    }
}
