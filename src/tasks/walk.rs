//! Walking forward or backward along a corridor: reward `v · e_target` (eq. 5),
//! plus, for bodies that have one, a small pull towards a walking pose.

use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

use super::{Goal, Outcome, Reward, StepView, Task};
use crate::bodies::Body;
use crate::geometry::to_body_frame;
use crate::obs::ObsLayout;
use crate::sim::Data;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    Forward,
    Backward,
}

impl Direction {
    /// The corridor direction in the world frame: the body starts facing +x.
    pub fn world_vector(self) -> [f64; 3] {
        match self {
            Direction::Forward => [1.0, 0.0, 0.0],
            Direction::Backward => [-1.0, 0.0, 0.0],
        }
    }
}

pub struct Walk {
    direction: Direction,
    layout: ObsLayout,
    reward: Arc<WalkReward>,
}

impl Walk {
    pub fn new(body: &dyn Body, direction: Direction) -> Self {
        let layout = ObsLayout::new().with("target_direction", 3);
        let full = body.proprio_layout().clone().then(&layout);
        let pose = body.walking_pose().map(|(pose, weight)| PoseTerm {
            joints: full.range("joint_angles").start,
            pose: pose.to_vec(),
            weight,
        });
        let reward = Arc::new(WalkReward {
            velocity: full.range("linear_velocity").start,
            target: full.range("target_direction").start,
            pose,
        });
        Self { direction, layout, reward }
    }
}

impl Task for Walk {
    fn name(&self) -> &'static str {
        match self.direction {
            Direction::Forward => "walk_forward",
            Direction::Backward => "walk_backward",
        }
    }

    fn layout(&self) -> &ObsLayout {
        &self.layout
    }

    fn new_goal(&self, _body: &dyn Body, _data: &Data, _achieved: usize, _rng: &mut ChaCha8Rng) -> Goal {
        Goal::Direction(self.direction.world_vector())
    }

    fn observe(&self, body: &dyn Body, data: &Data, goal: &Goal, out: &mut [f64]) {
        let Goal::Direction(d) = goal else { panic!("walking needs a direction goal, got {goal:?}") };
        out[..3].copy_from_slice(&to_body_frame(&body.root_rotation(data), d));
    }

    fn reward(&self, step: &StepView<'_>, _streak: &mut usize) -> Outcome {
        Outcome { reward: self.reward.reward(step.obs, step.action, step.next_obs), achieved: false }
    }

    fn planner_reward(&self) -> Arc<dyn Reward> {
        self.reward.clone()
    }
}

/// `weight · exp(-‖q − q_walk‖² / J)`: `weight` at the walking pose, towards 0
/// away from it. Positive and bounded, in the form of the paper's other
/// terms, so that a body earns it for every step it stays up: a fall, which
/// ends the episode, ends those earnings. (As `weight · (exp(…) − 1)`, at
/// most 0, it made falling early pay: the OP3 agents learnt to fall.)
struct PoseTerm {
    joints: usize,
    pose: Vec<f64>,
    weight: f64,
}

/// `v · e_target`, both egocentric, read from the next observation, plus the pose term.
pub struct WalkReward {
    velocity: usize,
    target: usize,
    pose: Option<PoseTerm>,
}

impl Reward for WalkReward {
    fn reward(&self, _obs: &[f64], _action: &[f64], next_obs: &[f64]) -> f64 {
        let v = &next_obs[self.velocity..self.velocity + 3];
        let e = &next_obs[self.target..self.target + 3];
        let speed = v[0] * e[0] + v[1] * e[1] + v[2] * e[2];
        let pose = self.pose.as_ref().map_or(0.0, |p| {
            let q = &next_obs[p.joints..p.joints + p.pose.len()];
            let d2: f64 = q.iter().zip(&p.pose).map(|(a, b)| (a - b).powi(2)).sum();
            p.weight * (-d2 / p.pose.len() as f64).exp()
        });
        speed + pose
    }
}
