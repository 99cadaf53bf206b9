//! Go-to-target-pose (App. A.2): reach a target configuration placed relative
//! to the body; dense pose reward (eqs. 7-14), a sparse bonus when reached
//! (eq. 6), then a new target further away (the intra-episode curriculum).
//! The planners use the observation-only rewards of eqs. 15-16.

use std::sync::Arc;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::poses::{self, uniform, PoseSet};
use super::{Goal, Outcome, Reward, StepView, Task};
use crate::bodies::{Body, BodyKind};
use crate::geometry::{dist_sq, heading, wrap_angle, quat_angle, quat_conj, quat_dist_sq, quat_mul, sub, to_body_frame, Quat, Vec3};
use crate::obs::ObsLayout;
use crate::sim::Data;
use crate::Error;

/// The curriculum phase of the first target (see [`GttpParams::first_phase`]):
/// the text's formula, under the agent.
pub const FIRST_PHASE: usize = 0;

/// Which pose reward a body uses (eqs. 8-10 or 11-14).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseReward {
    Ant,
    Op3,
}

/// The per-body constants of the task (App. A.2).
#[derive(Clone, Debug, PartialEq)]
pub struct GttpParams {
    /// `m_robot` of eq. 7.
    pub distance_scale: f64,
    pub threshold: f64,
    /// Consecutive steps over the threshold that count as success.
    pub steps_over: usize,
    pub bonus: f64,
    /// Curriculum bounds `a`, `b` (m) and phase count `M`.
    pub min_distance: f64,
    pub max_distance: f64,
    pub phases: usize,
    /// The curriculum phase of an episode's first target: the distance after
    /// `m` achieved targets is drawn at phase `m + first_phase`. The text's
    /// formula (`first_phase` 0) puts the first target where the agent
    /// stands, turned and in another pose: "quite close to the ant" (Fig. 7).
    /// At phase 1 (0.67 m away on the Ant) a random or untrained agent
    /// reached one in at most 1 % of episodes (`mbrl target-probe`,
    /// docs/deviations.md).
    pub first_phase: usize,
    /// Half-width of the heading and orientation shifts (rad).
    pub max_shift: f64,
    pub pose_reward: PoseReward,
    /// Length scale of the planner reward: 1 (OP3, eq. 15) or 4 (Ant, eq. 16).
    pub planner_scale: f64,
}

impl GttpParams {
    pub fn for_body(body: BodyKind) -> Result<Self, Error> {
        let shift = 120f64.to_radians();
        match body {
            BodyKind::Ant => Ok(Self {
                distance_scale: 1.0,
                threshold: 0.8,
                steps_over: 10,
                bonus: 50.0,
                min_distance: 0.5,
                max_distance: 5.0,
                phases: 4,
                first_phase: FIRST_PHASE,
                max_shift: shift,
                pose_reward: PoseReward::Ant,
                planner_scale: 4.0,
            }),
            BodyKind::Op3 => Ok(Self {
                distance_scale: 4.0,
                threshold: 0.65,
                steps_over: 1,
                bonus: 50.0,
                min_distance: 0.05,
                max_distance: 1.0,
                phases: 4,
                first_phase: FIRST_PHASE,
                max_shift: shift,
                pose_reward: PoseReward::Op3,
                planner_scale: 1.0,
            }),
            other => Err(Error::NotBuilt(format!("go-to-target-pose for the {} body", other.name()))),
        }
    }

    /// The distance range of the next target after `achieved` targets.
    pub fn distance_range(&self, achieved: usize) -> (f64, f64) {
        let f = ((achieved + self.first_phase) as f64 / self.phases as f64).min(1.0);
        (f * self.min_distance, f * self.max_distance)
    }
}

/// A target configuration in the world and the kinematics the rewards need.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetPose {
    /// Index in the pose set.
    pub index: usize,
    /// The whole configuration (`mbrl render` draws it).
    pub qpos: Vec<f64>,
    pub joints: Vec<f64>,
    pub root_pos: Vec3,
    pub root_quat: Quat,
    /// World positions and orientations of the body's pose bodies.
    pub body_pos: Vec<Vec3>,
    pub body_quat: Vec<Quat>,
    pub com: Vec3,
    pub end_effectors: Vec<Vec3>,
}

impl TargetPose {
    /// Kinematics of configuration `qpos` of `body`.
    pub fn from_qpos(body: &dyn Body, qpos: &[f64], index: usize) -> Self {
        let mut data = Data::new(body.scene().clone());
        data.qpos_mut().copy_from_slice(qpos);
        data.kinematics();
        data.com_pos();
        Self::of_data(body, &data, index)
    }

    /// The pose `data` is in (kinematics and centre of mass current).
    pub fn of_data(body: &dyn Body, data: &Data, index: usize) -> Self {
        let qpos = data.qpos();
        let root = body.root_body();
        Self {
            index,
            qpos: qpos.to_vec(),
            joints: body.joint_qpos().iter().map(|&a| qpos[a]).collect(),
            root_pos: data.xpos()[root],
            root_quat: data.xquat()[root],
            body_pos: body.pose_bodies().iter().map(|&b| data.xpos()[b]).collect(),
            body_quat: body.pose_bodies().iter().map(|&b| data.xquat()[b]).collect(),
            com: data.subtree_com()[root],
            end_effectors: body.end_effectors(data),
        }
    }
}

pub struct Gttp {
    params: GttpParams,
    poses: PoseSet,
    layout: ObsLayout,
    planner_reward: Arc<PlannerReward>,
    /// Per observed body (`Body::observed_bodies`), its index among the pose bodies.
    observed: Vec<usize>,
}

impl Gttp {
    /// The task for `body`, with its pose set from `assets/poses/`.
    pub fn new(body: &dyn Body) -> Result<Self, Error> {
        let poses = PoseSet::load(&poses::default_path(body.name()), body)?;
        Self::with_poses(body, poses)
    }

    pub fn with_poses(body: &dyn Body, poses: PoseSet) -> Result<Self, Error> {
        let params = GttpParams::for_body(body.kind())?;
        let observed = body
            .observed_bodies()
            .iter()
            .map(|b| body.pose_bodies().iter().position(|p| p == b))
            .collect::<Option<Vec<usize>>>()
            .ok_or_else(|| Error::Scene(format!("{}: an observed body is not a pose body", body.name())))?;
        let bodies = observed.len();
        let layout = ObsLayout::new()
            .with("relative_joint_angles", body.joint_qpos().len())
            .with("relative_root_position", 3)
            .with("relative_body_positions", 3 * bodies)
            .with("relative_body_orientations", 4 * bodies);
        let full = body.proprio_layout().clone().then(&layout);
        let planner_reward = Arc::new(PlannerReward {
            bodies: full.range("relative_body_positions"),
            root: full.range("relative_root_position").start,
            joints: body.joint_qpos().len(),
            scale: params.planner_scale,
        });
        Ok(Self { params, poses, layout, planner_reward, observed })
    }

    pub fn params(&self) -> &GttpParams {
        &self.params
    }

    /// The task with its first target drawn at curriculum phase `phase` (`mbrl target-probe`).
    pub fn with_first_phase(mut self, phase: usize) -> Self {
        self.params.first_phase = phase;
        self
    }

    /// The dense reward `r_dense` (eq. 7) of the state in `data` for `target`.
    pub fn dense_reward(&self, body: &dyn Body, data: &Data, target: &TargetPose) -> f64 {
        let agent = TargetPose::of_data(body, data, usize::MAX);
        let joint_vel: Vec<f64> = body.joint_qvel().iter().map(|&a| data.qvel()[a]).collect();
        dense_reward(&self.params, &agent, &joint_vel, target)
    }
}

/// `r_dense` (eq. 7) for an agent pose against a target; `joint_vel` are the
/// agent's joint velocities (the targets are static, so their reference is 0).
pub fn dense_reward(p: &GttpParams, agent: &TargetPose, joint_vel: &[f64], target: &TargetPose) -> f64 {
    let d = dist_sq(&agent.com, &target.com).sqrt();
    let r_pose = match p.pose_reward {
        PoseReward::Ant => ant_pose_reward(agent, target),
        PoseReward::Op3 => op3_pose_reward(agent, joint_vel, target),
    };
    let m = p.distance_scale;
    0.6 * (-(m * d / 0.3).powi(2)).exp() * r_pose + 0.4 * (-(m * d / 2.0).powi(2)).exp()
}

/// Positions relative to the root, in world axes: the pose without its place.
fn rooted(points: &[Vec3], root: &Vec3) -> Vec<Vec3> {
    points.iter().map(|p| sub(p, root)).collect()
}

fn sum_dist_sq(a: &[Vec3], b: &[Vec3]) -> f64 {
    a.iter().zip(b).map(|(x, y)| dist_sq(x, y)).sum()
}

/// Ant pose reward (eqs. 8-10).
pub fn ant_pose_reward(agent: &TargetPose, target: &TargetPose) -> f64 {
    let d_root = dist_sq(&agent.root_pos, &target.root_pos).sqrt();
    let pos = sum_dist_sq(&rooted(&agent.body_pos, &agent.root_pos), &rooted(&target.body_pos, &target.root_pos));
    let quat: f64 = agent.body_quat.iter().zip(&target.body_quat).map(|(a, b)| quat_dist_sq(a, b)).sum();
    let (r_pos, r_quat) = ((-0.85 * pos).exp(), (-4.0 * quat).exp());
    0.5 * (-d_root).exp() * (0.4 * r_pos + 0.6 * r_quat) + 0.5 * (-0.1 * d_root).exp()
}

/// OP3 pose reward (eqs. 11-14).
pub fn op3_pose_reward(agent: &TargetPose, joint_vel: &[f64], target: &TargetPose) -> f64 {
    let com = dist_sq(&sub(&agent.com, &agent.root_pos), &sub(&target.com, &target.root_pos));
    let vel: f64 = joint_vel.iter().map(|v| v * v).sum();
    let app = sum_dist_sq(&rooted(&agent.end_effectors, &agent.root_pos), &rooted(&target.end_effectors, &target.root_pos));
    let quat: f64 = agent.body_quat.iter().zip(&target.body_quat).map(|(a, b)| quat_angle(a, b).powi(2)).sum();
    0.1 * (-40.0 * com).exp() + (-0.1 * vel).exp() + 0.15 * (-160.0 * app).exp() + 0.65 * (-2.0 * quat).exp()
}

impl Task for Gttp {
    fn name(&self) -> &'static str {
        "gttp"
    }

    fn layout(&self) -> &ObsLayout {
        &self.layout
    }

    /// Uniform pose; heading and orientation shifts ~ U[-120°, 120°] relative
    /// to the body's heading; distance from the curriculum.
    fn new_goal(&self, body: &dyn Body, data: &Data, achieved: usize, rng: &mut ChaCha8Rng) -> Goal {
        let p = &self.params;
        let index = rng.random_range(0..self.poses.len());
        let bearing = uniform(rng, -p.max_shift, p.max_shift);
        let (lo, hi) = p.distance_range(achieved);
        let distance = uniform(rng, lo, hi);
        let turn = uniform(rng, -p.max_shift, p.max_shift);
        let qpos = data.qpos();
        let h = heading(&qpos[3..7]);
        let (x, y) = (qpos[0] + distance * (h + bearing).cos(), qpos[1] + distance * (h + bearing).sin());
        let mut target = qpos.to_vec();
        self.poses.place(index, body, x, y, wrap_angle(h + turn), &mut target);
        Goal::Pose(Arc::new(TargetPose::from_qpos(body, &target, index)))
    }

    /// Relative joint angles `q_ref − q`; the target root relative to the
    /// agent's root; per observed body (every body but the root, whose
    /// displacement is the relative root position), the displacement from the
    /// agent's body to the target's, in the agent's root frame, and the
    /// rotation from the agent's body orientation to the target's (`q⁻¹ q_ref`).
    fn observe(&self, body: &dyn Body, data: &Data, goal: &Goal, out: &mut [f64]) {
        let Goal::Pose(t) = goal else { panic!("go-to-target-pose needs a pose goal, got {goal:?}") };
        let qpos = data.qpos();
        let r = body.root_rotation(data);
        let root = &qpos[0..3];
        let mut k = 0;
        let mut put = |vals: &[f64]| {
            out[k..k + vals.len()].copy_from_slice(vals);
            k += vals.len();
        };
        for (&a, q) in body.joint_qpos().iter().zip(&t.joints) {
            put(&[q - qpos[a]]);
        }
        put(&to_body_frame(&r, &sub(&t.root_pos, root)));
        for (&b, &i) in body.observed_bodies().iter().zip(&self.observed) {
            put(&to_body_frame(&r, &sub(&t.body_pos[i], &data.xpos()[b])));
        }
        for (&b, &i) in body.observed_bodies().iter().zip(&self.observed) {
            put(&quat_mul(&quat_conj(&data.xquat()[b]), &t.body_quat[i]));
        }
    }

    fn reward(&self, step: &StepView<'_>, streak: &mut usize) -> Outcome {
        let Goal::Pose(t) = step.goal else { panic!("go-to-target-pose needs a pose goal") };
        let dense = self.dense_reward(step.body, step.data, t);
        *streak = if dense > self.params.threshold { *streak + 1 } else { 0 };
        let achieved = *streak >= self.params.steps_over;
        if achieved {
            *streak = 0;
        }
        Outcome { reward: dense + if achieved { self.params.bonus } else { 0.0 }, achieved }
    }

    fn planner_reward(&self) -> Arc<dyn Reward> {
        self.planner_reward.clone()
    }
}


/// Eqs. 15 (OP3, scale 1) and 16 (Ant, scale 4), from the next observation:
/// `d_root` is the norm of the relative root position, and `‖p − p_ref‖²` the
/// summed squared displacements of the pose bodies (the relative body
/// positions), divided by the number of joints `J`.
pub struct PlannerReward {
    bodies: std::ops::Range<usize>,
    root: usize,
    joints: usize,
    scale: f64,
}

impl Reward for PlannerReward {
    fn reward(&self, _obs: &[f64], _action: &[f64], next_obs: &[f64]) -> f64 {
        let rel = &next_obs[self.root..self.root + 3];
        let d = (rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]).sqrt();
        let dp: f64 = next_obs[self.bodies.clone()].iter().map(|v| v * v).sum();
        let joint_term = 0.6 * (-2.0 * dp / self.joints as f64).exp();
        let s = self.scale;
        0.5 * (0.9 * (-d / s).exp() + 0.1 * (-d / (10.0 * s)).exp()) * joint_term + 0.5 * (-d / (10.0 * s)).exp()
    }
}
