//! Tasks: the goal, the task observation, the reward, and success.

pub mod gttp;
pub mod poses;
pub mod suite;
pub mod walk;

use std::sync::Arc;

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::bodies::world::{Walls, World};
use crate::bodies::{Body, BodyKind};
use crate::obs::ObsLayout;
use crate::sim::Data;

/// A reward computed from observations alone, as the planners need it
/// (a learned model predicts observations, never physics state).
pub trait Reward: Send + Sync {
    /// `obs` and `next_obs` use the full layout: proprioception, then task groups.
    fn reward(&self, obs: &[f64], action: &[f64], next_obs: &[f64]) -> f64;
}

/// What the body is asked to reach: fixed for walking, resampled on success for GTTP.
#[derive(Clone, Debug)]
pub enum Goal {
    /// Walking: the corridor direction in the world frame.
    Direction([f64; 3]),
    /// Go-to-target-pose: a full target configuration and its kinematics.
    Pose(Arc<gttp::TargetPose>),
    /// The DM Control Suite's tasks: nothing to reach.
    None,
}

/// The environment's reward for one step, and whether the goal was achieved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    pub reward: f64,
    pub achieved: bool,
}

/// Everything a task reward may read about the step that just happened.
pub struct StepView<'a> {
    pub body: &'a dyn Body,
    /// Physics after the step, kinematics and centre of mass current.
    pub data: &'a Data,
    pub goal: &'a Goal,
    pub obs: &'a [f64],
    pub action: &'a [f64],
    pub next_obs: &'a [f64],
}

/// What a body is asked to do.
pub trait Task: Send + Sync {
    fn name(&self) -> &'static str;
    /// Named groups of the task observation (appended after proprioception).
    fn layout(&self) -> &ObsLayout;
    /// A new goal, after `achieved` goals were reached this episode.
    fn new_goal(&self, body: &dyn Body, data: &Data, achieved: usize, rng: &mut ChaCha8Rng) -> Goal;
    /// Writes the task observation; `data`'s kinematics must be current.
    fn observe(&self, body: &dyn Body, data: &Data, goal: &Goal, out: &mut [f64]);
    /// The environment's reward; `streak` counts consecutive steps above the
    /// success threshold and is kept by the caller.
    fn reward(&self, step: &StepView<'_>, streak: &mut usize) -> Outcome;
    /// The reward the planners maximise (eq. 15-16 for GTTP; the task reward for walking).
    fn planner_reward(&self) -> Arc<dyn Reward>;
}

/// The tasks a catalogue column may name (`task:`), under their serde names
/// (`walk_forward`, `gttp`, ...), which also go into job hashes and results
/// files. `stand`, `walk` and `run` are the DM Control Suite's (Fig. 20).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[serde(rename_all = "snake_case")]
pub enum TaskKind {
    WalkForward,
    WalkBackward,
    /// Go-to-target-pose.
    Gttp,
    Stand,
    Walk,
    Run,
}

impl TaskKind {
    pub const ALL: [TaskKind; 6] =
        [TaskKind::WalkForward, TaskKind::WalkBackward, TaskKind::Gttp, TaskKind::Stand, TaskKind::Walk, TaskKind::Run];

    /// The catalogue name, as serde writes it.
    pub fn name(self) -> &'static str {
        match self {
            TaskKind::WalkForward => "walk_forward",
            TaskKind::WalkBackward => "walk_backward",
            TaskKind::Gttp => "gttp",
            TaskKind::Stand => "stand",
            TaskKind::Walk => "walk",
            TaskKind::Run => "run",
        }
    }

    /// How many times the task's meaning for `body` (its reward, its goals)
    /// has changed since the job hashes first held it: part of the hash of
    /// every job of that body and task when it is not 0, so that results and
    /// checkpoints of an older meaning are never resumed as if they were
    /// current. The others keep their ids. 1 for OP3 walking (its pose term
    /// made positive, `walk.rs`) and for GTTP on both bodies (the first
    /// target drawn at the text's phase 0, `gttp::FIRST_PHASE`).
    pub fn task_revision(self, body: BodyKind) -> u32 {
        match (body, self) {
            (BodyKind::Op3, TaskKind::WalkForward | TaskKind::WalkBackward) => 1,
            (BodyKind::Ant | BodyKind::Op3, TaskKind::Gttp) => 1,
            _ => 0,
        }
    }

    /// Whether the task is the DM Control Suite's.
    pub fn is_suite(self) -> bool {
        matches!(self, TaskKind::Stand | TaskKind::Walk | TaskKind::Run)
    }

    /// Whether this build has the task for `body`: the paper's three on the
    /// Ant and the OP3, the suite's on its walker (all three) and humanoid
    /// (walk and run; [`TaskKind::left_out_because`] says why not stand).
    pub fn built_for(self, body: BodyKind) -> bool {
        match body {
            BodyKind::Ant | BodyKind::Op3 => !self.is_suite(),
            BodyKind::Walker => self.is_suite(),
            BodyKind::Humanoid => matches!(self, TaskKind::Walk | TaskKind::Run),
        }
    }

    /// Why this build leaves the task out for `body` on purpose, where it
    /// does (shown with the error `make` returns).
    pub fn left_out_because(self, body: BodyKind) -> Option<&'static str> {
        match (body, self) {
            (BodyKind::Humanoid, TaskKind::Stand) => {
                Some("the humanoid's stand reward scores the world-frame x and y velocities apart, which the egocentric observation cannot tell")
            }
            _ => None,
        }
    }

    /// The paper's world for this task on `body`: walking "in the direction
    /// of a narrow corridor" (App. A.1), GTTP "on a plane" (App. A.2);
    /// `None` for the Suite's bodies ([`World::paper`]).
    pub fn paper_world(self, body: BodyKind) -> Option<World> {
        let walls = if matches!(self, TaskKind::WalkForward | TaskKind::WalkBackward) { Walls::Corridor } else { Walls::None };
        World::paper(body, walls)
    }

    /// Builds the task for `body`.
    pub fn make(self, body: &dyn Body) -> Result<Arc<dyn Task>, crate::Error> {
        if !self.built_for(body.kind()) {
            let has = TaskKind::ALL.iter().filter(|t| t.built_for(body.kind())).map(|t| t.name()).collect::<Vec<_>>().join(", ");
            let why = self.left_out_because(body.kind()).map_or(String::new(), |w| format!("; {w}"));
            return Err(crate::Error::NotBuilt(format!("task `{}` for the {} body (it has: {has}){why}", self.name(), body.name())));
        }
        match self {
            TaskKind::WalkForward => Ok(Arc::new(walk::Walk::new(body, walk::Direction::Forward))),
            TaskKind::WalkBackward => Ok(Arc::new(walk::Walk::new(body, walk::Direction::Backward))),
            TaskKind::Gttp => Ok(Arc::new(gttp::Gttp::new(body)?)),
            TaskKind::Stand | TaskKind::Walk | TaskKind::Run => Ok(Arc::new(suite::SuiteTask::new(body, self)?)),
        }
    }
}
