//! The world: the corridor's walls stop a body that drifts sideways, the
//! Ant's floor takes a dm_control arena's contact settings and solver, and
//! the substeps split the paper's control step.

use mbrl_amortize::bodies::world::{Floor, Solver, Walls, World, CORRIDOR_WIDTH};
use mbrl_amortize::bodies::{ant::Ant, op3::Op3, Body, BodyKind};
use mbrl_amortize::sim::{control_step, Data};
use mbrl_amortize::tasks::TaskKind;
use mujoco_rs::prelude::*;

/// The root's sideways position after `steps` control steps of a body
/// launched at `speed` m/s across the walking axis, with zero controls.
fn drift(body: &dyn Body, speed: f64, steps: usize) -> f64 {
    let mut data = Data::new(body.scene().clone());
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    body.reset(&mut data, &mut rng);
    data.qvel_mut()[1] = speed;
    let ctrl = vec![0.0; body.action_len()];
    let mut furthest: f64 = 0.0;
    for _ in 0..steps {
        control_step(&mut data, &ctrl, body.substeps());
        furthest = furthest.max(data.qpos()[1].abs());
    }
    furthest
}

fn ant(world: &World) -> Ant {
    Ant::load_in(world).expect("run `make assets` first")
}

#[test]
fn a_body_that_drifts_sideways_meets_a_wall() {
    let corridor = TaskKind::WalkForward.paper_world(BodyKind::Ant).unwrap();
    assert_eq!(corridor.walls, Walls::Corridor);
    let open = World { walls: Walls::None, ..corridor };
    // Launched across the corridor at 8 m/s, the Ant would slide past the wall at 2 m.
    let free = drift(&ant(&open), 8.0, 100);
    assert!(free > CORRIDOR_WIDTH, "on the open plane the Ant slid only {free:.2} m");
    let walled = drift(&ant(&corridor), 8.0, 100);
    assert!(walled < CORRIDOR_WIDTH / 2.0, "the wall let the Ant's root reach {walled:.2} m from the axis");
    for speed in [-8.0, 8.0] {
        let op3 = Op3::load_in(&TaskKind::WalkBackward.paper_world(BodyKind::Op3).unwrap()).unwrap();
        let walled = drift(&op3, speed, 60);
        assert!(walled < CORRIDOR_WIDTH / 2.0, "the wall let the OP3's root reach {walled:.2} m from the axis");
    }
}

#[test]
fn gttp_is_on_a_plane_without_walls() {
    let world = TaskKind::Gttp.paper_world(BodyKind::Ant).unwrap();
    let free = drift(&ant(&world), 8.0, 100);
    assert!(free > CORRIDOR_WIDTH, "GTTP's plane stopped the Ant at {free:.2} m");
}

#[test]
fn the_ants_floor_is_a_dm_control_arenas_and_its_own_geoms_keep_the_ants_class() {
    let geom = |a: &Ant, name: &str| a.scene().name_to_id(MjtObjBase::mjOBJ_GEOM, name).unwrap_or_else(|| panic!("no geom {name}"));
    let arena = ant(&TaskKind::WalkForward.paper_world(BodyKind::Ant).unwrap());
    for name in ["floor", "left_wall", "right_wall"] {
        let g = geom(&arena, name);
        assert_eq!(arena.scene().geom_solimp()[g][..3], [0.9, 0.95, 0.001], "{name}");
        assert_eq!(arena.scene().geom_friction()[g], [1.0, 0.005, 0.0001], "{name}");
    }
    let torso = geom(&arena, "torso_geom");
    assert_eq!(arena.scene().geom_solimp()[torso][..3], [0.0, 0.8, 0.01], "the Ant's own geoms keep its default class");
    assert_eq!(arena.scene().opt().cone, 1, "elliptic cones (mjCONE_ELLIPTIC)");
    assert_eq!(arena.scene().opt().noslip_iterations, 5);
    let own = ant(&World { floor: Floor::Body, solver: Solver::Default, ..World::OPEN_PLANE });
    let g = geom(&own, "floor");
    assert_eq!(own.scene().geom_solimp()[g][..3], [0.0, 0.8, 0.01], "the open plane's floor inherits the Ant's class");
    assert_eq!(own.scene().opt().cone, 0, "pyramidal cones (mjCONE_PYRAMIDAL)");
    assert_eq!(own.scene().opt().noslip_iterations, 0);
}

#[test]
fn substeps_split_the_papers_control_step() {
    for n in [2, 4, 8] {
        let a = ant(&World { substeps: Some(n), ..World::OPEN_PLANE });
        assert_eq!(a.substeps(), n);
        assert!((a.control_dt() - 0.02).abs() < 1e-12, "{n} substeps: control step {}", a.control_dt());
    }
    let op3 = Op3::load_in(&World { substeps: Some(12), ..World::OPEN_PLANE }).unwrap();
    assert!((op3.control_dt() - 0.03).abs() < 1e-12);
}
