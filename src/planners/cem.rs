//! Cross-entropy method planning (Alg. 3): a Gaussian over open-loop action
//! sequences, initialised by rolling the proposal through the model, refined
//! for `iterations` rounds towards the top `elite_fraction` of sampled plans.

use rand_chacha::ChaCha8Rng;

use super::info::PlannerInfo;
use super::open_loop::{shift_forward, OpenLoop};
use super::settings::{Key, Settings};
use super::{carried_mean, restore_mean, Plan, Planner, PlanningParts};

pub static INFO: PlannerInfo = PlannerInfo {
    name: "cem",
    label: "CEM",
    keys: &[Key::Horizon, Key::Samples, Key::EliteFraction, Key::Iterations, Key::InitStd],
    options: &[Key::WarmStart],
    model_steps: |s| {
        let c = CemConfig::from_settings(s, &[])?;
        Ok((c.samples * c.horizon * c.iterations) as u64)
    },
    build: |s, range| Ok(Box::new(Cem::new(CemConfig::from_settings(s, range)?))),
    uses_value: false,
};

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

impl CemConfig {
    pub fn from_settings(s: &Settings, action_range: &[[f64; 2]]) -> Result<Self, String> {
        Ok(Self {
            horizon: s.required_count(Key::Horizon)?,
            samples: s.required_count(Key::Samples)?,
            elite_fraction: s.required_number(Key::EliteFraction)?,
            iterations: s.required_count(Key::Iterations)?,
            init_std: s.required_number(Key::InitStd)?,
            action_range: action_range.to_vec(),
            warm_start: s.flag(Key::WarmStart).unwrap_or(false),
        })
    }
}

pub struct Cem {
    pub config: CemConfig,
    mean: Vec<f64>,
    std: Vec<f64>,
    order: Vec<usize>,
    open_loop: OpenLoop,
    /// The previous plan's mean is valid for a warm start.
    warm: bool,
}

impl Cem {
    pub fn new(config: CemConfig) -> Self {
        Self {
            config,
            mean: vec![],
            std: vec![],
            order: vec![],
            open_loop: OpenLoop::default(),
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
    fn plan(&mut self, mut parts: PlanningParts<'_>, state: &[f64], obs: &[f64], rng: &mut ChaCha8Rng) -> Plan {
        let (h, s) = (self.config.horizon.max(1), self.config.samples);
        let al = parts.model.action_len();
        let plan_len = h * al;
        let mut warnings = 0;
        if self.config.warm_start && self.warm && self.mean.len() == plan_len {
            shift_forward(&mut self.mean, &self.config.action_range);
        } else {
            // Alg. 3's initial plan: one rollout of the proposal through the model.
            warnings += self.open_loop.from_proposal(&mut parts, state, obs, h, &mut self.mean, rng);
        }
        self.warm = true;
        self.std.clear();
        self.std.resize(plan_len, self.config.init_std);
        let elites = self.elite_count();
        for _ in 0..self.config.iterations.max(1) {
            warnings += self.open_loop.sample_and_roll(&mut parts, state, obs, &self.mean, &self.std, &self.config.action_range, s, rng);
            // Rank by return, best first; NaN-free because non-finite became -inf.
            self.order.clear();
            self.order.extend(0..s);
            let (returns, candidates) = (&self.open_loop.returns, &self.open_loop.candidates);
            self.order.sort_by(|&a, &b| returns[b].total_cmp(&returns[a]));
            for j in 0..plan_len {
                let elite = self.order[..elites].iter().map(|&k| candidates[k * plan_len + j]);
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

    /// The plan's mean, which a warm start (`warm_start`) shifts into the next plan.
    fn carried(&self) -> Vec<f64> {
        carried_mean(&self.mean, self.warm)
    }

    fn restore(&mut self, carried: &[f64]) {
        self.warm = restore_mean(&mut self.mean, carried);
    }
}
