//! `Env` = body + task: reset, step, observe, save and restore physics state.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::bodies::{clip_unit, Body};
use crate::obs::ObsLayout;
use crate::sim::{self, Data};
use crate::tasks::{Goal, StepView, Task};

/// What one control step produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    pub reward: f64,
    /// Numerical warnings MuJoCo raised during the step.
    pub warnings: u64,
    /// The goal was achieved on this step (a new one is now set).
    pub achieved: bool,
    /// The episode is over (the body fell).
    pub terminated: bool,
}

/// Writes the full observation (proprioception, then task groups) of `data`.
pub fn observe(body: &dyn Body, task: &dyn Task, goal: &Goal, data: &Data, out: &mut [f64]) {
    let n = body.proprio_layout().len();
    body.observe_proprio(data, &mut out[..n]);
    task.observe(body, data, goal, &mut out[n..]);
}


pub struct Env {
    body: Arc<dyn Body>,
    task: Arc<dyn Task>,
    data: Data,
    layout: ObsLayout,
    obs: Vec<f64>,
    next_obs: Vec<f64>,
    /// The last action, normalised to `[-1, 1]`, and the actuator control it maps to.
    action: Vec<f64>,
    ctrl: Vec<f64>,
    goal: Goal,
    /// Goals achieved this episode, and consecutive steps above the success threshold.
    achieved: usize,
    streak: usize,
    /// The episode's own randomness: initial state and new goals.
    rng: ChaCha8Rng,
}

impl Env {
    pub fn new(body: Arc<dyn Body>, task: Arc<dyn Task>) -> Self {
        let data = Data::new(body.scene().clone());
        let layout = body.proprio_layout().clone().then(task.layout());
        let n = layout.len();
        let action = vec![0.0; body.action_len()];
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let goal = task.new_goal(body.as_ref(), &data, 0, &mut rng);
        let ctrl = action.clone();
        Self { body, task, data, layout, obs: vec![0.0; n], next_obs: vec![0.0; n], action, ctrl, goal, achieved: 0, streak: 0, rng }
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

    /// Starts an episode: initial state and first goal drawn from `seed`.
    pub fn reset(&mut self, seed: u64) -> &[f64] {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.body.reset(&mut self.data, &mut self.rng);
        self.data.com_pos();
        self.body.compute_observed(&mut self.data);
        self.achieved = 0;
        self.streak = 0;
        self.goal = self.task.new_goal(self.body.as_ref(), &self.data, 0, &mut self.rng);
        observe(self.body.as_ref(), self.task.as_ref(), &self.goal, &self.data, &mut self.obs);
        &self.obs
    }

    pub fn obs(&self) -> &[f64] {
        &self.obs
    }

    pub fn data(&self) -> &Data {
        &self.data
    }

    pub fn goal(&self) -> &Goal {
        &self.goal
    }

    /// Goals achieved so far this episode.
    pub fn achieved(&self) -> usize {
        self.achieved
    }

    /// Applies the normalised `action` (clipped to `[-1, 1]`, then mapped
    /// onto the actuators' control ranges) for one control step.
    pub fn step(&mut self, action: &[f64]) -> Step {
        self.action.copy_from_slice(action);
        clip_unit(&mut self.action);
        self.body.action_to_ctrl(&self.action, &mut self.ctrl);
        let warnings = sim::control_step(&mut self.data, &self.ctrl, self.body.substeps());
        self.data.kinematics();
        self.data.com_pos();
        self.body.compute_observed(&mut self.data);
        let (body, task) = (self.body.as_ref(), self.task.as_ref());
        observe(body, task, &self.goal, &self.data, &mut self.next_obs);
        let view = StepView {
            body,
            data: &self.data,
            goal: &self.goal,
            obs: &self.obs,
            action: &self.action,
            next_obs: &self.next_obs,
        };
        let outcome = task.reward(&view, &mut self.streak);
        if outcome.achieved {
            self.achieved += 1;
            self.goal = task.new_goal(body, &self.data, self.achieved, &mut self.rng);
            observe(body, task, &self.goal, &self.data, &mut self.next_obs);
        }
        std::mem::swap(&mut self.obs, &mut self.next_obs);
        let terminated = body.has_fallen(&self.data);
        Step { reward: outcome.reward, warnings, achieved: outcome.achieved, terminated }
    }

    pub fn state_len(&self) -> usize {
        sim::state_len(self.body.scene())
    }

    pub fn save_state(&self, out: &mut [f64]) {
        sim::save_state(&self.data, out);
    }

    /// Restores a saved physics state (the goal stays) and recomputes the observation.
    pub fn restore_state(&mut self, state: &[f64]) {
        sim::restore_state(&mut self.data, state);
        self.data.kinematics();
        self.data.com_pos();
        self.body.compute_observed(&mut self.data);
        observe(self.body.as_ref(), self.task.as_ref(), &self.goal, &self.data, &mut self.obs);
    }
}
