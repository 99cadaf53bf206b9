//! Embodiments: each builds its MuJoCo scene and reads its proprioception.

pub mod ant;
pub mod humanoid;
pub mod op3;
pub mod suite;
pub mod walker;
pub mod world;

use std::str::FromStr;
use std::sync::Arc;

use mujoco_rs::prelude::*;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::geometry::{quat_to_mat, sub, to_body_frame, Vec3};
use crate::obs::ObsLayout;
use crate::sim::{Data, Scene};
use crate::Error;

/// The bodies a catalogue column may name (`body:`), under their serde names
/// (`ant`, `op3`, ...), which also go into job hashes and results files.
/// `walker` and `humanoid` are the DM Control Suite's (Fig. 20).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[serde(rename_all = "snake_case")]
pub enum BodyKind {
    Ant,
    Op3,
    Walker,
    Humanoid,
}

impl BodyKind {
    pub const ALL: [BodyKind; 4] = [BodyKind::Ant, BodyKind::Op3, BodyKind::Walker, BodyKind::Humanoid];

    /// The catalogue name, as serde writes it.
    pub fn name(self) -> &'static str {
        match self {
            BodyKind::Ant => "ant",
            BodyKind::Op3 => "op3",
            BodyKind::Walker => "walker",
            BodyKind::Humanoid => "humanoid",
        }
    }

    /// Compiles the body's scene in its file's own world: an open plane
    /// for the Ant and the OP3 ([`world::World::OPEN_PLANE`]).
    pub fn load(self) -> Result<Arc<dyn Body>, Error> {
        self.load_in(None)
    }

    /// Compiles the body's scene in `world` (`None`: the file's own world;
    /// the Suite's bodies have no other).
    pub fn load_in(self, world: Option<&world::World>) -> Result<Arc<dyn Body>, Error> {
        let world = world.unwrap_or(&world::World::OPEN_PLANE);
        if matches!(self, BodyKind::Walker | BodyKind::Humanoid) && !world.is_open_plane() {
            return Err(Error::Scene(format!("the {} is the DM Control Suite's: its file is its world, and no other is built for it", self.name())));
        }
        match self {
            BodyKind::Ant => Ok(Arc::new(ant::Ant::load_in(world)?)),
            BodyKind::Op3 => Ok(Arc::new(op3::Op3::load_in(world)?)),
            BodyKind::Walker => Ok(Arc::new(walker::Walker::load()?)),
            BodyKind::Humanoid => Ok(Arc::new(humanoid::Humanoid::load()?)),
        }
    }
}

/// For the command line: a body by its catalogue name.
impl FromStr for BodyKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|b| b.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|b| b.name()).collect();
            format!("no body `{s}` (bodies: {})", names.join(", "))
        })
    }
}

/// Every agent-facing action component lies in this range; the body maps it
/// affinely onto its actuator's control range (see [`Body::action_to_ctrl`]).
pub const ACTION_RANGE: [f64; 2] = [-1.0, 1.0];

/// One normalised action component clamped to [`ACTION_RANGE`] (NaN becomes 0).
fn unit(a: f64) -> f64 {
    if a.is_nan() {
        0.0
    } else {
        a.clamp(ACTION_RANGE[0], ACTION_RANGE[1])
    }
}

/// Clamps each normalised action component to [`ACTION_RANGE`] (NaN becomes 0).
pub fn clip_unit(action: &mut [f64]) {
    action.iter_mut().for_each(|a| *a = unit(*a));
}

/// What every body shares: its kind, its compiled scene and substeps, and
/// what it reads off the scene (actuated joints, control ranges, pose
/// bodies, the proprioception layout).
pub struct Rig {
    pub kind: BodyKind,
    pub scene: Scene,
    /// Physics steps per control step.
    pub substeps: usize,
    pub layout: ObsLayout,
    pub ctrl_range: Vec<[f64; 2]>,
    /// qpos and qvel addresses of the actuated hinge joints, in actuator order.
    pub joint_qpos: Vec<usize>,
    pub joint_qvel: Vec<usize>,
    /// Joint limits; an unlimited joint takes its actuator's control range.
    pub joint_range: Vec<[f64; 2]>,
    /// Every body but the world: the bodies whose poses the GTTP rewards compare.
    pub pose_bodies: Vec<usize>,
    /// Every body but the world and the root: the bodies the GTTP task
    /// observation describes (the root's own displacement is the relative root position).
    pub observed_bodies: Vec<usize>,
}

impl Rig {
    /// The rig of `kind`'s `scene`, stepped `substeps` times per control
    /// step, with `joints` in actuator order and `end_effectors` end effectors.
    pub fn new(kind: BodyKind, scene: Scene, substeps: usize, joints: &[&str], end_effectors: usize, origin: &str) -> Result<Self, Error> {
        let mut rig = Rig {
            kind,
            substeps,
            ctrl_range: scene.actuator_ctrlrange().to_vec(),
            pose_bodies: (1..scene.ffi().nbody as usize).collect(),
            observed_bodies: (2..scene.ffi().nbody as usize).collect(),
            layout: ObsLayout::new()
                .with("joint_angles", joints.len())
                .with("joint_velocities", joints.len())
                .with("linear_velocity", 3)
                .with("angular_velocity", 3)
                .with("end_effectors", 3 * end_effectors)
                .with("world_z_axis", 3),
            joint_qpos: vec![],
            joint_qvel: vec![],
            joint_range: vec![],
            scene,
        };
        for (i, name) in joints.iter().enumerate() {
            let j = rig.id(MjtObjBase::mjOBJ_JOINT, name, origin)?;
            let s = &rig.scene;
            rig.joint_qpos.push(s.jnt_qposadr()[j] as usize);
            rig.joint_qvel.push(s.jnt_dofadr()[j] as usize);
            rig.joint_range.push(if s.jnt_limited()[j] { s.jnt_range()[j] } else { rig.ctrl_range[i] });
        }
        Ok(rig)
    }

    /// Id of a named object of the scene.
    pub fn id(&self, kind: MjtObjBase, name: &str, origin: &str) -> Result<usize, Error> {
        self.scene.name_to_id(kind, name).ok_or_else(|| Error::Scene(format!("{origin}: no {kind:?} `{name}`")))
    }
}

/// A simulated robot: its scene, control timing and egocentric proprioception.
pub trait Body: Send + Sync {
    /// What every body shares (kind, scene, substeps, joints, ranges, layout).
    fn rig(&self) -> &Rig;
    fn kind(&self) -> BodyKind {
        self.rig().kind
    }
    /// The catalogue name (`ant`, `op3`).
    fn name(&self) -> &'static str {
        self.kind().name()
    }
    fn scene(&self) -> &Scene {
        &self.rig().scene
    }
    /// Physics steps per control step.
    fn substeps(&self) -> usize {
        self.rig().substeps
    }
    /// Seconds per control step.
    fn control_dt(&self) -> f64 {
        self.scene().opt().timestep * self.substeps() as f64
    }
    /// Control range `[low, high]` of each actuator (the body's own units:
    /// torque for the Ant, position target in radians for the OP3).
    fn ctrl_range(&self) -> &[[f64; 2]] {
        &self.rig().ctrl_range
    }
    fn action_len(&self) -> usize {
        self.ctrl_range().len()
    }
    /// The agent-facing action range of every component: `[-1, 1]`.
    fn action_range(&self) -> Vec<[f64; 2]> {
        vec![ACTION_RANGE; self.action_len()]
    }
    /// Maps a normalised action (clamped to `[-1, 1]`, NaN as 0) affinely
    /// onto the actuators' control ranges: -1 is the low end, 1 the high end.
    /// The one place agent actions become actuator controls.
    fn action_to_ctrl(&self, action: &[f64], ctrl: &mut [f64]) {
        for ((c, a), [lo, hi]) in ctrl.iter_mut().zip(action).zip(self.ctrl_range()) {
            *c = 0.5 * (lo + hi) + 0.5 * (hi - lo) * unit(*a);
        }
    }
    /// Named groups of the proprioceptive observation.
    fn proprio_layout(&self) -> &ObsLayout {
        &self.rig().layout
    }
    /// Writes proprioception; `data`'s kinematics, and whatever
    /// [`Body::compute_observed`] computes, must be current.
    fn observe_proprio(&self, data: &Data, out: &mut [f64]);
    /// Computes, after kinematics and before observing, the physics
    /// quantities beyond kinematics that proprioception or rewards read
    /// (the Suite's bodies: the centre of mass velocity). Default: none.
    fn compute_observed(&self, _data: &mut Data) {}
    /// Sets an initial state drawn from `rng`, with kinematics computed.
    fn reset(&self, data: &mut Data, rng: &mut ChaCha8Rng);
    /// qpos addresses of the actuated hinge joints, in actuator order.
    fn joint_qpos(&self) -> &[usize] {
        &self.rig().joint_qpos
    }
    /// qvel addresses of the same joints.
    fn joint_qvel(&self) -> &[usize] {
        &self.rig().joint_qvel
    }
    /// Limits of the same joints.
    fn joint_range(&self) -> &[[f64; 2]] {
        &self.rig().joint_range
    }
    /// Ids of the bodies whose positions and orientations define a pose.
    fn pose_bodies(&self) -> &[usize] {
        &self.rig().pose_bodies
    }
    /// Ids of the bodies the GTTP task observation describes: the pose bodies but the root.
    fn observed_bodies(&self) -> &[usize] {
        &self.rig().observed_bodies
    }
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
    /// Random joint angles (within the joint ranges) to hold while generating reference poses.
    fn pose_target(&self, rng: &mut ChaCha8Rng) -> Vec<f64>;
    /// The actuator control (the body's units) that drives the joints
    /// towards `target` from the state in `data`, for generating reference poses.
    fn pose_control(&self, data: &Data, target: &[f64], ctrl: &mut [f64]);
    /// Joint angles the walking tasks regularise towards, if any, and the weight.
    fn walking_pose(&self) -> Option<(&[f64], f64)> {
        None
    }
    /// Row-major rotation of the root frame in the world.
    fn root_rotation(&self, data: &Data) -> [f64; 9] {
        quat_to_mat(&data.qpos()[3..7])
    }
}

/// The root's frame and motion, as proprioception reads them.
pub struct RootFrame {
    /// Row-major rotation of the root frame in the world.
    pub rotation: [f64; 9],
    pub position: Vec3,
    /// Linear velocity of the root's origin, in the world frame.
    pub linear_world: Vec3,
    /// Angular velocity, in the root frame.
    pub angular_body: Vec3,
}

impl RootFrame {
    /// The frame of a free root joint: qpos `[pos, quat]`, qvel `[linear (world), angular (body)]`.
    pub fn free_joint(data: &Data) -> Self {
        let (qpos, qvel) = (data.qpos(), data.qvel());
        Self {
            rotation: quat_to_mat(&qpos[3..7]),
            position: [qpos[0], qpos[1], qpos[2]],
            linear_world: [qvel[0], qvel[1], qvel[2]],
            angular_body: [qvel[3], qvel[4], qvel[5]],
        }
    }
}

/// The egocentric proprioception of a free-joint body (the Ant, the OP3,
/// the humanoid): see [`egocentric_groups`].
pub fn egocentric_proprio(data: &Data, rig: &Rig, end_effectors: impl Iterator<Item = Vec3>, out: &mut [f64]) {
    egocentric_groups(data, rig, &RootFrame::free_joint(data), end_effectors, out)
}

/// The egocentric proprioception every body shares, in the paper's groups:
/// joint angles, joint velocities, root linear and angular velocity, end
/// effectors relative to the root, and the world z axis, all in the root frame.
pub fn egocentric_groups(data: &Data, rig: &Rig, root: &RootFrame, end_effectors: impl Iterator<Item = Vec3>, out: &mut [f64]) {
    let (joint_qpos, joint_qvel) = (&rig.joint_qpos, &rig.joint_qvel);
    let qpos = data.qpos();
    let qvel = data.qvel();
    let r = root.rotation;
    let mut k = 0;
    let mut put = |vals: &[f64]| {
        out[k..k + vals.len()].copy_from_slice(vals);
        k += vals.len();
    };
    for &a in joint_qpos.iter() {
        put(&[qpos[a]]);
    }
    for &a in joint_qvel.iter() {
        put(&[qvel[a]]);
    }
    put(&to_body_frame(&r, &root.linear_world));
    put(&root.angular_body);
    for p in end_effectors {
        put(&to_body_frame(&r, &sub(&p, &root.position)));
    }
    put(&to_body_frame(&r, &[0.0, 0.0, 1.0]));
    debug_assert_eq!(k, out.len());
}
