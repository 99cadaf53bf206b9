//! The world a body acts in: its floor, the walls of the walking tasks'
//! corridor, the contact solver, and the physics steps per control step.
//!
//! The paper walks "in the direction of a narrow corridor" (Sec. 3, App.
//! A.1) and puts GTTP "on a plane" (App. A.2), in dm_control's locomotion
//! framework. dm_control's `EmptyCorridor` arena
//! (`locomotion/arenas/corridors.py`) bounds a corridor by side planes
//! `corridor_width` apart (default 4 m), over a ground plane that takes
//! MuJoCo's own geom defaults, inside composer's base arena (`composer/arena.xml`:
//! elliptic friction cones, 5 noslip iterations). [`World::paper`] builds
//! that; the other settings exist to measure what each part does
//! (docs/world.md). Which walls a task gets is the task's to say
//! (`TaskKind::paper_world`).

use serde::{Deserialize, Serialize};

use super::BodyKind;

/// dm_control's `EmptyCorridor` default width (m).
pub const CORRIDOR_WIDTH: f64 = 4.0;
/// dm_control's `_SIDE_WALL_HEIGHT` (m): rendering only, a plane collides as a half-space.
pub const WALL_HEIGHT: f64 = 4.0;
/// How far the walls extend along x either side of the origin, for
/// rendering only (collision is unbounded): past any episode's reach.
pub const WALL_HALF_LENGTH: f64 = 100.0;

/// Whether side walls bound the walk.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Walls {
    /// An open plane.
    None,
    /// Two planes at y = ±width/2 facing inward, along the walking axis.
    Corridor,
}

/// Whose contact parameters the floor and the walls take.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Floor {
    /// The body file's default geom class, as a geom added inside that
    /// file inherits it (the Ant's: solimp 0 0.8 0.01, friction 1 0.5 0.5).
    Body,
    /// A dm_control arena's: MuJoCo's global geom defaults (solimp 0.9 0.95
    /// 0.001, friction 1 0.005 0.0001), since an attached body's classes do
    /// not reach the arena's geoms.
    Arena,
}

/// The contact solver's options.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    /// The body file's (MuJoCo's defaults: pyramidal cones, no noslip).
    Default,
    /// composer's base arena: elliptic cones, 5 noslip iterations at tolerance 0.
    Arena,
}

/// One resolved world. Serialised into a job's configuration hash only
/// when it is not [`World::is_open_plane`], the world every job had before
/// worlds existed, so those jobs keep their ids.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    pub walls: Walls,
    /// Distance between the walls (m), when there are walls.
    pub corridor_width: f64,
    pub floor: Floor,
    pub solver: Solver,
    /// Physics steps per control step; `None`: the body's own (Ant 4 × 5 ms,
    /// OP3 6 × 5 ms). The control step stays the paper's dt (0.02 s, 0.03 s).
    pub substeps: Option<usize>,
}

/// What a budget changes of a column's world; every key optional.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldPatch {
    pub walls: Option<Walls>,
    pub corridor_width: Option<f64>,
    pub floor: Option<Floor>,
    pub solver: Option<Solver>,
    pub substeps: Option<usize>,
}

impl WorldPatch {
    /// `self`, with the keys `over` sets replaced.
    pub fn then(self, over: &WorldPatch) -> WorldPatch {
        WorldPatch {
            walls: over.walls.or(self.walls),
            corridor_width: over.corridor_width.or(self.corridor_width),
            floor: over.floor.or(self.floor),
            solver: over.solver.or(self.solver),
            substeps: over.substeps.or(self.substeps),
        }
    }
}

impl World {
    /// An open plane in the body file's own contact and solver settings.
    pub const OPEN_PLANE: World =
        World { walls: Walls::None, corridor_width: CORRIDOR_WIDTH, floor: Floor::Body, solver: Solver::Default, substeps: None };

    /// The paper's world on `body`, with `walls` (the task decides:
    /// `TaskKind::paper_world`); `None` for the DM Control Suite's bodies,
    /// whose files are their own worlds.
    ///
    /// The Ant (dm_control's model) gets a dm_control arena's floor and
    /// solver; the OP3's file is this project's own, with its own floor (its
    /// robot geoms collide only with it), so it keeps that floor and solver.
    pub fn paper(body: BodyKind, walls: Walls) -> Option<World> {
        match body {
            BodyKind::Ant => Some(World { walls, floor: Floor::Arena, solver: Solver::Arena, ..Self::OPEN_PLANE }),
            BodyKind::Op3 => Some(World { walls, ..Self::OPEN_PLANE }),
            BodyKind::Walker | BodyKind::Humanoid => None,
        }
    }

    /// The world every job had before worlds existed.
    pub fn is_open_plane(&self) -> bool {
        *self == Self::OPEN_PLANE
    }

    /// `self` with `patch`'s keys, checked for `body`; the error names the key and the fix.
    pub fn patched(self, patch: &WorldPatch, body: BodyKind) -> Result<World, String> {
        let world = World {
            walls: patch.walls.unwrap_or(self.walls),
            corridor_width: patch.corridor_width.unwrap_or(self.corridor_width),
            floor: patch.floor.unwrap_or(self.floor),
            solver: patch.solver.unwrap_or(self.solver),
            substeps: patch.substeps.or(self.substeps),
        };
        world.check(body)?;
        Ok(world)
    }

    /// Whether `body` can be built in this world.
    pub fn check(&self, body: BodyKind) -> Result<(), String> {
        if !(self.corridor_width.is_finite() && (0.5..=100.0).contains(&self.corridor_width)) {
            return Err(format!("world.corridor_width: {} m is outside [0.5, 100] (fix: e.g. 4, dm_control's default)", self.corridor_width));
        }
        if let Some(n) = self.substeps {
            if !(1..=40).contains(&n) {
                return Err(format!("world.substeps: {n} is outside [1, 40] (fix: e.g. 4 on the Ant)"));
            }
        }
        if body == BodyKind::Op3 && (self.floor != Floor::Body || self.solver != Solver::Default) {
            return Err("world.floor / world.solver: the OP3's file has its own floor and solver; only `body` and `default` are built for it (fix: leave them out)".into());
        }
        Ok(())
    }

    /// The control step's physics timestep: `control_dt` split into the
    /// world's substeps, or the body's own `(timestep, substeps)`.
    pub fn timing(&self, control_dt: f64, own_substeps: usize) -> (f64, usize) {
        match self.substeps {
            Some(n) => (control_dt / n as f64, n),
            None => (control_dt / own_substeps as f64, own_substeps),
        }
    }

    /// MJCF geoms for the world body: the walls, in `class` when given
    /// (contact settings), with `extra` attributes (the OP3's contact bits).
    pub fn wall_geoms(&self, class: Option<&str>, extra: &str) -> String {
        if self.walls == Walls::None {
            return String::new();
        }
        let class = class.map_or(String::new(), |c| format!(" class=\"{c}\""));
        let (y, h, l) = (self.corridor_width / 2.0, WALL_HEIGHT / 2.0, WALL_HALF_LENGTH);
        // xyaxes as dm_control's: each plane's normal points into the corridor.
        [("left", y, "1 0 0 0 0 1"), ("right", -y, "-1 0 0 0 0 1")]
            .iter()
            .map(|(side, y, axes)| {
                format!(
                    "\n    <geom name=\"{side}_wall\" type=\"plane\" pos=\"0 {y} {h}\" xyaxes=\"{axes}\" size=\"{l} {h} 1\" rgba=\"1 0 0 0.5\" group=\"3\"{class}{extra}/>"
                )
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_world_changes_the_ant_and_only_the_op3s_walls() {
        assert!(World::paper(BodyKind::Op3, Walls::None).unwrap().is_open_plane());
        assert_eq!(World::paper(BodyKind::Op3, Walls::Corridor).unwrap(), World { walls: Walls::Corridor, ..World::OPEN_PLANE });
        let ant = World::paper(BodyKind::Ant, Walls::None).unwrap();
        assert_eq!((ant.floor, ant.solver), (Floor::Arena, Solver::Arena));
        assert_eq!(World::paper(BodyKind::Walker, Walls::None), None);
    }

    #[test]
    fn a_patch_sets_only_its_keys_and_is_checked() {
        let ant = World::paper(BodyKind::Ant, Walls::Corridor).unwrap();
        let open = ant.patched(&WorldPatch { walls: Some(Walls::None), ..Default::default() }, BodyKind::Ant).unwrap();
        assert_eq!(open, World { walls: Walls::None, ..ant });
        let e = ant.patched(&WorldPatch { corridor_width: Some(0.1), ..Default::default() }, BodyKind::Ant).unwrap_err();
        assert!(e.contains("world.corridor_width"), "{e}");
        let op3 = World::paper(BodyKind::Op3, Walls::Corridor).unwrap();
        let e = op3.patched(&WorldPatch { floor: Some(Floor::Arena), ..Default::default() }, BodyKind::Op3).unwrap_err();
        assert!(e.contains("world.floor"), "{e}");
    }

    #[test]
    fn the_walls_face_into_the_corridor() {
        let xml = World { walls: Walls::Corridor, ..World::OPEN_PLANE }.wall_geoms(None, "");
        assert!(xml.contains("name=\"left_wall\" type=\"plane\" pos=\"0 2 2\" xyaxes=\"1 0 0 0 0 1\""), "{xml}");
        assert!(xml.contains("name=\"right_wall\" type=\"plane\" pos=\"0 -2 2\" xyaxes=\"-1 0 0 0 0 1\""), "{xml}");
        assert!(World::OPEN_PLANE.wall_geoms(None, "").is_empty());
    }
}
