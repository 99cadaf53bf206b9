//! The hyper-parameter grid: lists of values per key, overridden by budget,
//! column and row, and every combination a row's planner uses. The keys
//! are the planners' (`planners::KEYS`), each with its declared type and
//! limits; a planner's declaration says which it combines.

use std::collections::BTreeMap;
use std::fmt;

use serde::de::{MapAccess, Visitor};
use serde::{Deserialize, Serialize};

use crate::job::{Key, Params, PlannerKind, SettingValue, Settings};
use crate::planners::{KeyType, KEYS};

/// Lists of hyper-parameter values; every combination relevant to a row's planner is run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sweep {
    pub proposal_std: Option<Vec<f64>>,
    /// The planner keys this sweep sets, each with its list.
    pub values: BTreeMap<Key, Values>,
}

/// One key's list, of the key's type.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    Counts(Vec<i64>),
    Numbers(Vec<f64>),
    Flags(Vec<bool>),
}

impl Values {
    fn len(&self) -> usize {
        match self {
            Values::Counts(v) => v.len(),
            Values::Numbers(v) => v.len(),
            Values::Flags(v) => v.len(),
        }
    }

    /// The list as settings (counts already checked positive by [`Sweep::check`]).
    fn settings(&self) -> Vec<SettingValue> {
        match self {
            Values::Counts(v) => v.iter().map(|&n| SettingValue::Count(n.max(0) as usize)).collect(),
            Values::Numbers(v) => v.iter().map(|&x| SettingValue::Number(x)).collect(),
            Values::Flags(v) => v.iter().map(|&b| SettingValue::Flag(b)).collect(),
        }
    }
}

/// The most values one sweep list takes, and the most settings one cell's
/// sweep may make: far past the paper's grids (6 values, 72 settings), and
/// short of a grid whose combinations would not fit in memory.
pub const MAX_VALUES: usize = 1_000;
pub const MAX_SETTINGS: usize = 10_000;

/// Every index tuple of a grid with these axis lengths, the last axis
/// varying fastest (the order nested loops over the axes give).
pub fn cartesian(lengths: &[usize]) -> Vec<Vec<usize>> {
    lengths.iter().fold(vec![vec![]], |tuples, &n| {
        tuples.iter().flat_map(|t| (0..n).map(move |i| t.iter().copied().chain([i]).collect())).collect()
    })
}

impl Sweep {
    /// This sweep with `key` set to `values` (for code and tests).
    pub fn with(mut self, key: Key, values: Values) -> Self {
        self.values.insert(key, values);
        self
    }

    /// Keys a planner needs that this sweep does not set.
    pub fn missing_for(&self, planner: PlannerKind) -> Vec<&'static str> {
        let needed = planner.info().map_or(&[][..], |p| p.keys);
        needed.iter().filter(|k| !self.values.contains_key(k)).map(|k| k.name()).collect()
    }

    /// This sweep with every key that `over` sets replaced.
    pub fn overridden_by(&self, over: &Sweep) -> Sweep {
        let mut values = self.values.clone();
        values.extend(over.values.iter().map(|(k, v)| (*k, v.clone())));
        Sweep { proposal_std: over.proposal_std.clone().or_else(|| self.proposal_std.clone()), values }
    }

    /// The lists `planner` combines, by key (an absent option counts once).
    fn axes(&self, planner: PlannerKind) -> Vec<(&'static str, usize)> {
        let mut axes = vec![("proposal_std", self.proposal_std.as_ref().map_or(1, Vec::len))];
        axes.extend(planner.grid_keys().into_iter().map(|k| (k.name(), self.values.get(&k).map_or(1, Values::len))));
        axes
    }

    /// How many settings [`Sweep::settings`] makes for `planner`, counted
    /// without making them (saturating), and the key of its longest list.
    pub fn count(&self, planner: PlannerKind) -> (usize, &'static str) {
        let axes = self.axes(planner);
        let longest = axes.iter().max_by_key(|(_, n)| *n).map_or("proposal_std", |(k, _)| *k);
        (axes.iter().fold(1usize, |n, (_, len)| n.saturating_mul(*len)), longest)
    }

    /// Every combination of the keys `planner` uses, in the grid's order:
    /// σ, then the planner's keys as it declares them, then its options.
    pub fn settings(&self, planner: PlannerKind) -> Result<Vec<Params>, String> {
        let stds = self.proposal_std.clone().unwrap_or_else(|| vec![1.0]);
        if let Some(key) = self.missing_for(planner).first() {
            return Err(format!("sweep.{key}: missing, and a {planner} row needs it"));
        }
        // Refused before the combinations are made: they would not fit in memory.
        let (n, key) = self.count(planner);
        if n > MAX_SETTINGS {
            return Err(format!("sweep: {n} settings, more than {MAX_SETTINGS} (fix: fewer values, e.g. in `sweep.{key}`)"));
        }
        // An option the sweep leaves out stays unset, so job ids from before it stay stable.
        let keys = planner.grid_keys();
        let lists: Vec<Vec<Option<SettingValue>>> =
            keys.iter().map(|k| self.values.get(k).map_or(vec![None], |v| v.settings().into_iter().map(Some).collect())).collect();
        let settings: Vec<Settings> = cartesian(&lists.iter().map(Vec::len).collect::<Vec<_>>())
            .into_iter()
            .map(|i| keys.iter().zip(&lists).zip(i).fold(Settings::default(), |s, ((k, list), j)| match list[j] {
                Some(v) => s.with(*k, v),
                None => s,
            }))
            .collect();
        Ok(stds.iter().flat_map(|&proposal_std| settings.iter().map(move |s| Params { proposal_std, planner, settings: s.clone() })).collect())
    }

    /// Checks every list against its key's type (counts from 1 to the key's
    /// limit, positive finite numbers, fractions in (0, 1]), no empty list,
    /// none longer than [`MAX_VALUES`]. `at` names the sweep in the messages.
    pub fn check(&self, at: &str) -> Result<(), String> {
        for (i, v) in self.proposal_std.iter().flatten().enumerate() {
            KeyType::Positive.check_number(*v).map_err(|e| format!("{at}.proposal_std[{i}]: {e}"))?;
        }
        for (key, values) in &self.values {
            let name = key.name();
            match values {
                Values::Counts(v) => {
                    let KeyType::Count { max } = key.info().ty else { unreachable!("counts are parsed for count keys only") };
                    for (i, n) in v.iter().enumerate() {
                        if *n < 1 {
                            return Err(format!("{at}.{name}[{i}]: must be a positive integer, got {n} (fix: use 1 or more)"));
                        }
                        if *n > max {
                            return Err(format!("{at}.{name}[{i}]: must be a positive integer at most {max}, got {n} (fix: a smaller value)"));
                        }
                    }
                }
                Values::Numbers(v) => {
                    for (i, x) in v.iter().enumerate() {
                        key.info().ty.check_number(*x).map_err(|e| format!("{at}.{name}[{i}]: {e}"))?;
                    }
                }
                Values::Flags(_) => {}
            }
        }
        let lengths = std::iter::once(("proposal_std", self.proposal_std.as_ref().map(Vec::len)))
            .chain(self.values.iter().map(|(k, v)| (k.name(), Some(v.len()))))
            .collect::<Vec<_>>();
        if let Some((name, Some(len))) = lengths.iter().find(|(_, len)| len.is_some_and(|n| n > MAX_VALUES)) {
            return Err(format!("{at}.{name}: {len} values, more than {MAX_VALUES} (fix: a shorter list)"));
        }
        match lengths.iter().find(|(_, len)| *len == Some(0)) {
            Some((name, _)) => Err(format!("{at}.{name}: empty list (fix: give at least one value, or leave the key out)")),
            None => Ok(()),
        }
    }
}

/// Every name a sweep takes, for the unknown-key message.
fn sweep_keys() -> &'static [&'static str] {
    static NAMES: std::sync::LazyLock<Vec<&'static str>> = std::sync::LazyLock::new(|| std::iter::once("proposal_std").chain(KEYS.iter().map(|k| k.name)).collect());
    &NAMES
}

impl<'de> Deserialize<'de> for Sweep {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct SweepVisitor;
        impl<'de> Visitor<'de> for SweepVisitor {
            type Value = Sweep;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a map from hyper-parameter names to lists of values")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Sweep, A::Error> {
                use serde::de::Error;
                let mut sweep = Sweep::default();
                while let Some(name) = map.next_key::<String>()? {
                    // A key given as null counts as left out.
                    if name == "proposal_std" {
                        if sweep.proposal_std.is_some() {
                            return Err(A::Error::duplicate_field("proposal_std"));
                        }
                        sweep.proposal_std = map.next_value()?;
                        continue;
                    }
                    let key = Key::named(&name).ok_or_else(|| A::Error::unknown_field(&name, sweep_keys()))?;
                    let values = match key.info().ty {
                        KeyType::Count { .. } => map.next_value::<Option<Vec<i64>>>()?.map(Values::Counts),
                        KeyType::Positive | KeyType::Fraction => map.next_value::<Option<Vec<f64>>>()?.map(Values::Numbers),
                        KeyType::Flag => map.next_value::<Option<Vec<bool>>>()?.map(Values::Flags),
                    };
                    if let Some(values) = values {
                        if sweep.values.insert(key, values).is_some() {
                            return Err(A::Error::duplicate_field(key.name()));
                        }
                    }
                }
                Ok(sweep)
            }
        }
        d.deserialize_map(SweepVisitor)
    }
}

impl Serialize for Sweep {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(None)?;
        if let Some(stds) = &self.proposal_std {
            map.serialize_entry("proposal_std", stds)?;
        }
        for (key, values) in &self.values {
            match values {
                Values::Counts(v) => map.serialize_entry(key.name(), v)?,
                Values::Numbers(v) => map.serialize_entry(key.name(), v)?,
                Values::Flags(v) => map.serialize_entry(key.name(), v)?,
            }
        }
        map.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_product_varies_the_last_axis_fastest() {
        assert_eq!(cartesian(&[2, 3]), vec![vec![0, 0], vec![0, 1], vec![0, 2], vec![1, 0], vec![1, 1], vec![1, 2]]);
        assert_eq!(cartesian(&[2, 0]), Vec::<Vec<usize>>::new());
        assert_eq!(cartesian(&[]), vec![Vec::<usize>::new()]);
    }

    fn smc() -> PlannerKind {
        PlannerKind::named("smc").unwrap()
    }

    fn cem() -> PlannerKind {
        PlannerKind::named("cem").unwrap()
    }

    #[test]
    fn each_planner_gets_only_its_keys() {
        let sweep = Sweep { proposal_std: Some(vec![0.5, 1.0]), ..Sweep::default() }
            .with(Key::Horizon, Values::Counts(vec![5, 10]))
            .with(Key::Samples, Values::Counts(vec![100]))
            .with(Key::Temperature, Values::Numbers(vec![0.1]))
            .with(Key::EliteFraction, Values::Numbers(vec![0.1]))
            .with(Key::Iterations, Values::Counts(vec![2, 4]))
            .with(Key::InitStd, Values::Numbers(vec![1.0]))
            .with(Key::WarmStart, Values::Flags(vec![true]));
        assert_eq!(sweep.settings(PlannerKind::NONE).unwrap().len(), 2);
        let smc_settings = sweep.settings(smc()).unwrap();
        assert_eq!(smc_settings.len(), 2 * 2);
        assert!(smc_settings.iter().all(|p| p.get(Key::Iterations).is_none() && p.get(Key::WarmStart).is_none()));
        let cem_settings = sweep.settings(cem()).unwrap();
        assert_eq!(cem_settings.len(), 2 * 2 * 2);
        assert!(cem_settings.iter().all(|p| p.get(Key::Temperature).is_none() && p.get(Key::WarmStart) == Some(SettingValue::Flag(true))));
        let mut no_temperature = sweep.clone();
        no_temperature.values.remove(&Key::Temperature);
        assert!(no_temperature.settings(smc()).unwrap_err().contains("temperature"));
        assert_eq!(sweep.count(cem()).0, cem_settings.len());
        assert_eq!(sweep.count(smc()).0, smc_settings.len());
    }

    #[test]
    fn a_grid_too_large_to_hold_is_refused_before_it_is_made() {
        let long: Vec<i64> = (1..=1_000).collect();
        let sweep = Sweep::default()
            .with(Key::Horizon, Values::Counts(long.clone()))
            .with(Key::Samples, Values::Counts(long))
            .with(Key::Temperature, Values::Numbers(vec![0.1]));
        assert_eq!(sweep.count(smc()).0, 1_000_000);
        assert!(sweep.settings(smc()).unwrap_err().contains("more than 10000"));
        let e = Sweep::default().with(Key::Samples, Values::Counts((1..=1_001).collect())).check("sweep").unwrap_err();
        assert!(e.contains("sweep.samples: 1001 values"), "{e}");
        let e = Sweep::default().with(Key::Samples, Values::Counts(vec![10_000_000])).check("sweep").unwrap_err();
        assert!(e.contains("sweep.samples[0]") && e.contains("at most 1000000"), "{e}");
    }

    #[test]
    fn keys_parse_by_their_declared_type_and_unknown_ones_are_named() {
        let s: Sweep = serde_yaml::from_str("{horizon: [10], temperature: [1], warm_start: [true], proposal_std: [0.5], init_std: null}").unwrap();
        assert!(!s.values.contains_key(&Key::InitStd), "null is left out");
        assert_eq!(s.values[&Key::Temperature], Values::Numbers(vec![1.0]));
        assert_eq!(s.values[&Key::WarmStart], Values::Flags(vec![true]));
        assert_eq!(serde_yaml::from_str::<Sweep>(&serde_yaml::to_string(&s).unwrap()).unwrap(), s);
        let e = serde_yaml::from_str::<Sweep>("{horizon: [1.5]}").unwrap_err().to_string();
        assert!(e.contains("horizon") && e.contains("1.5") && e.contains("i64"), "{e}");
        let e = serde_yaml::from_str::<Sweep>("{horizons: [10]}").unwrap_err().to_string();
        assert!(e.contains("unknown field `horizons`") && e.contains("`horizon`"), "{e}");
    }
}
