//! The 8-DoF Ant of dm_control in a world (floor, walls: `world.rs`), with its 37-d egocentric proprioception.

use std::path::{Path, PathBuf};

use mujoco_rs::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::world::{Floor, Solver, World};
use super::{egocentric_proprio, Body, BodyKind, Rig};
use crate::geometry::Vec3;
use crate::sim::{self, Data};
use crate::Error;

/// The paper's control step (s; App. E's dt for the Ant).
pub const CONTROL_DT: f64 = 0.02;
/// Physics timestep (s) in the body's own world: four substeps per control step.
pub const PHYSICS_DT: f64 = 0.005;
pub const SUBSTEPS: usize = 4;
/// Half-width of the uniform noise added to each joint angle at reset (rad).
pub const RESET_JOINT_NOISE: f64 = 0.1;

const LEGS: [&str; 4] = ["front_left", "front_right", "back_right", "back_left"];

/// Where `make assets` puts the dm_control Ant model.
pub fn default_xml_path() -> PathBuf {
    crate::asset_dir().join("third_party/ant.xml")
}

/// MuJoCo's global geom defaults, which a dm_control arena's geoms take
/// (an attached body's default classes stay the body's own).
const ARENA_CLASS: &str = "\n    <default class=\"arena\"><geom friction=\"1 0.005 0.0001\" solref=\"0.02 1\" solimp=\"0.9 0.95 0.001 0.5 2\" material=\"arena\"/></default>";
/// composer's base arena (`dm_control/composer/arena.xml`).
const ARENA_SOLVER: &str = " cone=\"elliptic\" noslip_iterations=\"5\" noslip_tolerance=\"0\"";

/// The Ant with a free root joint and `world`'s floor and walls added,
/// sensors removed (unused here, and the rangefinders' ray casts cost time
/// in every planner step).
pub fn scene_xml(ant_xml: &str, world: &World) -> Result<String, String> {
    let mut xml = ant_xml.to_string();
    let insert_after = |xml: &mut String, anchor: &str, text: &str| -> Result<(), String> {
        let start = xml.find(anchor).ok_or_else(|| format!("no `{anchor}` in the Ant XML"))?;
        let end = start + xml[start..].find('>').ok_or("unterminated tag")? + 1;
        xml.insert_str(end, text);
        Ok(())
    };
    let (timestep, _) = world.timing(CONTROL_DT, SUBSTEPS);
    let solver = if world.solver == Solver::Arena { ARENA_SOLVER } else { "" };
    insert_after(&mut xml, "<compiler", &format!("\n  <option timestep=\"{timestep}\"{solver}/>"))?;
    let class = (world.floor == Floor::Arena).then_some("arena");
    if class.is_some() {
        insert_after(&mut xml, "<default>", ARENA_CLASS)?;
        insert_after(&mut xml, "<asset>", "\n    <material name=\"arena\" rgba=\".5 .5 .5 1\"/>")?;
    }
    insert_after(&mut xml, "<body name=\"torso\"", "\n      <freejoint name=\"root\"/>")?;
    let class_attr = class.map_or(String::new(), |c| format!(" class=\"{c}\""));
    let world_geoms = format!("\n    <geom name=\"floor\" type=\"plane\" size=\"0 0 0.1\" pos=\"0 0 0\"{class_attr}/>{}", world.wall_geoms(class, ""));
    insert_after(&mut xml, "<worldbody", &world_geoms)?;
    if let (Some(a), Some(b)) = (xml.find("<sensor>"), xml.find("</sensor>")) {
        xml.replace_range(a..b + "</sensor>".len(), "");
    }
    Ok(xml)
}

/// Gains of the joint-space PD controller that holds random target poses
/// while reference poses are generated, in control units (torque / 75 N m)
/// per radian and per radian per second: strong enough to hold a leg against
/// gravity anywhere in its range.
pub const POSE_KP: f64 = 4.0;
pub const POSE_KD: f64 = 0.3;

pub struct Ant {
    rig: Rig,
    /// The four foot bodies: their origins (the ankle joints) are the end
    /// effectors, as dm_control's Ant walker defines them.
    foot_bodies: Vec<usize>,
}

impl Ant {
    /// Loads the Ant from the default asset path onto an open plane with
    /// the file's own contact settings ([`World::OPEN_PLANE`]).
    pub fn load() -> Result<Self, Error> {
        Self::load_in(&World::OPEN_PLANE)
    }

    /// Loads the Ant from the default asset path into `world`.
    pub fn load_in(world: &World) -> Result<Self, Error> {
        Self::from_file(&default_xml_path(), world)
    }

    pub fn from_file(path: &Path, world: &World) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::Scene(format!(
                "{}: {e} (run `make assets` to fetch the Ant model)",
                path.display()
            ))
        })?;
        let origin = path.display().to_string();
        let xml = scene_xml(&text, world).map_err(|e| Error::Scene(format!("{origin}: {e}")))?;
        let scene = sim::compile(&xml, &origin)?;
        let joints: Vec<String> = LEGS.iter().flat_map(|leg| ["hip", "ankle"].map(|p| format!("{leg}_{p}"))).collect();
        let joints: Vec<&str> = joints.iter().map(String::as_str).collect();
        let (_, substeps) = world.timing(CONTROL_DT, SUBSTEPS);
        let rig = Rig::new(BodyKind::Ant, scene, substeps, &joints, LEGS.len(), &origin)?;
        let foot_bodies = LEGS
            .iter()
            .map(|leg| rig.id(MjtObjBase::mjOBJ_BODY, &format!("{leg}_foot"), &origin))
            .collect::<Result<_, _>>()?;
        Ok(Self { rig, foot_bodies })
    }
}

impl Body for Ant {
    fn rig(&self) -> &Rig {
        &self.rig
    }

    fn observe_proprio(&self, data: &Data, out: &mut [f64]) {
        let feet = self.foot_bodies.iter().map(|&b| data.xpos()[b]);
        egocentric_proprio(data, &self.rig, feet, out);
    }

    fn reset(&self, data: &mut Data, rng: &mut ChaCha8Rng) {
        data.reset();
        for (i, &a) in self.rig.joint_qpos.iter().enumerate() {
            let [lo, hi] = self.rig.joint_range[i];
            let noise = rng.random_range(-RESET_JOINT_NOISE..RESET_JOINT_NOISE);
            data.qpos_mut()[a] = (data.qpos()[a] + noise).clamp(lo, hi);
        }
        data.forward();
    }

    /// Joint angles uniform over each joint's whole range.
    fn pose_target(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        self.rig.joint_range.iter().map(|[lo, hi]| rng.random_range(*lo..*hi)).collect()
    }

    /// Torque motors: a PD controller towards the target, clipped to the control range.
    fn pose_control(&self, data: &Data, target: &[f64], ctrl: &mut [f64]) {
        let (qpos, qvel) = (data.qpos(), data.qvel());
        for (i, c) in ctrl.iter_mut().enumerate() {
            let (q, v) = (qpos[self.rig.joint_qpos[i]], qvel[self.rig.joint_qvel[i]]);
            let [lo, hi] = self.rig.ctrl_range[i];
            *c = (POSE_KP * (target[i] - q) - POSE_KD * v).clamp(lo, hi);
        }
    }

    fn end_effectors(&self, data: &Data) -> Vec<Vec3> {
        self.foot_bodies.iter().map(|&b| data.xpos()[b]).collect()
    }
}
