//! Frames of a body through MuJoCo's offscreen renderer: a camera that
//! tracks the body's root, and the task's goal in the scene: on
//! go-to-target-pose the target pose as a translucent green ghost where it
//! stands in the world, on walking an arrow on the floor ahead of the body
//! pointing the way it is rewarded for going (as MJPC's and dm_control's
//! viewers mark a task's target).

use mujoco_rs::mujoco_c::{mjtCatBit, mjv_addGeoms, mjv_connector};
use mujoco_rs::prelude::*;

use super::egl::GlContext;
use crate::bodies::Body;
use crate::sim::{Data, Scene};
use crate::Error;

/// The floor's checker tiles (m) and how many are drawn around the body.
const TILE: f64 = 0.5;
const TILE_SPAN: i64 = 10;
const TILES: usize = (2 * TILE_SPAN * TILE_SPAN) as usize;

/// The arrow marking a walking task's direction: where it starts and ends
/// ahead of the body's root, and its shaft's width, in units of the robot's
/// reach (the Ant's 1.14 m: 0.7 m, 2 m and 0.1 m), and its colour (a
/// magenta no model part has).
const ARROW_FROM: f64 = 0.6;
const ARROW_TO: f64 = 1.75;
const ARROW_WIDTH: f64 = 0.09;
pub const ARROW_RGBA: [f32; 4] = [0.95, 0.1, 0.75, 1.0];

/// What a frame shows of the task's goal.
#[derive(Clone, Copy, Debug)]
pub enum Marker<'a> {
    /// Nothing (the Suite's tasks).
    None,
    /// Go-to-target-pose: the target configuration, drawn as a ghost.
    Pose(&'a [f64]),
    /// Walking: the rewarded direction in the world frame, drawn as an arrow.
    Direction([f64; 3]),
}

/// One RGB frame, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
}

/// Renders frames of one body's scene.
pub struct Camera {
    // Field order is drop order: MuJoCo's GL objects go before the context.
    scene: MjvScene,
    context: MjrContext,
    _gl: GlContext,
    camera: MjvCamera,
    option: MjvOption,
    /// The body's pose copied each frame (rendering writes into its data).
    pose: Data,
    /// The target pose's data, for the ghost.
    ghost: Data,
    width: usize,
    height: usize,
    /// The tracked body (the floor's tiles follow it).
    root: usize,
    /// How far the robot reaches from its root (m; [`reach`]).
    reach: f64,
}

impl Camera {
    /// A camera of `width` × `height` (at most the model's offscreen buffer,
    /// 640 × 480 unless its XML sets `offwidth`/`offheight`) tracking `body`'s root.
    pub fn new(body: &dyn Body, width: usize, height: usize) -> Result<Self, Error> {
        let model: &Scene = body.scene();
        let global = &model.vis().global;
        let (max_w, max_h) = (global.offwidth as usize, global.offheight as usize);
        if width == 0 || height == 0 || width > max_w || height > max_h {
            return Err(Error::Render(format!("--width {width} --height {height}: the {} model's offscreen buffer is {max_w} × {max_h} (fix: a size within it)", body.kind().name())));
        }
        let gl = GlContext::new(width as i32, height as i32)?;
        // SAFETY: `gl` made an OpenGL context current on this thread just now.
        let mut context = unsafe { MjrContext::new(model) };
        context.offscreen();
        let scene = MjvScene::new(model, 2 * model.ffi().ngeom as usize + TILES + 64);
        let mut camera = MjvCamera::new_tracking(body.root_body());
        let (mut pose, ghost) = (Data::new(model.clone()), Data::new(model.clone()));
        pose.forward();
        let reach = reach(&pose, body.root_body());
        camera.distance = (6.0 * reach).clamp(1.0, 10.0);
        camera.elevation = -20.0;
        camera.azimuth = 135.0;
        Ok(Camera { scene, context, _gl: gl, camera, option: MjvOption::default(), pose, ghost, width, height, root: body.root_body(), reach })
    }

    /// A frame of the body in `data`'s pose, with the task's goal `marker`.
    pub fn frame(&mut self, data: &Data, marker: Marker<'_>) -> Result<Frame, Error> {
        self._gl.make_current()?;
        self.pose.qpos_mut().copy_from_slice(data.qpos());
        // Positions, and the lights and cameras placed from them (the
        // walker's and humanoid's lights track the body).
        self.pose.forward();
        self.scene.update(&mut self.pose, &self.option, &MjvPerturb::default(), &mut self.camera);
        let root = self.pose.xpos()[self.root];
        match marker {
            Marker::Pose(q) => self.add_ghost(q),
            Marker::Direction(d) => self.add_arrow(root, d),
            Marker::None => {}
        }
        self.add_floor_tiles(root[0], root[1]);
        self.light_up();
        let viewport = MjrRectangle::new(0, 0, self.width as i32, self.height as i32);
        self.scene.render(&viewport, &self.context);
        let mut rgb = vec![0u8; self.width * self.height * 3];
        self.context.read_pixels(Some(&mut rgb), None, &viewport).map_err(|e| Error::Render(format!("reading the frame: {e}")))?;
        // OpenGL reads bottom row first.
        let row = self.width * 3;
        let flipped: Vec<u8> = rgb.chunks_exact(row).rev().flatten().copied().collect();
        Ok(Frame { width: self.width, height: self.height, rgb: flipped })
    }

    /// A checkerboard of dark tiles on the floor around (`x`, `y`): the
    /// model's plain floor would show no motion under a tracking camera.
    fn add_floor_tiles(&mut self, x: f64, y: f64) {
        let (cx, cy) = ((x / TILE).round() as i64, (y / TILE).round() as i64);
        for i in -TILE_SPAN..TILE_SPAN {
            for j in -TILE_SPAN / 2..TILE_SPAN / 2 {
                let (tx, ty) = (cx + i, cy + 2 * j + (cx + i).rem_euclid(2));
                let pos = [tx as f64 * TILE, ty as f64 * TILE, 0.0005];
                // SAFETY: a decoration with no material, texture or model object.
                let added = unsafe { self.scene.try_create_geom(MjtGeom::mjGEOM_BOX, Some([TILE / 2.0, TILE / 2.0, 0.0005]), Some(pos), None, Some([0.25, 0.2, 0.15, 1.0])) };
                if added.is_err() {
                    return;
                }
            }
        }
    }

    /// An arrow on the floor ahead of `root` along `direction` (its
    /// horizontal part), lit by its own emission so it reads in any light.
    fn add_arrow(&mut self, root: [f64; 3], direction: [f64; 3]) {
        let norm = direction[0].hypot(direction[1]);
        if norm < 1e-9 {
            return;
        }
        let (dx, dy) = (direction[0] / norm, direction[1] / norm);
        let at = |d: f64| [root[0] + d * dx, root[1] + d * dy, 0.02];
        let (from, to) = (at(ARROW_FROM * self.reach), at(ARROW_TO * self.reach));
        // SAFETY: a decoration with no material, texture or model object;
        // mjv_connector sets its type, size, position and frame from the two points.
        if let Ok(geom) = unsafe { self.scene.try_create_geom(MjtGeom::mjGEOM_ARROW, None, None, None, Some(ARROW_RGBA)) } {
            unsafe { mjv_connector(geom, MjtGeom::mjGEOM_ARROW as i32, ARROW_WIDTH * self.reach, &from, &to) };
            geom.emission = 0.6;
        }
    }

    /// A brighter headlight than the models' default, for a software renderer's dim frames.
    fn light_up(&mut self) {
        // SAFETY: the lights the scene's update just wrote.
        let scene = unsafe { self.scene.ffi_mut() };
        for k in 0..scene.nlight as usize {
            let light = &mut scene.lights[k];
            light.ambient = [0.35, 0.35, 0.35];
            light.diffuse = [0.8, 0.8, 0.8];
        }
    }

    /// Adds the target pose's moving geoms to the scene, green and translucent.
    fn add_ghost(&mut self, qpos: &[f64]) {
        self.ghost.qpos_mut().copy_from_slice(qpos);
        self.ghost.kinematics();
        // SAFETY: the scene was made for this model with room for a second
        // copy of its geoms; mjv_addGeoms appends at most `maxgeom - ngeom`.
        unsafe {
            let scene = self.scene.ffi_mut();
            let first = scene.ngeom as usize;
            mjv_addGeoms(self.ghost.model().ffi(), self.ghost.ffi_mut(), &self.option, &MjvPerturb::default(), mjtCatBit::mjCAT_DYNAMIC as i32, scene);
            for k in first..scene.ngeom as usize {
                let g = &mut *scene.geoms.add(k);
                g.rgba = [0.2, 0.85, 0.3, 0.35];
            }
        }
    }
}

/// How far the robot reaches from its root in `data`'s pose, its
/// kinematics current (m): the bounding spheres of the geoms of the root's
/// tree alone. The model's extent would do for a robot alone, but a
/// corridor's walls stretch it to metres and put the camera out of sight of
/// an OP3.
fn reach(data: &Data, root: usize) -> f64 {
    let model = data.model();
    let (xpos, centre) = (data.geom_xpos(), data.xpos()[root]);
    let (bodies, roots, radii) = (model.geom_bodyid(), model.body_rootid(), model.geom_rbound());
    (0..bodies.len())
        .filter(|&g| roots[bodies[g] as usize] as usize == root)
        .map(|g| (0..3).map(|k| (xpos[g][k] - centre[k]).powi(2)).sum::<f64>().sqrt() + radii[g])
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bodies::world::{Walls, World};
    use crate::bodies::BodyKind;

    /// The corridor's walls stretch the model's extent to metres; the
    /// camera's reach is the robot's own, the same with walls or without.
    #[test]
    fn the_camera_frames_the_robot_not_the_corridor() {
        for (kind, low, high) in [(BodyKind::Op3, 0.2, 0.5), (BodyKind::Ant, 0.6, 1.5)] {
            let [open, corridor] = [Walls::None, Walls::Corridor].map(|walls| kind.load_in(World::paper(kind, walls).as_ref()).unwrap());
            let reach_of = |body: &dyn Body| {
                let mut data = Data::new(body.scene().clone());
                data.forward();
                reach(&data, body.root_body())
            };
            let (in_open, in_corridor) = (reach_of(open.as_ref()), reach_of(corridor.as_ref()));
            assert_eq!(in_open, in_corridor, "{kind:?}: the walls moved the camera");
            assert!((low..high).contains(&in_open), "{kind:?} reaches {in_open} m");
            assert!(corridor.scene().stat().extent > 2.0 * high, "{kind:?}: the walls no longer stretch the extent; the test shows nothing");
        }
    }
}
