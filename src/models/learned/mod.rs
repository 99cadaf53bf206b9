//! The learned model the planners roll particles through (Sec. 4.2, App. C):
//! the structured dynamics network predicts proprioception, the task
//! observation follows in closed form (with the learned forward kinematics
//! for go-to-target-pose). A particle's state is its observation row; every
//! step is one batched forward pass over all particles.

pub mod closed_form;
pub mod dynamics;
pub mod kinematics;
pub mod open_loop;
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
    /// An ensemble's other members: particle i steps through member i mod K.
    others: Vec<DynamicsNet>,
    /// Draws of a stochastic model's next states (reseeded per plan).
    noise: rand_chacha::ChaCha8Rng,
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
            others: vec![],
            noise: <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0),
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

    /// The model with an ensemble's other members (PETS's per-particle assignment).
    pub fn with_ensemble(mut self, others: Vec<DynamicsNet>) -> Self {
        self.others = others;
        self
    }

    /// Whether a step draws: a stochastic member, or an ensemble.
    pub fn samples(&self) -> bool {
        self.dynamics.is_stochastic() || self.others.iter().any(DynamicsNet::is_stochastic)
    }

    /// Restarts the stochastic draws from `seed`.
    pub fn reseed(&mut self, seed: u64) {
        self.noise = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
    }

    /// The next proprioception of every row: member i mod K for row i, a
    /// stochastic member's draw (trajectory sampling).
    fn members_step(&mut self, s_rows: &[f64], actions: &[f64]) -> candle_core::Result<Vec<f64>> {
        use rand_distr::{Distribution, StandardNormal};
        let (pl, al) = (self.proprio.len, self.dynamics.layout().action_len);
        let rows = s_rows.len() / pl;
        let k = 1 + self.others.len();
        let mut next = vec![0.0; rows * pl];
        for m in 0..k {
            let idx: Vec<usize> = (m..rows).step_by(k).collect();
            if idx.is_empty() {
                continue;
            }
            let net = if m == 0 { &self.dynamics } else { &self.others[m - 1] };
            let s: Vec<f64> = idx.iter().flat_map(|&i| s_rows[i * pl..(i + 1) * pl].iter().copied()).collect();
            let a: Vec<f64> = idx.iter().flat_map(|&i| actions[i * al..(i + 1) * al].iter().copied()).collect();
            let (s, a) = (rows_to_tensor(&s, pl)?, rows_to_tensor(&a, al)?);
            let out = if net.is_stochastic() {
                let eps: Vec<f64> = (0..idx.len() * pl).map(|_| StandardNormal.sample(&mut self.noise)).collect();
                net.sample_step(&s, &a, &rows_to_tensor(&eps, pl)?)?
            } else {
                net.step(&s, &a)?
            };
            let out = tensor_to_rows(&out)?;
            for (j, &i) in idx.iter().enumerate() {
                next[i * pl..(i + 1) * pl].copy_from_slice(&out[j * pl..(j + 1) * pl]);
            }
        }
        Ok(next)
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
        let next = if self.others.is_empty() && !self.dynamics.is_stochastic() {
            let next = self.dynamics.step(&s, &rows_to_tensor(actions, al)?)?;
            self.next_rows = tensor_to_rows(&next)?;
            next
        } else {
            let rows_now = std::mem::take(&mut self.proprio_rows);
            self.next_rows = self.members_step(&rows_now, actions)?;
            self.proprio_rows = rows_now;
            rows_to_tensor(&self.next_rows, pl)?
        };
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
