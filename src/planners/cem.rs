//! Cross-entropy method planning (Alg. 3): a Gaussian over open-loop action
//! sequences, initialised by rolling the proposal through the model, refined
//! for `iterations` rounds towards the top `elite_fraction` of sampled plans.

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::{fill_rows, Plan, Planner, PlanningParts};

/// Weights of the exponential averages of the plan's mean and std (Alg. 3).
pub const ALPHA_MEAN: f64 = 0.9;
pub const ALPHA_STD: f64 = 0.5;

#[derive(Clone, Debug, PartialEq)]
pub struct CemConfig {
    pub horizon: usize,
    pub samples: usize,
    pub elite_fraction: f64,
    pub iterations: usize,
    pub init_std: f64,
    /// Per-dimension action bounds; candidates are clipped to them.
    pub action_range: Vec<[f64; 2]>,
    /// Start from the previous plan's mean shifted by one step (the last step
    /// padded with the middle of the action range), as MJPC and mbrl-lib do,
    /// instead of a fresh proposal rollout. Alg. 3 has no warm start: off by default.
    pub warm_start: bool,
}

pub struct Cem {
    pub config: CemConfig,
    mean: Vec<f64>,
    std: Vec<f64>,
    candidates: Vec<f64>,
    returns: Vec<f64>,
    order: Vec<usize>,
    states: Vec<f64>,
    obs: Vec<f64>,
    next_obs: Vec<f64>,
    /// The previous plan's mean is valid for a warm start.
    warm: bool,
}

impl Cem {
    pub fn new(config: CemConfig) -> Self {
        Self {
            config,
            mean: vec![],
            std: vec![],
            candidates: vec![],
            returns: vec![],
            order: vec![],
            states: vec![],
            obs: vec![],
            next_obs: vec![],
            warm: false,
        }
    }

    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// Number of elite plans kept from `samples` candidates (at least one).
    pub fn elite_count(&self) -> usize {
        ((self.config.elite_fraction * self.config.samples as f64).ceil() as usize).clamp(1, self.config.samples)
    }
}

impl Planner for Cem {
    fn plan(&mut self, parts: PlanningParts<'_>, state: &[f64], obs: &[f64], rng: &mut ChaCha8Rng) -> Plan {
        let PlanningParts { model, proposal, reward, .. } = parts;
        let (h, s) = (self.config.horizon.max(1), self.config.samples);
        let (sl, ol, al) = (model.state_len(), model.obs_len(), model.action_len());
        let plan_len = h * al;
        let mut warnings = 0;

        if self.config.warm_start && self.warm && self.mean.len() == plan_len {
            // Warm start: the previous mean, one step on; the new last step at the range's middle.
            self.mean.copy_within(al.., 0);
            for (j, x) in self.mean[plan_len - al..].iter_mut().enumerate() {
                let [lo, hi] = self.config.action_range[j];
                *x = 0.5 * (lo + hi);
            }
        } else {
            // Initial plan: one rollout of the proposal through the model.
            self.mean.resize(plan_len, 0.0);
            self.states.clear();
            self.states.extend_from_slice(state);
            self.obs.clear();
            self.obs.extend_from_slice(obs);
            self.next_obs.resize(ol, 0.0);
            for t in 0..h {
                let a = &mut self.mean[t * al..(t + 1) * al];
                proposal.sample(&self.obs, rng, a);
                if t + 1 < h {
                    warnings += model.step(&mut self.states, a, &mut self.next_obs);
                    std::mem::swap(&mut self.obs, &mut self.next_obs);
                }
            }
        }
        self.warm = true;
        self.std.clear();
        self.std.resize(plan_len, self.config.init_std);

        self.candidates.resize(s * plan_len, 0.0);
        self.returns.resize(s, 0.0);
        self.states.resize(s * sl, 0.0);
        self.obs.resize(s * ol, 0.0);
        let elites = self.elite_count();
        for _ in 0..self.config.iterations.max(1) {
            for c in self.candidates.chunks_mut(plan_len) {
                for (j, x) in c.iter_mut().enumerate() {
                    let z: f64 = StandardNormal.sample(rng);
                    let [lo, hi] = self.config.action_range[j % al];
                    *x = (self.mean[j] + self.std[j] * z).clamp(lo, hi);
                }
            }
            // Open-loop evaluation of every candidate (the model rolls each
            // through the whole horizon where it can).
            fill_rows(&mut self.states, state);
            fill_rows(&mut self.obs, obs);
            self.returns.iter_mut().for_each(|r| *r = 0.0);
            warnings += model.rollout(&mut self.states, &mut self.obs, &self.candidates, h, reward, &mut self.returns);
            // Rank by return, best first; NaN-free because non-finite became -inf.
            self.order.clear();
            self.order.extend(0..s);
            let returns = &self.returns;
            self.order.sort_by(|&a, &b| returns[b].total_cmp(&returns[a]));
            for j in 0..plan_len {
                let elite = self.order[..elites].iter().map(|&k| self.candidates[k * plan_len + j]);
                let mean = elite.clone().sum::<f64>() / elites as f64;
                let var = elite.map(|x| (x - mean) * (x - mean)).sum::<f64>() / elites as f64;
                self.mean[j] = (1.0 - ALPHA_MEAN) * self.mean[j] + ALPHA_MEAN * mean;
                self.std[j] = (1.0 - ALPHA_STD) * self.std[j] + ALPHA_STD * var.sqrt();
            }
        }
        Plan { action: self.mean[..al].to_vec(), warnings }
    }

    fn reset(&mut self) {
        self.warm = false;
    }
}
