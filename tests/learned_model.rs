//! The learned model's pieces against the simulator: the closed-form task
//! observations fed true proprioception and exact kinematics, the forward
//! kinematics network, and a briefly trained dynamics model.

use std::sync::Arc;

use mbrl_amortize::bodies::{Body, BodyKind};
use mbrl_amortize::env::Env;
use mbrl_amortize::models::learned::{BodyPoses, ExactKinematics, KinematicsNet, ProprioIndex, StepTiming, TaskIntegrator};
use mbrl_amortize::tasks::TaskKind;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn env(body: BodyKind, task: TaskKind) -> Env {
    let body = body.load().expect("run `make assets` first");
    let task = task.make(body.as_ref()).unwrap();
    Env::new(body, task)
}

/// Over short random-action rollouts, the task part integrated from the true
/// proprioception (and, for GTTP, MuJoCo's kinematics of the true joint
/// angles) is compared with the simulator's, one step at a time: returns
/// the largest error of a number, the mean error of a number, and the mean
/// change of a number over a step (what a model that held the task
/// observation still would get wrong).
fn closed_form_error(body: BodyKind, task: TaskKind, steps: usize) -> (f64, f64, f64) {
    let mut env = env(body, task);
    let b: Arc<dyn Body> = env.body().clone();
    let proprio = b.proprio_layout().clone();
    let full = env.layout().clone();
    let p = ProprioIndex::of(&proprio);
    let bodies = b.observed_bodies().len();
    let integrator = TaskIntegrator::of(&full, bodies).expect("walking and GTTP integrate");
    let mut fk = ExactKinematics::new(b.clone());
    let (mut pos0, mut quat0, mut pos1, mut quat1) = (vec![0.0; 3 * bodies], vec![0.0; 4 * bodies], vec![0.0; 3 * bodies], vec![0.0; 4 * bodies]);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut worst: f64 = 0.0;
    let (mut sum, mut change, mut count) = (0.0, 0.0, 0.0);
    for episode in 0..3 {
        env.reset(100 + episode);
        for _ in 0..steps {
            let obs = env.obs().to_vec();
            let action: Vec<f64> = (0..b.action_len()).map(|_| rng.random_range(-0.7..0.7)).collect();
            let step = env.step(&action);
            if step.achieved || step.terminated {
                break;
            }
            let truth = env.obs().to_vec();
            let mut next = truth.clone();
            next[p.len..].iter_mut().for_each(|x| *x = f64::NAN);
            let poses = integrator.needs_kinematics().then(|| {
                fk.poses(&obs[p.angles.clone()], &mut pos0, &mut quat0);
                fk.poses(&truth[p.angles.clone()], &mut pos1, &mut quat1);
            });
            let view = poses.map(|_| {
                (BodyPoses { positions: &pos0, orientations: &quat0 }, BodyPoses { positions: &pos1, orientations: &quat1 })
            });
            integrator.advance(&p, StepTiming::new(b.control_dt(), b.substeps()), &obs, &mut next, view);
            // One step's error, not accumulated: each step starts from the truth.
            for g in full.groups().iter().filter(|g| g.offset >= p.len) {
                let (a, t) = (&next[g.offset..g.offset + g.len], &truth[g.offset..g.offset + g.len]);
                assert!(a.iter().all(|x| x.is_finite()), "{}: not written", g.name);
                let diff = |sign: f64| a.iter().zip(t).map(|(x, y)| (x - sign * y).abs()).fold(0.0, f64::max);
                // A quaternion and its negative are one rotation.
                let e = if g.name == "relative_body_orientations" {
                    a.chunks(4).zip(t.chunks(4)).map(|(x, y)| {
                        let d = |sign: f64| x.iter().zip(y).map(|(u, v)| (u - sign * v).abs()).fold(0.0, f64::max);
                        d(1.0).min(d(-1.0))
                    }).fold(0.0, f64::max)
                } else {
                    diff(1.0)
                };
                worst = worst.max(e);
            }
            for (i, (a, t)) in next.iter().zip(&truth).enumerate().skip(p.len) {
                sum += (a - t).abs().min((a + t).abs());
                change += (obs[i] - t).abs();
                count += 1.0;
            }
        }
    }
    (worst, sum / count, change / count)
}

/// The closed form leaves a small fraction of a step's change unexplained:
/// it sees the velocities at the two ends of a step only (contacts change
/// them within it), so it is exact only in the limit of small steps.
fn assert_integrates(body: BodyKind, task: TaskKind) {
    let (worst, mean, change) = closed_form_error(body, task, 40);
    eprintln!("{body:?} {task:?}: largest one-step error {worst:.2e}, mean {mean:.2e}, mean change {change:.2e}");
    assert!(mean < 0.1 * change, "{body:?} {task:?}: mean one-step error {mean:.2e} against a mean change of {change:.2e}");
    assert!(worst < 0.03, "{body:?} {task:?}: largest one-step error {worst:.2e}");
}

#[test]
fn walking_target_direction_follows_the_integrated_rotation() {
    assert_integrates(BodyKind::Ant, TaskKind::WalkForward);
    assert_integrates(BodyKind::Op3, TaskKind::WalkBackward);
}

#[test]
fn gttp_relative_poses_follow_the_integrated_motion_and_kinematics() {
    assert_integrates(BodyKind::Ant, TaskKind::Gttp);
    assert_integrates(BodyKind::Op3, TaskKind::Gttp);
}

#[test]
fn exact_kinematics_puts_the_root_pose_of_an_env_state_at_the_origin() {
    // The bodies' poses relative to the root, as the simulator has them
    // mid-episode, equal the kinematics of the joint angles alone.
    let mut env = env(BodyKind::Ant, TaskKind::WalkForward);
    env.reset(3);
    for _ in 0..10 {
        env.step(&[0.5, -0.5, 0.3, 0.1, -0.2, 0.4, 0.0, 0.6]);
    }
    let b = env.body().clone();
    let data = env.data();
    let r = b.root_rotation(data);
    let root = &data.qpos()[0..3];
    let angles: Vec<f64> = b.joint_qpos().iter().map(|&a| data.qpos()[a]).collect();
    let n = b.observed_bodies().len();
    let (mut pos, mut quat) = (vec![0.0; 3 * n], vec![0.0; 4 * n]);
    ExactKinematics::new(b.clone()).poses(&angles, &mut pos, &mut quat);
    for (k, &body) in b.observed_bodies().iter().enumerate() {
        let rel = mbrl_amortize::geometry::to_body_frame(&r, &mbrl_amortize::geometry::sub(&data.xpos()[body], root));
        for i in 0..3 {
            assert!((rel[i] - pos[3 * k + i]).abs() < 1e-9, "body {body}: {rel:?} vs {:?}", &pos[3 * k..3 * k + 3]);
        }
    }
}

#[test]
fn the_kinematics_network_gives_unit_quaternions() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let net = KinematicsNet::new(8, 12, &[32, 32], &mut rng).unwrap();
    let angles: Vec<f32> = (0..5 * 8).map(|_| rng.random_range(-1.5f32..1.5)).collect();
    let angles = candle_core::Tensor::from_vec(angles, (5, 8), &mbrl_amortize::nets::DEVICE).unwrap();
    let (pos, quat) = net.forward(&angles).unwrap();
    assert_eq!(pos.dims(), &[5, 36]);
    let q = quat.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    for body in q.chunks(4) {
        let norm: f32 = body.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5, "{body:?}");
    }
}


/// Random-action Ant episodes: proprioception rows (steps + 1 each) and actions.
fn random_episodes(n: usize, steps: usize, seed: u64) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut env = env(BodyKind::Ant, TaskKind::WalkForward);
    let (p, a) = (env.body().proprio_layout().len(), env.body().action_len());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|k| {
            let mut states = env.reset(seed + k as u64)[..p].to_vec();
            let mut actions = vec![];
            // Smoothly varying actions, as a policy's are.
            let mut act: Vec<f64> = vec![0.0; a];
            for _ in 0..steps {
                act.iter_mut().for_each(|x| *x = (0.8 * *x + 0.4 * rng.random_range(-1.0..1.0f64)).clamp(-1.0, 1.0));
                env.step(&act);
                actions.extend_from_slice(&act);
                states.extend_from_slice(&env.obs()[..p]);
            }
            (states, actions)
        })
        .collect()
}

/// A dynamics model trained for a few hundred steps on simulator data
/// predicts held-out 10-step open loops better than one that predicts no
/// change, and its loss falls.
#[test]
fn a_briefly_trained_model_beats_holding_still_on_held_out_data() {
    use mbrl_amortize::learning::{ModelBatch, ModelConfig, ModelLearner};
    use mbrl_amortize::models::learned::{DynamicsLayout, DynamicsNet, Scales};
    let body = BodyKind::Ant.load().unwrap();
    let layout = DynamicsLayout::of(body.as_ref());
    let (p, a, t) = (layout.proprio_len, layout.action_len, 10);
    let train = random_episodes(12, 100, 1);
    let test = random_episodes(3, 100, 1000);
    let pairs = train.iter().flat_map(|(s, _)| (0..100).map(move |i| (&s[i * p..(i + 1) * p], &s[(i + 1) * p..(i + 2) * p])));
    let scales = Scales::fit(&layout, pairs);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let config = ModelConfig { hidden: vec![64, 64], kinematics_hidden: vec![], learning_rate: 1e-3, batch: 16, sequence: t, ..ModelConfig::default() };
    let net = DynamicsNet::new(layout.clone(), &config.hidden, scales.clone(), &mut rng).unwrap();
    let mut learner = ModelLearner::new(net, None, &config).unwrap();
    let windows = |eps: &[(Vec<f64>, Vec<f64>)]| -> Vec<(usize, usize)> { (0..eps.len()).flat_map(|e| (0..=100 - (t - 1)).step_by(3).map(move |s| (e, s))).collect() };
    let (train_windows, test_windows) = (windows(&train), windows(&test));
    let batch_of = |eps: &'static [(Vec<f64>, Vec<f64>)], picks: &[(usize, usize)]| ModelBatch {
        states: picks.iter().map(|&(e, s)| &eps[e].0[s * p..(s + t) * p]).collect(),
        actions: picks.iter().map(|&(e, s)| &eps[e].1[s * a..(s + t - 1) * a]).collect(),
        steps: t,
    };
    let train: &'static [(Vec<f64>, Vec<f64>)] = Box::leak(train.into_boxed_slice());
    let test: &'static [(Vec<f64>, Vec<f64>)] = Box::leak(test.into_boxed_slice());
    let mut first = None;
    let mut last = 0.0;
    for _ in 0..300 {
        let picks: Vec<(usize, usize)> = (0..16).map(|_| train_windows[rng.random_range(0..train_windows.len())]).collect();
        last = learner.step(&batch_of(train, &picks)).unwrap().dynamics_loss;
        first.get_or_insert(last);
    }
    let first = first.unwrap();
    assert!(last < 0.7 * first, "the multi-step loss did not fall: {first} -> {last}");
    // Held out: the learned model's loss against holding the first state still.
    let (net, _) = learner.into_nets();
    let held = batch_of(test, &test_windows);
    let col = |t_: usize, len: usize, rows: &[&[f64]]| {
        let flat: Vec<f64> = rows.iter().flat_map(|r| r[t_ * len..(t_ + 1) * len].iter().copied()).collect();
        mbrl_amortize::nets::rows_to_tensor(&flat, len).unwrap()
    };
    let states: Vec<_> = (0..t).map(|i| col(i, p, &held.states)).collect();
    let actions: Vec<_> = (0..t - 1).map(|i| col(i, a, &held.actions)).collect();
    let learned = net.multi_step_loss(&states, &actions).unwrap().to_scalar::<f32>().unwrap();
    let std = candle_core::Tensor::from_vec(scales.std.iter().map(|&x| x as f32).collect::<Vec<f32>>(), (1, p), &mbrl_amortize::nets::DEVICE).unwrap();
    let still: f32 = states[1..]
        .iter()
        .map(|s| (s - &states[0]).unwrap().broadcast_div(&std).unwrap().sqr().unwrap().mean_all().unwrap().to_scalar::<f32>().unwrap())
        .sum::<f32>()
        / (t - 1) as f32;
    assert!(learned < 0.8 * still, "held-out 10-step error: learned {learned} vs holding still {still}");
}

#[test]
fn suite_root_height_follows_the_integrated_motion() {
    assert_integrates(BodyKind::Walker, TaskKind::Walk);
    assert_integrates(BodyKind::Humanoid, TaskKind::Walk);
}
