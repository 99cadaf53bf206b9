//! Faults: a run killed mid-sweep resumes to the same results with nothing
//! lost or duplicated; a panicking job is recorded and retried; a diverging
//! simulation is an error, not a result.

mod common;

use std::path::Path;
use std::process::Command;
use std::sync::Arc;
use std::time::{Duration, Instant};

use mbrl_amortize::evaluation_agent::EvaluationAgent;
use mbrl_amortize::bodies::{ant::Ant, Body};
use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::env::Env;
use mbrl_amortize::obs::ObsLayout;
use mbrl_amortize::results::Store;
use mbrl_amortize::runner::{self, INJECT_PANIC_VAR};
use mbrl_amortize::sim::Data;
use mbrl_amortize::tasks::{Goal, Outcome, Reward, StepView, Task, TaskKind};
use rand_chacha::ChaCha8Rng;

const SWEEP: &str = r#"
entry: sweep
title: a sweep to kill
seed: 1
columns:
  - {id: fwd, label: Ant fwd, body: ant, task: walk_forward}
rows:
  - {id: gaussian, model: none, planner: none, proposal: gaussian}
  - {id: smc, model: ground_truth, planner: smc, proposal: gaussian}
sweep:
  horizon: [5]
  samples: [48, 64]
  proposal_std: [0.5, 1.0]
  temperature: [0.1]
budgets:
  tiny: {description: tiny, episodes: 3, episode_length: 40}
"#;

fn mbrl(results: &Path, args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_mbrl"));
    cmd.arg("--results").arg(results).args(args);
    cmd
}

fn write_catalogue(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("sweep.yaml");
    std::fs::write(&path, SWEEP).unwrap();
    path
}

fn returns(entry: &Entry, root: &Path) -> Vec<(String, usize, u64)> {
    let mut out: Vec<_> = Store::new(root, &entry.id)
        .load_episodes(entry.plan("tiny").unwrap().jobs.evaluation().unwrap())
        .unwrap()
        .into_iter()
        .map(|r| (r.job_id, r.episode, r.ret.to_bits()))
        .collect();
    out.sort();
    out
}

#[test]
fn a_killed_run_resumes_to_the_same_results() {
    let dir = common::tempdir().unwrap();
    let catalogue = write_catalogue(dir.path());
    let entry = Entry::parse(SWEEP, &catalogue).unwrap();
    let plan = entry.plan("tiny").unwrap();
    let jobs = plan.jobs.evaluation().unwrap();
    let (killed, reference) = (dir.path().join("killed"), dir.path().join("reference"));

    // Start a run and kill it (SIGKILL) as soon as the first planner job has stored an episode.
    let mut child = mbrl(&killed, &["run", catalogue.to_str().unwrap(), "--budget", "tiny", "--quiet"]).spawn().unwrap();
    let store = Store::new(&killed, "sweep");
    let planner_jobs: Vec<_> = jobs.iter().filter(|j| j.row == "smc").collect();
    let start = Instant::now();
    while !planner_jobs.iter().any(|j| store.job_path(&j.id()).exists()) {
        assert!(start.elapsed() < Duration::from_secs(60), "no job finished an episode within a minute");
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it could be killed");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!killed.join("sweep/episodes-tiny.parquet").exists(), "the run was not killed mid-sweep");
    let partial = returns(&entry, &killed);
    assert!(partial.len() < jobs.len() * 3, "everything had finished before the kill");

    // Rerun to completion, and run the same sweep uninterrupted elsewhere.
    assert!(mbrl(&killed, &["run", catalogue.to_str().unwrap(), "--budget", "tiny", "--quiet"]).status().unwrap().success());
    assert!(mbrl(&reference, &["run", catalogue.to_str().unwrap(), "--budget", "tiny", "--quiet"]).status().unwrap().success());
    let (resumed, fresh) = (returns(&entry, &killed), returns(&entry, &reference));
    assert_eq!(resumed.len(), jobs.len() * 3, "episodes lost or duplicated");
    let mut keys: Vec<_> = resumed.iter().map(|(j, e, _)| (j.clone(), *e)).collect();
    keys.dedup();
    assert_eq!(keys.len(), resumed.len(), "duplicated episodes");
    assert_eq!(resumed, fresh, "the resumed run differs from an uninterrupted one");
    // Whatever was stored before the kill was kept, not redone differently.
    assert!(partial.iter().all(|p| resumed.contains(p)));
    // The table of both is the same.
    let table = |root: &Path| {
        let out = mbrl(root, &["table", catalogue.to_str().unwrap(), "--budget", "tiny"]).output().unwrap();
        assert!(out.status.success());
        String::from_utf8(out.stdout).unwrap()
    };
    assert_eq!(table(&killed), table(&reference));
}

#[test]
fn a_panicking_job_is_recorded_marked_and_retried() {
    let dir = common::tempdir().unwrap();
    let catalogue = write_catalogue(dir.path());
    let cat = catalogue.to_str().unwrap();
    let root = dir.path().join("results");
    let out = mbrl(&root, &["run", cat, "--budget", "tiny", "--quiet"]).env(INJECT_PANIC_VAR, "smc").output().unwrap();
    assert_eq!(out.status.code(), Some(1), "a failed job must fail the run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("panicked") && stderr.contains("injected fault"), "{stderr}");
    let table = |root: &Path| String::from_utf8(mbrl(root, &["table", cat, "--budget", "tiny"]).output().unwrap().stdout).unwrap();
    let t = table(&root);
    assert!(t.contains("failed: job: panicked: injected fault"), "{t}");
    assert!(t.contains("Failed jobs"), "{t}");
    // The other row still ran.
    let entry = Entry::parse(SWEEP, &catalogue).unwrap();
    let plan = entry.plan("tiny").unwrap();
    let (store, jobs) = (Store::new(&root, "sweep"), plan.jobs.evaluation().unwrap());
    let records = store.load_episodes(jobs).unwrap();
    assert_eq!(records.iter().filter(|r| r.job.row == "gaussian").count(), 2 * 3);
    assert!(records.iter().all(|r| r.job.row != "smc"));
    // Without the fault, a rerun retries and clears the failures.
    assert!(mbrl(&root, &["run", cat, "--budget", "tiny", "--quiet"]).status().unwrap().success());
    assert!(store.failures(jobs).is_empty());
    assert!(!table(&root).contains("failed"));
}

/// Walking, but its reward turns NaN after a few steps: a diverged simulation.
struct Diverging {
    inner: Arc<dyn Task>,
    steps: std::sync::atomic::AtomicUsize,
}

struct NanReward;
impl Reward for NanReward {
    fn reward(&self, _: &[f64], _: &[f64], _: &[f64]) -> f64 {
        f64::NAN
    }
}

impl Task for Diverging {
    fn name(&self) -> &'static str {
        "diverging"
    }
    fn layout(&self) -> &ObsLayout {
        self.inner.layout()
    }
    fn new_goal(&self, body: &dyn Body, data: &Data, achieved: usize, rng: &mut ChaCha8Rng) -> Goal {
        self.inner.new_goal(body, data, achieved, rng)
    }
    fn observe(&self, body: &dyn Body, data: &Data, goal: &Goal, out: &mut [f64]) {
        self.inner.observe(body, data, goal, out)
    }
    fn reward(&self, step: &StepView<'_>, streak: &mut usize) -> Outcome {
        let n = self.steps.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let normal = self.inner.reward(step, streak);
        Outcome { reward: if n >= 5 { f64::NAN } else { normal.reward }, achieved: false }
    }
    fn planner_reward(&self) -> Arc<dyn Reward> {
        Arc::new(NanReward)
    }
}

#[test]
fn a_diverging_simulation_is_an_error() {
    let body: Arc<dyn Body> = Arc::new(Ant::load().unwrap());
    let inner = TaskKind::WalkForward.make(body.as_ref()).unwrap();
    let task = Arc::new(Diverging { inner, steps: 0.into() });
    let mut env = Env::new(body, task);
    let entry = Entry::parse(SWEEP, Path::new("sweep.yaml")).unwrap();
    let job = entry.plan("tiny").unwrap().jobs.evaluation().unwrap()[0].clone();
    let mut agent = EvaluationAgent::for_job(&job, &env).unwrap();
    let err = runner::run_episode(&job, &job.id(), &mut env, &mut agent, 0).unwrap_err();
    assert!(err.to_string().contains("diverged") && err.to_string().contains("step 5"), "{err}");
}
