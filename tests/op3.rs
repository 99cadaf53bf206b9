//! The OP3 model: mass and standing height against the menagerie model it is
//! built from, observation sizes, control timing and the fall detector.

use std::sync::Arc;

use mbrl_amortize::bodies::{op3::Op3, Body};
use mbrl_amortize::env::Env;
use mbrl_amortize::proposals::{Gaussian, Proposal};
use mbrl_amortize::sim::Data;
use mbrl_amortize::tasks::TaskKind;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// From mujoco_menagerie robotis_op3/op3.xml: the sum of its inertial masses,
/// and its root and head heights standing on the `stand` joint angles
/// (computed with the menagerie model, meshes stripped; assets/op3/NOTES.md).
const MENAGERIE_MASS: f64 = 3.14747;
const MENAGERIE_ROOT_Z_AFTER_2S: f64 = 0.2714;
const MENAGERIE_HEAD_Z_AFTER_2S: f64 = 0.4668;

#[test]
fn mass_and_standing_height_match_the_menagerie_model() {
    let op3 = Op3::load().unwrap();
    let mass: f64 = op3.scene().body_mass().iter().sum();
    assert!((mass - MENAGERIE_MASS).abs() < 1e-4, "mass {mass}");
    let mut data = Data::new(op3.scene().clone());
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    op3.reset(&mut data, &mut rng);
    data.reset_keyframe(0).unwrap();
    let ctrl = op3.standing_pose().to_vec();
    let steps = (2.0 / op3.control_dt()).round() as usize;
    for _ in 0..steps {
        mbrl_amortize::sim::control_step(&mut data, &ctrl, op3.substeps());
    }
    data.kinematics();
    let head = op3.scene().name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_SITE, "head").unwrap();
    let (root_z, head_z) = (data.qpos()[2], data.site_xpos()[head][2]);
    assert!((root_z - MENAGERIE_ROOT_Z_AFTER_2S).abs() < 0.002, "root z {root_z}");
    assert!((head_z - MENAGERIE_HEAD_Z_AFTER_2S).abs() < 0.002, "head z {head_z}");
    assert!(!op3.has_fallen(&data));
}

#[test]
fn observation_sizes_and_timing() {
    let body: Arc<dyn Body> = Arc::new(Op3::load().unwrap());
    assert_eq!(body.proprio_layout().len(), 64, "the paper's OP3 proprioception is 64-d");
    assert_eq!(body.action_len(), 20);
    assert!((body.control_dt() - 0.03).abs() < 1e-12);
    let walk = TaskKind::WalkForward.make(body.as_ref()).unwrap();
    assert_eq!(body.proprio_layout().len() + walk.layout().len(), 67);
    let gttp = TaskKind::Gttp.make(body.as_ref()).unwrap();
    // 20 joints + root 3 + 20 jointed links x (3 + 4), without the torso: the paper's 163.
    assert_eq!(gttp.layout().len(), 163);
}

#[test]
fn fall_detector() {
    let body: Arc<dyn Body> = Arc::new(Op3::load().unwrap());
    let task = TaskKind::WalkForward.make(body.as_ref()).unwrap();
    let mut env = Env::new(body.clone(), task);
    // Holding the standing pose: no fall for 3 s.
    env.reset(0);
    // The standing joint angles as normalised actions: targets over ±π rad.
    let stand: Vec<f64> = Op3::load().unwrap().standing_pose().iter().map(|q| q / std::f64::consts::PI).collect();
    for _ in 0..100 {
        assert!(!env.step(&stand).terminated, "fell while standing");
    }
    // Random position targets (the Gaussian proposal, std 1 in normalised units): it falls, and the episode ends.
    env.reset(1);
    let g = Gaussian::new(1.0, &body.action_range());
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut a = vec![0.0; 20];
    let mut fell_at = None;
    for t in 0..300 {
        g.sample(env.obs(), &mut rng, &mut a);
        if env.step(&a).terminated {
            fell_at = Some(t);
            break;
        }
    }
    let t = fell_at.expect("random targets never made the OP3 fall");
    assert!(body.has_fallen(env.data()));
    assert!(t < 200, "took {t} steps to fall");
    // A body lying on its back is fallen.
    let mut data = Data::new(body.scene().clone());
    data.reset_keyframe(0).unwrap();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    data.qpos_mut()[3..7].copy_from_slice(&[s, 0.0, s, 0.0]);
    data.qpos_mut()[2] = 0.1;
    data.forward();
    assert!(body.has_fallen(&data));
}

#[test]
fn fall_termination_marks_fallen_particles_terminal() {
    use mbrl_amortize::models::{GroundTruth, Model, RootView};
    let body: Arc<dyn Body> = Arc::new(Op3::load().unwrap());
    let task = TaskKind::WalkForward.make(body.as_ref()).unwrap();
    let mut env = Env::new(body.clone(), task.clone());
    env.reset(0);
    let mut on = GroundTruth::new(body.clone(), task.clone(), 1).with_fall_termination(true);
    let mut off = GroundTruth::new(body.clone(), task, 1);
    let (mut s_on, mut s_off) = (vec![], vec![]);
    let mut physics = vec![];
    on.root_state(&RootView::of_env(&env, &mut physics), &mut s_on);
    off.root_state(&RootView::of_env(&env, &mut physics), &mut s_off);
    let mut obs = vec![0.0; on.obs_len()];
    // Joints thrown to alternate ends of their ranges: the OP3 falls.
    let action: Vec<f64> = (0..20).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
    let mut fell = false;
    for t in 0..200 {
        assert_eq!(on.terminal(&s_on), fell, "step {t}: the particle's flag disagrees with the env's fall");
        on.step(&mut s_on, &action, &mut obs);
        off.step(&mut s_off, &action, &mut obs);
        fell |= env.step(&action).terminated;
    }
    assert!(fell, "the OP3 never fell");
    assert!(on.terminal(&s_on) && !off.terminal(&s_off), "without the option no particle is terminal");
}

#[test]
fn normalised_actions_map_onto_the_control_range() {
    let body: Arc<dyn Body> = Arc::new(Op3::load().unwrap());
    let n = body.action_len();
    let mut ctrl = vec![0.0; n];
    for (a, pick) in [(-1.0, 0usize), (1.0, 1), (5.0, 1), (-5.0, 0)] {
        body.action_to_ctrl(&vec![a; n], &mut ctrl);
        for (c, r) in ctrl.iter().zip(body.ctrl_range()) {
            assert!((c - r[pick]).abs() < 1e-12, "action {a} gave {c}, want {}", r[pick]);
        }
    }
    body.action_to_ctrl(&vec![f64::NAN; n], &mut ctrl);
    for (c, [lo, hi]) in ctrl.iter().zip(body.ctrl_range()) {
        assert!((c - 0.5 * (lo + hi)).abs() < 1e-12, "NaN maps to the middle of the range");
    }
    // The OP3's position targets span ±π: half an action is π/2 rad.
    body.action_to_ctrl(&vec![0.5; n], &mut ctrl);
    assert!(ctrl.iter().all(|c| (c - std::f64::consts::FRAC_PI_2).abs() < 1e-5), "{ctrl:?}");
}

/// The OP3 walking reward (`v · e_target + 0.1 · exp(−‖q − q_stand‖² / J)`,
/// docs/deviations.md): standing earns a little every step, a fall ends the
/// episode and so those earnings, and walking earns more than standing.
/// With the old pose term, `0.1 · (exp(…) − 1)`, standing earned at most 0
/// and a fall within a few steps paid more than staying up.
#[test]
fn standing_pays_falling_ends_the_pay_and_walking_pays_more() {
    let op3 = Op3::load().unwrap();
    let stand: Vec<f64> = op3.standing_pose().iter().map(|q| q / std::f64::consts::PI).collect();
    let body: Arc<dyn Body> = Arc::new(op3);
    let task = TaskKind::WalkForward.make(body.as_ref()).unwrap();
    let mut env = Env::new(body.clone(), task.clone());
    let steps = 300;
    env.reset(0);
    let (mut standing, mut stand_obs) = (0.0, vec![]);
    for t in 0..steps {
        let s = env.step(&stand);
        assert!(!s.terminated, "fell while standing at step {t}");
        // After the first second's settling, every step pays the pose term, and barely anything else.
        if t >= 33 {
            assert!(s.reward > 0.05 && s.reward < 0.15, "standing still earns a small positive reward, got {} at step {t}", s.reward);
        }
        standing += s.reward;
        stand_obs = env.obs().to_vec();
    }
    // Random position targets: the OP3 falls, the episode ends, and its return stays below standing's.
    env.reset(1);
    let g = Gaussian::new(1.0, &body.action_range());
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (mut a, mut falling, mut ended) = (vec![0.0; 20], 0.0, false);
    for _ in 0..steps {
        g.sample(env.obs(), &mut rng, &mut a);
        let s = env.step(&a);
        falling += s.reward;
        if s.terminated {
            ended = true;
            break;
        }
    }
    assert!(ended, "random targets never made the OP3 fall");
    assert!(standing / steps as f64 > 0.05, "standing earned {standing:.2} over {steps} steps");
    assert!(falling < 0.5 * standing, "falling earned {falling:.2} against standing's {standing:.2} over {steps} steps");
    // Walking at 0.25 m/s along the target direction, the joints 0.25 rad off the standing pose
    // (a gait's spread), earns more per step than standing still in the standing pose.
    let layout = body.proprio_layout();
    let (v, q) = (layout.range("linear_velocity"), layout.range("joint_angles"));
    let target = body.proprio_layout().len()..body.proprio_layout().len() + 3;
    let mut walking_obs = stand_obs.clone();
    let e: Vec<f64> = stand_obs[target].to_vec();
    for (k, x) in walking_obs[v.clone()].iter_mut().enumerate() {
        *x = 0.25 * e[k];
    }
    for (k, x) in walking_obs[q.clone()].iter_mut().enumerate() {
        *x += if k % 2 == 0 { 0.25 } else { -0.25 };
    }
    let mut still_obs = stand_obs.clone();
    still_obs[v].iter_mut().for_each(|x| *x = 0.0);
    let reward = task.planner_reward();
    let (walk_r, still_r) = (reward.reward(&stand_obs, &stand, &walking_obs), reward.reward(&stand_obs, &stand, &still_obs));
    assert!(still_r > 0.05, "standing still in the standing pose earns {still_r}");
    assert!(walk_r > still_r + 0.1, "walking earns {walk_r} per step, standing still {still_r}");
}
