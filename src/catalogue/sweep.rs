//! The hyper-parameter grid: lists of values per key, overridden by budget,
//! column and row, and every combination a row's planner uses.

use serde::{Deserialize, Serialize};

use crate::job::{CemParams, Params, PlannerKind, PlannerParams, SmcParams};

/// Lists of hyper-parameter values; every combination relevant to a row's planner is run.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    pub horizon: Option<Vec<i64>>,
    pub samples: Option<Vec<i64>>,
    pub proposal_std: Option<Vec<f64>>,
    pub temperature: Option<Vec<f64>>,
    pub elite_fraction: Option<Vec<f64>>,
    pub iterations: Option<Vec<i64>>,
    pub init_std: Option<Vec<f64>>,
    /// CEM: warm-start each plan from the previous one, shifted by a step (not in Alg. 3).
    pub warm_start: Option<Vec<bool>>,
    /// Planners: a particle whose body fell earns no further reward (the paper is silent).
    pub fall_termination: Option<Vec<bool>>,
}

/// The most values one sweep list takes, and the most settings one cell's
/// sweep may make: far past the paper's grids (6 values, 72 settings), and
/// short of a grid whose combinations would not fit in memory.
pub const MAX_VALUES: usize = 1_000;
pub const MAX_SETTINGS: usize = 10_000;

/// Upper bounds of the integer keys: S = 25,600 and H = 30 are the paper's largest.
const INT_LIMITS: [(&str, i64); 3] = [("horizon", 10_000), ("samples", 1_000_000), ("iterations", 1_000)];

/// Every index tuple of a grid with these axis lengths, the last axis
/// varying fastest (the order nested loops over the axes give).
pub fn cartesian(lengths: &[usize]) -> Vec<Vec<usize>> {
    lengths.iter().fold(vec![vec![]], |tuples, &n| {
        tuples.iter().flat_map(|t| (0..n).map(move |i| t.iter().copied().chain([i]).collect())).collect()
    })
}

impl Sweep {
    /// Keys a planner needs that this sweep does not set.
    pub fn missing_for(&self, planner: PlannerKind) -> Vec<&'static str> {
        let needed: &[(&str, bool)] = match planner {
            PlannerKind::None => &[],
            PlannerKind::Smc => &[("horizon", self.horizon.is_some()), ("samples", self.samples.is_some()), ("temperature", self.temperature.is_some())],
            PlannerKind::Cem => &[
                ("horizon", self.horizon.is_some()),
                ("samples", self.samples.is_some()),
                ("elite_fraction", self.elite_fraction.is_some()),
                ("iterations", self.iterations.is_some()),
                ("init_std", self.init_std.is_some()),
            ],
        };
        needed.iter().filter(|(_, set)| !set).map(|(key, _)| *key).collect()
    }

    /// This sweep with every key that `over` sets replaced.
    pub fn overridden_by(&self, over: &Sweep) -> Sweep {
        fn pick<T: Clone>(over: &Option<T>, base: &Option<T>) -> Option<T> {
            over.clone().or_else(|| base.clone())
        }
        Sweep {
            horizon: pick(&over.horizon, &self.horizon),
            samples: pick(&over.samples, &self.samples),
            proposal_std: pick(&over.proposal_std, &self.proposal_std),
            temperature: pick(&over.temperature, &self.temperature),
            elite_fraction: pick(&over.elite_fraction, &self.elite_fraction),
            iterations: pick(&over.iterations, &self.iterations),
            init_std: pick(&over.init_std, &self.init_std),
            warm_start: pick(&over.warm_start, &self.warm_start),
            fall_termination: pick(&over.fall_termination, &self.fall_termination),
        }
    }

    /// The lists `planner` combines, by key (an absent option counts once).
    fn axes(&self, planner: PlannerKind) -> Vec<(&'static str, usize)> {
        fn len<T>(v: &Option<Vec<T>>) -> usize {
            v.as_ref().map_or(1, Vec::len)
        }
        let mut axes = vec![("proposal_std", len(&self.proposal_std))];
        let (h, s, f) = (("horizon", len(&self.horizon)), ("samples", len(&self.samples)), ("fall_termination", len(&self.fall_termination)));
        match planner {
            PlannerKind::None => {}
            PlannerKind::Smc => axes.extend([h, s, ("temperature", len(&self.temperature)), f]),
            PlannerKind::Cem => axes.extend([
                h,
                s,
                ("elite_fraction", len(&self.elite_fraction)),
                ("iterations", len(&self.iterations)),
                ("init_std", len(&self.init_std)),
                ("warm_start", len(&self.warm_start)),
                f,
            ]),
        }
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
    /// σ, then H, S, then the planner's own keys, then its options.
    pub fn settings(&self, planner: PlannerKind) -> Result<Vec<Params>, String> {
        let stds = self.proposal_std.clone().unwrap_or_else(|| vec![1.0]);
        if let Some(key) = self.missing_for(planner).first() {
            return Err(format!("sweep.{key}: missing, and a {planner:?} row needs it"));
        }
        // Refused before the combinations are made: they would not fit in memory.
        let (n, key) = self.count(planner);
        if n > MAX_SETTINGS {
            return Err(format!("sweep: {n} settings, more than {MAX_SETTINGS} (fix: fewer values, e.g. in `sweep.{key}`)"));
        }
        let ints = |v: &Option<Vec<i64>>| -> Vec<usize> { v.iter().flatten().map(|x| *x as usize).collect() };
        let floats = |v: &Option<Vec<f64>>| -> Vec<f64> { v.clone().unwrap_or_default() };
        // An option the sweep leaves out stays unset, so job ids from before it stay stable.
        let option = |v: &Option<Vec<bool>>| -> Vec<Option<bool>> { v.as_ref().map_or(vec![None], |v| v.iter().map(|b| Some(*b)).collect()) };
        let (h, s, falls) = (ints(&self.horizon), ints(&self.samples), option(&self.fall_termination));
        let planners: Vec<PlannerParams> = match planner {
            PlannerKind::None => vec![PlannerParams::None],
            PlannerKind::Smc => {
                let temps = floats(&self.temperature);
                cartesian(&[h.len(), s.len(), temps.len(), falls.len()])
                    .into_iter()
                    .map(|i| PlannerParams::Smc(SmcParams { horizon: h[i[0]], samples: s[i[1]], temperature: temps[i[2]], fall_termination: falls[i[3]] }))
                    .collect()
            }
            PlannerKind::Cem => {
                let (elite, iters, init) = (floats(&self.elite_fraction), ints(&self.iterations), floats(&self.init_std));
                let warm = option(&self.warm_start);
                cartesian(&[h.len(), s.len(), elite.len(), iters.len(), init.len(), warm.len(), falls.len()])
                    .into_iter()
                    .map(|i| {
                        PlannerParams::Cem(CemParams {
                            horizon: h[i[0]],
                            samples: s[i[1]],
                            elite_fraction: elite[i[2]],
                            iterations: iters[i[3]],
                            init_std: init[i[4]],
                            warm_start: warm[i[5]],
                            fall_termination: falls[i[6]],
                        })
                    })
                    .collect()
            }
        };
        Ok(stds.iter().flat_map(|&proposal_std| planners.iter().map(move |planner| Params { proposal_std, planner: planner.clone() })).collect())
    }

    /// Checks every list: positive counts, positive finite scales, fractions
    /// in (0, 1], no empty list, none longer than [`MAX_VALUES`]. `at` names
    /// the sweep in the messages.
    pub fn check(&self, at: &str) -> Result<(), String> {
        let ints = [&self.horizon, &self.samples, &self.iterations];
        for ((name, max), vals) in INT_LIMITS.into_iter().zip(ints) {
            for (i, v) in vals.iter().flatten().enumerate() {
                if *v < 1 {
                    return Err(format!("{at}.{name}[{i}]: must be a positive integer, got {v} (fix: use 1 or more)"));
                }
                if *v > max {
                    return Err(format!("{at}.{name}[{i}]: must be a positive integer at most {max}, got {v} (fix: a smaller value)"));
                }
            }
        }
        let positive = [("proposal_std", &self.proposal_std), ("temperature", &self.temperature), ("init_std", &self.init_std)];
        for (name, vals) in positive {
            for (i, v) in vals.iter().flatten().enumerate() {
                if !(*v > 0.0 && v.is_finite()) {
                    return Err(format!("{at}.{name}[{i}]: must be a positive number, got {v} (fix: use a value > 0)"));
                }
            }
        }
        for (i, v) in self.elite_fraction.iter().flatten().enumerate() {
            if !(*v > 0.0 && *v <= 1.0) {
                return Err(format!("{at}.elite_fraction[{i}]: must lie in (0, 1], got {v}"));
            }
        }
        let lengths = [
            ("horizon", self.horizon.as_ref().map(Vec::len)),
            ("samples", self.samples.as_ref().map(Vec::len)),
            ("proposal_std", self.proposal_std.as_ref().map(Vec::len)),
            ("temperature", self.temperature.as_ref().map(Vec::len)),
            ("elite_fraction", self.elite_fraction.as_ref().map(Vec::len)),
            ("iterations", self.iterations.as_ref().map(Vec::len)),
            ("init_std", self.init_std.as_ref().map(Vec::len)),
            ("warm_start", self.warm_start.as_ref().map(Vec::len)),
            ("fall_termination", self.fall_termination.as_ref().map(Vec::len)),
        ];
        if let Some((name, Some(len))) = lengths.iter().find(|(_, len)| len.is_some_and(|n| n > MAX_VALUES)) {
            return Err(format!("{at}.{name}: {len} values, more than {MAX_VALUES} (fix: a shorter list)"));
        }
        match lengths.iter().find(|(_, len)| *len == Some(0)) {
            Some((name, _)) => Err(format!("{at}.{name}: empty list (fix: give at least one value, or leave the key out)")),
            None => Ok(()),
        }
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

    #[test]
    fn each_planner_gets_only_its_keys() {
        let sweep = Sweep {
            horizon: Some(vec![5, 10]),
            samples: Some(vec![100]),
            proposal_std: Some(vec![0.5, 1.0]),
            temperature: Some(vec![0.1]),
            elite_fraction: Some(vec![0.1]),
            iterations: Some(vec![2, 4]),
            init_std: Some(vec![1.0]),
            warm_start: Some(vec![true]),
            fall_termination: None,
        };
        assert_eq!(sweep.settings(PlannerKind::None).unwrap().len(), 2);
        let smc = sweep.settings(PlannerKind::Smc).unwrap();
        assert_eq!(smc.len(), 2 * 2);
        assert!(smc.iter().all(|p| p.flat().iterations.is_none() && p.flat().warm_start.is_none()));
        let cem = sweep.settings(PlannerKind::Cem).unwrap();
        assert_eq!(cem.len(), 2 * 2 * 2);
        assert!(cem.iter().all(|p| p.flat().temperature.is_none() && p.flat().warm_start == Some(true)));
        let mut no_temperature = sweep.clone();
        no_temperature.temperature = None;
        assert!(no_temperature.settings(PlannerKind::Smc).unwrap_err().contains("temperature"));
        assert_eq!(sweep.count(PlannerKind::Cem).0, cem.len());
        assert_eq!(sweep.count(PlannerKind::Smc).0, smc.len());
    }

    #[test]
    fn a_grid_too_large_to_hold_is_refused_before_it_is_made() {
        let long: Vec<i64> = (1..=1_000).collect();
        let sweep = Sweep { horizon: Some(long.clone()), samples: Some(long), temperature: Some(vec![0.1]), ..Sweep::default() };
        assert_eq!(sweep.count(PlannerKind::Smc).0, 1_000_000);
        assert!(sweep.settings(PlannerKind::Smc).unwrap_err().contains("more than 10000"));
        let e = Sweep { samples: Some((1..=1_001).collect()), ..Sweep::default() }.check("sweep").unwrap_err();
        assert!(e.contains("sweep.samples: 1001 values"), "{e}");
        let e = Sweep { samples: Some(vec![10_000_000]), ..Sweep::default() }.check("sweep").unwrap_err();
        assert!(e.contains("sweep.samples[0]") && e.contains("at most 1000000"), "{e}");
    }
}
