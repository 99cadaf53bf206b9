//! Tasks: the task observation, the reward, and termination.

pub mod walk;

use std::sync::Arc;

use crate::bodies::Body;
use crate::obs::ObsLayout;
use crate::sim::Data;

/// A reward computed from observations alone, as the planners need it
/// (a learned model predicts observations, never physics state).
pub trait Reward: Send + Sync {
    /// `obs` and `next_obs` use the full layout: proprioception, then task groups.
    fn reward(&self, obs: &[f64], action: &[f64], next_obs: &[f64]) -> f64;
}

/// What a body is asked to do.
pub trait Task: Send + Sync {
    fn name(&self) -> &'static str;
    /// Named groups of the task observation (appended after proprioception).
    fn layout(&self) -> &ObsLayout;
    /// Writes the task observation; `data`'s kinematics must be current.
    fn observe(&self, body: &dyn Body, data: &Data, out: &mut [f64]);
    /// The environment's reward for a transition.
    fn reward(&self) -> &dyn Reward;
    /// The reward the planners maximise (eq. 15-16 for GTTP; the task reward for walking).
    fn planner_reward(&self) -> Arc<dyn Reward>;
}

/// The task names a catalogue may use, and whether this build has them.
pub const TASKS: [(&str, bool); 3] = [("walk_forward", true), ("walk_backward", true), ("gttp", false)];

/// Builds the task `name` for `body`.
pub fn make(name: &str, body: &dyn Body) -> Result<Arc<dyn Task>, crate::Error> {
    match name {
        "walk_forward" => Ok(Arc::new(walk::Walk::new(body, walk::Direction::Forward))),
        "walk_backward" => Ok(Arc::new(walk::Walk::new(body, walk::Direction::Backward))),
        other => Err(crate::Error::NotBuilt(format!("task `{other}`"))),
    }
}
