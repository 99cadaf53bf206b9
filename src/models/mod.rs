//! Dynamics models the planners roll particles through.

pub mod ground_truth;

pub use ground_truth::GroundTruth;

use crate::env::Env;

/// Steps a batch of states. States are opaque rows of `state_len` numbers
/// (physics state for the simulator, observations for a learned model); the
/// planner only copies them, and reads the observations the model writes.
pub trait Model: Send {
    /// The model state that corresponds to the environment's current state
    /// (and the goal the model's observations are relative to).
    fn root_state(&mut self, env: &Env, out: &mut Vec<f64>);
    fn state_len(&self) -> usize;
    fn obs_len(&self) -> usize;
    /// Actions are normalised to `[-1, 1]` per component.
    fn action_len(&self) -> usize;
    /// Whether the particle in `state` has reached a terminal state (the body
    /// fell): it earns no further reward. Models without termination say no.
    fn terminal(&self, _state: &[f64]) -> bool {
        false
    }
    /// Observation of each state in `states` (rows), written to `obs`.
    fn observe(&mut self, states: &[f64], obs: &mut [f64]);
    /// Advances every state one control step under its action, in place, and
    /// writes the resulting observations. Returns the number of numerical
    /// warnings (diverging simulation) raised.
    fn step(&mut self, states: &mut [f64], actions: &[f64], next_obs: &mut [f64]) -> u64;
}
