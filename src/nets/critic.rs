//! The distributional critic (App. E.1): observations and action → logits
//! over `bins` equally spaced values on `[v_min, v_max]`.

use candle_core::{Device, Module, Result, Tensor};
use candle_nn::Linear;
use rand_chacha::ChaCha8Rng;

use super::dense::dense;
use super::{Mlp, ParamSet};

/// Scale of the initial value distribution above the support's lower edge.
const INITIAL_VALUE_SCALE: f64 = 10.0;

/// Cloning shares the weights.
#[derive(Clone)]
pub struct DistributionalCritic {
    pub params: ParamSet,
    torso: Mlp,
    head: Linear,
    /// The bins' values, `[1, bins]`, and on the host.
    support: Tensor,
    support_values: std::sync::Arc<[f32]>,
}

impl DistributionalCritic {
    pub fn new(inputs: usize, hidden: &[usize], bins: usize, range: [f64; 2], rng: &mut ChaCha8Rng) -> Result<Self> {
        Self::new_on(&Device::Cpu, inputs, hidden, bins, range, rng)
    }

    /// The critic with its parameters on `device` (the same initial values as on the CPU).
    pub fn new_on(device: &Device, inputs: usize, hidden: &[usize], bins: usize, range: [f64; 2], rng: &mut ChaCha8Rng) -> Result<Self> {
        let mut params = ParamSet::on(device);
        let torso = Mlp::new(&mut params, "torso", inputs, hidden, rng)?;
        let values = support(bins, range);
        // The head starts near a fixed distribution that decays from the
        // support's lower edge (mean ≈ v_min + 10): from the uniform one (mean
        // 150 on [0, 300]) the bootstrapped targets take tens of thousands of
        // steps to come down to returns of a few tens, and the policy learns
        // from that drift meanwhile.
        let head = params.linear_with(
            "head",
            torso.out_len(),
            bins,
            rng,
            0.1,
            &values.iter().map(|z| (-(z - range[0]) / INITIAL_VALUE_SCALE) as f32).collect::<Vec<_>>(),
        )?;
        let support_values: std::sync::Arc<[f32]> = values.iter().map(|&z| z as f32).collect();
        let support = Tensor::from_slice(&support_values, (1, bins), device)?;
        Ok(Self { params, torso, head, support, support_values })
    }

    /// Logits `[rows, bins]` for `obs` `[rows, O]` and `actions` `[rows, A]`.
    pub fn logits(&self, obs: &Tensor, actions: &Tensor) -> Result<Tensor> {
        let x = Tensor::cat(&[obs, actions], 1)?;
        dense(&self.head, &self.torso.forward(&x)?)
    }

    /// The expected value of each row's distribution: `[rows]`, with no
    /// gradient (on the CPU one fused pass with candle's bits).
    pub fn mean(&self, logits: &Tensor) -> Result<Tensor> {
        if logits.device().is_cpu() {
            return super::expectation::softmax_expectation(logits, &self.support_values);
        }
        Ok(candle_nn::ops::softmax_last_dim(logits)?.broadcast_mul(&self.support)?.sum(1)?.detach())
    }
}

/// `bins` equally spaced values from `range[0]` to `range[1]`.
pub fn support(bins: usize, [lo, hi]: [f64; 2]) -> Vec<f64> {
    (0..bins).map(|k| lo + (hi - lo) * k as f64 / (bins - 1) as f64).collect()
}
