//! Walking forward or backward along a corridor: reward `v · e_target` (eq. 5).

use std::sync::Arc;

use super::{Reward, Task};
use crate::bodies::Body;
use crate::obs::ObsLayout;
use crate::sim::{to_body_frame, Data};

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
    reward: Arc<VelocityAlongTarget>,
}

impl Walk {
    pub fn new(body: &dyn Body, direction: Direction) -> Self {
        let layout = ObsLayout::new().with("target_direction", 3);
        let full = body.proprio_layout().clone().then(&layout);
        let reward = Arc::new(VelocityAlongTarget {
            velocity: full.range("linear_velocity").start,
            target: full.range("target_direction").start,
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

    fn observe(&self, body: &dyn Body, data: &Data, out: &mut [f64]) {
        let r = body.root_rotation(data);
        out[..3].copy_from_slice(&to_body_frame(&r, &self.direction.world_vector()));
    }

    fn reward(&self) -> &dyn Reward {
        self.reward.as_ref()
    }

    fn planner_reward(&self) -> Arc<dyn Reward> {
        self.reward.clone()
    }
}

/// `v · e_target`, both egocentric, read from the next observation.
pub struct VelocityAlongTarget {
    velocity: usize,
    target: usize,
}

impl Reward for VelocityAlongTarget {
    fn reward(&self, _obs: &[f64], _action: &[f64], next_obs: &[f64]) -> f64 {
        let v = &next_obs[self.velocity..self.velocity + 3];
        let e = &next_obs[self.target..self.target + 3];
        v[0] * e[0] + v[1] * e[1] + v[2] * e[2]
    }
}
