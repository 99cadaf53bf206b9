//! The DM Control Suite's humanoid: 21 hinge joints under a free root, with
//! the shared egocentric proprioception (its end effectors the suite's
//! extremities: hands and feet) and its centre of mass velocity.

use std::path::Path;

use mujoco_rs::prelude::*;
use rand_chacha::ChaCha8Rng;

use super::{suite, Body, BodyKind, RootFrame, Rig};
use crate::geometry::Vec3;
use crate::sim::Data;
use crate::Error;

/// The suite's control step is 0.025 s; its physics step 0.005 s.
pub const SUBSTEPS: usize = 5;

/// The actuated joints, in actuator order.
const JOINTS: [&str; 21] = [
    "abdomen_y", "abdomen_z", "abdomen_x", "right_hip_x", "right_hip_z", "right_hip_y", "right_knee", "right_ankle_x",
    "right_ankle_y", "left_hip_x", "left_hip_z", "left_hip_y", "left_knee", "left_ankle_x", "left_ankle_y",
    "right_shoulder1", "right_shoulder2", "right_elbow", "left_shoulder1", "left_shoulder2", "left_elbow",
];

/// The suite's extremities, in its order.
const EXTREMITIES: [&str; 4] = ["left_hand", "left_foot", "right_hand", "right_foot"];

pub struct Humanoid {
    rig: Rig,
    extremities: Vec<usize>,
}

impl Humanoid {
    pub fn load() -> Result<Self, Error> {
        Self::from_file(&suite::xml_path("humanoid"))
    }

    pub fn from_file(path: &Path) -> Result<Self, Error> {
        let origin = path.display().to_string();
        let scene = suite::load_scene(path, "humanoid")?;
        let mut rig = Rig::new(BodyKind::Humanoid, scene, SUBSTEPS, &JOINTS, EXTREMITIES.len(), &origin)?;
        rig.layout = rig.layout.clone().with("com_velocity", 3);
        let extremities = EXTREMITIES.iter().map(|n| rig.id(MjtObjBase::mjOBJ_BODY, n, &origin)).collect::<Result<_, _>>()?;
        Ok(Self { rig, extremities })
    }
}

impl Body for Humanoid {
    fn rig(&self) -> &Rig {
        &self.rig
    }

    fn observe_proprio(&self, data: &Data, out: &mut [f64]) {
        let ends = self.extremities.iter().map(|&b| data.xpos()[b]);
        suite::observe_proprio(data, &self.rig, self.root_body(), &RootFrame::free_joint(data), ends, out);
    }

    fn compute_observed(&self, data: &mut Data) {
        suite::compute_com_velocity(data);
    }

    /// The suite's humanoid: joints and orientation randomised until no
    /// geometry touches (the suite's loop), then it falls from there.
    fn reset(&self, data: &mut Data, rng: &mut ChaCha8Rng) {
        data.reset();
        loop {
            suite::randomize_joints(&self.rig.scene, data, rng);
            data.forward();
            if data.ffi().ncon == 0 {
                break;
            }
        }
    }

    fn end_effectors(&self, data: &Data) -> Vec<Vec3> {
        self.extremities.iter().map(|&b| data.xpos()[b]).collect()
    }

    fn pose_target(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        suite::uniform_pose(&self.rig, rng)
    }

    fn pose_control(&self, data: &Data, target: &[f64], ctrl: &mut [f64]) {
        suite::pose_control(data, &self.rig, target, ctrl);
    }
}
