//! The DM Control Suite's stand, walk and run tasks for its walker and
//! humanoid (Fig. 20), with the rewards `walker.py` and `humanoid.py`
//! define, through the suite's `rewards.tolerance`.
//!
//! The environment's reward reads the physics as the suite does (torso or
//! head height, the torso's `zz`, the centre of mass velocity, the
//! control). The planners' reward is the same formula read off the
//! observation: the root's height (the one task observation, integrated in
//! closed form by a learned model), the world z axis and the centre of mass
//! velocity in the root frame (proprioception), and the action.

use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

use super::{Goal, Outcome, Reward, StepView, Task, TaskKind};
use crate::bodies::{Body, BodyKind};
use crate::geometry::Vec3;
use crate::obs::ObsLayout;
use crate::sim::Data;
use crate::Error;

/// The suite's sigmoids of `rewards.tolerance`, those its walker and humanoid use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sigmoid {
    Gaussian,
    Linear,
    Quadratic,
}

/// `rewards.tolerance`'s default value at the margin.
pub const DEFAULT_VALUE_AT_MARGIN: f64 = 0.1;

/// dm_control's `rewards.tolerance`: 1 inside `[lower, upper]`, falling off
/// outside with `sigmoid` to `value_at_margin` at a distance of `margin`.
pub fn tolerance(x: f64, bounds: (f64, f64), margin: f64, sigmoid: Sigmoid, value_at_margin: f64) -> f64 {
    let (lower, upper) = bounds;
    if lower <= x && x <= upper {
        return 1.0;
    }
    if margin == 0.0 {
        return 0.0;
    }
    let d = if x < lower { lower - x } else { x - upper } / margin;
    match sigmoid {
        Sigmoid::Gaussian => {
            let scale = (-2.0 * value_at_margin.ln()).sqrt();
            (-0.5 * (d * scale).powi(2)).exp()
        }
        Sigmoid::Linear => {
            let scaled = d * (1.0 - value_at_margin);
            if scaled.abs() < 1.0 { 1.0 - scaled } else { 0.0 }
        }
        Sigmoid::Quadratic => {
            let scaled = d * (1.0 - value_at_margin).sqrt();
            if scaled.abs() < 1.0 { 1.0 - scaled * scaled } else { 0.0 }
        }
    }
}

/// The suite's constants: `walker.py` and `humanoid.py`.
pub const WALKER_STAND_HEIGHT: f64 = 1.2;
pub const HUMANOID_STAND_HEIGHT: f64 = 1.4;

/// The target speed of a task on a body (0: stand), as the suite sets it.
fn move_speed(body: BodyKind, task: TaskKind) -> Result<f64, Error> {
    match (body, task) {
        (BodyKind::Walker, TaskKind::Stand) => Ok(0.0),
        (BodyKind::Walker, TaskKind::Walk) => Ok(1.0),
        (BodyKind::Walker, TaskKind::Run) => Ok(8.0),
        (BodyKind::Humanoid, TaskKind::Walk) => Ok(1.0),
        (BodyKind::Humanoid, TaskKind::Run) => Ok(10.0),
        (b, t) => Err(Error::NotBuilt(format!("task `{}` for the {} body", t.name(), b.name()))),
    }
}

/// What a suite reward reads, from the physics or from an observation.
pub struct SuiteState<'a> {
    /// Height of the standing point (walker: torso; humanoid: head).
    pub height: f64,
    /// The torso's `zz`: the world z axis' z component in the torso frame.
    pub upright: f64,
    /// Walker: the centre of mass velocity's world x component;
    /// humanoid: the norm of its horizontal part.
    pub speed: f64,
    pub control: &'a [f64],
}

/// The reward of one body's stand, walk or run.
pub struct SuiteReward {
    body: BodyKind,
    move_speed: f64,
    /// Offsets in the full observation.
    root_height: usize,
    z_axis: usize,
    com_velocity: usize,
    /// The standing point in the root frame (the humanoid's head; the walker's torso origin).
    standing_point: Vec3,
}

impl SuiteReward {
    /// The suite's reward of `s`.
    pub fn score(&self, s: &SuiteState<'_>) -> f64 {
        let speed = self.move_speed;
        match self.body {
            BodyKind::Walker => {
                let h = WALKER_STAND_HEIGHT;
                let standing = tolerance(s.height, (h, f64::INFINITY), h / 2.0, Sigmoid::Gaussian, DEFAULT_VALUE_AT_MARGIN);
                let upright = (1.0 + s.upright) / 2.0;
                let stand = (3.0 * standing + upright) / 4.0;
                if speed == 0.0 {
                    return stand;
                }
                let moving = tolerance(s.speed, (speed, f64::INFINITY), speed / 2.0, Sigmoid::Linear, 0.5);
                stand * (5.0 * moving + 1.0) / 6.0
            }
            _ => {
                let h = HUMANOID_STAND_HEIGHT;
                let standing = tolerance(s.height, (h, f64::INFINITY), h / 4.0, Sigmoid::Gaussian, DEFAULT_VALUE_AT_MARGIN);
                let upright = tolerance(s.upright, (0.9, f64::INFINITY), 1.9, Sigmoid::Linear, 0.0);
                // The control as the actuators see it: clamped, NaN as 0 (as the env maps actions).
                let ctrl = |c: f64| if c.is_nan() { 0.0 } else { c.clamp(-1.0, 1.0) };
                let small: f64 = s.control.iter().map(|&c| tolerance(ctrl(c), (0.0, 0.0), 1.0, Sigmoid::Quadratic, 0.0)).sum::<f64>()
                    / s.control.len().max(1) as f64;
                let small_control = (4.0 + small) / 5.0;
                let moving = tolerance(s.speed, (speed, f64::INFINITY), speed, Sigmoid::Linear, 0.0);
                small_control * standing * upright * (5.0 * moving + 1.0) / 6.0
            }
        }
    }

    /// The suite state an observation row describes.
    fn read<'a>(&self, next_obs: &[f64], action: &'a [f64]) -> SuiteState<'a> {
        let zb = &next_obs[self.z_axis..self.z_axis + 3];
        let v = &next_obs[self.com_velocity..self.com_velocity + 3];
        let p = &self.standing_point;
        let height = next_obs[self.root_height] + p[0] * zb[0] + p[1] * zb[1] + p[2] * zb[2];
        let speed = match self.body {
            // Planar: the root turns about y only, so its rotation is
            // [[c, 0, s], [0, 1, 0], [-s, 0, c]] with (-s, 0, c) = z_b.
            BodyKind::Walker => zb[2] * v[0] - zb[0] * v[2],
            _ => {
                let up = v[0] * zb[0] + v[1] * zb[1] + v[2] * zb[2];
                (0..3).map(|i| (v[i] - up * zb[i]).powi(2)).sum::<f64>().sqrt()
            }
        };
        SuiteState { height, upright: zb[2], speed, control: action }
    }
}

impl Reward for SuiteReward {
    fn reward(&self, _obs: &[f64], action: &[f64], next_obs: &[f64]) -> f64 {
        self.score(&self.read(next_obs, action))
    }
}

pub struct SuiteTask {
    kind: TaskKind,
    layout: ObsLayout,
    reward: Arc<SuiteReward>,
    /// The body whose height the reward reads (walker: torso; humanoid: head).
    height_body: usize,
}

impl SuiteTask {
    pub fn new(body: &dyn Body, kind: TaskKind) -> Result<Self, Error> {
        let move_speed = move_speed(body.kind(), kind)?;
        let layout = ObsLayout::new().with("root_height", 1);
        let full = body.proprio_layout().clone().then(&layout);
        let root = body.root_body();
        let height_body = match body.kind() {
            BodyKind::Humanoid => body
                .scene()
                .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, "head")
                .ok_or_else(|| Error::Scene("the humanoid has no body `head`".into()))?,
            _ => root,
        };
        let standing_point = if height_body == root { [0.0; 3] } else { body.scene().body_pos()[height_body] };
        let reward = Arc::new(SuiteReward {
            body: body.kind(),
            move_speed,
            root_height: full.range("root_height").start,
            z_axis: full.range("world_z_axis").start,
            com_velocity: full.range("com_velocity").start,
            standing_point,
        });
        Ok(Self { kind, layout, reward, height_body })
    }
}

impl Task for SuiteTask {
    fn name(&self) -> &'static str {
        self.kind.name()
    }

    fn layout(&self) -> &ObsLayout {
        &self.layout
    }

    fn new_goal(&self, _body: &dyn Body, _data: &Data, _achieved: usize, _rng: &mut ChaCha8Rng) -> Goal {
        Goal::None
    }

    fn observe(&self, body: &dyn Body, data: &Data, _goal: &Goal, out: &mut [f64]) {
        out[0] = data.xpos()[body.root_body()][2];
    }

    /// The suite's reward from the physics, as `get_reward` reads it.
    fn reward(&self, step: &StepView<'_>, _streak: &mut usize) -> Outcome {
        let (data, root) = (step.data, step.body.root_body());
        let com = crate::bodies::suite::com_velocity(data, root);
        let speed = match self.reward.body {
            BodyKind::Walker => com[0],
            _ => com[0].hypot(com[1]),
        };
        let state = SuiteState { height: data.xpos()[self.height_body][2], upright: data.xmat()[root][8], speed, control: data.ctrl() };
        Outcome { reward: self.reward.score(&state), achieved: false }
    }

    fn planner_reward(&self) -> Arc<dyn Reward> {
        self.reward.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values of dm_control's `rewards.tolerance` (computed with its
    /// formulas by hand): in bounds, at the margin, beyond it.
    #[test]
    fn tolerance_matches_the_suites() {
        let inf = f64::INFINITY;
        assert_eq!(tolerance(1.3, (1.2, inf), 0.6, Sigmoid::Gaussian, 0.1), 1.0);
        assert!((tolerance(0.6, (1.2, inf), 0.6, Sigmoid::Gaussian, 0.1) - 0.1).abs() < 1e-12);
        assert!((tolerance(0.9, (1.2, inf), 0.6, Sigmoid::Gaussian, 0.1) - 0.1f64.powf(0.25)).abs() < 1e-12);
        assert!((tolerance(0.5, (1.0, inf), 0.5, Sigmoid::Linear, 0.5) - 0.5).abs() < 1e-12);
        assert_eq!(tolerance(-5.0, (1.0, inf), 0.5, Sigmoid::Linear, 0.5), 0.0);
        assert!((tolerance(0.5, (0.0, 0.0), 1.0, Sigmoid::Quadratic, 0.0) - 0.75).abs() < 1e-12);
        assert_eq!(tolerance(1.0, (0.0, 0.0), 1.0, Sigmoid::Quadratic, 0.0), 0.0);
        assert_eq!(tolerance(2.0, (0.0, 0.0), 0.0, Sigmoid::Gaussian, 0.1), 0.0);
    }
}
