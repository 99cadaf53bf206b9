//! The DM Control Suite's planar walker: a torso on two three-joint legs,
//! its root two slides (x, z) and a hinge (pitch) instead of a free joint,
//! with the shared egocentric proprioception and its centre of mass velocity.

use std::path::Path;

use mujoco_rs::prelude::*;
use rand_chacha::ChaCha8Rng;

use super::{suite, Body, BodyKind, RootFrame, Rig};
use crate::geometry::Vec3;
use crate::sim::Data;
use crate::Error;

/// The suite's control step is 0.025 s; its physics step 0.0025 s.
pub const SUBSTEPS: usize = 10;

/// The actuated joints, in actuator order.
const JOINTS: [&str; 6] = ["right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle"];

pub struct Walker {
    rig: Rig,
    /// The foot bodies: their origins are the end effectors.
    feet: [usize; 2],
    /// dof addresses of the root's slides and hinge.
    root_x: usize,
    root_z: usize,
    root_pitch: usize,
}

impl Walker {
    pub fn load() -> Result<Self, Error> {
        Self::from_file(&suite::xml_path("walker"))
    }

    pub fn from_file(path: &Path) -> Result<Self, Error> {
        let origin = path.display().to_string();
        let scene = suite::load_scene(path, "walker")?;
        let mut rig = Rig::new(BodyKind::Walker, scene, SUBSTEPS, &JOINTS, 2, &origin)?;
        rig.layout = rig.layout.clone().with("com_velocity", 3);
        let foot = |name: &str| rig.id(MjtObjBase::mjOBJ_BODY, name, &origin);
        let feet = [foot("right_foot")?, foot("left_foot")?];
        let dof = |name: &str| rig.id(MjtObjBase::mjOBJ_JOINT, name, &origin).map(|j| rig.scene.jnt_dofadr()[j] as usize);
        let (root_x, root_z, root_pitch) = (dof("rootx")?, dof("rootz")?, dof("rooty")?);
        Ok(Self { rig, feet, root_x, root_z, root_pitch })
    }

    /// The torso's frame: its rotation and origin from kinematics, the
    /// slides' rates its velocity, the hinge's rate about the (fixed) y axis.
    fn root_frame(&self, data: &Data) -> RootFrame {
        let qvel = data.qvel();
        RootFrame {
            rotation: data.xmat()[self.root_body()],
            position: data.xpos()[self.root_body()],
            linear_world: [qvel[self.root_x], 0.0, qvel[self.root_z]],
            angular_body: [0.0, qvel[self.root_pitch], 0.0],
        }
    }
}

impl Body for Walker {
    fn rig(&self) -> &Rig {
        &self.rig
    }

    fn observe_proprio(&self, data: &Data, out: &mut [f64]) {
        let feet = self.feet.iter().map(|&b| data.xpos()[b]);
        suite::observe_proprio(data, &self.rig, self.root_body(), &self.root_frame(data), feet, out);
    }

    fn compute_observed(&self, data: &mut Data) {
        suite::compute_com_velocity(data);
    }

    /// The suite's walker: joints randomised, then it falls from there.
    fn reset(&self, data: &mut Data, rng: &mut ChaCha8Rng) {
        data.reset();
        suite::randomize_joints(&self.rig.scene, data, rng);
        data.forward();
    }

    fn end_effectors(&self, data: &Data) -> Vec<Vec3> {
        self.feet.iter().map(|&b| data.xpos()[b]).collect()
    }

    fn pose_target(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        suite::uniform_pose(&self.rig, rng)
    }

    fn pose_control(&self, data: &Data, target: &[f64], ctrl: &mut [f64]) {
        suite::pose_control(data, &self.rig, target, ctrl);
    }

    fn root_rotation(&self, data: &Data) -> [f64; 9] {
        data.xmat()[self.root_body()]
    }
}
