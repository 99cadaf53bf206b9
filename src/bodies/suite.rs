//! What the DM Control Suite's walker and humanoid share: their scenes as
//! the suite ships them, its initial-state randomisation, and the centre of
//! mass velocity its rewards read.

use std::path::{Path, PathBuf};

use mujoco_rs::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{egocentric_groups, RootFrame, Rig};
use crate::geometry::Vec3;
use crate::sim::{self, Data, Scene};
use crate::Error;

/// Where `make assets` puts the suite's model `name` (`walker`, `humanoid`).
pub fn xml_path(name: &str) -> PathBuf {
    crate::asset_dir().join(format!("third_party/suite/{name}.xml"))
}

/// The suite's XML without what only rendering or its Python tasks use:
/// the `common/` includes (skybox, visual, materials), the materials they
/// define, and the sensors (the centre of mass velocity is computed
/// directly, see [`com_velocity`]; the humanoid's touch and force sensors
/// would cost time in every planner step).
pub fn scene_xml(text: &str) -> String {
    let mut xml: String = text.lines().filter(|l| !l.trim_start().starts_with("<include")).collect::<Vec<_>>().join("\n");
    while let Some(a) = xml.find(" material=\"") {
        let end = a + " material=\"".len() + xml[a + " material=\"".len()..].find('"').map_or(0, |e| e + 1);
        xml.replace_range(a..end, "");
    }
    if let (Some(a), Some(b)) = (xml.find("<sensor>"), xml.find("</sensor>")) {
        xml.replace_range(a..b + "</sensor>".len(), "");
    }
    xml
}

/// Compiles the suite's model `name` from `path`.
pub fn load_scene(path: &Path, name: &str) -> Result<Scene, Error> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::Scene(format!("{}: {e} (run `make assets` to fetch the suite's {name} model)", path.display())))?;
    sim::compile(&scene_xml(&text), &path.display().to_string())
}

/// dm_control's `randomize_limited_and_rotational_joints`: limited hinges
/// and slides uniform in their range, unlimited hinges uniform in [-π, π],
/// a free joint's orientation the normalised draw of four uniforms on
/// [0, 1) (the suite's own, not uniform on the sphere; its position stays).
pub fn randomize_joints(scene: &MjModel, data: &mut Data, rng: &mut ChaCha8Rng) {
    for j in 0..scene.ffi().njnt as usize {
        let adr = scene.jnt_qposadr()[j] as usize;
        let [lo, hi] = scene.jnt_range()[j];
        match (scene.jnt_type()[j], scene.jnt_limited()[j]) {
            (MjtJoint::mjJNT_HINGE | MjtJoint::mjJNT_SLIDE, true) => data.qpos_mut()[adr] = rng.random_range(lo..hi),
            (MjtJoint::mjJNT_HINGE, false) => data.qpos_mut()[adr] = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
            (MjtJoint::mjJNT_FREE, false) => {
                let q: [f64; 4] = std::array::from_fn(|_| rng.random::<f64>());
                let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                for (i, x) in q.iter().enumerate() {
                    data.qpos_mut()[adr + 3 + i] = x / n;
                }
            }
            _ => {}
        }
    }
}

/// Computes the subtree velocities after kinematics (centre of mass
/// positions, body velocities, then subtree velocities).
pub fn compute_com_velocity(data: &mut Data) {
    data.com_pos();
    data.com_vel();
    data.subtree_vel();
}

/// The linear velocity of the whole body's centre of mass, in the world
/// frame: the suite's `torso_subtreelinvel` sensor (the root's subtree).
/// [`compute_com_velocity`] must have run.
pub fn com_velocity(data: &Data, root: usize) -> Vec3 {
    data.subtree_linvel()[root]
}

/// Gains of the joint-space PD controller that holds random target poses
/// (reference poses only), in control units per radian and per radian per second.
pub const POSE_KP: f64 = 4.0;
pub const POSE_KD: f64 = 0.3;

/// The suite's bodies' proprioception: the shared egocentric groups of
/// the root frame `frame` (see [`egocentric_groups`]), then the centre of
/// mass velocity in that frame.
pub fn observe_proprio(data: &Data, rig: &Rig, root: usize, frame: &RootFrame, end_effectors: impl Iterator<Item = Vec3>, out: &mut [f64]) {
    let n = out.len() - 3;
    egocentric_groups(data, rig, frame, end_effectors, &mut out[..n]);
    out[n..].copy_from_slice(&crate::geometry::to_body_frame(&frame.rotation, &com_velocity(data, root)));
}

/// Joint angles uniform over each joint's range (reference poses only).
pub fn uniform_pose(rig: &Rig, rng: &mut ChaCha8Rng) -> Vec<f64> {
    rig.joint_range.iter().map(|[lo, hi]| rng.random_range(*lo..*hi)).collect()
}

/// Torque motors: a PD controller towards `target`, clipped to the control range.
pub fn pose_control(data: &Data, rig: &Rig, target: &[f64], ctrl: &mut [f64]) {
    let (qpos, qvel) = (data.qpos(), data.qvel());
    for (i, c) in ctrl.iter_mut().enumerate() {
        let (q, v) = (qpos[rig.joint_qpos[i]], qvel[rig.joint_qvel[i]]);
        let [lo, hi] = rig.ctrl_range[i];
        *c = (POSE_KP * (target[i] - q) - POSE_KD * v).clamp(lo, hi);
    }
}
