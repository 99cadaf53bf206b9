//! The 8-DoF Ant of dm_control, on a floor, with its 37-d egocentric proprioception.

use std::path::{Path, PathBuf};

use mujoco_rs::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{egocentric_proprio, Body};
use crate::obs::ObsLayout;
use crate::geometry::Vec3;
use crate::sim::{self, Data, Scene};
use crate::Error;

/// Physics timestep (s). Four substeps give the paper's 0.02 s control step.
pub const PHYSICS_DT: f64 = 0.005;
pub const SUBSTEPS: usize = 4;
/// Half-width of the uniform noise added to each joint angle at reset (rad).
pub const RESET_JOINT_NOISE: f64 = 0.1;

const LEGS: [&str; 4] = ["front_left", "front_right", "back_right", "back_left"];

/// Where `make assets` puts the dm_control Ant model.
pub fn default_xml_path() -> PathBuf {
    crate::asset_dir().join("third_party/ant.xml")
}

/// The Ant with a free root joint and a floor added, sensors removed (unused
/// here, and the rangefinders' ray casts cost time in every planner step).
pub fn scene_xml(ant_xml: &str) -> Result<String, String> {
    let mut xml = ant_xml.to_string();
    let insert_after = |xml: &mut String, anchor: &str, text: &str| -> Result<(), String> {
        let start = xml.find(anchor).ok_or_else(|| format!("no `{anchor}` in the Ant XML"))?;
        let end = start + xml[start..].find('>').ok_or("unterminated tag")? + 1;
        xml.insert_str(end, text);
        Ok(())
    };
    insert_after(&mut xml, "<compiler", &format!("\n  <option timestep=\"{PHYSICS_DT}\"/>"))?;
    insert_after(&mut xml, "<body name=\"torso\"", "\n      <freejoint name=\"root\"/>")?;
    insert_after(
        &mut xml,
        "<worldbody",
        "\n    <geom name=\"floor\" type=\"plane\" size=\"0 0 0.1\" pos=\"0 0 0\"/>",
    )?;
    if let (Some(a), Some(b)) = (xml.find("<sensor>"), xml.find("</sensor>")) {
        xml.replace_range(a..b + "</sensor>".len(), "");
    }
    Ok(xml)
}

pub struct Ant {
    scene: Scene,
    layout: ObsLayout,
    ctrl_range: Vec<[f64; 2]>,
    /// qpos addresses of the 8 hinge joints, in actuator order.
    joint_qpos: Vec<usize>,
    /// qvel addresses of the same joints.
    joint_qvel: Vec<usize>,
    joint_range: Vec<[f64; 2]>,
    /// The ankle capsules whose far ends are the feet (end effectors).
    foot_geoms: Vec<usize>,
    /// Every body but the world: torso, then each leg's three links.
    pose_bodies: Vec<usize>,
}

impl Ant {
    /// Loads the Ant from the default asset path.
    pub fn load() -> Result<Self, Error> {
        Self::from_file(&default_xml_path())
    }

    pub fn from_file(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::Scene(format!(
                "{}: {e} (run `make assets` to fetch the Ant model)",
                path.display()
            ))
        })?;
        let xml = scene_xml(&text).map_err(|e| Error::Scene(format!("{}: {e}", path.display())))?;
        let scene = sim::compile(&xml, &path.display().to_string())?;
        Self::from_scene(scene)
    }

    fn from_scene(scene: Scene) -> Result<Self, Error> {
        let find = |kind: MjtObjBase, name: &str| {
            scene
                .name_to_id(kind, name)
                .ok_or_else(|| Error::Scene(format!("Ant scene has no {kind:?} `{name}`")))
        };
        let mut joint_qpos = Vec::new();
        let mut joint_qvel = Vec::new();
        let mut joint_range = Vec::new();
        let mut foot_geoms = Vec::new();
        for leg in LEGS {
            for part in ["hip", "ankle"] {
                let j = find(MjtObjBase::mjOBJ_JOINT, &format!("{leg}_{part}"))?;
                joint_qpos.push(scene.jnt_qposadr()[j] as usize);
                joint_qvel.push(scene.jnt_dofadr()[j] as usize);
                joint_range.push(scene.jnt_range()[j]);
            }
            foot_geoms.push(find(MjtObjBase::mjOBJ_GEOM, &format!("{leg}_ankle_geom"))?);
        }
        let ctrl_range = scene.actuator_ctrlrange().to_vec();
        let layout = ObsLayout::new()
            .with("joint_angles", joint_qpos.len())
            .with("joint_velocities", joint_qvel.len())
            .with("linear_velocity", 3)
            .with("angular_velocity", 3)
            .with("end_effectors", 3 * foot_geoms.len())
            .with("world_z_axis", 3);
        let pose_bodies = (1..scene.ffi().nbody as usize).collect();
        Ok(Self { scene, layout, ctrl_range, joint_qpos, joint_qvel, joint_range, foot_geoms, pose_bodies })
    }

    /// World position of a toe: the far end of ankle capsule `g`.
    fn toe(&self, data: &Data, g: usize) -> Vec3 {
        // MuJoCo points a `fromto` capsule's z axis from its end back to its
        // start, so the far end is the centre minus half-length along z.
        let (c, m, half) = (data.geom_xpos()[g], data.geom_xmat()[g], self.scene.geom_size()[g][1]);
        [c[0] - half * m[2], c[1] - half * m[5], c[2] - half * m[8]]
    }
}

impl Body for Ant {
    fn name(&self) -> &'static str {
        "ant"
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
        let toes = self.foot_geoms.iter().map(|&g| self.toe(data, g));
        egocentric_proprio(data, &self.joint_qpos, &self.joint_qvel, toes, out);
    }

    fn reset(&self, data: &mut Data, rng: &mut ChaCha8Rng) {
        data.reset();
        for (i, &a) in self.joint_qpos.iter().enumerate() {
            let [lo, hi] = self.joint_range[i];
            let noise = rng.random_range(-RESET_JOINT_NOISE..RESET_JOINT_NOISE);
            data.qpos_mut()[a] = (data.qpos()[a] + noise).clamp(lo, hi);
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

    /// Torques of at most 1 % of the range: with the joints' unit stiffness and
    /// gear 75 that spans the joint ranges instead of pinning them at a limit.
    fn pose_control(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        self.ctrl_range.iter().map(|[lo, hi]| 0.01 * rng.random_range(*lo..*hi)).collect()
    }

    fn end_effectors(&self, data: &Data) -> Vec<Vec3> {
        self.foot_geoms.iter().map(|&g| self.toe(data, g)).collect()
    }
}
