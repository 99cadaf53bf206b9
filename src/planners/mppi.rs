//! Model-predictive path integral control (MPPI), as TD-MPC2 and mbrl-lib
//! use it: a Gaussian over open-loop action sequences, refined for
//! `iterations` rounds to the `exp(R / λ)`-weighted mean and spread of
//! `samples` sequences drawn from it, then shifted forward one step so that
//! the next plan starts where this one ended. Not in the paper: a third
//! planner beside SMC (Alg. 2) and CEM (Alg. 3) for equal-compute
//! comparisons.
//!
//! The choices where the two differ: every sample is weighted (no elite set,
//! as in mbrl-lib), the spread is refitted each round as TD-MPC2 does (with
//! its floor, [`MIN_STD`]) and restarts at `init_std` every plan, and no
//! momentum is mixed in. The first plan of an episode starts from one
//! rollout of the proposal through the model, as CEM's does.

use rand_chacha::ChaCha8Rng;

use super::info::PlannerInfo;
use super::open_loop::{shift_forward, OpenLoop};
use super::settings::{Key, Settings};
use super::smc::resampling_weights;
use super::{carried_mean, restore_mean, Plan, Planner, PlanningParts};

pub static INFO: PlannerInfo = PlannerInfo {
    name: "mppi",
    label: "MPPI",
    keys: &[Key::Horizon, Key::Samples, Key::Iterations, Key::Temperature, Key::InitStd],
    options: &[],
    model_steps: |s| {
        let c = MppiConfig::from_settings(s, &[])?;
        Ok((c.samples * c.horizon * c.iterations) as u64)
    },
    build: |s, range| Ok(Box::new(Mppi::new(MppiConfig::from_settings(s, range)?))),
    uses_value: false,
};

/// TD-MPC2's floor on the refitted spread, so that the Gaussian never
/// collapses onto one sequence.
pub const MIN_STD: f64 = 0.05;

#[derive(Clone, Debug, PartialEq)]
pub struct MppiConfig {
    pub horizon: usize,
    pub samples: usize,
    pub iterations: usize,
    /// λ: the weights are `exp((R - max R) / λ)`.
    pub temperature: f64,
    /// The spread every plan starts from.
    pub init_std: f64,
    /// Per-dimension action bounds; samples are clipped to them.
    pub action_range: Vec<[f64; 2]>,
}

impl MppiConfig {
    pub fn from_settings(s: &Settings, action_range: &[[f64; 2]]) -> Result<Self, String> {
        Ok(Self {
            horizon: s.required_count(Key::Horizon)?,
            samples: s.required_count(Key::Samples)?,
            iterations: s.required_count(Key::Iterations)?,
            temperature: s.required_number(Key::Temperature)?,
            init_std: s.required_number(Key::InitStd)?,
            action_range: action_range.to_vec(),
        })
    }
}

pub struct Mppi {
    pub config: MppiConfig,
    mean: Vec<f64>,
    std: Vec<f64>,
    weights: Vec<f64>,
    open_loop: OpenLoop,
    /// The previous plan's mean is there to be shifted.
    warm: bool,
}

impl Mppi {
    pub fn new(config: MppiConfig) -> Self {
        Self { config, mean: vec![], std: vec![], weights: vec![], open_loop: OpenLoop::default(), warm: false }
    }

    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    pub fn std(&self) -> &[f64] {
        &self.std
    }

    /// One round: sample around the Gaussian, roll every sample through
    /// the model, refit the Gaussian to the exp(R/λ)-weighted samples.
    fn refine(&mut self, parts: &mut PlanningParts<'_>, state: &[f64], obs: &[f64], rng: &mut ChaCha8Rng) -> u64 {
        let c = &self.config;
        let warnings = self.open_loop.sample_and_roll(parts, state, obs, &self.mean, &self.std, &c.action_range, c.samples.max(1), rng);
        resampling_weights(&self.open_loop.returns, c.temperature, &mut self.weights);
        let plan_len = self.mean.len();
        for j in 0..plan_len {
            let column = self.weights.iter().zip(self.open_loop.candidates.chunks(plan_len)).map(|(w, c)| (*w, c[j]));
            let mean: f64 = column.clone().map(|(w, x)| w * x).sum();
            let var: f64 = column.map(|(w, x)| w * (x - mean) * (x - mean)).sum();
            self.mean[j] = mean;
            self.std[j] = var.sqrt().max(MIN_STD);
        }
        warnings
    }
}

impl Planner for Mppi {
    fn plan(&mut self, mut parts: PlanningParts<'_>, state: &[f64], obs: &[f64], rng: &mut ChaCha8Rng) -> Plan {
        let h = self.config.horizon.max(1);
        let al = parts.model.action_len();
        let mut warnings = 0;
        if self.warm && self.mean.len() == h * al {
            shift_forward(&mut self.mean, &self.config.action_range);
        } else {
            warnings += self.open_loop.from_proposal(&mut parts, state, obs, h, &mut self.mean, rng);
        }
        self.warm = true;
        self.std.clear();
        self.std.resize(h * al, self.config.init_std);
        for _ in 0..self.config.iterations.max(1) {
            warnings += self.refine(&mut parts, state, obs, rng);
        }
        Plan { action: self.mean[..al].to_vec(), warnings }
    }

    fn reset(&mut self) {
        self.warm = false;
    }

    /// The plan's mean, which the next plan shifts and refines.
    fn carried(&self) -> Vec<f64> {
        carried_mean(&self.mean, self.warm)
    }

    fn restore(&mut self, carried: &[f64]) {
        self.warm = restore_mean(&mut self.mean, carried);
    }
}
