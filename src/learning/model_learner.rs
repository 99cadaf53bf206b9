//! Training the learned model (App. C): the dynamics network by the
//! multi-step open-loop loss (eq. 20) over sequences of T steps, and, for
//! go-to-target-pose, the forward-kinematics network on the true joint
//! angles, each with Adam (lr 1e-4 in the paper).

use serde::{Deserialize, Serialize};

use candle_core::{Result, Tensor};

use super::optim::Adam;
use crate::models::learned::{DynamicsNet, ExactKinematics, KinematicsNet};
use crate::nets::rows_to_tensor;

/// What training the model needs to know; the catalogue sets it per budget.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelConfig {
    /// Hidden widths of each group's MLP (the first layer is shared by all groups' matmul).
    pub hidden: Vec<usize>,
    /// Hidden widths of the forward-kinematics MLPs (positions; orientations).
    pub kinematics_hidden: Vec<usize>,
    pub learning_rate: f64,
    /// Sequences per learner step, and steps per sequence (T).
    pub batch: usize,
    pub sequence: usize,
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self { hidden: vec![256, 256], kinematics_hidden: vec![256, 256], learning_rate: 1e-4, batch: 256, sequence: 10 }
    }
}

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
    pub dynamics: DynamicsNet,
    dynamics_opt: Adam,
    /// The FK network, MuJoCo's kinematics that give its targets, and its optimiser.
    kinematics: Option<(KinematicsNet, ExactKinematics, Adam)>,
    pub steps: u64,
}

impl ModelLearner {
    pub fn new(dynamics: DynamicsNet, kinematics: Option<(KinematicsNet, ExactKinematics)>, config: &ModelConfig) -> Result<Self> {
        let dynamics_opt = Adam::for_params(&dynamics.params, config.learning_rate, None)?;
        let kinematics = kinematics
            .map(|(net, exact)| -> Result<_> {
                let opt = Adam::for_params(&net.params, config.learning_rate, None)?;
                Ok((net, exact, opt))
            })
            .transpose()?;
        Ok(Self { dynamics, dynamics_opt, kinematics, steps: 0 })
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

    /// One update of each network on `batch`.
    pub fn step(&mut self, batch: &ModelBatch<'_>) -> Result<ModelMetrics> {
        let layout = self.dynamics.layout().clone();
        let (p, a) = (layout.proprio_len, layout.action_len);
        let states = (0..batch.steps).map(|t| Self::column(&batch.states, t, p)).collect::<Result<Vec<_>>>()?;
        let actions = (0..batch.steps - 1).map(|t| Self::column(&batch.actions, t, a)).collect::<Result<Vec<_>>>()?;
        let loss = self.dynamics.multi_step_loss(&states, &actions)?;
        self.dynamics_opt.step(&loss.backward()?)?;
        let mut metrics = ModelMetrics { dynamics_loss: loss.to_scalar::<f32>()? as f64, ..Default::default() };
        if let Some((net, exact, opt)) = &mut self.kinematics {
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
