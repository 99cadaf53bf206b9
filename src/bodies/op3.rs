//! The 20-DoF Robotis OP3: the project's own MJCF (`assets/op3/op3.xml`,
//! numbers from the public menagerie model, primitive collision shapes),
//! position actuators, 64-d egocentric proprioception, falling detection.

use std::path::{Path, PathBuf};

use mujoco_rs::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{egocentric_proprio, Body};
use crate::geometry::{quat_to_mat, Vec3};
use crate::obs::ObsLayout;
use crate::sim::{self, Data, Scene};
use crate::Error;

/// Six 0.005 s physics steps per 0.03 s control step (the paper's OP3 dt).
pub const SUBSTEPS: usize = 6;
/// Half-width of the uniform noise added to each joint of the standing pose at reset (rad).
pub const RESET_JOINT_NOISE: f64 = 0.05;
/// Fallen: the torso below this height (m; standing is 0.27) ...
pub const FALLEN_HEIGHT: f64 = 0.18;
/// ... or its up axis more than 60° from vertical.
pub const FALLEN_UP_COS: f64 = 0.5;
/// Weight of the walking-pose term of the walking reward.
pub const WALKING_POSE_WEIGHT: f64 = 0.1;
/// Spread (rad) of the random joint targets held to generate reference poses.
pub const POSE_TARGET_SPREAD: f64 = 0.4;

/// Joints in actuator (and qpos) order.
pub const JOINTS: [&str; 20] = [
    "head_pan", "head_tilt", "l_sho_pitch", "l_sho_roll", "l_el", "r_sho_pitch", "r_sho_roll", "r_el",
    "l_hip_yaw", "l_hip_roll", "l_hip_pitch", "l_knee", "l_ank_pitch", "l_ank_roll",
    "r_hip_yaw", "r_hip_roll", "r_hip_pitch", "r_knee", "r_ank_pitch", "r_ank_roll",
];

/// End-effector sites: head, hands, feet.
pub const END_EFFECTORS: [&str; 5] = ["head", "left_hand", "right_hand", "left_foot", "right_foot"];

pub fn default_xml_path() -> PathBuf {
    crate::asset_dir().join("op3/op3.xml")
}

pub struct Op3 {
    scene: Scene,
    layout: ObsLayout,
    ctrl_range: Vec<[f64; 2]>,
    joint_qpos: Vec<usize>,
    joint_qvel: Vec<usize>,
    joint_range: Vec<[f64; 2]>,
    sites: Vec<usize>,
    pose_bodies: Vec<usize>,
    /// The `stand` keyframe's joint angles: reset pose and walking pose.
    stand: Vec<f64>,
    stand_key: usize,
}

impl Op3 {
    pub fn load() -> Result<Self, Error> {
        Self::from_file(&default_xml_path())
    }

    pub fn from_file(path: &Path) -> Result<Self, Error> {
        let origin = path.display().to_string();
        let xml = std::fs::read_to_string(path).map_err(|e| Error::Scene(format!("{origin}: {e}")))?;
        let scene = sim::compile(&xml, &origin)?;
        let find = |kind: MjtObjBase, name: &str| {
            scene.name_to_id(kind, name).ok_or_else(|| Error::Scene(format!("{origin}: no {kind:?} `{name}`")))
        };
        let mut joint_qpos = vec![];
        let mut joint_qvel = vec![];
        let mut joint_range = vec![];
        for (i, name) in JOINTS.iter().enumerate() {
            let j = find(MjtObjBase::mjOBJ_JOINT, name)?;
            joint_qpos.push(scene.jnt_qposadr()[j] as usize);
            joint_qvel.push(scene.jnt_dofadr()[j] as usize);
            // The model's joints are unlimited; the position targets bound them.
            let limited = scene.jnt_limited()[j];
            joint_range.push(if limited { scene.jnt_range()[j] } else { scene.actuator_ctrlrange()[i] });
        }
        let sites = END_EFFECTORS.iter().map(|s| find(MjtObjBase::mjOBJ_SITE, s)).collect::<Result<Vec<_>, _>>()?;
        let stand_key = find(MjtObjBase::mjOBJ_KEY, "stand")?;
        let nq = scene.ffi().nq as usize;
        let key_qpos = &scene.key_qpos()[stand_key * nq..(stand_key + 1) * nq];
        let stand = joint_qpos.iter().map(|&a| key_qpos[a]).collect();
        let layout = ObsLayout::new()
            .with("joint_angles", JOINTS.len())
            .with("joint_velocities", JOINTS.len())
            .with("linear_velocity", 3)
            .with("angular_velocity", 3)
            .with("end_effectors", 3 * sites.len())
            .with("world_z_axis", 3);
        Ok(Self {
            ctrl_range: scene.actuator_ctrlrange().to_vec(),
            pose_bodies: (1..scene.ffi().nbody as usize).collect(),
            scene,
            layout,
            joint_qpos,
            joint_qvel,
            joint_range,
            sites,
            stand,
            stand_key,
        })
    }

    /// Joint angles of the standing keyframe.
    pub fn standing_pose(&self) -> &[f64] {
        &self.stand
    }
}

impl Body for Op3 {
    fn name(&self) -> &'static str {
        "op3"
    }

    fn scene(&self) -> &Scene {
        &self.scene
    }

    fn substeps(&self) -> usize {
        SUBSTEPS
    }

    fn ctrl_range(&self) -> &[[f64; 2]] {
        &self.ctrl_range
    }

    fn proprio_layout(&self) -> &ObsLayout {
        &self.layout
    }

    fn observe_proprio(&self, data: &Data, out: &mut [f64]) {
        let sites = self.sites.iter().map(|&s| data.site_xpos()[s]);
        egocentric_proprio(data, &self.joint_qpos, &self.joint_qvel, sites, out);
    }

    fn reset(&self, data: &mut Data, rng: &mut ChaCha8Rng) {
        data.reset_keyframe(self.stand_key).expect("the stand keyframe exists");
        for (i, &a) in self.joint_qpos.iter().enumerate() {
            let noise = rng.random_range(-RESET_JOINT_NOISE..RESET_JOINT_NOISE);
            data.qpos_mut()[a] = self.stand[i] + noise;
        }
        data.forward();
    }

    fn joint_qpos(&self) -> &[usize] {
        &self.joint_qpos
    }

    fn joint_qvel(&self) -> &[usize] {
        &self.joint_qvel
    }

    fn joint_range(&self) -> &[[f64; 2]] {
        &self.joint_range
    }

    fn pose_bodies(&self) -> &[usize] {
        &self.pose_bodies
    }

    fn end_effectors(&self, data: &Data) -> Vec<Vec3> {
        self.sites.iter().map(|&s| data.site_xpos()[s]).collect()
    }

    fn has_fallen(&self, data: &Data) -> bool {
        let qpos = data.qpos();
        qpos[2] < FALLEN_HEIGHT || quat_to_mat(&qpos[3..7])[8] < FALLEN_UP_COS
    }

    fn pose_control(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        self.stand
            .iter()
            .zip(&self.ctrl_range)
            .map(|(q, [lo, hi])| (q + rng.random_range(-POSE_TARGET_SPREAD..POSE_TARGET_SPREAD)).clamp(*lo, *hi))
            .collect()
    }

    fn walking_pose(&self) -> Option<(&[f64], f64)> {
        Some((&self.stand, WALKING_POSE_WEIGHT))
    }
}
