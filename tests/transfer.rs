//! Transfer (Fig. 3): a transfer series expands into jobs that name their
//! source assets; a frozen model stays the source's, through a kill and a
//! resume; a fine-tuned one moves; proposal transfer changes what the actor
//! does. The sources are the committed `assets/pretrained/` (128-wide).

mod common;

use std::collections::HashMap;

use candle_core::Tensor;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::job::{ModelTransfer, TrainSpec};
use mbrl_amortize::learning::checkpoint;
use mbrl_amortize::results::Store;
use mbrl_amortize::runner::train::{checkpoint_dir, train};

const ENTRY: &str = r#"
entry: tiny_transfer
title: Tiny transfer runs
kind: learning
needs: [learning, planning_actor, transfer]
columns:
  - {id: ant_gttp_to_gttp, label: Ant GTTP -> GTTP, body: ant, task: gttp, source: gttp}
  - {id: ant_fwd_to_gttp, label: Ant fwd -> GTTP, body: ant, task: gttp, source: walk_forward}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return]
  seeds: 1
  series:
    - {id: scratch, label: MPC+MPO+BC, settings: {beta: 0.1, p_plan: 0.5, samples: 8}}
    - {id: frozen, label: Frozen, settings: {beta: 0.1, p_plan: 0.5, samples: 8, model: frozen}}
    - {id: finetune, label: Finetune, settings: {beta: 0.1, p_plan: 0.5, samples: 8, model: fine_tuned}}
    - {id: pt, label: PT, settings: {beta: 0.1, p_plan: 0.5, samples: 8, proposal: transferred}}
  budgets:
    tiny:
      description: 400 steps, checkpoints every 200.
      seeds: 1
      env_steps: 400
      episode_length: 100
      eval_every: 200
      eval_episodes: 1
      checkpoint_every: 200
      anneal_steps: {ant_gttp_to_gttp: [20], ant_fwd_to_gttp: [20]}
      planner: {horizon: 3}
      learned_model: {hidden: [128, 128], kinematics_hidden: [128, 128], batch: 4}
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

fn jobs(yaml: &str) -> Result<Vec<TrainSpec>, String> {
    let entry = Entry::parse(yaml, std::path::Path::new("tiny_transfer.yaml")).map_err(|e| e.to_string())?;
    entry.plan("tiny").map(|p| p.jobs.training().unwrap_or_default().to_vec()).map_err(|e| e.to_string())
}

fn job(series: &str, column: &str) -> TrainSpec {
    jobs(ENTRY).unwrap().into_iter().find(|j| j.series == series && j.column == column).unwrap()
}

fn source_tensors(column: &str) -> HashMap<String, Tensor> {
    let path = mbrl_amortize::pretrained::pretrained_dir(column).join("model.safetensors");
    candle_core::safetensors::load(path, &mbrl_amortize::nets::DEVICE).unwrap()
}

fn saved_model(store: &Store, job: &TrainSpec) -> HashMap<String, Tensor> {
    let (tensors, _) = checkpoint::load::<serde_json::Value>(&checkpoint_dir(store, job)).unwrap().expect("a checkpoint");
    tensors
}

/// Whether every `source.<name>` tensor equals `saved.model.<name>`; there must be some.
fn same_weights(source: &HashMap<String, Tensor>, prefix: &str, saved: &HashMap<String, Tensor>) -> bool {
    let names: Vec<&String> = source.keys().filter(|k| k.starts_with(prefix) && !k.contains("scale")).collect();
    assert!(!names.is_empty(), "the source has {prefix} tensors");
    names.iter().all(|k| {
        let mine = &saved[&format!("model.{k}")];
        let a: Vec<f32> = source[*k].flatten_all().unwrap().to_vec1().unwrap();
        let b: Vec<f32> = mine.flatten_all().unwrap().to_vec1().unwrap();
        a == b
    })
}

#[test]
fn transfer_series_name_their_source_and_what_they_reload() {
    let same_task = job("frozen", "ant_gttp_to_gttp");
    let t = same_task.transfer.as_ref().expect("a transfer job");
    assert_eq!((t.source.as_str(), t.model, t.kinematics, t.anneal_steps), ("ant_gttp", Some(ModelTransfer::Frozen), true, None));
    assert!(t.identity.contains("model.json="), "the source's identity is in the job: {}", t.identity);
    let across = job("finetune", "ant_fwd_to_gttp");
    let t = across.transfer.as_ref().unwrap();
    assert_eq!((t.source.as_str(), t.model, t.kinematics), ("ant_walk_forward", Some(ModelTransfer::FineTuned), false), "fwd -> GTTP: the dynamics model only");
    let pt = job("pt", "ant_gttp_to_gttp");
    let t = pt.transfer.as_ref().unwrap();
    assert_eq!((t.model, t.anneal_steps), (None, Some(20)));
    assert!(t.identity.contains("manifest.json="));
    assert!(job("scratch", "ant_gttp_to_gttp").transfer.is_none());
    assert_eq!(pt.variant(), "β=0.1, M=20");
}

#[test]
fn transfer_settings_that_cannot_run_are_refused_by_name() {
    let no_source = ENTRY.replace(", source: walk_forward}", "}");
    let e = jobs(&no_source).unwrap_err();
    assert!(e.contains("columns.ant_fwd_to_gttp.source"), "{e}");
    let no_m = ENTRY.replace("      anneal_steps: {ant_gttp_to_gttp: [20], ant_fwd_to_gttp: [20]}\n", "");
    let e = jobs(&no_m).unwrap_err();
    assert!(e.contains("anneal_steps.ant_gttp_to_gttp"), "{e}");
    let bad = ENTRY.replace("model: frozen}", "model: thawed}");
    let e = jobs(&bad).unwrap_err();
    assert!(e.contains("settings.model") && e.contains("fine_tuned"), "{e}");
    let wrong_size = ENTRY.replace("hidden: [128, 128], kinematics", "hidden: [64], kinematics");
    let job = jobs(&wrong_size).unwrap().into_iter().find(|j| j.series == "frozen").unwrap();
    let dir = common::tempdir().unwrap();
    let e = train(&job, &Store::new(dir.path(), &job.entry), None).err().expect("a size mismatch fails").to_string();
    assert!(e.contains("learned_model.hidden") && e.contains("[128, 128]"), "{e}");
}

#[test]
fn a_frozen_model_stays_the_sources_through_a_kill_and_a_resume() {
    let job = job("frozen", "ant_gttp_to_gttp");
    let dir = common::tempdir().unwrap();
    let whole_store = Store::new(&dir.path().join("whole"), &job.entry);
    let whole = train(&job, &whole_store, None).unwrap();
    let source = source_tensors("ant_gttp");
    let saved = saved_model(&whole_store, &job);
    assert!(same_weights(&source, "dynamics", &saved), "frozen dynamics unchanged");
    assert!(same_weights(&source, "kinematics", &saved), "GTTP -> GTTP: the FK model is the source's, frozen too");
    let last = whole.curve.last().unwrap();
    assert!(last.model_loss.is_some_and(f64::is_finite) && last.planned_fraction.unwrap() > 0.2);
    // Killed after 2 episodes, resumed: the same curve (a resume that forgot to freeze would train the model).
    let cut_store = Store::new(&dir.path().join("cut"), &job.entry);
    assert!(!train(&job, &cut_store, Some(2)).unwrap().complete);
    let resumed = train(&job, &cut_store, None).unwrap();
    assert_eq!(common::without_wall(&resumed.curve), common::without_wall(&whole.curve));
    assert!(same_weights(&source, "dynamics", &saved_model(&cut_store, &job)));
}

#[test]
fn a_fine_tuned_model_moves_from_the_source_and_proposal_transfer_changes_the_actor() {
    let dir = common::tempdir().unwrap();
    let finetune = job("finetune", "ant_fwd_to_gttp");
    let store = Store::new(dir.path(), "tiny_transfer");
    train(&finetune, &store, None).unwrap();
    assert!(!same_weights(&source_tensors("ant_walk_forward"), "dynamics", &saved_model(&store, &finetune)), "fine-tuning updates the dynamics");

    let scratch = train(&job("scratch", "ant_gttp_to_gttp"), &store, None).unwrap();
    let pt = train(&job("pt", "ant_gttp_to_gttp"), &store, None).unwrap();
    // The same seed: before the learner starts the scratch actor samples its
    // policy, the transfer actor the reloaded proposal.
    let first = |c: &[mbrl_amortize::results::CurvePoint]| c.iter().find_map(|p| p.actor_return).unwrap();
    assert_ne!(first(&scratch.curve), first(&pt.curve));
    assert!(pt.curve.iter().all(|p| p.actor_return.is_none_or(f64::is_finite)));
}
