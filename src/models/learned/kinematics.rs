//! Forward kinematics for go-to-target-pose (App. C): joint angles → the
//! observed bodies' positions (one MLP) and orientations as unit quaternions
//! (another), in the root frame. `ExactKinematics` computes the same with
//! MuJoCo from the angles alone: the FK model's training targets, and the
//! reference the closed-form integration is tested against.

use std::sync::Arc;

use candle_core::{Module, Result, Tensor, D};
use candle_nn::Linear;
use rand_chacha::ChaCha8Rng;

use crate::bodies::Body;
use crate::nets::{Mlp, ParamSet};
use crate::sim::Data;

pub struct ExactKinematics {
    body: Arc<dyn Body>,
    data: Data,
}

impl ExactKinematics {
    pub fn new(body: Arc<dyn Body>) -> Self {
        let data = Data::new(body.scene().clone());
        Self { body, data }
    }

    pub fn bodies(&self) -> usize {
        self.body.observed_bodies().len()
    }

    /// Poses of the observed bodies with the root at the origin, unrotated,
    /// and the actuated joints at `angles`.
    pub fn poses(&mut self, angles: &[f64], positions: &mut [f64], orientations: &mut [f64]) {
        {
            let qpos = self.data.qpos_mut();
            qpos[0..7].copy_from_slice(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
            for (&a, &q) in self.body.joint_qpos().iter().zip(angles) {
                qpos[a] = q;
            }
        }
        self.data.kinematics();
        for (k, &b) in self.body.observed_bodies().iter().enumerate() {
            positions[3 * k..3 * k + 3].copy_from_slice(&self.data.xpos()[b]);
            orientations[4 * k..4 * k + 4].copy_from_slice(&self.data.xquat()[b]);
        }
    }
}

/// The learned forward-kinematics model.
/// Cloning shares the weights.
#[derive(Clone)]
pub struct KinematicsNet {
    pub params: ParamSet,
    positions: (Mlp, Linear),
    orientations: (Mlp, Linear),
    bodies: usize,
}

impl KinematicsNet {
    pub fn new(joints: usize, bodies: usize, hidden: &[usize], rng: &mut ChaCha8Rng) -> Result<Self> {
        let mut params = ParamSet::new();
        let pos = Mlp::new(&mut params, "positions", joints, hidden, rng)?;
        let pos_head = params.linear("positions.head", pos.out_len(), 3 * bodies, rng)?;
        let quat = Mlp::new(&mut params, "orientations", joints, hidden, rng)?;
        let quat_head = params.linear("orientations.head", quat.out_len(), 4 * bodies, rng)?;
        Ok(Self { params, positions: (pos, pos_head), orientations: (quat, quat_head), bodies })
    }

    pub fn bodies(&self) -> usize {
        self.bodies
    }

    /// Positions `[rows, 3 · bodies]` and unit quaternions `[rows, 4 · bodies]` for joint angles `[rows, joints]`.
    pub fn forward(&self, angles: &Tensor) -> Result<(Tensor, Tensor)> {
        let rows = angles.dim(0)?;
        let pos = self.positions.1.forward(&self.positions.0.forward(angles)?)?;
        let raw = self.orientations.1.forward(&self.orientations.0.forward(angles)?)?.reshape((rows, self.bodies, 4))?;
        let norm = (raw.sqr()?.sum_keepdim(D::Minus1)? + 1e-12)?.sqrt()?;
        let quat = raw.broadcast_div(&norm)?.reshape((rows, 4 * self.bodies))?;
        Ok((pos, quat))
    }

    /// Squared position error (summed over a body's coordinates, averaged
    /// over bodies and rows) plus the quaternion difference `1 − ⟨q̂, q⟩²`
    /// (zero for the same rotation, whichever sign either quaternion has).
    pub fn loss(&self, angles: &Tensor, positions: &Tensor, orientations: &Tensor) -> Result<(Tensor, Tensor)> {
        let rows = angles.dim(0)?;
        let (pos, quat) = self.forward(angles)?;
        let pos_loss = ((pos - positions)?.sqr()?.sum_all()? / (rows * self.bodies) as f64)?;
        let dot = (quat * orientations)?.reshape((rows, self.bodies, 4))?.sum(D::Minus1)?;
        let quat_loss = dot.sqr()?.affine(-1.0, 1.0)?.mean_all()?;
        Ok((pos_loss, quat_loss))
    }
}
