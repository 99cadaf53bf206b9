//! Lockstep actors (`actors: N`): N actors step side by side beside the
//! learner; a run is the same on 1 and 2 threads, resumes after a kill onto
//! the same curve, counts every actor's steps in the rate limiter, and bad
//! counts are refused when the entry is read.

mod common;

use std::collections::HashMap;
use std::path::Path;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::job::TrainSpec;
use mbrl_amortize::results::{CurvePoint, Store};
use mbrl_amortize::runner::train::{train, Outcome};

use common::without_wall;

/// `yaml`'s tiny budget with 2 actors, 800 steps and checkpoints every 400
/// (groups of 2 episodes of 100 steps).
fn two_actors(yaml: &str) -> String {
    let text = yaml.replace("env_steps: 600", "env_steps: 800").replace("eval_every: 200", "eval_every: 400");
    let text = text.replace("checkpoint_every: 200", "checkpoint_every: 400\n      actors: 2");
    assert!(text.contains("actors: 2") && text.contains("env_steps: 800"), "the tiny entries changed shape");
    text
}

fn job(yaml: &str) -> TrainSpec {
    common::tiny_training_job(&two_actors(yaml), "tiny_lockstep.yaml")
}

/// Every tensor of the learner, in name order.
fn weights(outcome: &Outcome) -> Vec<(String, Vec<f32>)> {
    let mut map = HashMap::new();
    outcome.learner.save_into(&mut map).unwrap();
    let mut named: Vec<(String, Vec<f32>)> = map.into_iter().map(|(k, t)| (k, t.flatten_all().unwrap().to_dtype(candle_core::DType::F32).unwrap().to_vec1().unwrap())).collect();
    named.sort_by(|a, b| a.0.cmp(&b.0));
    named
}

fn on_threads(job: &TrainSpec, root: &Path, threads: usize) -> (Vec<CurvePoint>, Vec<(String, Vec<f32>)>) {
    let store = Store::new(&root.join(format!("t{threads}")), &job.entry);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let outcome = pool.install(|| train(job, &store, None).unwrap());
    assert!(outcome.complete);
    (without_wall(&outcome.curve), weights(&outcome))
}

#[test]
fn the_actor_count_is_part_of_the_job_id_except_for_one() {
    let two = job(common::TINY_LEARNING);
    let one = common::tiny_training_job(&two_actors(common::TINY_LEARNING).replace("actors: 2", "actors: 1"), "one.yaml");
    let unset = common::tiny_training_job(&two_actors(common::TINY_LEARNING).replace("\n      actors: 2", ""), "unset.yaml");
    assert_eq!(one.id(), unset.id(), "one actor is the default, with the id it always had");
    assert_ne!(one.id(), two.id(), "a checkpoint of 2 actors never resumes a run of 1");
}

#[test]
fn two_actors_give_the_same_run_on_one_and_two_threads() {
    let job = job(common::TINY_LEARNING);
    let dir = common::tempdir().unwrap();
    let (curve, weights) = on_threads(&job, dir.path(), 1);
    assert_eq!(on_threads(&job, dir.path(), 2), (curve.clone(), weights), "curve and every learner tensor");
    let last = curve.last().unwrap();
    assert_eq!((last.env_steps, last.episodes), (800, 8), "every actor's steps count");
    // The rate limiter counts both actors' steps: 8 env steps per learner
    // step after the first 100, within its error buffer.
    let expected = (800 - 100) / 8;
    assert!(last.learner_steps.abs_diff(expected) <= 2, "{} learner steps, expected about {expected}", last.learner_steps);
}

#[test]
fn two_planning_actors_give_the_same_run_on_one_and_two_threads_and_resume_after_a_kill() {
    let job = job(common::TINY_PLANNING);
    let dir = common::tempdir().unwrap();
    let (curve, weights) = on_threads(&job, dir.path(), 1);
    let last = curve.last().unwrap();
    let planned = last.planned_fraction.unwrap();
    assert!((0.3..=0.7).contains(&planned), "each actor plans about half its steps once the model exists: {planned}");
    assert!(last.model_loss.is_some_and(f64::is_finite));
    assert_eq!(on_threads(&job, dir.path(), 2), (curve.clone(), weights));
    // Killed after 3 groups (600 steps): the checkpoint at 400 survives.
    let store = Store::new(&dir.path().join("cut"), &job.entry);
    assert!(!train(&job, &store, Some(3)).unwrap().complete);
    let resumed = train(&job, &store, None).unwrap();
    assert!(resumed.complete);
    assert_eq!(without_wall(&resumed.curve), curve, "the resumed run is the uninterrupted one");
}

#[test]
fn bad_actor_counts_are_refused_naming_the_field() {
    let walking = two_actors(common::TINY_LEARNING);
    let zero = Entry::parse(&walking.replace("actors: 2", "actors: 0"), Path::new("zero.yaml")).err().expect("0 actors is refused").to_string();
    assert!(zero.contains("zero.yaml") && zero.contains("learning.budgets.tiny.actors"), "{zero}");
    // 40 actors write 40 × 10 sequences per round of episodes; replay holds 100.
    let text = walking.replace("actors: 2", "actors: 40").replace("replay_capacity: 1000", "replay_capacity: 100");
    let entry = Entry::parse(&text, Path::new("many.yaml")).unwrap();
    let many = entry.plan("tiny").err().expect("more actors than replay holds is refused").to_string();
    assert!(many.contains("many.yaml") && many.contains("learning.budgets.tiny.actors") && many.contains("replay_capacity"), "{many}");
}
