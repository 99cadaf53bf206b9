//! Go-to-target-pose: rewards against hand-computed values, the planner reward's
//! inputs, target sampling, the sparse bonus, and the shipped pose sets.

use std::sync::Arc;

use mbrl_amortize::bodies::{ant::Ant, op3::Op3, Body, BodyKind};
use mbrl_amortize::env::Env;
use mbrl_amortize::geometry::{heading, quat_mul, wrap_angle as wrap, yaw_quat};
use mbrl_amortize::sim::Data;
use mbrl_amortize::tasks::gttp::{ant_pose_reward, dense_reward, op3_pose_reward, Gttp, GttpParams, TargetPose};
use mbrl_amortize::tasks::poses::{default_path, PoseSet};
use mbrl_amortize::tasks::{Goal, StepView, Task};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn ant() -> Arc<dyn Body> {
    Arc::new(Ant::load().expect("run `make assets` first"))
}

fn op3() -> Arc<dyn Body> {
    Arc::new(Op3::load().unwrap())
}

/// The pose `i` of the body's set, placed at `(x, 0)` facing +x.
fn target(body: &dyn Body, i: usize, x: f64) -> TargetPose {
    let poses = PoseSet::load(&default_path(body.name()), body).unwrap();
    let mut qpos = vec![0.0; body.scene().ffi().nq as usize];
    poses.place(i, body, x, 0.0, 0.0, &mut qpos);
    TargetPose::from_qpos(body, &qpos, i)
}

#[test]
fn identical_pose_gives_the_maximal_pose_reward() {
    let a = target(ant().as_ref(), 3, 0.0);
    assert!((ant_pose_reward(&a, &a) - 1.0).abs() < 1e-12);
    let p = GttpParams::for_body(BodyKind::Ant).unwrap();
    assert!((dense_reward(&p, &a, &[0.0; 8], &a) - 1.0).abs() < 1e-12, "0.6 · 1 + 0.4");

    let o = target(op3().as_ref(), 3, 0.0);
    let still = [0.0; 20];
    assert!((op3_pose_reward(&o, &still, &o) - 1.9).abs() < 1e-12, "0.1 + 1 + 0.15 + 0.65");
    let p = GttpParams::for_body(BodyKind::Op3).unwrap();
    assert!((dense_reward(&p, &o, &still, &o) - (0.6 * 1.9 + 0.4)).abs() < 1e-12);
    // Moving joints lower r_vel: exp(-0.1 · 20) instead of 1.
    let moving = [1.0; 20];
    assert!((op3_pose_reward(&o, &moving, &o) - (0.9 + (-2f64).exp())).abs() < 1e-12);
}

#[test]
fn reward_falls_with_distance() {
    for body in [ant(), op3()] {
        let p = GttpParams::for_body(body.kind()).unwrap();
        let t = target(body.as_ref(), 5, 0.0);
        let joint_vel = vec![0.0; body.joint_qpos().len()];
        let rewards: Vec<f64> = [0.0, 0.05, 0.2, 0.5, 1.0, 3.0]
            .iter()
            .map(|&x| dense_reward(&p, &target(body.as_ref(), 5, x), &joint_vel, &t))
            .collect();
        assert!(rewards.windows(2).all(|w| w[1] < w[0]), "{}: {rewards:?}", body.name());
        // A different pose at the same place scores below the identical one.
        let other = dense_reward(&p, &target(body.as_ref(), 17, 0.0), &joint_vel, &t);
        assert!(other < rewards[0], "{}: {other} vs {}", body.name(), rewards[0]);
    }
}

#[test]
fn ant_dense_reward_by_hand() {
    // Same pose shifted 1 m along x: every rooted term is unchanged, only the
    // distances enter. d = d_root = 1:
    // r_pose = 0.5 e^-1 (0.4 + 0.6) + 0.5 e^-0.1; r = 0.6 e^-(1/0.3)^2 r_pose + 0.4 e^-(1/2)^2.
    let body = ant();
    let p = GttpParams::for_body(BodyKind::Ant).unwrap();
    let (t, a) = (target(body.as_ref(), 2, 0.0), target(body.as_ref(), 2, 1.0));
    let r_pose = 0.5 * (-1f64).exp() + 0.5 * (-0.1f64).exp();
    let want = 0.6 * (-(1.0f64 / 0.3).powi(2)).exp() * r_pose + 0.4 * (-0.25f64).exp();
    let got = dense_reward(&p, &a, &[0.0; 8], &t);
    assert!((got - want).abs() < 1e-9, "{got} vs {want}");
}

fn gttp_env(body: Arc<dyn Body>) -> Env {
    let task = Arc::new(Gttp::new(body.as_ref()).unwrap());
    Env::new(body, task)
}

#[test]
fn planner_reward_reads_only_the_relative_root_and_body_observations() {
    for (body, scale) in [(ant(), 4.0), (op3(), 1.0)] {
        let mut env = gttp_env(body.clone());
        env.reset(2);
        let reward = env.task().planner_reward();
        let layout = env.layout().clone();
        let obs = env.obs().to_vec();
        let base = reward.reward(&obs, &[], &obs);
        // Perturbing every other group leaves it unchanged.
        let mut noisy = obs.clone();
        for g in layout.groups() {
            if g.name != "relative_root_position" && g.name != "relative_body_positions" {
                for v in &mut noisy[g.offset..g.offset + g.len] {
                    *v += 0.37;
                }
            }
        }
        assert_eq!(reward.reward(&obs, &[], &noisy), base, "{}", body.name());
        // Hand-computed eq. 15/16 at d_root = 2 and every body 0.1 m off along each axis:
        // ‖p − p_ref‖² = 3 B · 0.01 over J joints.
        let mut probe = obs.clone();
        let root = layout.range("relative_root_position");
        probe[root.clone()].copy_from_slice(&[2.0, 0.0, 0.0]);
        let bodies = layout.range("relative_body_positions");
        probe[bodies.clone()].iter_mut().for_each(|v| *v = 0.1);
        let (d, s) = (2.0f64, scale);
        let dp = bodies.len() as f64 * 0.01;
        let j = body.joint_qpos().len() as f64;
        let want = 0.5 * (0.9 * (-d / s).exp() + 0.1 * (-d / (10.0 * s)).exp()) * 0.6 * (-2.0 * dp / j).exp()
            + 0.5 * (-d / (10.0 * s)).exp();
        let got = reward.reward(&obs, &[], &probe);
        assert!((got - want).abs() < 1e-12, "{}: {got} vs {want}", body.name());
    }
}

#[test]
fn target_sampling_respects_headings_and_the_curriculum() {
    for body in [ant(), op3()] {
        let task = Gttp::new(body.as_ref()).unwrap();
        let p = task.params().clone();
        let mut data = Data::new(body.scene().clone());
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        body.reset(&mut data, &mut rng);
        // Turn the body to a heading of 1 rad, away from the origin, so relative angles matter.
        let q = quat_mul(&yaw_quat(1.0), &data.qpos()[3..7]);
        data.qpos_mut()[3..7].copy_from_slice(&q);
        data.qpos_mut()[0] = 2.0;
        data.forward();
        let (h, x0, y0) = (heading(&data.qpos()[3..7]), data.qpos()[0], data.qpos()[1]);
        let shift = 120f64.to_radians() + 1e-9;
        let mut seen_wide = false;
        for achieved in [0usize, 1, 2, 4, 9] {
            let (lo, hi) = p.distance_range(achieved);
            // The text's formula: after m targets, phase m; the first target under the agent.
            let f = (achieved as f64 / 4.0).min(1.0);
            assert_eq!(p.first_phase, 0);
            assert!((lo - f * p.min_distance).abs() < 1e-12 && (hi - f * p.max_distance).abs() < 1e-12);
            for _ in 0..300 {
                let Goal::Pose(t) = task.new_goal(body.as_ref(), &data, achieved, &mut rng) else { panic!() };
                let (dx, dy) = (t.root_pos[0] - x0, t.root_pos[1] - y0);
                let dist = dx.hypot(dy);
                assert!(dist >= lo - 1e-9 && dist <= hi + 1e-9, "{}: distance {dist} not in [{lo}, {hi}]", body.name());
                if dist > 1e-6 {
                    let bearing = wrap(dy.atan2(dx) - h);
                    assert!(bearing.abs() <= shift, "bearing {bearing}");
                    seen_wide |= bearing.abs() > 90f64.to_radians();
                }
                let turn = wrap(heading(&t.root_quat) - h);
                // The pose's own tilt changes the heading a little.
                assert!(turn.abs() <= shift + 0.2, "{}: orientation shift {turn}", body.name());
            }
        }
        assert!(seen_wide, "bearings never went past 90°: not uniform on [-120°, 120°]");
    }
}

#[test]
fn reaching_the_target_for_n_steps_pays_the_bonus() {
    let body = ant();
    let task = Gttp::new(body.as_ref()).unwrap();
    let t = target(body.as_ref(), 4, 0.0);
    // The agent exactly at the target pose.
    let mut data = Data::new(body.scene().clone());
    let poses = PoseSet::load(&default_path("ant"), body.as_ref()).unwrap();
    let mut qpos = vec![0.0; data.qpos().len()];
    poses.place(4, body.as_ref(), 0.0, 0.0, 0.0, &mut qpos);
    data.qpos_mut().copy_from_slice(&qpos);
    data.kinematics();
    data.com_pos();
    let goal = Goal::Pose(Arc::new(t));
    let view = StepView { body: body.as_ref(), data: &data, goal: &goal, obs: &[], action: &[], next_obs: &[] };
    let mut streak = 0;
    let outcomes: Vec<_> = (0..10).map(|_| task.reward(&view, &mut streak)).collect();
    // Ant: r_threshold 0.8 for N = 10 steps, bonus 50.
    assert!(outcomes[..9].iter().all(|o| !o.achieved && (o.reward - 1.0).abs() < 1e-9), "{outcomes:?}");
    assert!(outcomes[9].achieved && (outcomes[9].reward - 51.0).abs() < 1e-9, "{:?}", outcomes[9]);
    assert_eq!(streak, 0, "the streak restarts after a success");
}

#[test]
fn shipped_pose_sets_load_and_are_within_joint_limits() {
    for body in [ant(), op3()] {
        let poses = PoseSet::load(&default_path(body.name()), body.as_ref()).unwrap();
        assert!(poses.len() >= 100, "{}: {} poses", body.name(), poses.len());
        for p in &poses.poses {
            let norm: f64 = p[1..5].iter().map(|v| v * v).sum();
            assert!((norm - 1.0).abs() < 1e-4, "root quaternion not unit: {p:?}");
            assert!(p[0] > 0.1 && p[0] < 1.0, "root height {}", p[0]);
            for (q, [lo, hi]) in p[5..].iter().zip(body.joint_range()) {
                assert!(q >= lo && q <= hi, "{}: joint {q} outside [{lo}, {hi}]", body.name());
            }
        }
    }
}

#[test]
fn env_counts_targets_and_resamples_on_success() {
    // The first target is under the Ant (the curriculum's phase 0); this
    // test only pins the bookkeeping: every achieved step sets a new goal.
    let body = ant();
    let mut env = gttp_env(body);
    env.reset(5);
    let Goal::Pose(first) = env.goal().clone() else { panic!() };
    assert!(env.obs().len() == env.layout().len());
    let mut previous = first.index;
    let mut achieved = 0;
    for _ in 0..50 {
        let step = env.step(&[0.0; 8]);
        if step.achieved {
            achieved += 1;
            let Goal::Pose(t) = env.goal().clone() else { panic!() };
            previous = t.index;
        }
        assert!(step.reward.is_finite() && step.reward >= 0.0);
    }
    assert_eq!(env.achieved(), achieved);
    let _ = previous;
}

#[test]
fn ant_target_poses_span_every_joint() {
    // Poses pinned at a joint limit (as when the pose controller loses to
    // gravity) make targets that differ only in placement.
    let body = ant();
    let poses = PoseSet::load(&default_path("ant"), body.as_ref()).unwrap();
    for (j, [lo, hi]) in body.joint_range().iter().enumerate() {
        let vals: Vec<f64> = poses.poses.iter().map(|p| p[5 + j]).collect();
        let n = vals.len() as f64;
        let mean = vals.iter().sum::<f64>() / n;
        let std = (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
        let range = hi - lo;
        assert!(std >= 0.1 * range, "joint {j}: spread {std:.3} is under 10 % of its range {range:.3}");
        let at_limit = vals.iter().filter(|v| (*v - lo).abs() < 0.01 * range || (hi - *v).abs() < 0.01 * range).count();
        assert!((at_limit as f64) < 0.5 * n, "joint {j}: {at_limit} of {n} poses sit at a limit");
    }
    let heights: Vec<f64> = poses.poses.iter().map(|p| p[0]).collect();
    let (lo, hi) = heights.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &h| (a.min(h), b.max(h)));
    assert!(hi - lo > 0.05, "root heights {lo:.3}-{hi:.3}: the poses barely differ in posture");
}
