//! Reliability: replay that cannot panic on episodes shorter than a
//! sequence, two runners on one entry, and results of several builds.

mod common;

use std::path::Path;
use std::process::Command;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::learning::LearnerMetric;
use mbrl_amortize::results::Store;
use mbrl_amortize::runner::train::checkpoint_dir;
use mbrl_amortize::runner::INJECT_FALL_VAR;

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
    let out = common::mbrl(&results, &["run", file.to_str().unwrap(), "--budget", "tiny"]).env(INJECT_FALL_VAR, "5").output().unwrap();
    assert!(out.status.success(), "the run failed: {}", String::from_utf8_lossy(&out.stderr));
    let entry = Entry::parse(SHORT_EPISODES, &file).unwrap();
    let job = entry.plan("tiny").unwrap().jobs.training().unwrap()[0].clone();
    let store = Store::new(&results, &entry.id);
    let curve = store.load_curve(&job).unwrap();
    let last = curve.last().expect("a curve point");
    assert_eq!(last.episodes, 50, "every episode ended at its fifth step");
    // 230 steps past the warm-up at 2 actor steps per learner step.
    assert!(last.learner_steps >= 100, "the learner stepped {} times", last.learner_steps);
    let critic_loss = last.learner.get(LearnerMetric::CriticLoss);
    assert!(critic_loss.is_some_and(f64::is_finite), "critic loss {critic_loss:?}");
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

/// Six evaluation jobs of a second or so each.
const SWEEP: &str = r#"
entry: two_runners
title: a sweep two runners share
seed: 1
columns:
  - {id: fwd, label: Ant fwd, body: ant, task: walk_forward}
rows:
  - {id: gaussian, model: none, planner: none, proposal: gaussian}
  - {id: smc, model: ground_truth, planner: smc, proposal: gaussian}
sweep:
  horizon: [4]
  samples: [8, 12]
  proposal_std: [0.5, 1.0]
  temperature: [0.1]
budgets:
  tiny: {description: tiny, episodes: 3, episode_length: 20}
"#;

/// The combined episode file's CSV rows, without the wall-clock column.
fn combined_rows(results: &Path) -> Vec<String> {
    common::csv_rows_without_wall(&results.join("two_runners/episodes-tiny.csv"))
}

/// `N episodes run` from a run's summary line.
fn episodes_run(stderr: &str) -> usize {
    let line = stderr.lines().find(|l| l.contains("episodes run")).unwrap_or_else(|| panic!("no summary in {stderr}"));
    let before = line.split(" episodes run").next().unwrap();
    before.rsplit(' ').next().unwrap().parse().unwrap()
}

#[test]
fn two_runners_on_one_entry_split_its_jobs_and_run_none_twice() {
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("sweep.yaml");
    std::fs::write(&file, SWEEP).unwrap();
    let (single, shared) = (dir.path().join("single"), dir.path().join("shared"));
    let run = |results: &Path| {
        let mut cmd = common::mbrl(results, &["run", file.to_str().unwrap(), "--budget", "tiny"]);
        // One thread each: both runners start at the first job.
        cmd.env("RAYON_NUM_THREADS", "1").stderr(std::process::Stdio::piped());
        cmd
    };
    assert!(run(&single).status().unwrap().success());
    let (a, b) = (run(&shared).spawn().unwrap(), run(&shared).spawn().unwrap());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let (ea, eb) = (String::from_utf8_lossy(&a.stderr).to_string(), String::from_utf8_lossy(&b.stderr).to_string());
    assert!(a.status.success() && b.status.success(), "{ea}\n{eb}");
    let expected = combined_rows(&single);
    assert_eq!(expected.len(), 6 * 3);
    let (na, nb) = (episodes_run(&ea), episodes_run(&eb));
    assert_eq!(na + nb, expected.len(), "episodes run twice: {na} + {nb}\n{ea}\n{eb}");
    assert!(na > 0 && nb > 0, "one runner did everything: {na} + {nb}");
    assert_eq!(combined_rows(&shared), expected, "the combined file is the single run's");
    // Each job ran once: its run record holds one run.
    for record in std::fs::read_dir(shared.join("two_runners/runs")).unwrap() {
        let text = std::fs::read_to_string(record.unwrap().path()).unwrap();
        assert_eq!(text.matches("outcome:").count(), 1, "{text}");
    }
}

#[test]
fn a_lock_left_by_a_killed_runner_is_taken_over() {
    use mbrl_amortize::results::Claim;
    let dir = common::tempdir().unwrap();
    let store = Store::new(dir.path(), "entry");
    assert!(matches!(store.claim_job("j").unwrap(), Claim::Held(_)), "a free lock is taken");
    // Another process holds job `j`'s lock (util-linux's flock takes the same
    // kernel lock; `-o`: only that process holds it, not its command).
    let path = dir.path().join("entry/locks/j.lock");
    let mut holder = Command::new("flock").arg("-o").arg(&path).args(["sleep", "60"]).spawn().expect("util-linux's flock");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while !matches!(store.claim_job("j").unwrap(), Claim::Busy(_)) {
        assert!(std::time::Instant::now() < deadline, "the other process never took the lock");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // Killed with the lock held: the next runner takes it over.
    holder.kill().unwrap();
    holder.wait().unwrap();
    match store.claim_job("j").unwrap() {
        Claim::Held(_) => {}
        Claim::Busy(who) => panic!("a dead process's lock is still held ({who})"),
    }
    let stamp = std::fs::read_to_string(&path).unwrap();
    assert!(stamp.contains(&format!("pid {}", std::process::id())), "the lock names its new holder: {stamp}");
}
