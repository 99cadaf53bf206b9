//! Test helpers shared by the integration tests.
//!
//! A temporary folder by hand rather than the `tempfile` crate: as a
//! dev-dependency it switches on features of crates polars also uses, so
//! `cargo test` and `cargo build` would compile polars twice.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A fresh folder under the system's temporary folder, removed on drop.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Makes a new empty temporary folder, unique to this process and call.
pub fn tempdir() -> std::io::Result<TempDir> {
    static COUNT: AtomicUsize = AtomicUsize::new(0);
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    let name = format!("mbrl-test-{}-{}-{nanos}", std::process::id(), COUNT.fetch_add(1, Ordering::SeqCst));
    let path = std::env::temp_dir().join(name);
    std::fs::create_dir_all(&path)?;
    Ok(TempDir(path))
}

/// The one training job of budget `tiny` of the learning entry `yaml`.
#[allow(dead_code)]
pub fn tiny_training_job(yaml: &str, file: &str) -> mbrl_amortize::job::TrainSpec {
    let entry = mbrl_amortize::catalogue::Entry::parse(yaml, Path::new(file)).unwrap();
    let mut jobs = entry.plan("tiny").unwrap().jobs.training().unwrap().to_vec();
    assert_eq!(jobs.len(), 1);
    jobs.remove(0)
}

/// A curve with its wall-clock times zeroed, for comparing runs.
#[allow(dead_code)]
pub fn without_wall(curve: &[mbrl_amortize::results::CurvePoint]) -> Vec<mbrl_amortize::results::CurvePoint> {
    curve.iter().cloned().map(|p| mbrl_amortize::results::CurvePoint { wall_s: 0.0, ..p }).collect()
}

/// A tiny MPO+BC run on Ant forward walking: 600 steps, checkpoints every 200.
#[allow(dead_code)]
pub const TINY_LEARNING: &str = r#"
entry: tiny_learning
title: A tiny training run
kind: learning
needs: [learning]
columns:
  - {id: ant_walk_forward, label: Ant fwd, body: ant, task: walk_forward}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return]
  seeds: 1
  series:
    - {id: mpo_bc, label: MPO+BC, settings: {beta: 0.1}}
  budgets:
    tiny:
      description: 600 steps, checkpoints every 200.
      seeds: 1
      env_steps: 600
      episode_length: 100
      eval_every: 200
      eval_episodes: 1
      checkpoint_every: 200
      learner:
        policy_hidden: [32, 32]
        critic_hidden: [32, 32]
        proposal_hidden: [32]
        batch: 8
        action_samples: 4
        min_replay_steps: 100
        replay_capacity: 1000
"#;

/// A tiny MPC+MPO+BC run on Ant GTTP, planning through the model learned alongside.
#[allow(dead_code)]
pub const TINY_PLANNING: &str = r#"
entry: tiny_planning
title: A tiny training run that plans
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
      description: 600 steps, checkpoints every 200.
      seeds: 1
      env_steps: 600
      episode_length: 100
      eval_every: 200
      eval_episodes: 1
      checkpoint_every: 200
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

/// The `mbrl` binary with `--results results` and `args`.
#[allow(dead_code)]
pub fn mbrl(results: &Path, args: &[&str]) -> std::process::Command {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_mbrl"));
    cmd.arg("--results").arg(results).args(args);
    cmd
}

/// The rows of a results CSV file without its wall-clock column (`wall_s`),
/// for comparing two runs of the same jobs.
#[allow(dead_code)]
pub fn csv_rows_without_wall(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let wall = header.iter().position(|&h| h == "wall_s").expect("a wall_s column");
    lines.map(|l| l.split(',').enumerate().filter(|&(i, _)| i != wall).map(|(_, v)| v).collect::<Vec<_>>().join(",")).collect()
}

/// A one-cell table with two budgets (the Gaussian proposal alone on Ant
/// walking, one episode of 20 steps at `small`, two at `twice`) in a
/// catalogue folder under `dir`: that folder and a results folder beside it.
#[allow(dead_code)]
pub fn tiny_catalogue(dir: &Path) -> (String, String) {
    let cat = dir.join("experiments");
    std::fs::create_dir_all(&cat).unwrap();
    std::fs::write(
        cat.join("tiny.yaml"),
        "entry: tiny\ntitle: One cell\ncolumns: [{id: ant_walk_forward, label: Ant fwd, body: ant, task: walk_forward}]\n\
         rows: [{id: gaussian, model: none, planner: none, proposal: gaussian}]\nsweep: {proposal_std: [1.0]}\n\
         budgets: {small: {description: one episode, episodes: 1, episode_length: 20}, twice: {description: two episodes, episodes: 2, episode_length: 20}}\n",
    )
    .unwrap();
    (cat.to_str().unwrap().to_string(), dir.join("results").to_str().unwrap().to_string())
}
