//! The structured dynamics model over proprioception (App. C, eqs. 17-18):
//! one MLP per observation group, each reading all of proprioception and the
//! action, predicting a rate of change scaled by dt,
//! `ŝᵏ' = sᵏ + mᵏ(s, a) · dt`, and joint angles by an Euler step with the
//! predicted joint velocities plus a learned correction,
//! `q̂' = q + (m^q(s, a) + q̇̂') · dt`.
//!
//! Inputs are standardised and each rate is the network's output times a
//! fixed per-number scale, both fitted once on the training data and saved
//! with the weights (the paper does not say how it scales them).
//!
//! A stochastic network (PETS, Chua et al. 2018) also predicts each rate's
//! log-variance, bounded softly between learned limits, and is trained by
//! the one-step Gaussian negative log-likelihood; planning then samples
//! each particle's next state.

use std::collections::HashMap;
use std::ops::Range;

use candle_core::{Result, Tensor};
use rand_chacha::ChaCha8Rng;

use crate::bodies::Body;
use crate::nets::{GroupMlp, ParamSet, DEVICE};

/// The proprioceptive groups the model predicts, and which are the joints.
#[derive(Clone, Debug, PartialEq)]
pub struct DynamicsLayout {
    /// Ranges tiling proprioception in order.
    pub groups: Vec<Range<usize>>,
    /// Indices into `groups` of the joint angles and the joint velocities.
    pub angles: usize,
    pub velocities: usize,
    pub proprio_len: usize,
    pub action_len: usize,
    /// Seconds per control step.
    pub dt: f64,
}

impl DynamicsLayout {
    pub fn of(body: &dyn Body) -> Self {
        let layout = body.proprio_layout();
        let groups: Vec<Range<usize>> = layout.groups().iter().map(|g| g.offset..g.offset + g.len).collect();
        let index = |name: &str| layout.groups().iter().position(|g| g.name == name).expect("every body has joint groups");
        Self {
            angles: index("joint_angles"),
            velocities: index("joint_velocities"),
            groups,
            proprio_len: layout.len(),
            action_len: body.action_len(),
            dt: body.control_dt(),
        }
    }
}

/// Fixed scales: input mean and std, and the scale of each predicted rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Scales {
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
    pub rate: Vec<f64>,
}

/// Below this a standard deviation is taken as this (a constant observation).
const MIN_STD: f64 = 1e-3;

fn std_of(n: f64, sum: f64, sum_sq: f64) -> f64 {
    ((sum_sq / n - (sum / n).powi(2)).max(0.0)).sqrt().max(MIN_STD)
}

impl Scales {
    /// Fitted on `pairs` of consecutive proprioception rows `(s, s')`.
    pub fn fit<'a>(layout: &DynamicsLayout, pairs: impl Iterator<Item = (&'a [f64], &'a [f64])>) -> Self {
        let p = layout.proprio_len;
        let (angles, velocities) = (layout.groups[layout.angles].clone(), layout.groups[layout.velocities].clone());
        let (mut s1, mut s2, mut r1, mut r2, mut n) = (vec![0.0; p], vec![0.0; p], vec![0.0; p], vec![0.0; p], 0.0f64);
        for (s, next) in pairs {
            n += 1.0;
            for i in 0..p {
                let mut rate = (next[i] - s[i]) / layout.dt;
                if angles.contains(&i) {
                    rate -= next[velocities.start + (i - angles.start)];
                }
                s1[i] += s[i];
                s2[i] += s[i] * s[i];
                r1[i] += rate;
                r2[i] += rate * rate;
            }
        }
        let n: f64 = n.max(1.0);
        Self {
            mean: s1.iter().map(|x| x / n).collect(),
            std: s1.iter().zip(&s2).map(|(a, b)| std_of(n, *a, *b)).collect(),
            rate: r1.iter().zip(&r2).map(|(a, b)| std_of(n, *a, *b)).collect(),
        }
    }

    /// No scaling (unit tests, hand examples).
    pub fn unit(p: usize) -> Self {
        Self { mean: vec![0.0; p], std: vec![1.0; p], rate: vec![1.0; p] }
    }
}

fn row(values: &[f64]) -> Result<Tensor> {
    Tensor::from_vec(values.iter().map(|&x| x as f32).collect::<Vec<f32>>(), (1, values.len()), &DEVICE)
}

/// Cloning shares the weights (the planner's view of the network the learner trains).
#[derive(Clone)]
pub struct DynamicsNet {
    pub params: ParamSet,
    net: GroupMlp,
    layout: DynamicsLayout,
    scales: Scales,
    mean: Tensor,
    std: Tensor,
    /// Per group, its slice of the rate scales, `[1, len]`.
    rates: Vec<Tensor>,
    /// All rate scales `[1, P]`.
    rate_row: Tensor,
    /// Stochastic networks: the learned upper and lower log-variance bounds `[1, P]`.
    logvar_bounds: Option<(Tensor, Tensor)>,
}

/// PETS's initial log-variance bounds (in units of the scaled rates) and the
/// weight of the term that pulls them together.
const MAX_LOGVAR_INIT: f32 = 0.5;
const MIN_LOGVAR_INIT: f32 = -10.0;
const LOGVAR_BOUND_WEIGHT: f64 = 0.01;

impl DynamicsNet {
    pub fn new(layout: DynamicsLayout, hidden: &[usize], scales: Scales, rng: &mut ChaCha8Rng) -> Result<Self> {
        Self::build(layout, hidden, scales, false, rng)
    }

    /// A PETS-style network: each group's head also gives its log-variances.
    pub fn stochastic(layout: DynamicsLayout, hidden: &[usize], scales: Scales, rng: &mut ChaCha8Rng) -> Result<Self> {
        Self::build(layout, hidden, scales, true, rng)
    }

    fn build(layout: DynamicsLayout, hidden: &[usize], scales: Scales, stochastic: bool, rng: &mut ChaCha8Rng) -> Result<Self> {
        let mut params = ParamSet::new();
        let k = if stochastic { 2 } else { 1 };
        let outputs: Vec<usize> = layout.groups.iter().map(|g| k * g.len()).collect();
        // Small heads: the model starts near "nothing changes but the Euler step".
        let net = GroupMlp::new(&mut params, "groups", layout.proprio_len + layout.action_len, hidden, &outputs, 0.1, rng)?;
        let (mean, std) = (row(&scales.mean)?, row(&scales.std)?);
        let rates = layout.groups.iter().map(|g| row(&scales.rate[g.clone()])).collect::<Result<Vec<_>>>()?;
        let rate_row = row(&scales.rate)?;
        let p = layout.proprio_len;
        let logvar_bounds = if stochastic {
            let max = params.add("logvar.max", vec![MAX_LOGVAR_INIT; p], &[1, p])?;
            let min = params.add("logvar.min", vec![MIN_LOGVAR_INIT; p], &[1, p])?;
            Some((max, min))
        } else {
            None
        };
        Ok(Self { params, net, layout, scales, mean, std, rates, rate_row, logvar_bounds })
    }

    pub fn is_stochastic(&self) -> bool {
        self.logvar_bounds.is_some()
    }

    pub fn layout(&self) -> &DynamicsLayout {
        &self.layout
    }

    pub fn scales(&self) -> &Scales {
        &self.scales
    }

    /// The next proprioception `[rows, P]` from proprioception `[rows, P]`
    /// and actions `[rows, A]` (a stochastic network's mean).
    pub fn step(&self, s: &Tensor, a: &Tensor) -> Result<Tensor> {
        Ok(self.step_with_logvar(s, a)?.0)
    }

    /// The mean next proprioception and, for a stochastic network, each
    /// number's log-variance `[rows, P]` in units of its scaled rate.
    pub fn step_with_logvar(&self, s: &Tensor, a: &Tensor) -> Result<(Tensor, Option<Tensor>)> {
        let x = Tensor::cat(&[&s.broadcast_sub(&self.mean)?.broadcast_div(&self.std)?, a], 1)?;
        let outs = self.net.forward_groups(&x)?;
        let Some((max, min)) = &self.logvar_bounds else { return Ok((self.mean_next(s, &outs)?, None)) };
        let (mut means, mut raw) = (Vec::with_capacity(outs.len()), Vec::with_capacity(outs.len()));
        for (g, out) in outs.iter().enumerate() {
            let n = self.layout.groups[g].len();
            means.push(out.narrow(1, 0, n)?);
            raw.push(out.narrow(1, n, n)?);
        }
        // PETS's soft bounds: below max, above min, both learned.
        let raw = Tensor::cat(&raw, 1)?;
        let below = max.broadcast_sub(&crate::nets::softplus(&max.broadcast_sub(&raw)?)?)?;
        let logvar = min.broadcast_add(&crate::nets::softplus(&below.broadcast_sub(min)?)?)?;
        Ok((self.mean_next(s, &means)?, Some(logvar)))
    }

    /// A sample of the next proprioception: the mean plus `eps` (standard
    /// normal, `[rows, P]`) times each number's predicted std, in state units.
    pub fn sample_step(&self, s: &Tensor, a: &Tensor, eps: &Tensor) -> Result<Tensor> {
        match self.step_with_logvar(s, a)? {
            (mean, None) => Ok(mean),
            (mean, Some(logvar)) => {
                let std = (logvar * 0.5)?.exp()?.broadcast_mul(&self.rate_row)?;
                mean + ((std * eps)? * self.layout.dt)?
            }
        }
    }

    /// The PETS loss over sequences `states` s_1..s_T and `actions`
    /// a_1..a_{T−1}: each step's Gaussian negative log-likelihood from the
    /// true state (teacher-forced), its error in units of the scaled rate,
    /// averaged over numbers, rows and steps, plus 0.01 (Σ max − Σ min) of
    /// the log-variance bounds.
    pub fn nll_loss(&self, states: &[Tensor], actions: &[Tensor]) -> Result<Tensor> {
        let (max, min) = self.logvar_bounds.as_ref().ok_or_else(|| candle_core::Error::Msg("the NLL loss needs a stochastic network".into()))?;
        let mut total: Option<Tensor> = None;
        for (t, a) in actions.iter().enumerate() {
            let (mean, logvar) = self.step_with_logvar(&states[t], a)?;
            let logvar = logvar.expect("stochastic");
            let e = (&states[t + 1] - mean)?.broadcast_div(&(&self.rate_row * self.layout.dt)?)?;
            let nll = ((e.sqr()? * logvar.neg()?.exp()?)? + &logvar)?.mean_all()?;
            total = Some(match total {
                Some(x) => (x + nll)?,
                None => nll,
            });
        }
        let total = (total.ok_or_else(|| candle_core::Error::Msg("NLL loss: no steps".into()))? / actions.len() as f64)?;
        let bounds = ((max.sum_all()? - min.sum_all()?)? * LOGVAR_BOUND_WEIGHT)?;
        total + bounds
    }

    /// What the network trains on: eq. 20, or for a stochastic network the NLL.
    pub fn training_loss(&self, states: &[Tensor], actions: &[Tensor]) -> Result<Tensor> {
        if self.is_stochastic() {
            self.nll_loss(states, actions)
        } else {
            self.multi_step_loss(states, actions)
        }
    }

    /// Eq. 18 from the groups' rate outputs.
    fn mean_next(&self, s: &Tensor, outs: &[Tensor]) -> Result<Tensor> {
        let dt = self.layout.dt;
        let part = |g: usize| s.narrow(1, self.layout.groups[g].start, self.layout.groups[g].len());
        let mut next: Vec<Tensor> = Vec::with_capacity(outs.len());
        for (g, out) in outs.iter().enumerate() {
            if g == self.layout.angles {
                next.push(Tensor::new(0f32, &DEVICE)?); // placeholder until the velocities are known
                continue;
            }
            next.push((part(g)? + (out.broadcast_mul(&self.rates[g])? * dt)?)?);
        }
        let (qa, qv) = (self.layout.angles, self.layout.velocities);
        let correction = outs[qa].broadcast_mul(&self.rates[qa])?;
        next[qa] = (part(qa)? + ((correction + &next[qv])? * dt)?)?;
        Tensor::cat(&next, 1)
    }

    /// Open loop from `s1` under `actions`: the predicted states after each action.
    pub fn unroll(&self, s1: &Tensor, actions: &[Tensor]) -> Result<Vec<Tensor>> {
        let mut s = s1.clone();
        let mut out = Vec::with_capacity(actions.len());
        for a in actions {
            s = self.step(&s, a)?;
            out.push(s.clone());
        }
        Ok(out)
    }

    /// Eq. 20: `1/(T−1) Σ_{i=2..T} ‖ŝ_i − s_i‖²` for `states` s_1..s_T
    /// (each `[rows, P]`) and `actions` a_1..a_{T−1}, the open loop starting
    /// at s_1. Errors are in units of each number's standard deviation and
    /// averaged over numbers and rows, so that no group dominates by its units.
    pub fn multi_step_loss(&self, states: &[Tensor], actions: &[Tensor]) -> Result<Tensor> {
        debug_assert_eq!(states.len(), actions.len() + 1);
        let predicted = self.unroll(&states[0], actions)?;
        let mut total: Option<Tensor> = None;
        for (p, s) in predicted.iter().zip(&states[1..]) {
            let e = (p - s)?.broadcast_div(&self.std)?.sqr()?.mean_all()?;
            total = Some(match total {
                Some(t) => (t + e)?,
                None => e,
            });
        }
        let total = total.ok_or_else(|| candle_core::Error::Msg("multi-step loss: no steps".into()))?;
        total / actions.len() as f64
    }

    /// Writes the weights and the scales into `map` under `prefix`.
    pub fn save_into(&self, prefix: &str, map: &mut HashMap<String, Tensor>) -> Result<()> {
        self.params.save_into(prefix, map)?;
        for (name, v) in [("mean", &self.scales.mean), ("std", &self.scales.std), ("rate", &self.scales.rate)] {
            map.insert(format!("{prefix}.scales.{name}"), Tensor::from_vec(v.clone(), v.len(), &DEVICE)?);
        }
        Ok(())
    }

    /// The network saved under `prefix` in `map`, for `layout` and `hidden`.
    pub fn load(layout: DynamicsLayout, hidden: &[usize], prefix: &str, map: &HashMap<String, Tensor>) -> Result<Self> {
        let get = |name: &str| -> Result<Vec<f64>> {
            let key = format!("{prefix}.scales.{name}");
            let t = map.get(&key).ok_or_else(|| candle_core::Error::Msg(format!("no tensor `{key}`")))?;
            let v = t.to_dtype(candle_core::DType::F64)?.to_vec1::<f64>()?;
            if v.len() != layout.proprio_len {
                return Err(candle_core::Error::Msg(format!("`{key}` has {} numbers, proprioception {}", v.len(), layout.proprio_len)));
            }
            Ok(v)
        };
        let scales = Scales { mean: get("mean")?, std: get("std")?, rate: get("rate")? };
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        let stochastic = map.contains_key(&format!("{prefix}.logvar.max"));
        let net = Self::build(layout, hidden, scales, stochastic, &mut rng)?;
        net.params.load_from(prefix, map)?;
        Ok(net)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn layout() -> DynamicsLayout {
        // Two joints (angles, velocities) and a 1-d group, one action, dt = 0.5.
        DynamicsLayout { groups: vec![0..2, 2..4, 4..5], angles: 0, velocities: 1, proprio_len: 5, action_len: 1, dt: 0.5 }
    }

    fn t(rows: &[f32], cols: usize) -> Tensor {
        Tensor::from_vec(rows.to_vec(), (rows.len() / cols, cols), &DEVICE).unwrap()
    }

    /// Eq. 18 by hand: with the network's outputs zeroed, every group stays
    /// and the joint angles move by the (unchanged) velocities times dt.
    #[test]
    fn joint_angles_take_an_euler_step_with_the_predicted_velocities() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let net = DynamicsNet::new(layout(), &[8], Scales::unit(5), &mut rng).unwrap();
        for (name, var) in net.params.named() {
            if name.starts_with("groups.1.") {
                var.set(&var.as_tensor().zeros_like().unwrap()).unwrap();
            }
        }
        let s = t(&[0.1, -0.2, 2.0, 4.0, 7.0], 5);
        let next = net.step(&s, &t(&[0.3], 1)).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let want = [0.1 + 2.0 * 0.5, -0.2 + 4.0 * 0.5, 2.0, 4.0, 7.0];
        for (a, b) in next.iter().zip(want) {
            assert!((a - b).abs() < 1e-6, "{next:?} vs {want:?}");
        }
        // A bias of 1 on the velocities' head: q̇' = q̇ + dt, and q' uses q̇' (plus the angle head's bias of 2).
        for (name, var) in net.params.named() {
            if name == "groups.1.bias" {
                var.set(&t(&[2.0, 2.0, 1.0, 1.0, 0.0, 0.0], 2).reshape((3, 1, 2)).unwrap()).unwrap();
            }
        }
        let next = net.step(&s, &t(&[0.3], 1)).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let (v0, v1) = (2.0 + 0.5, 4.0 + 0.5);
        let want = [0.1 + (2.0 + v0) * 0.5, -0.2 + (2.0 + v1) * 0.5, v0, v1, 7.0];
        for (a, b) in next.iter().zip(want) {
            assert!((a - b).abs() < 1e-6, "{next:?} vs {want:?}");
        }
    }

    /// The multi-step loss is the open loop's mean squared error, step by step.
    #[test]
    fn multi_step_loss_matches_a_hand_unroll() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let scales = Scales { mean: vec![0.5; 5], std: vec![2.0; 5], rate: vec![3.0; 5] };
        let net = DynamicsNet::new(layout(), &[8, 8], scales, &mut rng).unwrap();
        let states: Vec<Tensor> = (0..4).map(|i| t(&[i as f32, 0.5, -1.0, 0.25 * i as f32, 1.0, 0.0, 0.1, 0.2, 0.3, 0.4], 5)).collect();
        let actions: Vec<Tensor> = (0..3).map(|i| t(&[0.1 * i as f32, -0.5], 1)).collect();
        let loss = net.multi_step_loss(&states, &actions).unwrap().to_scalar::<f32>().unwrap();
        let mut s = states[0].flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let mut want = 0.0;
        for i in 0..3 {
            s = net.step(&t(&s, 5), &actions[i]).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let truth = states[i + 1].flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let e: f32 = s.iter().zip(&truth).map(|(a, b)| ((a - b) / 2.0).powi(2)).sum::<f32>() / 10.0;
            want += e / 3.0;
        }
        assert!((loss - want).abs() < 1e-4 * want.max(1.0), "{loss} vs {want}");
    }
}
