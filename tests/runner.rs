//! The runner: results are written per job, a rerun resumes without redoing
//! finished work, and the same config and seed give the same numbers.

mod common;

use std::path::Path;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::results::{EpisodeRecord, Store};
use mbrl_amortize::runner::{self, RunOptions};

const TINY: &str = r#"
entry: tiny
title: a tiny sweep for tests
seed: 3
columns:
  - {id: fwd, label: Ant fwd, body: ant, task: walk_forward}
  - {id: walker, label: Walker fwd, body: walker, task: walk_forward}
rows:
  - {id: gaussian, model: none, planner: none, proposal: gaussian}
  - {id: smc, model: ground_truth, planner: smc, proposal: gaussian}
  - {id: cem, model: ground_truth, planner: cem, proposal: gaussian}
sweep:
  horizon: [2]
  samples: [4]
  proposal_std: [0.5, 1.0]
  temperature: [0.1]
  elite_fraction: [0.5]
  iterations: [1]
  init_std: [0.5]
budgets:
  tiny: {description: tiny, episodes: 2, episode_length: 5}
"#;

fn opts(root: &Path) -> RunOptions {
    RunOptions { results_root: root.to_path_buf(), progress: false, shard: None }
}

/// Runs the tiny entry's `tiny` budget into `root`.
fn run(entry: &Entry, options: &RunOptions) -> runner::RunSummary {
    runner::run(&entry.plan("tiny").unwrap(), options).unwrap()
}

/// Every episode the store holds for the tiny budget, in the plan's order.
fn stored(entry: &Entry, root: &Path) -> Vec<EpisodeRecord> {
    Store::new(root, "tiny").load_episodes(entry.plan("tiny").unwrap().jobs.evaluation().unwrap()).unwrap()
}

#[test]
fn rerun_resumes_without_redoing_finished_jobs() {
    let dir = common::tempdir().unwrap();
    let entry = Entry::parse(TINY, Path::new("tiny.yaml")).unwrap();
    let plan = entry.plan("tiny").unwrap();
    let jobs = plan.jobs.evaluation().unwrap();
    // Only the Ant column is runnable (the walker has the suite's tasks, not
    // walk_forward): 3 rows x 2 σ.
    assert_eq!(jobs.len(), 6);

    let first = run(&entry, &opts(dir.path()));
    assert!(first.failures.is_empty(), "{:?}", first.failures);
    let first_records = stored(&entry, dir.path());
    assert_eq!((first.skipped, first.episodes_run, first_records.len()), (0, 12, 12));
    let store = Store::new(dir.path(), "tiny");
    for job in jobs {
        assert!(store.job_path(&job.id()).exists());
        assert!(store.job_path(&job.id()).with_extension("csv").exists());
    }
    assert!(dir.path().join("tiny/episodes-tiny.parquet").exists());

    let second = run(&entry, &opts(dir.path()));
    assert_eq!((second.skipped, second.episodes_run), (6, 0), "a rerun redid finished jobs");
    assert_eq!(stored(&entry, dir.path()), first_records);

    // A job that lost its file reruns, alone, and gives the same episodes.
    std::fs::remove_file(store.job_path(&jobs[1].id())).unwrap();
    let third = run(&entry, &opts(dir.path()));
    assert_eq!((third.skipped, third.episodes_run), (5, 2));
    let returns = |rs: &[EpisodeRecord]| rs.iter().map(|r| (r.job_id.clone(), r.episode, r.ret)).collect::<Vec<_>>();
    assert_eq!(returns(&stored(&entry, dir.path())), returns(&first_records), "the same config and seed gave other numbers");

    // A corrupted file is detected and its job reruns.
    std::fs::write(store.job_path(&jobs[2].id()), b"not parquet").unwrap();
    assert!(store.load_job(&jobs[2]).is_err());
    let fourth = run(&entry, &opts(dir.path()));
    assert_eq!((fourth.skipped, fourth.episodes_run), (5, 2));
    assert_eq!(returns(&stored(&entry, dir.path())), returns(&first_records));
}

#[test]
fn a_changed_setting_is_a_new_job() {
    let entry = Entry::parse(TINY, Path::new("tiny.yaml")).unwrap();
    let changed = Entry::parse(&TINY.replace("horizon: [2]", "horizon: [3]"), Path::new("tiny.yaml")).unwrap();
    let ids = |e: &Entry| e.plan("tiny").unwrap().jobs.evaluation().unwrap().iter().map(|j| j.id()).collect::<Vec<_>>();
    let (a, b) = (ids(&entry), ids(&changed));
    // The Gaussian-alone jobs do not use the horizon; the planner jobs do.
    assert_eq!(a[..2], b[..2]);
    assert!(a[2..].iter().all(|id| !b.contains(id)));
}

#[test]
fn one_and_two_worker_threads_give_identical_returns() {
    let entry = Entry::parse(TINY, Path::new("tiny.yaml")).unwrap();
    let run_with = |threads: usize| {
        let dir = common::tempdir().unwrap();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| run(&entry, &opts(dir.path())));
        let mut out: Vec<_> = stored(&entry, dir.path()).iter().map(|r| (r.job_id.clone(), r.episode, r.ret.to_bits(), r.length)).collect();
        out.sort();
        out
    };
    let (one, two) = (run_with(1), run_with(2));
    assert_eq!(one.len(), 12);
    assert_eq!(one, two, "returns depend on the thread count");
}

/// The shards of a budget partition its jobs: run one after another into
/// one folder they give exactly the records of one unsharded run, and the
/// status counts each shard's progress.
#[test]
fn shards_together_give_the_unsharded_run() {
    use mbrl_amortize::report::status;
    let entry = Entry::parse(TINY, Path::new("tiny.yaml")).unwrap();
    let (whole, sharded) = (common::tempdir().unwrap(), common::tempdir().unwrap());
    run(&entry, &opts(whole.path()));
    let all = stored(&entry, whole.path());
    let plan = entry.plan("tiny").unwrap();
    let progress = |root: &Path| status::progress(&plan, &Store::new(root, "tiny")).unwrap();
    let mut ran = 0;
    for i in 0..4 {
        let shard = Some(runner::Shard { index: i, count: 4 });
        let summary = run(&entry, &RunOptions { shard, ..opts(sharded.path()) });
        assert_eq!(summary.jobs, if i < 2 { 2 } else { 1 }, "shard {i} of 6 jobs");
        ran += summary.jobs;
        let done: usize = progress(sharded.path()).iter().map(|(_, p)| p.done).sum();
        assert_eq!(done, ran, "status after shard {i}");
    }
    let cells = progress(sharded.path());
    assert!(cells.iter().all(|(_, p)| p.left == 0 && p.started == 0 && p.failed == 0));
    let key = |r: &mbrl_amortize::results::episodes::EpisodeRecord| (r.job_id.clone(), r.episode, r.ret.to_bits());
    let mut a: Vec<_> = all.iter().map(key).collect();
    let mut b: Vec<_> = stored(&entry, sharded.path()).iter().map(key).collect();
    a.sort();
    b.sort();
    assert_eq!(a, b, "the shards' episodes are the unsharded run's, none lost or repeated");
    // The last shard's combined file holds every shard's episodes, as the unsharded run's does.
    let rows = |dir: &Path| std::fs::read_to_string(dir.join("tiny/episodes-tiny.csv")).unwrap().lines().count();
    assert_eq!(rows(sharded.path()), rows(whole.path()));
    assert_eq!(rows(whole.path()), a.len() + 1);
}
