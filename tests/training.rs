//! Training runs: a killed run resumes onto the same curve, and the curve
//! does not depend on the number of threads.

mod common;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::job::TrainSpec;
use mbrl_amortize::results::{curves, Store};
use mbrl_amortize::runner::train::train;

use common::TINY_LEARNING as ENTRY;

fn job() -> TrainSpec {
    common::tiny_training_job(ENTRY, "tiny.yaml")
}

use common::without_wall;

#[test]
fn a_killed_training_run_resumes_onto_the_same_curve() {
    let job = job();
    let dir = common::tempdir().unwrap();
    let whole_store = Store::new(&dir.path().join("whole"), &job.entry);
    let whole = train(&job, &whole_store, None).unwrap();
    assert!(whole.complete);
    assert_eq!(whole.curve.len(), 4, "points at 0, 200, 400, 600 steps");
    assert!(whole.learner.steps() > 0);
    assert_eq!(without_wall(&whole_store.load_curve(&job).unwrap()), without_wall(&whole.curve), "the stored curve is the run's");
    // Killed after 3 episodes: the checkpoint at 200 steps survives, the third episode is lost.
    let cut_store = Store::new(&dir.path().join("cut"), &job.entry);
    let first = train(&job, &cut_store, Some(3)).unwrap();
    assert!(!first.complete);
    assert!(!curves::complete(&job, &cut_store.load_curve(&job).unwrap()));
    let resumed = train(&job, &cut_store, None).unwrap();
    assert!(resumed.complete);
    assert_eq!(without_wall(&resumed.curve), without_wall(&whole.curve));
}

#[test]
fn a_run_resumed_without_its_replay_refills_it_and_finishes() {
    let mut job = job();
    job.length.checkpoint_replay = false;
    let dir = common::tempdir().unwrap();
    let store = Store::new(dir.path(), &job.entry);
    assert!(!train(&job, &store, Some(3)).unwrap().complete);
    let resumed = train(&job, &store, None).unwrap();
    assert!(resumed.complete);
    assert!(curves::complete(&job, &store.load_curve(&job).unwrap()));
}

#[test]
fn a_longer_budget_continues_a_finished_run() {
    let short = job();
    let mut long = short.clone();
    long.length.env_steps = 800;
    assert_eq!(short.id(), long.id(), "the run length is not part of the id");
    let dir = common::tempdir().unwrap();
    let store = Store::new(dir.path(), &short.entry);
    let first = train(&short, &store, None).unwrap();
    let extended = train(&long, &store, None).unwrap();
    let steps: Vec<u64> = extended.curve.iter().map(|p| p.env_steps).collect();
    assert_eq!(steps, vec![0, 200, 400, 600, 800], "no point twice");
    assert_eq!(without_wall(&extended.curve[..4]), without_wall(&first.curve));
    // The shorter budget reads the shared curve up to its own end only.
    assert_eq!(without_wall(&store.load_curve(&short).unwrap()), without_wall(&first.curve));
    assert_eq!(store.load_curve(&long).unwrap().len(), 5);
}

#[test]
fn one_and_two_threads_give_the_same_curve() {
    let job = job();
    let dir = common::tempdir().unwrap();
    let run = |threads: usize| {
        let store = Store::new(&dir.path().join(format!("t{threads}")), &job.entry);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| train(&job, &store, None).unwrap().curve)
    };
    assert_eq!(without_wall(&run(1)), without_wall(&run(2)));
}

/// Minutes, not seconds: `make learning-test` (CI) runs it. The fig13
/// `small` budget's MPO job, shortened: the actor's return over the last
/// two points must beat its first 5k steps' by a margin no untrained policy
/// reaches (random actions average about 0 on forward walking).
#[test]
#[ignore]
fn an_ant_walking_mpo_run_improves_its_return() {
    let entry = Entry::load(&mbrl_amortize::experiments_dir().join("fig13.yaml")).unwrap();
    let mut job = entry.plan("small").unwrap().jobs.training().unwrap().iter().cloned().find(|j| j.series == "mpo").unwrap();
    job.length.env_steps = 15_000;
    let dir = common::tempdir().unwrap();
    let out = train(&job, &Store::new(dir.path(), &job.entry), None).unwrap();
    let actor: Vec<f64> = out.curve.iter().filter_map(|p| p.actor_return).collect();
    let (first, last) = (actor[0], (actor[actor.len() - 1] + actor[actor.len() - 2]) / 2.0);
    eprintln!("actor return per 250-step episode: {actor:?}");
    assert!(last > first + 5.0, "actor return {first:.1} at 5k steps, {last:.1} at 10k-15k: no learning");
}
