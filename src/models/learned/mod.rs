//! The learned model the planners roll particles through (Sec. 4.2, App. C):
//! the structured dynamics network predicts proprioception, the task
//! observation follows in closed form (with the learned forward kinematics
//! for go-to-target-pose). A particle's state is its observation row; every
//! step is one batched forward pass over all particles.

pub mod closed_form;
pub mod dynamics;
pub mod kinematics;
pub mod weights;

use candle_core::Tensor;

pub use closed_form::{BodyPoses, ProprioIndex, StepTiming, TaskIntegrator};
pub use dynamics::{DynamicsLayout, DynamicsNet, Scales};
pub use kinematics::{ExactKinematics, KinematicsNet};

use super::{Model, RootView};
use crate::bodies::Body;
use crate::obs::ObsLayout;
use crate::nets::{rows_to_tensor, tensor_to_rows};

pub struct LearnedModel {
    dynamics: DynamicsNet,
    kinematics: Option<KinematicsNet>,
    integrator: TaskIntegrator,
    proprio: ProprioIndex,
    timing: StepTiming,
    obs_len: usize,
    /// Scratch rows, kept between steps.
    proprio_rows: Vec<f64>,
    next_rows: Vec<f64>,
}

/// Why a learned model cannot serve a task.
#[derive(Debug, thiserror::Error)]
pub enum LearnedModelError {
    #[error("the observation has no task group the closed-form integration knows (groups: {0:?})")]
    UnknownTask(Vec<&'static str>),
    #[error("go-to-target-pose needs a forward-kinematics model, and none was given")]
    NoKinematics,
}

impl LearnedModel {
    /// A model of `body` over the observation `full` (its proprioception,
    /// then the task's groups).
    pub fn new(dynamics: DynamicsNet, kinematics: Option<KinematicsNet>, body: &dyn Body, full: &ObsLayout) -> Result<Self, LearnedModelError> {
        let integrator = TaskIntegrator::of(full, body.observed_bodies().len()).ok_or_else(|| LearnedModelError::UnknownTask(full.names()))?;
        if integrator.needs_kinematics() && kinematics.is_none() {
            return Err(LearnedModelError::NoKinematics);
        }
        Ok(Self {
            dynamics,
            kinematics,
            integrator,
            proprio: ProprioIndex::of(body.proprio_layout()),
            timing: StepTiming::new(body.control_dt(), body.substeps()),
            obs_len: full.len(),
            proprio_rows: vec![],
            next_rows: vec![],
        })
    }

    pub fn dynamics(&self) -> &DynamicsNet {
        &self.dynamics
    }

    pub fn kinematics(&self) -> Option<&KinematicsNet> {
        self.kinematics.as_ref()
    }

    fn try_step(&mut self, states: &mut [f64], actions: &[f64], next_obs: &mut [f64]) -> candle_core::Result<u64> {
        let (ol, pl, al) = (self.obs_len, self.proprio.len, self.dynamics.layout().action_len);
        let rows = states.len() / ol;
        self.proprio_rows.clear();
        for s in states.chunks(ol) {
            self.proprio_rows.extend_from_slice(&s[..pl]);
        }
        let s = rows_to_tensor(&self.proprio_rows, pl)?;
        let next = self.dynamics.step(&s, &rows_to_tensor(actions, al)?)?;
        self.next_rows = tensor_to_rows(&next)?;
        // Body poses before and after, one forward pass over both.
        let poses = match &self.kinematics {
            Some(k) if self.integrator.needs_kinematics() => {
                let a = self.proprio.angles.clone();
                let angles = Tensor::cat(&[&s.narrow(1, a.start, a.len())?, &next.narrow(1, a.start, a.len())?], 0)?;
                let (pos, quat) = k.forward(&angles)?;
                Some((tensor_to_rows(&pos)?, tensor_to_rows(&quat)?, k.bodies()))
            }
            _ => None,
        };
        let mut warnings = 0;
        for (i, (state, out)) in states.chunks_mut(ol).zip(next_obs.chunks_mut(ol)).enumerate() {
            out[..pl].copy_from_slice(&self.next_rows[i * pl..(i + 1) * pl]);
            let view = poses.as_ref().map(|(pos, quat, b)| {
                let (p3, p4) = (3 * b, 4 * b);
                let at = |r: usize| BodyPoses { positions: &pos[r * p3..(r + 1) * p3], orientations: &quat[r * p4..(r + 1) * p4] };
                (at(i), at(rows + i))
            });
            self.integrator.advance(&self.proprio, self.timing, state, out, view);
            if out.iter().any(|x| !x.is_finite()) {
                // A diverging particle: counted like the simulator's warnings, and held still.
                warnings += 1;
                out.copy_from_slice(state);
            }
            state.copy_from_slice(out);
        }
        Ok(warnings)
    }
}

impl Model for LearnedModel {
    fn root_state(&mut self, root: &RootView<'_>, out: &mut Vec<f64>) {
        out.clear();
        out.extend_from_slice(root.obs);
    }

    fn state_len(&self) -> usize {
        self.obs_len
    }

    fn obs_len(&self) -> usize {
        self.obs_len
    }

    fn action_len(&self) -> usize {
        self.dynamics.layout().action_len
    }

    fn observe(&mut self, states: &[f64], obs: &mut [f64]) {
        obs.copy_from_slice(states);
    }

    fn step(&mut self, states: &mut [f64], actions: &[f64], next_obs: &mut [f64]) -> u64 {
        self.try_step(states, actions, next_obs).unwrap_or_else(|e| panic!("learned model: {e}"))
    }
}
