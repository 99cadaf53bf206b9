//! `Env` = body + task: reset, step, observe, save and restore physics state.

use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

use crate::bodies::Body;
use crate::obs::ObsLayout;
use crate::sim::{self, Data};
use crate::tasks::Task;

/// What one control step produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    pub reward: f64,
    /// Numerical warnings MuJoCo raised during the step.
    pub warnings: u64,
}

/// Writes the full observation (proprioception, then task groups) of `data`.
pub fn observe(body: &dyn Body, task: &dyn Task, data: &Data, out: &mut [f64]) {
    let n = body.proprio_layout().len();
    body.observe_proprio(data, &mut out[..n]);
    task.observe(body, data, &mut out[n..]);
}

/// Clamps each action component to its actuator's control range.
pub fn clip_action(range: &[[f64; 2]], action: &mut [f64]) {
    for (a, [lo, hi]) in action.iter_mut().zip(range) {
        *a = if a.is_nan() { 0.0 } else { a.clamp(*lo, *hi) };
    }
}

pub struct Env {
    body: Arc<dyn Body>,
    task: Arc<dyn Task>,
    data: Data,
    layout: ObsLayout,
    obs: Vec<f64>,
    next_obs: Vec<f64>,
    action: Vec<f64>,
}

impl Env {
    pub fn new(body: Arc<dyn Body>, task: Arc<dyn Task>) -> Self {
        let data = Data::new(body.scene().clone());
        let layout = body.proprio_layout().clone().then(task.layout());
        let n = layout.len();
        let action = vec![0.0; body.action_len()];
        Self { body, task, data, layout, obs: vec![0.0; n], next_obs: vec![0.0; n], action }
    }

    pub fn body(&self) -> &Arc<dyn Body> {
        &self.body
    }

    pub fn task(&self) -> &Arc<dyn Task> {
        &self.task
    }

    /// Full observation layout: proprioception groups, then task groups.
    pub fn layout(&self) -> &ObsLayout {
        &self.layout
    }

    pub fn reset(&mut self, rng: &mut ChaCha8Rng) -> &[f64] {
        self.body.reset(&mut self.data, rng);
        observe(self.body.as_ref(), self.task.as_ref(), &self.data, &mut self.obs);
        &self.obs
    }

    pub fn obs(&self) -> &[f64] {
        &self.obs
    }

    pub fn data(&self) -> &Data {
        &self.data
    }

    /// Applies `action` (clipped to the control range) for one control step.
    pub fn step(&mut self, action: &[f64]) -> Step {
        self.action.copy_from_slice(action);
        clip_action(self.body.ctrl_range(), &mut self.action);
        let warnings = sim::control_step(&mut self.data, &self.action, self.body.substeps());
        self.data.kinematics();
        observe(self.body.as_ref(), self.task.as_ref(), &self.data, &mut self.next_obs);
        let reward = self.task.reward().reward(&self.obs, &self.action, &self.next_obs);
        std::mem::swap(&mut self.obs, &mut self.next_obs);
        Step { reward, warnings }
    }

    pub fn state_len(&self) -> usize {
        sim::state_len(self.body.scene())
    }

    pub fn save_state(&self, out: &mut [f64]) {
        sim::save_state(&self.data, out);
    }

    /// Restores a saved state and recomputes the observation.
    pub fn restore_state(&mut self, state: &[f64]) {
        sim::restore_state(&mut self.data, state);
        self.data.kinematics();
        observe(self.body.as_ref(), self.task.as_ref(), &self.data, &mut self.obs);
    }
}
