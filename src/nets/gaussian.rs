//! A network with a diagonal Gaussian head (App. E): the mean through tanh,
//! std = softplus(x) + 1e-4. The policy sees every observation; the
//! task-agnostic proposal only the proprioceptive prefix (`inputs` numbers).

use candle_core::{Device, Module, Result, Tensor};
use candle_nn::Linear;
use rand_chacha::ChaCha8Rng;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use super::dense::dense;
use super::{rows_to_tensor, tensor_to_rows, Mlp, ParamSet};

/// Smallest std, so log-probabilities stay finite.
pub const MIN_STD: f64 = 1e-4;

/// Cloning shares the weights: the clone acts with the latest parameters.
#[derive(Clone)]
pub struct GaussianNet {
    pub params: ParamSet,
    torso: Mlp,
    head: Linear,
    inputs: usize,
    actions: usize,
}

/// `softplus(x) = log(1 + e^x)`, stable for large |x|: max(x, 0) + log1p(e^−|x|).
pub fn softplus(x: &Tensor) -> Result<Tensor> {
    x.relu()? + x.abs()?.neg()?.exp()?.affine(1.0, 1.0)?.log()?
}

impl GaussianNet {
    pub fn new(inputs: usize, hidden: &[usize], actions: usize, rng: &mut ChaCha8Rng) -> Result<Self> {
        Self::new_on(&Device::Cpu, inputs, hidden, actions, rng)
    }

    /// The network with its parameters on `device` (the same initial values as on the CPU).
    pub fn new_on(device: &Device, inputs: usize, hidden: &[usize], actions: usize, rng: &mut ChaCha8Rng) -> Result<Self> {
        let mut params = ParamSet::on(device);
        let torso = Mlp::new(&mut params, "torso", inputs, hidden, rng)?;
        let head = params.linear("head", torso.out_len(), 2 * actions, rng)?;
        Ok(Self { params, torso, head, inputs, actions })
    }

    /// Restarts the head as acme's `MultivariateNormalDiagHead` starts:
    /// weights of variance 1e-4 / fan-in (uniform here, where acme draws a
    /// truncated normal) and biases that put every state's mean at 0 and its
    /// σ at `init_std` (std = softplus(bias) + [`MIN_STD`]).
    pub fn start_small(&self, init_std: f64, rng: &mut ChaCha8Rng) -> Result<()> {
        let fan_in = self.torso.out_len();
        let bound = (3e-4 / fan_in as f64).sqrt() as f32;
        let weights: Vec<f32> = (0..2 * self.actions * fan_in).map(|_| rng.random_range(-bound..bound)).collect();
        // softplus⁻¹(y) = ln(e^y − 1).
        let raw = ((init_std - MIN_STD).exp() - 1.0).ln() as f32;
        let biases: Vec<f32> = (0..2 * self.actions).map(|k| if k < self.actions { 0.0 } else { raw }).collect();
        let device = self.params.device();
        let mut set = 0;
        for (name, var) in self.params.named() {
            match name {
                "head.weight" => var.set(&Tensor::from_vec(weights.clone(), (2 * self.actions, fan_in), device)?)?,
                "head.bias" => var.set(&Tensor::from_vec(biases.clone(), 2 * self.actions, device)?)?,
                _ => continue,
            }
            set += 1;
        }
        if set != 2 {
            candle_core::bail!("start_small: the network has no `head.weight` and `head.bias` to restart");
        }
        Ok(())
    }

    /// The network saved under `prefix` in `tensors` (every parameter must
    /// be there with its shape; the initialisation is overwritten).
    pub fn saved(inputs: usize, hidden: &[usize], actions: usize, prefix: &str, tensors: &std::collections::HashMap<String, Tensor>) -> Result<Self> {
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        let net = Self::new(inputs, hidden, actions, &mut rng)?;
        net.params.load_from(prefix, tensors)?;
        Ok(net)
    }

    pub fn inputs(&self) -> usize {
        self.inputs
    }

    pub fn actions(&self) -> usize {
        self.actions
    }

    /// Mean and std `[rows, actions]` for observations `[rows, ≥ inputs]`
    /// (only the first `inputs` columns are read).
    pub fn forward(&self, obs: &Tensor) -> Result<(Tensor, Tensor)> {
        let x = if obs.dim(1)? == self.inputs { obs.clone() } else { obs.narrow(1, 0, self.inputs)? };
        let out = dense(&self.head, &self.torso.forward(&x)?)?;
        let mean = super::activations::tanh(&out.narrow(1, 0, self.actions)?)?;
        let std = (softplus(&out.narrow(1, self.actions, self.actions)?)? + MIN_STD)?;
        Ok((mean, std))
    }

    /// One forward pass for every row of `obs` (rows of `obs_len`): draws
    /// `a = clip(μ + σ z, −1, 1)` per row into `actions`, z from `rng` in
    /// row-major order, and, when asked, log N(a; μ, σ) of the clipped action
    /// under the unsquashed Gaussian. `mean_only` writes μ instead (evaluation).
    pub fn act(&self, obs: &[f64], obs_len: usize, rng: &mut ChaCha8Rng, mean_only: bool, actions: &mut [f64], log_probs: Option<&mut [f64]>) -> Result<()> {
        let (mean, std) = self.forward(&rows_to_tensor(obs, obs_len)?)?;
        let (mean, std) = (tensor_to_rows(&mean)?, tensor_to_rows(&std)?);
        for ((a, &m), &s) in actions.iter_mut().zip(&mean).zip(&std) {
            let z: f64 = if mean_only { 0.0 } else { StandardNormal.sample(rng) };
            *a = (m + s * z).clamp(-1.0, 1.0);
        }
        if let Some(lp) = log_probs {
            row_log_probs(actions, &mean, &std, self.actions, lp);
        }
        Ok(())
    }

    /// log N(a; μ, σ) of each row of `actions` given the row of `obs` (rows of `obs_len`).
    pub fn log_probs(&self, obs: &[f64], obs_len: usize, actions: &[f64], out: &mut [f64]) -> Result<()> {
        let (mean, std) = self.forward(&rows_to_tensor(obs, obs_len)?)?;
        row_log_probs(actions, &tensor_to_rows(&mean)?, &tensor_to_rows(&std)?, self.actions, out);
        Ok(())
    }
}

fn row_log_probs(actions: &[f64], mean: &[f64], std: &[f64], n: usize, out: &mut [f64]) {
    let half_ln_2pi = 0.5 * (2.0 * std::f64::consts::PI).ln();
    for (i, o) in out.iter_mut().enumerate() {
        *o = (i * n..(i + 1) * n)
            .map(|k| {
                let z = (actions[k] - mean[k]) / std[k];
                -0.5 * z * z - std[k].ln() - half_ln_2pi
            })
            .sum();
    }
}

/// log N(x; mean, std) summed over the last dimension: `[rows]`.
pub fn diag_gaussian_log_prob(x: &Tensor, mean: &Tensor, std: &Tensor) -> Result<Tensor> {
    let z = ((x - mean)? / std)?;
    let per_dim = ((z.sqr()? * -0.5)? - std.log()?)?;
    let d = x.dim(x.rank() - 1)? as f64;
    per_dim.sum(x.rank() - 1)? - 0.5 * d * (2.0 * std::f64::consts::PI).ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::DEVICE;
    use rand::SeedableRng;

    #[test]
    fn log_prob_matches_the_closed_form() {
        let x = Tensor::new(&[[0.5f32, -1.0]], &DEVICE).unwrap();
        let m = Tensor::new(&[[0.0f32, 0.0]], &DEVICE).unwrap();
        let s = Tensor::new(&[[1.0f32, 2.0]], &DEVICE).unwrap();
        let lp = diag_gaussian_log_prob(&x, &m, &s).unwrap().to_vec1::<f32>().unwrap()[0] as f64;
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        let want = (-0.125 - 0.5 * ln2pi) + (-0.125 - 2f64.ln() - 0.5 * ln2pi);
        assert!((lp - want).abs() < 1e-5, "{lp} vs {want}");
    }

    #[test]
    fn heads_bound_the_mean_and_keep_std_positive() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let net = GaussianNet::new(3, &[16, 16], 2, &mut rng).unwrap();
        let obs = Tensor::new(&[[100.0f32, -50.0, 3.0, 9.0], [0.0, 0.0, 0.0, 9.0]], &DEVICE).unwrap();
        let (m, s) = net.forward(&obs).unwrap();
        assert_eq!(m.dims(), &[2, 2]);
        for v in m.flatten_all().unwrap().to_vec1::<f32>().unwrap() {
            assert!(v.abs() <= 1.0);
        }
        for v in s.flatten_all().unwrap().to_vec1::<f32>().unwrap() {
            assert!(v >= 1e-4);
        }
    }
}
