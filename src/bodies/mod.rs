//! Embodiments: each builds its MuJoCo scene and reads its proprioception.

pub mod ant;
pub mod op3;

use rand_chacha::ChaCha8Rng;

use crate::geometry::{quat_to_mat, sub, to_body_frame, Vec3};
use crate::obs::ObsLayout;
use crate::sim::{Data, Scene};

/// The body names a catalogue may use.
pub const BODIES: [&str; 2] = ["ant", "op3"];

/// A simulated robot: its scene, control timing and egocentric proprioception.
pub trait Body: Send + Sync {
    fn name(&self) -> &'static str;
    fn scene(&self) -> &Scene;
    /// Physics steps per control step.
    fn substeps(&self) -> usize;
    /// Seconds per control step.
    fn control_dt(&self) -> f64 {
        self.scene().opt().timestep * self.substeps() as f64
    }
    /// Control range `[low, high]` of each actuator.
    fn ctrl_range(&self) -> &[[f64; 2]];
    fn action_len(&self) -> usize {
        self.ctrl_range().len()
    }
    /// Named groups of the proprioceptive observation.
    fn proprio_layout(&self) -> &ObsLayout;
    /// Writes proprioception; `data`'s kinematics must be current.
    fn observe_proprio(&self, data: &Data, out: &mut [f64]);
    /// Sets an initial state drawn from `rng`, with kinematics computed.
    fn reset(&self, data: &mut Data, rng: &mut ChaCha8Rng);
    /// qpos addresses of the actuated hinge joints, in actuator order.
    fn joint_qpos(&self) -> &[usize];
    /// qvel addresses of the same joints.
    fn joint_qvel(&self) -> &[usize];
    /// Limits of the same joints.
    fn joint_range(&self) -> &[[f64; 2]];
    /// Ids of the bodies whose positions and orientations define a pose.
    fn pose_bodies(&self) -> &[usize];
    /// Id of the root (free-joint) body.
    fn root_body(&self) -> usize {
        1
    }
    /// World positions of the end effectors; kinematics must be current.
    fn end_effectors(&self, data: &Data) -> Vec<Vec3>;
    /// Whether the body has fallen (an episode of the OP3 ends then).
    fn has_fallen(&self, _data: &Data) -> bool {
        false
    }
    /// A random control to hold while generating reference poses.
    fn pose_control(&self, rng: &mut ChaCha8Rng) -> Vec<f64>;
    /// Joint angles the walking tasks regularise towards, if any, and the weight.
    fn walking_pose(&self) -> Option<(&[f64], f64)> {
        None
    }
    /// Row-major rotation of the root frame in the world.
    fn root_rotation(&self, data: &Data) -> [f64; 9] {
        quat_to_mat(&data.qpos()[3..7])
    }
}

/// The egocentric proprioception both bodies share, in the paper's groups:
/// joint angles, joint velocities, root linear and angular velocity, end
/// effectors relative to the root, and the world z axis, all in the root frame.
pub fn egocentric_proprio(
    data: &Data,
    joint_qpos: &[usize],
    joint_qvel: &[usize],
    end_effectors: impl Iterator<Item = Vec3>,
    out: &mut [f64],
) {
    let qpos = data.qpos();
    let qvel = data.qvel();
    let r = quat_to_mat(&qpos[3..7]);
    let mut k = 0;
    let mut put = |vals: &[f64]| {
        out[k..k + vals.len()].copy_from_slice(vals);
        k += vals.len();
    };
    for &a in joint_qpos {
        put(&[qpos[a]]);
    }
    for &a in joint_qvel {
        put(&[qvel[a]]);
    }
    // Free joint: linear velocity is in the world frame, angular in the body frame.
    put(&to_body_frame(&r, &qvel[0..3]));
    put(&qvel[3..6]);
    for p in end_effectors {
        put(&to_body_frame(&r, &sub(&p, &qpos[0..3])));
    }
    put(&to_body_frame(&r, &[0.0, 0.0, 1.0]));
    debug_assert_eq!(k, out.len());
}
