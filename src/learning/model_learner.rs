//! Training the learned model (App. C): the dynamics network by the
//! multi-step open-loop loss (eq. 20) over sequences of T steps, and, for
//! go-to-target-pose, the forward-kinematics network on the true joint
//! angles, each with Adam (lr 1e-4 in the paper).

use std::collections::HashMap;
use std::sync::Arc;

use candle_core::{Result, Tensor};
use rand_chacha::ChaCha8Rng;

use super::optim::Adam;
use super::replay::Batch;
use crate::bodies::Body;
use crate::models::learned::{DynamicsLayout, DynamicsNet, ExactKinematics, KinematicsNet, Scales};
use crate::nets::rows_to_tensor;
pub use crate::job::ModelConfig;

/// Sequences of proprioception and actions: `states[b][t]` for t in 0..T
/// (rows of P numbers), `actions[b][t]` for t in 0..T−1.
pub struct ModelBatch<'a> {
    pub states: Vec<&'a [f64]>,
    pub actions: Vec<&'a [f64]>,
    pub steps: usize,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ModelMetrics {
    pub dynamics_loss: f64,
    pub kinematics_position_loss: f64,
    pub kinematics_orientation_loss: f64,
}

pub struct ModelLearner {
    /// The first (or only) dynamics network of the ensemble.
    pub dynamics: DynamicsNet,
    dynamics_opt: Adam,
    /// The ensemble's other members (none for a single model).
    others: Vec<(DynamicsNet, Adam)>,
    /// The FK network, MuJoCo's kinematics that give its targets, and its optimiser.
    kinematics: Option<(KinematicsNet, ExactKinematics, Adam)>,
    pub steps: u64,
    /// Frozen parts (a transferred model kept fixed): their loss is still
    /// measured, their weights never change.
    frozen_dynamics: bool,
    frozen_kinematics: bool,
}

/// Replay's sequences as the model reads them: the proprioceptive prefix of
/// each of the T + 1 observations, and the T actions, in f64.
pub struct ProprioSequences {
    states: Vec<Vec<f64>>,
    actions: Vec<Vec<f64>>,
    steps: usize,
}

impl ProprioSequences {
    /// From a replay batch of sequences with observations of `obs` numbers,
    /// the first `proprio` of which are proprioception.
    pub fn of(batch: &Batch, obs: usize, proprio: usize, actions: usize) -> Self {
        // B·(T + 1) observation rows and B·T rewards.
        let b = (batch.obs.len() / obs).saturating_sub(batch.rewards.len()).max(1);
        let t = batch.rewards.len() / b;
        let steps = t + 1;
        let states = batch.obs.chunks(steps * obs).map(|seq| proprio_rows(seq, obs, proprio)).collect();
        let actions = batch.actions.chunks(t * actions).map(|seq| seq.iter().map(|&x| x as f64).collect()).collect();
        Self { states, actions, steps }
    }

    pub fn batch(&self) -> ModelBatch<'_> {
        ModelBatch { states: self.states.iter().map(|s| s.as_slice()).collect(), actions: self.actions.iter().map(|a| a.as_slice()).collect(), steps: self.steps }
    }
}

/// The proprioceptive prefix (`proprio` of each `obs` numbers) of every row of `rows`, in f64.
pub fn proprio_rows(rows: &[f32], obs: usize, proprio: usize) -> Vec<f64> {
    rows.chunks(obs).flat_map(|row| row[..proprio].iter().map(|&x| x as f64)).collect()
}

/// A fresh forward-kinematics network for `body`, with MuJoCo's kinematics for its targets.
pub(crate) fn fresh_kinematics(body: &Arc<dyn Body>, config: &ModelConfig, rng: &mut ChaCha8Rng) -> Result<(KinematicsNet, ExactKinematics)> {
    let net = KinematicsNet::new(body.joint_qpos().len(), body.observed_bodies().len(), &config.kinematics_hidden, rng)?;
    Ok((net, ExactKinematics::new(body.clone())))
}

impl ModelLearner {
    /// The networks for `body` (with the forward-kinematics model when the
    /// task needs one), freshly initialised from `rng`, inputs scaled by `scales`.
    pub fn build(body: &Arc<dyn Body>, with_kinematics: bool, scales: Scales, config: &ModelConfig, rng: &mut ChaCha8Rng) -> Result<Self> {
        let layout = DynamicsLayout::of(body.as_ref());
        let make = |rng: &mut ChaCha8Rng| {
            if config.stochastic {
                DynamicsNet::stochastic(layout.clone(), &config.hidden, scales.clone(), rng)
            } else {
                DynamicsNet::new(layout.clone(), &config.hidden, scales.clone(), rng)
            }
        };
        let dynamics = make(rng)?;
        let kinematics = with_kinematics.then(|| fresh_kinematics(body, config, rng)).transpose()?;
        let mut learner = Self::new(dynamics, kinematics, config)?;
        // Members after the first draw after it (a single model's draws are unchanged).
        for _ in 1..config.ensemble.max(1) {
            let net = make(rng)?;
            let opt = Adam::for_params(&net.params, config.learning_rate, None)?;
            learner.others.push((net, opt));
        }
        Ok(learner)
    }

    /// Every dynamics network, the first first.
    pub fn members(&self) -> impl Iterator<Item = &DynamicsNet> {
        std::iter::once(&self.dynamics).chain(self.others.iter().map(|(n, _)| n))
    }

    pub fn ensemble_size(&self) -> usize {
        1 + self.others.len()
    }

    /// Every tensor (weights, scales, optimiser moments) under `prefix`, for a checkpoint.
    pub fn save_into(&self, prefix: &str, map: &mut HashMap<String, Tensor>) -> Result<()> {
        self.dynamics.save_into(&format!("{prefix}.dynamics"), map)?;
        self.dynamics_opt.save_into(&format!("{prefix}.opt.dynamics"), map)?;
        for (k, (net, opt)) in self.others.iter().enumerate() {
            net.save_into(&format!("{prefix}.dynamics_{}", k + 1), map)?;
            opt.save_into(&format!("{prefix}.opt.dynamics_{}", k + 1), map)?;
        }
        if let Some((net, _, opt)) = &self.kinematics {
            net.params.save_into(&format!("{prefix}.kinematics"), map)?;
            opt.save_into(&format!("{prefix}.opt.kinematics"), map)?;
        }
        map.insert(format!("{prefix}.steps"), super::checkpoint::u64_tensor(self.steps)?);
        Ok(())
    }

    /// The learner saved under `prefix` by [`save_into`](Self::save_into), for `body`.
    pub fn load(body: &Arc<dyn Body>, with_kinematics: bool, config: &ModelConfig, prefix: &str, map: &HashMap<String, Tensor>) -> Result<Self> {
        let dynamics = DynamicsNet::load(DynamicsLayout::of(body.as_ref()), &config.hidden, &format!("{prefix}.dynamics"), map)?;
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        let kinematics = with_kinematics.then(|| fresh_kinematics(body, config, &mut rng)).transpose()?;
        if let Some((net, _)) = &kinematics {
            net.params.load_from(&format!("{prefix}.kinematics"), map)?;
        }
        let mut learner = Self::new(dynamics, kinematics, config)?;
        learner.dynamics_opt.load_from(&format!("{prefix}.opt.dynamics"), map)?;
        for k in 1..config.ensemble.max(1) {
            let net = DynamicsNet::load(DynamicsLayout::of(body.as_ref()), &config.hidden, &format!("{prefix}.dynamics_{k}"), map)?;
            let mut opt = Adam::for_params(&net.params, config.learning_rate, None)?;
            opt.load_from(&format!("{prefix}.opt.dynamics_{k}"), map)?;
            learner.others.push((net, opt));
        }
        if let Some((_, _, opt)) = &mut learner.kinematics {
            opt.load_from(&format!("{prefix}.opt.kinematics"), map)?;
        }
        learner.steps = super::checkpoint::read_u64(map, &format!("{prefix}.steps"))?;
        Ok(learner)
    }

    /// A learner that continues trained networks (a saved pre-trained
    /// model's), with fresh Adam moments at `config`'s learning rate.
    pub fn from_nets(body: &Arc<dyn Body>, dynamics: DynamicsNet, kinematics: Option<KinematicsNet>, config: &ModelConfig) -> Result<Self> {
        let kinematics = kinematics.map(|net| (net, ExactKinematics::new(body.clone())));
        Self::new(dynamics, kinematics, config)
    }

    /// The dynamics network's multi-step loss on `batch`, no update: a
    /// held-out measure.
    pub fn loss(&self, batch: &ModelBatch<'_>) -> Result<f64> {
        let (states, actions) = self.tensors(batch)?;
        Ok(self.dynamics.training_loss(&states, &actions)?.to_scalar::<f32>()? as f64)
    }

    pub fn new(dynamics: DynamicsNet, kinematics: Option<(KinematicsNet, ExactKinematics)>, config: &ModelConfig) -> Result<Self> {
        let dynamics_opt = Adam::for_params(&dynamics.params, config.learning_rate, None)?;
        let kinematics = kinematics
            .map(|(net, exact)| -> Result<_> {
                let opt = Adam::for_params(&net.params, config.learning_rate, None)?;
                Ok((net, exact, opt))
            })
            .transpose()?;
        Ok(Self { dynamics, dynamics_opt, others: vec![], kinematics, steps: 0, frozen_dynamics: false, frozen_kinematics: false })
    }

    /// Sets every network's weights (each ensemble member's, the FK
    /// network's) to `other`'s, which has the same shapes.
    pub fn copy_weights_from(&self, other: &ModelLearner) -> Result<()> {
        for (dst, src) in self.members().zip(other.members()) {
            dst.params.copy_from(&src.params)?;
        }
        if let (Some(dst), Some(src)) = (self.kinematics(), other.kinematics()) {
            dst.params.copy_from(&src.params)?;
        }
        Ok(())
    }

    /// Keeps the dynamics network and/or the FK network fixed from now on.
    pub fn freeze(&mut self, dynamics: bool, kinematics: bool) {
        self.frozen_dynamics = dynamics;
        self.frozen_kinematics = kinematics;
    }

    /// The trained networks.
    pub fn into_nets(self) -> (DynamicsNet, Option<KinematicsNet>) {
        (self.dynamics, self.kinematics.map(|(k, _, _)| k))
    }

    pub fn kinematics(&self) -> Option<&KinematicsNet> {
        self.kinematics.as_ref().map(|(k, _, _)| k)
    }

    /// Step `t` of every sequence as one `[B, len]` tensor.
    fn column(rows: &[&[f64]], t: usize, len: usize) -> Result<Tensor> {
        let flat: Vec<f64> = rows.iter().flat_map(|r| r[t * len..(t + 1) * len].iter().copied()).collect();
        rows_to_tensor(&flat, len)
    }

    /// `batch` as the dynamics network reads it: per step, `[B, P]` states and `[B, A]` actions.
    fn tensors(&self, batch: &ModelBatch<'_>) -> Result<(Vec<Tensor>, Vec<Tensor>)> {
        let layout = self.dynamics.layout();
        let (p, a) = (layout.proprio_len, layout.action_len);
        let states = (0..batch.steps).map(|t| Self::column(&batch.states, t, p)).collect::<Result<Vec<_>>>()?;
        let actions = (0..batch.steps - 1).map(|t| Self::column(&batch.actions, t, a)).collect::<Result<Vec<_>>>()?;
        Ok((states, actions))
    }

    /// One update of each network on `batch` (an ensemble: every member on it).
    pub fn step(&mut self, batch: &ModelBatch<'_>) -> Result<ModelMetrics> {
        let all = vec![batch; self.ensemble_size()];
        self.step_ensemble(&all)
    }

    /// One update of each network, ensemble member k on `batches[k]` (its
    /// bootstrapped batch), the FK model on the first; the dynamics loss
    /// reported is the members' mean.
    pub fn step_ensemble(&mut self, batches: &[&ModelBatch<'_>]) -> Result<ModelMetrics> {
        if batches.len() != self.ensemble_size() {
            return Err(candle_core::Error::Msg(format!("{} batches for an ensemble of {}", batches.len(), self.ensemble_size())));
        }
        let batch = batches[0];
        let layout = self.dynamics.layout().clone();
        let p = layout.proprio_len;
        let (states, actions) = self.tensors(batch)?;
        let loss = self.dynamics.training_loss(&states, &actions)?;
        if !self.frozen_dynamics {
            self.dynamics_opt.step(&loss.backward()?)?;
        }
        let mut total = loss.to_scalar::<f32>()? as f64;
        for k in 0..self.others.len() {
            let (states, actions) = self.tensors(batches[k + 1])?;
            let (net, opt) = &mut self.others[k];
            let loss = net.training_loss(&states, &actions)?;
            if !self.frozen_dynamics {
                opt.step(&loss.backward()?)?;
            }
            total += loss.to_scalar::<f32>()? as f64;
        }
        let mut metrics = ModelMetrics { dynamics_loss: total / self.ensemble_size() as f64, ..Default::default() };
        let train_kinematics = !self.frozen_kinematics;
        if let Some((net, exact, opt)) = self.kinematics.as_mut().filter(|_| train_kinematics) {
            // Every state of every sequence: true angles in, MuJoCo's poses as targets.
            let angles_range = layout.groups[layout.angles].clone();
            let bodies = exact.bodies();
            let (mut angles, mut pos, mut quat) = (vec![], vec![], vec![]);
            let (mut p3, mut q4) = (vec![0.0; 3 * bodies], vec![0.0; 4 * bodies]);
            for seq in &batch.states {
                for t in 0..batch.steps {
                    let q = &seq[t * p + angles_range.start..t * p + angles_range.end];
                    exact.poses(q, &mut p3, &mut q4);
                    angles.extend_from_slice(q);
                    pos.extend_from_slice(&p3);
                    quat.extend_from_slice(&q4);
                }
            }
            let j = angles_range.len();
            let (pl, ql) = net.loss(&rows_to_tensor(&angles, j)?, &rows_to_tensor(&pos, 3 * bodies)?, &rows_to_tensor(&quat, 4 * bodies)?)?;
            opt.step(&(&pl + &ql)?.backward()?)?;
            metrics.kinematics_position_loss = pl.to_scalar::<f32>()? as f64;
            metrics.kinematics_orientation_loss = ql.to_scalar::<f32>()? as f64;
        }
        self.steps += 1;
        Ok(metrics)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two sequences of T = 2 steps, observations of 3 numbers of which the
    /// first 2 are proprioception, one action each step.
    #[test]
    fn replay_sequences_become_proprioception_and_actions() {
        let obs: Vec<f32> = (0..2 * 3 * 3).map(|i| i as f32).collect();
        let batch = Batch::whole(obs, vec![0.5, 0.25, -0.5, -0.25], vec![0.0; 4], vec![1.0; 4], vec![0.0; 4]);
        let seqs = ProprioSequences::of(&batch, 3, 2, 1);
        let b = seqs.batch();
        assert_eq!(b.steps, 3, "T + 1 states");
        assert_eq!(b.states, vec![&[0.0, 1.0, 3.0, 4.0, 6.0, 7.0][..], &[9.0, 10.0, 12.0, 13.0, 15.0, 16.0][..]]);
        assert_eq!(b.actions, vec![&[0.5, 0.25][..], &[-0.5, -0.25][..]]);
    }
}
