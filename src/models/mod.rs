//! Dynamics models the planners roll particles through.

pub mod ground_truth;
pub mod learned;

pub use ground_truth::GroundTruth;
pub use learned::LearnedModel;

use crate::env::Env;
use crate::tasks::{Goal, Reward};

/// What a model may start planning from: the state the agent is in, as
/// much of it as is known. A learned model reads the observation only, so it
/// needs no simulator; the ground truth reads the physics state.
pub struct RootView<'a> {
    /// The full observation (proprioception, then task groups).
    pub obs: &'a [f64],
    /// The simulator state, as [`Env::save_state`] writes it, when there is a simulator.
    pub physics: Option<&'a [f64]>,
    /// The goal observations are relative to.
    pub goal: &'a Goal,
}

impl<'a> RootView<'a> {
    /// The view of `env`'s current state; its physics state is saved into
    /// `physics`, a buffer the caller keeps (no allocation per step).
    pub fn of_env(env: &'a Env, physics: &'a mut Vec<f64>) -> Self {
        physics.resize(env.state_len(), 0.0);
        env.save_state(physics);
        let physics: &'a Vec<f64> = physics;
        Self { obs: env.obs(), physics: Some(physics), goal: env.goal() }
    }
}

/// Steps a batch of states. States are opaque rows of `state_len` numbers
/// (physics state for the simulator, observations for a learned model); the
/// planner only copies them, and reads the observations the model writes.
pub trait Model: Send {
    /// The model state that corresponds to `root` (and the goal the model's
    /// observations are relative to, from then on).
    fn root_state(&mut self, root: &RootView<'_>, out: &mut Vec<f64>);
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

    /// Rolls every row of `states` open loop through its own action
    /// sequence (`plans`: one row of `horizon × action_len` per state),
    /// adding each step's reward to `returns`: a row terminal before a step
    /// earns nothing from it, a non-finite reward makes its return −∞.
    /// `obs` holds the rows' observations on entry and their last on exit.
    /// Returns the numerical warnings raised.
    ///
    /// The default steps all rows together, one [`Model::step`] per time
    /// step; a model may instead roll each row through the whole horizon
    /// at once (the ground truth does: no barrier per step), with the same
    /// numbers.
    fn rollout(&mut self, states: &mut [f64], obs: &mut [f64], plans: &[f64], horizon: usize, reward: &dyn Reward, returns: &mut [f64]) -> u64 {
        let (sl, ol, al) = (self.state_len(), self.obs_len(), self.action_len());
        let (s, plan_len) = (returns.len(), horizon * al);
        // Buffers for the whole rollout, not per step.
        let (mut actions, mut next, mut terminal) = (vec![0.0; s * al], vec![0.0; s * ol], Vec::with_capacity(s));
        let mut warnings = 0;
        for t in 0..horizon {
            for (k, a) in actions.chunks_mut(al).enumerate() {
                a.copy_from_slice(&plans[k * plan_len + t * al..k * plan_len + (t + 1) * al]);
            }
            terminal.clear();
            terminal.extend(states.chunks(sl).map(|st| self.terminal(st)));
            warnings += self.step(states, &actions, &mut next);
            for k in 0..s {
                if terminal[k] {
                    continue;
                }
                add_reward(&mut returns[k], reward.reward(&obs[k * ol..(k + 1) * ol], &actions[k * al..(k + 1) * al], &next[k * ol..(k + 1) * ol]));
            }
            obs.copy_from_slice(&next);
        }
        warnings
    }
}

/// Adds a step's reward to a rollout's return; a non-finite reward makes it −∞.
fn add_reward(ret: &mut f64, r: f64) {
    *ret += if r.is_finite() { r } else { f64::NEG_INFINITY };
}
