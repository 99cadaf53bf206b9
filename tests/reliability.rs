//! Reliability: replay that cannot panic on episodes shorter than a
//! sequence, two runners on one entry, and results of several builds.

mod common;

use std::path::Path;
use std::process::Command;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::results::Store;
use mbrl_amortize::runner::train::checkpoint_dir;
use mbrl_amortize::runner::INJECT_FALL_VAR;

fn mbrl(results: &Path, args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_mbrl"));
    cmd.arg("--results").arg(results).args(args);
    cmd
}

/// An OP3 run that plans through a learned model: 250 env steps, which the
/// injected falls cut into 50 episodes of 5 steps, half a replay sequence each.
const SHORT_EPISODES: &str = r#"
entry: short_episodes
title: OP3 episodes that end within five steps
kind: learning
needs: [learning, planning_actor]
columns:
  - {id: op3_walk_forward, label: OP3 fwd, body: op3, task: walk_forward}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return]
  seeds: 1
  series:
    - {id: mpc_mpo_bc, label: MPC+MPO+BC, settings: {beta: 0.1, p_plan: 0.5, samples: 4}}
  budgets:
    tiny:
      description: 250 steps in 5-step episodes.
      seeds: 1
      env_steps: 250
      episode_length: 20
      eval_every: 250
      eval_episodes: 1
      checkpoint_every: 250
      planner: {horizon: 2}
      learned_model: {hidden: [8], kinematics_hidden: [8]}
      learner:
        policy_hidden: [16]
        critic_hidden: [16]
        proposal_hidden: [16]
        batch: 4
        action_samples: 4
        min_replay_steps: 20
        replay_capacity: 1000
        actor_steps_per_learner_step: 2
"#;

#[test]
fn episodes_shorter_than_a_sequence_are_padded_and_learned_from() {
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("short.yaml");
    std::fs::write(&file, SHORT_EPISODES).unwrap();
    let results = dir.path().join("results");
    let out = mbrl(&results, &["run", file.to_str().unwrap(), "--budget", "tiny"]).env(INJECT_FALL_VAR, "5").output().unwrap();
    assert!(out.status.success(), "the run failed: {}", String::from_utf8_lossy(&out.stderr));
    let entry = Entry::parse(SHORT_EPISODES, &file).unwrap();
    let job = entry.plan("tiny").unwrap().jobs.training().unwrap()[0].clone();
    let store = Store::new(&results, &entry.id);
    let curve = store.load_curve(&job).unwrap();
    let last = curve.last().expect("a curve point");
    assert_eq!(last.episodes, 50, "every episode ended at its fifth step");
    // 230 steps past the warm-up at 2 actor steps per learner step.
    assert!(last.learner_steps >= 100, "the learner stepped {} times", last.learner_steps);
    assert!(last.critic_loss.is_some_and(f64::is_finite), "critic loss {:?}", last.critic_loss);
    let tensors = candle_core::safetensors::load(checkpoint_dir(&store, &job).join("tensors.safetensors"), &candle_core::Device::Cpu).unwrap();
    let field = |k: &str| -> Vec<f32> { tensors.get(&format!("replay.{k}")).unwrap_or_else(|| panic!("no replay.{k}")).to_vec1().unwrap() };
    let (mask, continues) = (field("mask"), field("continues"));
    let t = 10;
    assert_eq!(mask.len(), 50 * t, "one sequence per episode, none dropped");
    for (s, (m, c)) in mask.chunks(t).zip(continues.chunks(t)).enumerate() {
        assert_eq!(m, &[1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0], "sequence {s}'s mask");
        assert_eq!(c[4], 0.0, "sequence {s} keeps its terminal step");
    }
    // The model waits for a whole sequence, which such a run never has.
    assert!(!tensors.contains_key("model.steps"), "a model trained on padding");
}
