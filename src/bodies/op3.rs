//! The 20-DoF Robotis OP3: the project's own MJCF (`assets/op3/op3.xml`,
//! numbers from the public menagerie model, primitive collision shapes),
//! position actuators, 64-d egocentric proprioception, falling detection.

use std::path::{Path, PathBuf};

use mujoco_rs::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::world::World;
use super::{egocentric_proprio, Body, BodyKind, Rig};
use crate::geometry::{quat_to_mat, Vec3};
use crate::sim::{self, Data};
use crate::Error;

/// The paper's OP3 control step (s).
pub const CONTROL_DT: f64 = 0.03;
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
    rig: Rig,
    sites: Vec<usize>,
    /// The `stand` keyframe's joint angles: reset pose and walking pose.
    stand: Vec<f64>,
    stand_key: usize,
}

impl Op3 {
    /// The OP3 on its file's own open plane ([`World::OPEN_PLANE`]).
    pub fn load() -> Result<Self, Error> {
        Self::load_in(&World::OPEN_PLANE)
    }

    pub fn load_in(world: &World) -> Result<Self, Error> {
        Self::from_file(&default_xml_path(), world)
    }

    /// The OP3 of `path` in `world`: its walls take the floor's contact bits
    /// (contype 1, conaffinity 0), so the robot's geoms touch them as they do the floor.
    pub fn from_file(path: &Path, world: &World) -> Result<Self, Error> {
        let origin = path.display().to_string();
        world.check(BodyKind::Op3).map_err(|e| Error::Scene(format!("{origin}: {e}")))?;
        let mut xml = std::fs::read_to_string(path).map_err(|e| Error::Scene(format!("{origin}: {e}")))?;
        let (timestep, substeps) = world.timing(CONTROL_DT, SUBSTEPS);
        let walls = world.wall_geoms(None, " contype=\"1\" conaffinity=\"0\"");
        let floor = xml.find("<geom name=\"floor\"").ok_or_else(|| Error::Scene(format!("{origin}: no floor geom")))?;
        xml.insert_str(floor, &format!("{}\n    ", walls.trim_start()));
        if world.substeps.is_some() {
            let own = "<option timestep=\"0.005\"/>";
            if !xml.contains(own) {
                return Err(Error::Scene(format!("{origin}: no `{own}` to set world.substeps in")));
            }
            xml = xml.replacen(own, &format!("<option timestep=\"{timestep}\"/>"), 1);
        }
        let scene = sim::compile(&xml, &origin)?;
        // The model's joints are unlimited: the position targets bound them.
        let rig = Rig::new(BodyKind::Op3, scene, substeps, &JOINTS, END_EFFECTORS.len(), &origin)?;
        let sites = END_EFFECTORS.iter().map(|s| rig.id(MjtObjBase::mjOBJ_SITE, s, &origin)).collect::<Result<Vec<_>, _>>()?;
        let stand_key = rig.id(MjtObjBase::mjOBJ_KEY, "stand", &origin)?;
        let nq = rig.scene.ffi().nq as usize;
        let key_qpos = &rig.scene.key_qpos()[stand_key * nq..(stand_key + 1) * nq];
        let stand = rig.joint_qpos.iter().map(|&a| key_qpos[a]).collect();
        Ok(Self { rig, sites, stand, stand_key })
    }

    /// Joint angles of the standing keyframe.
    pub fn standing_pose(&self) -> &[f64] {
        &self.stand
    }
}

impl Body for Op3 {
    fn rig(&self) -> &Rig {
        &self.rig
    }

    fn observe_proprio(&self, data: &Data, out: &mut [f64]) {
        let sites = self.sites.iter().map(|&s| data.site_xpos()[s]);
        egocentric_proprio(data, &self.rig, sites, out);
    }

    fn reset(&self, data: &mut Data, rng: &mut ChaCha8Rng) {
        data.reset_keyframe(self.stand_key).expect("the stand keyframe exists");
        for (i, &a) in self.rig.joint_qpos.iter().enumerate() {
            let noise = rng.random_range(-RESET_JOINT_NOISE..RESET_JOINT_NOISE);
            data.qpos_mut()[a] = self.stand[i] + noise;
        }
        data.forward();
    }

    fn end_effectors(&self, data: &Data) -> Vec<Vec3> {
        self.sites.iter().map(|&s| data.site_xpos()[s]).collect()
    }

    fn has_fallen(&self, data: &Data) -> bool {
        let qpos = data.qpos();
        qpos[2] < FALLEN_HEIGHT || quat_to_mat(&qpos[3..7])[8] < FALLEN_UP_COS
    }

    /// The standing pose with every joint shifted by up to `POSE_TARGET_SPREAD`.
    fn pose_target(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        self.stand
            .iter()
            .zip(&self.rig.ctrl_range)
            .map(|(q, [lo, hi])| (q + rng.random_range(-POSE_TARGET_SPREAD..POSE_TARGET_SPREAD)).clamp(*lo, *hi))
            .collect()
    }

    /// Position actuators: the control is the target itself.
    fn pose_control(&self, _data: &Data, target: &[f64], ctrl: &mut [f64]) {
        for ((c, t), [lo, hi]) in ctrl.iter_mut().zip(target).zip(&self.rig.ctrl_range) {
            *c = t.clamp(*lo, *hi);
        }
    }

    fn walking_pose(&self) -> Option<(&[f64], f64)> {
        Some((&self.stand, WALKING_POSE_WEIGHT))
    }
}
