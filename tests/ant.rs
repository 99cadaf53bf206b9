//! The Ant environment: observation sizes, exact save/restore, walking rewards,
//! and the ground-truth model agreeing with the environment.

use std::sync::Arc;

use mbrl_amortize::bodies::{ant::Ant, Body};
use mbrl_amortize::env::Env;
use mbrl_amortize::models::{GroundTruth, Model, RootView};
use mbrl_amortize::tasks::TaskKind;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn env(task: TaskKind) -> Env {
    let body: Arc<dyn Body> = Arc::new(Ant::load().expect("run `make assets` first"));
    let task = task.make(body.as_ref()).unwrap();
    Env::new(body, task)
}

fn random_actions(n: usize, seed: u64) -> Vec<[f64; 8]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0))).collect()
}

#[test]
fn observation_groups_and_sizes() {
    let e = env(TaskKind::WalkForward);
    let proprio = e.body().proprio_layout();
    assert_eq!(proprio.len(), 37, "the paper's Ant proprioception is 37-d");
    assert_eq!(
        proprio.names(),
        ["joint_angles", "joint_velocities", "linear_velocity", "angular_velocity", "end_effectors", "world_z_axis"]
    );
    assert_eq!(e.layout().len(), 40, "walking adds the 3-d target direction");
    assert_eq!(e.body().action_len(), 8);
    assert!((e.body().control_dt() - 0.02).abs() < 1e-12);
}

#[test]
fn standing_observation_is_sensible() {
    let mut e = env(TaskKind::WalkForward);
    e.reset(0);
    for _ in 0..50 {
        e.step(&[0.0; 8]);
    }
    let obs = e.obs().to_vec();
    let z = &obs[e.layout().range("world_z_axis")];
    assert!(z[2] > 0.95, "upright Ant sees world z nearly along its own z: {z:?}");
    let target = &obs[e.layout().range("target_direction")];
    assert!(target[0] > 0.9, "forward is ahead at the start: {target:?}");
    let feet = &obs[e.layout().range("end_effectors")];
    for foot in feet.chunks(3) {
        let reach = (foot[0] * foot[0] + foot[1] * foot[1]).sqrt();
        // dm_control's feet: the foot bodies (ankle joints), hip (0.28) + leg
        // (0.28) out along the diagonal, level with the torso centre.
        assert!((reach - 0.566).abs() < 0.05 && foot[2].abs() < 0.1, "foot at {foot:?}");
    }
}

#[test]
fn restoring_a_state_reproduces_the_trajectory_bit_for_bit() {
    let mut e = env(TaskKind::WalkForward);
    e.reset(1);
    for a in random_actions(20, 2) {
        e.step(&a);
    }
    let mut saved = vec![0.0; e.state_len()];
    e.save_state(&mut saved);
    let obs_at_save = e.obs().to_vec();
    let actions = random_actions(40, 3);
    let first: Vec<(f64, Vec<f64>)> = actions.iter().map(|a| (e.step(a).reward, e.obs().to_vec())).collect();
    e.restore_state(&saved);
    assert_eq!(e.obs(), &obs_at_save[..]);
    let second: Vec<(f64, Vec<f64>)> = actions.iter().map(|a| (e.step(a).reward, e.obs().to_vec())).collect();
    assert_eq!(first, second, "a restored state must step exactly like the original");
}

#[test]
fn moving_forward_is_rewarded_forward_and_penalised_backward() {
    // Push the Ant along +x: velocity along the corridor is the reward.
    for (task, sign) in [(TaskKind::WalkForward, 1.0), (TaskKind::WalkBackward, -1.0)] {
        let mut e = env(task);
        e.reset(4);
        let mut state = vec![0.0; e.state_len()];
        e.save_state(&mut state);
        // Integration state layout: time, qpos (nq = 15), qvel; qvel[0] is world x velocity.
        state[1 + 15] = 1.5;
        e.restore_state(&state);
        let total: f64 = (0..10).map(|_| e.step(&[0.0; 8]).reward).sum();
        assert!(sign * total > 1.0, "{task:?}: return {total} for a forward push");
    }
}

#[test]
fn ground_truth_model_steps_like_the_environment() {
    let mut e = env(TaskKind::WalkBackward);
    e.reset(9);
    let mut model = GroundTruth::new(e.body().clone(), e.task().clone(), 3);
    let actions = random_actions(5, 10);
    let mut root = vec![];
    model.root_state(&RootView::of_env(&e, &mut vec![]), &mut root);
    // Five copies of the root state, each stepped with its own action, in one batch.
    let mut states: Vec<f64> = (0..5).flat_map(|_| root.clone()).collect();
    let flat: Vec<f64> = actions.iter().flatten().copied().collect();
    let mut next_obs = vec![0.0; 5 * model.obs_len()];
    model.step(&mut states, &flat, &mut next_obs);
    for (i, a) in actions.iter().enumerate() {
        e.restore_state(&root);
        e.step(a);
        assert_eq!(&next_obs[i * model.obs_len()..(i + 1) * model.obs_len()], e.obs(), "particle {i}");
    }
    // The same batch with a different worker count gives identical states.
    let mut model1 = GroundTruth::new(e.body().clone(), e.task().clone(), 1);
    let mut states1: Vec<f64> = (0..5).flat_map(|_| root.clone()).collect();
    let mut next_obs1 = next_obs.clone();
    model1.step(&mut states1, &flat, &mut next_obs1);
    assert_eq!(states, states1);
    assert_eq!(next_obs, next_obs1);
}

/// Delegates every method but `rollout` to the ground truth, so that the
/// trait's default rollout (one batched step per time step) runs.
struct Stepwise(GroundTruth);

impl Model for Stepwise {
    fn root_state(&mut self, root: &RootView<'_>, out: &mut Vec<f64>) {
        self.0.root_state(root, out)
    }
    fn state_len(&self) -> usize {
        self.0.state_len()
    }
    fn obs_len(&self) -> usize {
        self.0.obs_len()
    }
    fn action_len(&self) -> usize {
        self.0.action_len()
    }
    fn terminal(&self, state: &[f64]) -> bool {
        self.0.terminal(state)
    }
    fn observe(&mut self, states: &[f64], obs: &mut [f64]) {
        self.0.observe(states, obs)
    }
    fn step(&mut self, states: &mut [f64], actions: &[f64], next_obs: &mut [f64]) -> u64 {
        self.0.step(states, actions, next_obs)
    }
}

/// The ground truth's whole-horizon rollout (each particle stepped through
/// the horizon on one thread, each step's first half computed with the
/// previous observation) gives bit for bit the returns, states,
/// observations and warnings of stepping every particle one step at a
/// time: with fall termination on (the OP3 falls) and off, on a suite body
/// (its observation computes more physics), and from a state so fast that
/// it diverges within the horizon (MuJoCo resets it mid-rollout).
#[test]
fn whole_horizon_rollout_equals_stepping_one_step_at_a_time() {
    use mbrl_amortize::bodies::BodyKind;
    for (kind, task, fall, diverge) in [
        (BodyKind::Ant, TaskKind::WalkForward, false, false),
        (BodyKind::Op3, TaskKind::WalkForward, true, false),
        (BodyKind::Walker, TaskKind::Walk, false, false),
        (BodyKind::Ant, TaskKind::WalkForward, false, true),
    ] {
        let body = kind.load().unwrap();
        let task = task.make(body.as_ref()).unwrap();
        let mut e = Env::new(body.clone(), task.clone());
        e.reset(2);
        if diverge {
            // High above the floor, flying along x at 9e9 m/s from just
            // short of MuJoCo's bad-value bound (1e10), which its position
            // crosses at the end of the second control step (8 substeps of
            // 4.5e7 m): MuJoCo resets it when the third begins.
            let mut state = vec![0.0; e.state_len()];
            e.save_state(&mut state);
            let (nq, dx) = (body.scene().ffi().nq as usize, 9e9 * body.scene().opt().timestep);
            state[1] = 1e10 - 8.0 * dx + 1e6;
            state[3] = 100.0;
            state[1 + nq] = 9e9;
            e.restore_state(&state);
        }
        let (s, h, al) = (37, 12, body.action_len());
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let plans: Vec<f64> = (0..s * h * al).map(|_| rng.random_range(-1.0..1.0)).collect();
        let reward = task.planner_reward();
        let mut physics = vec![];
        let run = |model: &mut dyn Model| {
            let mut root = vec![];
            model.root_state(&RootView::of_env(&e, &mut physics.clone()), &mut root);
            let mut states: Vec<f64> = root.iter().copied().cycle().take(s * root.len()).collect();
            let mut obs: Vec<f64> = e.obs().iter().copied().cycle().take(s * e.obs().len()).collect();
            let mut returns = vec![0.0; s];
            let warnings = model.rollout(&mut states, &mut obs, &plans, h, reward.as_ref(), &mut returns);
            (returns, states, obs, warnings)
        };
        let mut whole = GroundTruth::new(body.clone(), task.clone(), 5).with_fall_termination(fall);
        let mut stepwise = Stepwise(GroundTruth::new(body.clone(), task.clone(), 3).with_fall_termination(fall));
        let (a, b) = (run(&mut whole), run(&mut stepwise));
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.0), bits(&b.0), "{kind:?}: returns");
        assert_eq!(bits(&a.1), bits(&b.1), "{kind:?}: states");
        assert_eq!(bits(&a.2), bits(&b.2), "{kind:?}: observations");
        assert_eq!(a.3, b.3, "{kind:?}: warnings");
        assert!(a.0.iter().any(|r| *r != 0.0));
        let want = if diverge { s as u64 } else { 0 };
        assert_eq!(a.3, want, "{kind:?}: every particle of the diverging start is reset once, and no other warns");
        if fall {
            assert!(a.1.chunks(whole.state_len()).any(|st| whole.terminal(st)), "some OP3 particle fell: the terminal path ran");
        }
        physics.clear();
    }
}
