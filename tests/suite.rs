//! The DM Control Suite's walker and humanoid: observation sizes, the
//! suite's initial states, the planners' reward read off the observation
//! agreeing with the suite's reward read off the physics, and the ground
//! truth model agreeing with the environment.

mod common;

use mbrl_amortize::bodies::BodyKind;
use mbrl_amortize::env::Env;
use mbrl_amortize::learning::LearnerMetric;
use mbrl_amortize::models::{GroundTruth, Model, RootView};
use mbrl_amortize::tasks::TaskKind;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn env(body: BodyKind, task: TaskKind) -> Env {
    let body = body.load().expect("run `make assets` first");
    let task = task.make(body.as_ref()).unwrap();
    Env::new(body, task)
}

#[test]
fn observation_groups_and_sizes() {
    for (body, joints, ends, substeps) in [(BodyKind::Walker, 6, 2, 10), (BodyKind::Humanoid, 21, 4, 5)] {
        let e = env(body, TaskKind::Walk);
        let proprio = e.body().proprio_layout();
        assert_eq!(
            proprio.names(),
            ["joint_angles", "joint_velocities", "linear_velocity", "angular_velocity", "end_effectors", "world_z_axis", "com_velocity"]
        );
        assert_eq!(proprio.len(), 2 * joints + 3 + 3 + 3 * ends + 3 + 3, "{body:?}");
        assert_eq!(e.layout().names().last(), Some(&"root_height"));
        assert_eq!(e.body().action_len(), joints);
        assert_eq!(e.body().substeps(), substeps);
        assert!((e.body().control_dt() - 0.025).abs() < 1e-12, "the suite's control step");
    }
}

#[test]
fn tasks_are_refused_on_bodies_that_lack_them() {
    let walker = BodyKind::Walker.load().unwrap();
    let humanoid = BodyKind::Humanoid.load().unwrap();
    let ant = BodyKind::Ant.load().unwrap();
    for (task, body) in [(TaskKind::Gttp, &walker), (TaskKind::WalkForward, &walker), (TaskKind::Stand, &humanoid), (TaskKind::Walk, &ant)] {
        let err = task.make(body.as_ref()).err().unwrap_or_else(|| panic!("{task:?} on {} should be refused", body.name()));
        assert!(err.to_string().contains(task.name()), "{err}");
    }
    // A task left out on purpose says why, beside what the body has.
    let err = TaskKind::Stand.make(humanoid.as_ref()).err().unwrap().to_string();
    assert!(err.contains("it has: walk, run") && err.contains("egocentric"), "{err}");
    assert!(TaskKind::Stand.make(walker.as_ref()).is_ok());
    assert!(TaskKind::Run.make(humanoid.as_ref()).is_ok());
}

/// The suite randomises every limited joint within its range and the
/// rotational ones fully; the humanoid starts touching nothing.
#[test]
fn initial_states_are_the_suites() {
    let mut heights = vec![];
    for seed in 0..10 {
        let mut e = env(BodyKind::Humanoid, TaskKind::Walk);
        e.reset(seed);
        assert_eq!(e.data().ffi().ncon, 0, "seed {seed}: the humanoid starts touching nothing");
        let z = &e.obs()[e.layout().range("world_z_axis")];
        heights.push(z[2]);
        let b = e.body().clone();
        for (i, &a) in b.joint_qpos().iter().enumerate() {
            let [lo, hi] = b.joint_range()[i];
            assert!((lo..=hi).contains(&e.data().qpos()[a]));
        }
    }
    let spread = heights.iter().cloned().fold(f64::MIN, f64::max) - heights.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread > 0.5, "random orientations: the torso's zz spans {spread}");
    let mut e = env(BodyKind::Walker, TaskKind::Walk);
    let pitches: Vec<f64> = (0..10).map(|s| { e.reset(s); e.data().qpos()[2] }).collect();
    assert!(pitches.iter().any(|&p| p.abs() > 1.0), "the root hinge is uniform in [-π, π]: {pitches:?}");
}

/// Over random-action rollouts the planners' reward, read off the
/// observation, is the suite's, read off the physics.
#[test]
fn planner_reward_from_observations_is_the_suites_reward() {
    for (body, task) in [(BodyKind::Walker, TaskKind::Stand), (BodyKind::Walker, TaskKind::Walk), (BodyKind::Walker, TaskKind::Run), (BodyKind::Humanoid, TaskKind::Walk), (BodyKind::Humanoid, TaskKind::Run)] {
        let mut e = env(body, task);
        let reward = e.task().planner_reward();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (mut total, mut worst) = (0.0, 0.0f64);
        for episode in 0..2 {
            e.reset(episode);
            for _ in 0..150 {
                let obs = e.obs().to_vec();
                let action: Vec<f64> = (0..e.body().action_len()).map(|_| rng.random_range(-1.0..1.0)).collect();
                let step = e.step(&action);
                let r = reward.reward(&obs, &action, e.obs());
                assert!((0.0..=1.0).contains(&step.reward), "{body:?} {task:?}: the suite's rewards lie in [0, 1]: {}", step.reward);
                worst = worst.max((r - step.reward).abs());
                total += step.reward;
            }
        }
        assert!(worst < 1e-9, "{body:?} {task:?}: planner reward differs by {worst:e}");
        assert!(total > 0.0, "{body:?} {task:?}: some reward");
    }
}

/// The walker standing still at its initial height, upright, scores the
/// stand reward's maximum; lying on the floor it scores less.
#[test]
fn an_upright_walker_stands() {
    let mut e = env(BodyKind::Walker, TaskKind::Stand);
    e.reset(0);
    let mut state = vec![0.0; e.state_len()];
    e.save_state(&mut state);
    // Physics state: time, then qpos (rootz, rootx, rooty, joints), qvel, ...: upright at rest.
    let mut upright = state.clone();
    let nq = e.body().scene().ffi().nq as usize;
    upright[1..1 + nq].iter_mut().for_each(|x| *x = 0.0);
    e.restore_state(&upright);
    let r = e.task().planner_reward().reward(e.obs(), &[0.0; 6], e.obs());
    assert!((r - 1.0).abs() < 1e-9, "upright at 1.3 m: {r}");
    for _ in 0..200 {
        e.step(&[0.0; 6]);
    }
    let r = e.task().planner_reward().reward(e.obs(), &[0.0; 6], e.obs());
    assert!(r < 0.9, "unactuated, it collapses: {r}");
}

#[test]
fn ground_truth_model_matches_the_environment() {
    let mut e = env(BodyKind::Humanoid, TaskKind::Walk);
    e.reset(4);
    for _ in 0..20 {
        e.step(&[0.1; 21]);
    }
    let mut model = GroundTruth::new(e.body().clone(), e.task().clone(), 1);
    let mut state = vec![0.0; e.state_len()];
    e.save_state(&mut state);
    let mut s = vec![];
    model.root_state(&RootView { obs: e.obs(), physics: Some(&state), goal: e.goal() }, &mut s);
    let action = [0.3; 21];
    let mut next = vec![0.0; e.layout().len()];
    model.step(&mut s, &action, &mut next);
    e.step(&action);
    for (a, b) in next.iter().zip(e.obs()) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
}

/// Fig. 20's `small` planning jobs (walker and humanoid walking,
/// MPC+MPO+BC with value bootstrapping through a model learned alongside),
/// cut to their first two episodes with the learner starting after one: each
/// trains its model and plans through it on the suite's bodies. CI runs
/// this in place of the whole figure (docs/testing.md, "CI").
#[test]
fn fig20s_planning_jobs_learn_a_model_and_plan_through_it() {
    let path = std::path::Path::new("experiments/fig20.yaml");
    let entry = mbrl_amortize::catalogue::Entry::load(path).unwrap();
    let jobs: Vec<_> = entry.plan("small").unwrap().jobs.training().unwrap().iter().cloned().filter(|j| j.p_plan > 0.0 && j.seed == 0).collect();
    let columns: Vec<_> = jobs.iter().map(|j| j.body).collect();
    assert_eq!(columns, [BodyKind::Walker, BodyKind::Humanoid], "one planning job per column at seed 0");
    let dir = common::tempdir().unwrap();
    for mut job in jobs {
        assert!(job.planning.as_ref().is_some_and(|p| p.value_bootstrap), "Fig. 20 bootstraps with the critic");
        job.length.env_steps = 500;
        job.length.eval_every = 250;
        job.length.checkpoint_every = 500;
        job.learner.min_replay_steps = 250;
        let store = mbrl_amortize::results::Store::new(dir.path(), &job.entry);
        let run = mbrl_amortize::runner::train::train(&job, &store, None).unwrap();
        assert!(run.complete, "{:?}", job.body);
        let last = run.curve.last().unwrap();
        assert_eq!(last.env_steps, 500);
        let planned = last.planned_fraction.unwrap_or(0.0);
        assert!(planned > 0.1, "{:?}: the actor plans once the model exists: {planned}", job.body);
        assert!(last.model_loss.is_some_and(f64::is_finite), "{:?}: the model trains", job.body);
        assert!(last.learner.get(LearnerMetric::CriticLoss).is_some_and(f64::is_finite) && last.proposal_return.is_finite(), "{:?}", job.body);
    }
}
