//! Task observations integrated in closed form from predicted
//! proprioception (App. C): no network ever predicts them.
//!
//! The root frame moves by a rotation ΔR, the integrated angular velocity,
//! and a translation Δp, the integrated egocentric linear velocity, in the
//! frame at the step's start. Both integrate as the simulator does: its
//! substeps each move by the velocity at their end (semi-implicit Euler),
//! so, with the velocity varying linearly over a control step of n
//! substeps, the displacement is `dt · (w v' + (1 − w) v)` with
//! `w = (n + 1) / 2n`.
//! Walking rotates the target direction by ΔRᵀ; the DM Control Suite's
//! tasks move the root's height by the world z component of Δp,
//! `h' = h + ẑ · Δp` with `ẑ` the world z axis in the old root frame; go-to-target-pose moves the
//! relative joint angles by the joint change, the relative root by the frame
//! motion, and the relative body poses by the frame motion and the body
//! poses in the root frame (forward kinematics) before and after the step:
//!
//! - `rel_root' = ΔRᵀ (rel_root − Δp)`
//! - `rel_pos_b' = ΔRᵀ (rel_pos_b + fk_b(q) − Δp) − fk_b(q')`
//! - `rel_quat_b' = fk_b(q')⁻¹ ⊗ Δq⁻¹ ⊗ fk_b(q) ⊗ rel_quat_b`

use std::ops::Range;

use crate::geometry::{quat_conj, quat_mul, quat_to_mat, rotate, rotvec_quat, to_body_frame, Quat};
use crate::obs::ObsLayout;

/// Where the integration reads proprioception in an observation row.
#[derive(Clone, Debug)]
pub struct ProprioIndex {
    pub angles: Range<usize>,
    pub linear: usize,
    pub angular: usize,
    /// The world z axis in the root frame.
    pub z_axis: usize,
    pub len: usize,
}

impl ProprioIndex {
    pub fn of(proprio: &ObsLayout) -> Self {
        Self {
            angles: proprio.range("joint_angles"),
            linear: proprio.range("linear_velocity").start,
            angular: proprio.range("angular_velocity").start,
            z_axis: proprio.range("world_z_axis").start,
            len: proprio.len(),
        }
    }
}

/// A control step: its length, and the weight of the velocity at its end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepTiming {
    pub dt: f64,
    pub end_weight: f64,
}

impl StepTiming {
    /// A control step of `dt` seconds made of `substeps` semi-implicit Euler steps.
    pub fn new(dt: f64, substeps: usize) -> Self {
        let n = substeps.max(1) as f64;
        Self { dt, end_weight: (n + 1.0) / (2.0 * n) }
    }

    /// `dt · (w b + (1 − w) a)`, componentwise.
    fn integrate(&self, a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
        let (w, dt) = (self.end_weight, self.dt);
        [dt * (w * b[0] + (1.0 - w) * a[0]), dt * (w * b[1] + (1.0 - w) * a[1]), dt * (w * b[2] + (1.0 - w) * a[2])]
    }
}

/// Body poses in the root frame: positions `[3 · bodies]`, unit quaternions `[4 · bodies]`.
#[derive(Clone, Copy, Debug)]
pub struct BodyPoses<'a> {
    pub positions: &'a [f64],
    pub orientations: &'a [f64],
}

/// How a task's observation moves with the body.
#[derive(Clone, Debug)]
pub enum TaskIntegrator {
    /// Walking: the target direction (offset in the full observation).
    Walk { target: usize },
    /// The DM Control Suite's tasks: the root's height (offset in the full observation).
    Height { height: usize },
    /// Go-to-target-pose: offsets in the full observation, and the number of observed bodies.
    Gttp { joints: Range<usize>, root: usize, positions: usize, orientations: usize, bodies: usize },
}

/// The root frame's motion over one step: rotation `dq` (and its matrix) and translation `dp`, in the old frame.
struct FrameMotion {
    dq: Quat,
    dr: [f64; 9],
    dp: [f64; 3],
}

fn vec3(x: &[f64]) -> [f64; 3] {
    [x[0], x[1], x[2]]
}

impl FrameMotion {
    fn between(p: &ProprioIndex, timing: StepTiming, obs: &[f64], next: &[f64]) -> Self {
        let dq = rotvec_quat(&timing.integrate(&vec3(&obs[p.angular..]), &vec3(&next[p.angular..])));
        let dr = quat_to_mat(&dq);
        // The new velocity is egocentric in the new frame: ΔR brings it into the old one.
        let dp = timing.integrate(&vec3(&obs[p.linear..]), &rotate(&dr, &next[p.linear..p.linear + 3]));
        Self { dq, dr, dp }
    }
}

impl TaskIntegrator {
    /// The integrator of a task's observation groups in `full` (proprioception then task), if it has one.
    pub fn of(full: &ObsLayout, bodies: usize) -> Option<Self> {
        let names = full.names();
        if names.contains(&"target_direction") {
            return Some(TaskIntegrator::Walk { target: full.range("target_direction").start });
        }
        if names.contains(&"root_height") {
            return Some(TaskIntegrator::Height { height: full.range("root_height").start });
        }
        if names.contains(&"relative_joint_angles") {
            return Some(TaskIntegrator::Gttp {
                joints: full.range("relative_joint_angles"),
                root: full.range("relative_root_position").start,
                positions: full.range("relative_body_positions").start,
                orientations: full.range("relative_body_orientations").start,
                bodies,
            });
        }
        None
    }

    /// Whether the integration needs body poses in the root frame.
    pub fn needs_kinematics(&self) -> bool {
        matches!(self, TaskIntegrator::Gttp { .. })
    }

    /// Writes the task part of `next` (whose proprioception is already
    /// predicted) from `obs`, the row one control step earlier.
    /// `poses` are the body poses in the root frame at `obs` and at `next`
    /// (go-to-target-pose only).
    pub fn advance(&self, p: &ProprioIndex, timing: StepTiming, obs: &[f64], next: &mut [f64], poses: Option<(BodyPoses<'_>, BodyPoses<'_>)>) {
        let m = FrameMotion::between(p, timing, obs, next);
        match self {
            TaskIntegrator::Walk { target } => {
                let e = to_body_frame(&m.dr, &obs[*target..*target + 3]);
                next[*target..*target + 3].copy_from_slice(&e);
            }
            TaskIntegrator::Height { height } => {
                let z = &obs[p.z_axis..p.z_axis + 3];
                next[*height] = obs[*height] + z[0] * m.dp[0] + z[1] * m.dp[1] + z[2] * m.dp[2];
            }
            TaskIntegrator::Gttp { joints, root, positions, orientations, bodies } => {
                let (now, after) = poses.expect("go-to-target-pose integration needs body poses");
                for (k, (i, a)) in joints.clone().zip(p.angles.clone()).enumerate() {
                    debug_assert!(k < p.angles.len());
                    next[i] = obs[i] - (next[a] - obs[a]);
                }
                let moved = |x: [f64; 3]| to_body_frame(&m.dr, &[x[0] - m.dp[0], x[1] - m.dp[1], x[2] - m.dp[2]]);
                let r = moved(vec3(&obs[*root..]));
                next[*root..*root + 3].copy_from_slice(&r);
                let dq_inv = quat_conj(&m.dq);
                for b in 0..*bodies {
                    let (o, fk0, fk1) = (positions + 3 * b, &now.positions[3 * b..3 * b + 3], &after.positions[3 * b..3 * b + 3]);
                    let x = moved([obs[o] + fk0[0], obs[o + 1] + fk0[1], obs[o + 2] + fk0[2]]);
                    next[o..o + 3].copy_from_slice(&[x[0] - fk1[0], x[1] - fk1[1], x[2] - fk1[2]]);
                    let (o, q0, q1) = (orientations + 4 * b, &now.orientations[4 * b..4 * b + 4], &after.orientations[4 * b..4 * b + 4]);
                    let q = quat_mul(&quat_conj(q1), &quat_mul(&dq_inv, &quat_mul(q0, &obs[o..o + 4])));
                    next[o..o + 4].copy_from_slice(&q);
                }
            }
        }
    }
}
