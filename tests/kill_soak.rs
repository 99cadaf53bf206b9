//! The kill soak: a training run that plans through its learned model, and
//! an evaluation sweep, each SIGKILLed at 20 seeded random moments (during
//! acting, a learner step, a checkpoint write, an evaluation, a results file
//! write) and resumed every time, must end bit-identical to one
//! uninterrupted run: the curve, every checkpoint tensor (replay included)
//! and the checkpoint's state; every job file and the combined file.
//!
//! Ignored in `cargo test`: `make kill-soak` runs it, and CI's log shows
//! the kills each soak survived.

mod common;

use std::collections::HashMap;
use std::os::unix::process::ExitStatusExt;
use std::path::Path;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::fault::{Phase, KILL_AT_VAR};
use mbrl_amortize::results::Store;
use mbrl_amortize::runner::train::checkpoint_dir;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const KILLS: usize = 20;

/// 1500 env steps of MPC+MPO+BC on Ant GTTP in 50-step episodes, a
/// checkpoint after every episode, replay kept in it.
const TRAINING: &str = r#"
entry: soak_training
title: a training run to kill
kind: learning
needs: [learning, planning_actor]
columns:
  - {id: ant_gttp, label: Ant GTTP, body: ant, task: gttp}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return]
  seeds: 1
  series:
    - {id: mpc_mpo_bc, label: MPC+MPO+BC, settings: {beta: 0.1, p_plan: 0.5, samples: 8}}
  budgets:
    tiny:
      description: 1500 steps, a checkpoint per episode.
      seeds: 1
      env_steps: 1500
      episode_length: 50
      eval_every: 300
      eval_episodes: 1
      checkpoint_every: 50
      planner: {horizon: 3}
      learned_model: {hidden: [16], kinematics_hidden: [16]}
      learner:
        policy_hidden: [16]
        critic_hidden: [16]
        proposal_hidden: [16]
        batch: 4
        action_samples: 4
        min_replay_steps: 100
        replay_capacity: 1000
        actor_steps_per_learner_step: 4
"#;

/// Six evaluation jobs of five 20-step episodes.
const EVALUATION: &str = r#"
entry: soak_evaluation
title: a sweep to kill
seed: 3
columns:
  - {id: fwd, label: Ant fwd, body: ant, task: walk_forward}
rows:
  - {id: gaussian, model: none, planner: none, proposal: gaussian}
  - {id: smc, model: ground_truth, planner: smc, proposal: gaussian}
sweep:
  horizon: [3]
  samples: [8, 12]
  proposal_std: [0.5, 1.0]
  temperature: [0.1]
budgets:
  tiny: {description: tiny, episodes: 5, episode_length: 20}
"#;

fn run(file: &Path, results: &Path, kill_at: Option<String>) -> std::process::ExitStatus {
    let mut cmd = common::mbrl(results, &["run", file.to_str().unwrap(), "--budget", "tiny", "--quiet"]);
    cmd.env("RAYON_NUM_THREADS", "2").stderr(std::process::Stdio::null());
    if let Some(at) = kill_at {
        cmd.env(KILL_AT_VAR, at);
    }
    cmd.status().unwrap()
}

/// Kills the run `KILLS` times at seeded moments (the phases in turn, the
/// arrival drawn from each phase's range), resuming it each time, then lets
/// it finish. Returns the kills that landed.
fn soak(file: &Path, results: &Path, phases: &[(Phase, u64)], seed: u64) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut killed = 0;
    for i in 0..KILLS {
        let (phase, most) = phases[i % phases.len()];
        let at = format!("{}:{}", phase.name(), rng.random_range(1..=most));
        let status = run(file, results, Some(at.clone()));
        match status.signal() {
            Some(9) => killed += 1,
            _ => assert!(status.success(), "the run killed at {at} failed otherwise: {status}"),
        }
    }
    assert!(run(file, results, None).success(), "the resumed run did not finish");
    killed
}

/// A JSON value with every `wall_s` (the one field wall-clock time decides) removed.
fn without_wall(v: serde_json::Value) -> serde_json::Value {
    match v {
        serde_json::Value::Object(m) => m.into_iter().filter(|(k, _)| k != "wall_s").map(|(k, v)| (k, without_wall(v))).collect(),
        serde_json::Value::Array(a) => a.into_iter().map(without_wall).collect(),
        other => other,
    }
}

/// Every tensor of a checkpoint as the bits of its numbers (each exact in
/// f64), its state without wall-clock times, and the env steps it resumed at
/// (the record of its own resumes: only a killed run has any).
fn checkpoint(dir: &Path) -> (HashMap<String, Vec<u64>>, serde_json::Value, Vec<u64>) {
    let tensors = candle_core::safetensors::load(dir.join("tensors.safetensors"), &candle_core::Device::Cpu).unwrap();
    let bits = |t: &candle_core::Tensor| t.flatten_all().unwrap().to_dtype(candle_core::DType::F64).unwrap().to_vec1::<f64>().unwrap().into_iter().map(f64::to_bits).collect();
    let bytes = tensors.iter().map(|(k, t)| (k.clone(), bits(t))).collect();
    let mut state: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("state.json")).unwrap()).unwrap();
    let resumed_at = state.as_object_mut().and_then(|m| m.remove("resumed_at")).map(|v| serde_json::from_value(v).unwrap()).unwrap_or_default();
    (bytes, without_wall(state), resumed_at)
}

#[test]
#[ignore]
fn a_training_run_killed_twenty_times_ends_bit_identical() {
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("training.yaml");
    std::fs::write(&file, TRAINING).unwrap();
    let (once, killed) = (dir.path().join("once"), dir.path().join("killed"));
    let start = std::time::Instant::now();
    assert!(run(&file, &once, None).success());
    let uninterrupted = start.elapsed().as_secs_f64();
    let phases = [(Phase::Act, 60), (Phase::Learn, 15), (Phase::Checkpoint, 3), (Phase::Evaluate, 1), (Phase::ResultsFile, 6)];
    let kills = soak(&file, &killed, &phases, 1);
    let entry = Entry::parse(TRAINING, &file).unwrap();
    let job = entry.plan("tiny").unwrap().jobs.training().unwrap()[0].clone();
    let (a, b) = (Store::new(&once, &entry.id), Store::new(&killed, &entry.id));
    let (ca, cb) = (a.load_curve(&job).unwrap(), b.load_curve(&job).unwrap());
    assert_eq!(ca.last().unwrap().env_steps, 1500);
    assert_eq!(common::without_wall(&ca), common::without_wall(&cb), "the curves differ");
    let ((ta, sa, ra), (tb, sb, rb)) = (checkpoint(&checkpoint_dir(&a, &job)), checkpoint(&checkpoint_dir(&b, &job)));
    assert!(ra.is_empty() && !rb.is_empty(), "only the killed run records resumes: {ra:?}, {rb:?}");
    assert!(ta.contains_key("replay.obs") && ta.contains_key("model.steps"), "the checkpoint holds replay and the model");
    let mut keys: Vec<_> = ta.keys().collect();
    keys.sort();
    assert_eq!(keys.len(), tb.len());
    for k in keys {
        assert!(tb.get(k) == Some(&ta[k]), "checkpoint tensor {k} differs");
    }
    assert_eq!(sa, sb, "the checkpoint states differ");
    println!(
        "kill soak (training): survived {kills} of {KILLS} kills (act, learn, checkpoint, evaluate, results-file); curve ({} points), {} checkpoint tensors (replay included) and state bit-identical to one uninterrupted run ({uninterrupted:.1} s)",
        ca.len(),
        ta.len()
    );
    assert_eq!(kills, KILLS, "some kills never landed: the run finished first");
}

/// The combined file's CSV rows and every job file's, without wall-clock times.
fn evaluation_files(results: &Path) -> Vec<(String, Vec<String>)> {
    let dir = results.join("soak_evaluation");
    let mut files: Vec<_> = std::fs::read_dir(dir.join("jobs")).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == "csv")).collect();
    files.sort();
    files.push(dir.join("episodes-tiny.csv"));
    files
        .into_iter()
        .map(|p| (p.file_name().unwrap().to_string_lossy().to_string(), common::csv_rows_without_wall(&p)))
        .collect()
}

#[test]
#[ignore]
fn an_evaluation_sweep_killed_twenty_times_ends_bit_identical() {
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("evaluation.yaml");
    std::fs::write(&file, EVALUATION).unwrap();
    let (once, killed) = (dir.path().join("once"), dir.path().join("killed"));
    assert!(run(&file, &once, None).success());
    let kills = soak(&file, &killed, &[(Phase::ResultsFile, 4), (Phase::Act, 30)], 2);
    let (a, b) = (evaluation_files(&once), evaluation_files(&killed));
    assert_eq!(a.len(), 7, "six job files and the combined one");
    assert_eq!(a.last().unwrap().1.len(), 30);
    assert_eq!(a, b, "the files differ from the uninterrupted run's");
    let leftovers: Vec<_> = std::fs::read_dir(killed.join("soak_evaluation/jobs")).unwrap().map(|e| e.unwrap().file_name()).filter(|n| n.to_string_lossy().ends_with(".tmp")).collect();
    println!(
        "kill soak (evaluation): survived {kills} of {KILLS} kills (results-file writes, acting); {} job files and the combined file ({} episodes) identical to one uninterrupted run; {} temporary files a kill left are never read",
        a.len() - 1,
        a.last().unwrap().1.len(),
        leftovers.len()
    );
    assert_eq!(kills, KILLS, "some kills never landed: the sweep finished first");
}
