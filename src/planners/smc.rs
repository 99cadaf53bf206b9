//! Sequential Monte Carlo planning (Alg. 2): particles follow the proposal
//! through the model and are resampled at every step with weights
//! `exp(A / τ)`; the first action of a uniformly chosen survivor is returned.
//! The advantage is the step reward, or with a value function (value
//! bootstrapping) the one-step advantage `r + γ V(s') − V(s)` of Piché et al.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::info::PlannerInfo;
use super::settings::{Key, Settings};
use super::{copy_row, fill_rows, Plan, Planner, PlanningParts};

pub static INFO: PlannerInfo = PlannerInfo {
    name: "smc",
    label: "SMC",
    keys: &[Key::Horizon, Key::Samples, Key::Temperature],
    options: &[],
    model_steps: |s| {
        let c = SmcConfig::from_settings(s)?;
        Ok((c.samples * c.horizon) as u64)
    },
    build: |s, _| Ok(Box::new(Smc::new(SmcConfig::from_settings(s)?))),
    uses_value: true,
};

#[derive(Clone, Debug, PartialEq)]
pub struct SmcConfig {
    pub horizon: usize,
    pub samples: usize,
    pub temperature: f64,
}

impl SmcConfig {
    pub fn from_settings(s: &Settings) -> Result<Self, String> {
        Ok(Self { horizon: s.required_count(Key::Horizon)?, samples: s.required_count(Key::Samples)?, temperature: s.required_number(Key::Temperature)? })
    }
}

/// SMC with its particle buffers kept between calls (no allocation per plan).
pub struct Smc {
    pub config: SmcConfig,
    states: Vec<f64>,
    obs: Vec<f64>,
    next_obs: Vec<f64>,
    actions: Vec<f64>,
    first_actions: Vec<f64>,
    rewards: Vec<f64>,
    weights: Vec<f64>,
    indices: Vec<usize>,
    uniforms: Vec<f64>,
    scratch: Vec<f64>,
    /// Whether each particle was terminal before the current step.
    terminal: Vec<bool>,
    /// With a value function: V of each particle's current and next state.
    values: Vec<f64>,
    next_values: Vec<f64>,
}

impl Smc {
    pub fn new(config: SmcConfig) -> Self {
        Self {
            config,
            states: vec![],
            obs: vec![],
            next_obs: vec![],
            actions: vec![],
            first_actions: vec![],
            rewards: vec![],
            weights: vec![],
            indices: vec![],
            uniforms: vec![],
            scratch: vec![],
            terminal: vec![],
            values: vec![],
            next_values: vec![],
        }
    }
}

/// Resampling weights `exp(A/τ)` normalised; shifted by the max for stability.
/// Non-finite advantages get weight zero; if none is finite, weights are uniform.
pub fn resampling_weights(advantages: &[f64], temperature: f64, weights: &mut Vec<f64>) {
    let max = advantages.iter().copied().filter(|a| a.is_finite()).fold(f64::NEG_INFINITY, f64::max);
    weights.clear();
    if max == f64::NEG_INFINITY {
        weights.resize(advantages.len(), 1.0 / advantages.len() as f64);
        return;
    }
    weights.extend(advantages.iter().map(|&a| if a.is_finite() { ((a - max) / temperature).exp() } else { 0.0 }));
    let total: f64 = weights.iter().sum();
    weights.iter_mut().for_each(|w| *w /= total);
}

/// Draws `weights.len()` indices from Categorical(weights) (multinomial
/// resampling); `sorted` is scratch space kept by the caller.
pub fn draw_indices(weights: &[f64], rng: &mut ChaCha8Rng, indices: &mut Vec<usize>, sorted: &mut Vec<f64>) {
    let n = weights.len();
    indices.clear();
    sorted.clear();
    // Sorted uniforms by the exponential-spacing trick, then one sweep of the CDF.
    let mut acc = 0.0;
    for _ in 0..=n {
        acc += -(1.0 - rng.random::<f64>()).ln();
        sorted.push(acc);
    }
    let total = sorted[n];
    let (mut cdf, mut i) = (weights[0], 0);
    for u in sorted[..n].iter().map(|s| s / total) {
        while u > cdf && i + 1 < n {
            i += 1;
            cdf += weights[i];
        }
        indices.push(i);
    }
}

impl Planner for Smc {
    fn plan(&mut self, parts: PlanningParts<'_>, state: &[f64], obs: &[f64], rng: &mut ChaCha8Rng) -> Plan {
        let PlanningParts { model, proposal, reward, value } = parts;
        let SmcConfig { horizon, samples: s, temperature } = self.config.clone();
        let (sl, ol, al) = (model.state_len(), model.obs_len(), model.action_len());
        self.states.resize(s * sl, 0.0);
        self.obs.resize(s * ol, 0.0);
        self.next_obs.resize(s * ol, 0.0);
        self.actions.resize(s * al, 0.0);
        self.first_actions.resize(s * al, 0.0);
        self.rewards.resize(s, 0.0);
        fill_rows(&mut self.states, state);
        fill_rows(&mut self.obs, obs);
        if let Some(v) = value {
            // Every particle starts at s0: one value, the same for all.
            let mut v0 = [0.0];
            v.values(obs, rng, &mut v0);
            self.values.clear();
            self.values.resize(s, v0[0]);
            self.next_values.resize(s, 0.0);
        }
        let mut warnings = 0;
        for t in 0..horizon.max(1) {
            proposal.sample_batch(&self.obs, rng, &mut self.actions);
            if t == 0 {
                self.first_actions.copy_from_slice(&self.actions);
            }
            self.terminal.clear();
            self.terminal.extend(self.states.chunks(sl).map(|st| model.terminal(st)));
            warnings += model.step(&mut self.states, &self.actions, &mut self.next_obs);
            {
                // Rewards are independent per particle: over the pool.
                use rayon::prelude::*;
                let (obs, actions, next, terminal) = (&self.obs, &self.actions, &self.next_obs, &self.terminal);
                self.rewards.par_iter_mut().enumerate().with_min_len(32).for_each(|(i, r)| {
                    *r = if terminal[i] { 0.0 } else { reward.reward(&obs[i * ol..(i + 1) * ol], &actions[i * al..(i + 1) * al], &next[i * ol..(i + 1) * ol]) };
                });
            }
            // Without a value function the advantage is the step reward.
            if let Some(v) = value {
                v.values(&self.next_obs, rng, &mut self.next_values);
                let gamma = v.discount();
                for i in 0..s {
                    // A fallen particle is worth nothing from then on.
                    if self.terminal[i] || model.terminal(&self.states[i * sl..(i + 1) * sl]) {
                        self.next_values[i] = 0.0;
                    }
                    self.rewards[i] += gamma * self.next_values[i] - self.values[i];
                }
            }
            resampling_weights(&self.rewards, temperature, &mut self.weights);
            draw_indices(&self.weights, rng, &mut self.indices, &mut self.uniforms);
            resample(&mut self.states, &self.indices, sl, &mut self.scratch);
            resample(&mut self.next_obs, &self.indices, ol, &mut self.scratch);
            resample(&mut self.first_actions, &self.indices, al, &mut self.scratch);
            if value.is_some() {
                resample(&mut self.next_values, &self.indices, 1, &mut self.scratch);
                std::mem::swap(&mut self.values, &mut self.next_values);
            }
            std::mem::swap(&mut self.obs, &mut self.next_obs);
        }
        let pick = rng.random_range(0..s);
        Plan { action: self.first_actions[pick * al..(pick + 1) * al].to_vec(), warnings }
    }
}

/// Replaces rows by `rows[indices[k]]`: gathered into `scratch` (in
/// parallel for the particle states, the largest rows), then swapped in.
fn resample(rows: &mut Vec<f64>, indices: &[usize], len: usize, scratch: &mut Vec<f64>) {
    use rayon::prelude::*;
    scratch.resize(rows.len(), 0.0);
    if rows.len() >= PARALLEL_GATHER {
        let src: &[f64] = rows;
        scratch.par_chunks_mut(len).zip(indices.par_iter()).with_min_len(16).for_each(|(dst, &i)| dst.copy_from_slice(&src[i * len..(i + 1) * len]));
    } else {
        for (k, &i) in indices.iter().enumerate() {
            copy_row(rows, i, scratch, k, len);
        }
    }
    std::mem::swap(rows, scratch);
}

/// Numbers to gather, above which the gather is split over the pool.
const PARALLEL_GATHER: usize = 1 << 14;
