//! Data aggregation (`mbrl aggregate`): the committed Ant forward model,
//! refit on its planner's own episodes in two tiny rounds. Every round's
//! episodes reach the training data (all but the held-out ones), the refit
//! moves every weight, and a rerun from the checkpoint, or a shorter run
//! continued, gives the same model.

mod common;

use std::collections::HashMap;

use candle_core::Tensor;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::models::learned::weights::load_model_manifest;
use mbrl_amortize::runner::aggregate::aggregate;

const ENTRY: &str = r#"
entry: tiny_aggregate
title: Tiny aggregation
kind: learning
needs: [learning]
columns:
  - {id: ant_walk_forward, label: Ant fwd, body: ant, task: walk_forward}
learning:
  x: env_steps
  metrics: [actor_return]
  seeds: 1
  series:
    - {id: mpo, label: MPO, settings: {alpha: 1, beta: 0, p_plan: 0}}
  budgets:
    tiny:
      description: Two rounds of two 15-step episodes per proposal, six refit steps each.
      seeds: 1
      env_steps: 200
      episode_length: 100
      eval_every: 200
      checkpoint_every: 200
      learner: {policy_hidden: [16], critic_hidden: [16], proposal_hidden: [16], batch: 4}
      aggregate:
        columns: [ant_walk_forward]
        rounds: 2
        episodes: 2
        episode_length: 15
        proposals: [pretrained, gaussian]
        horizon: 4
        samples: 8
        temperature: 0.1
        proposal_std: 1.0
        policy_episodes: 4
        policy_episode_length: 20
        action_noise: [0.0, 0.5]
        steps: 6
        batch: 8
        sequence: 4
        learning_rate: 1.0e-3
        held_out_every: 2
        eval_every: 3
        eval_windows: 16
        eval_horizon: 5
"#;

fn weights(path: &std::path::Path) -> HashMap<String, Vec<f32>> {
    let map: HashMap<String, Tensor> = candle_core::safetensors::load(path, &mbrl_amortize::nets::DEVICE).unwrap();
    map.into_iter().map(|(k, t)| (k, t.flatten_all().unwrap().to_dtype(candle_core::DType::F32).unwrap().to_vec1::<f32>().unwrap())).collect()
}

#[test]
fn aggregation_adds_every_rounds_episodes_moves_every_weight_and_resumes_to_the_same_model() {
    let entry = Entry::parse(ENTRY, std::path::Path::new("tiny_aggregate.yaml")).unwrap();
    let plan = entry.plan("tiny").unwrap();
    let pretrained = mbrl_amortize::asset_dir().join("pretrained");
    let dir = common::tempdir().unwrap();
    let (out, results) = (dir.path().join("out"), dir.path().join("results"));
    let m = aggregate(&plan, None, &pretrained, &out, &results).unwrap().remove(0);
    let rec = m.aggregation.as_ref().expect("the aggregation's record");
    assert_eq!(rec.rounds.len(), 2);
    let base = load_model_manifest(&pretrained.join("ant_walk_forward")).unwrap();
    assert_eq!((rec.base_model.as_str(), rec.base_learner_steps), (base.config_hash.as_str(), base.learner_steps));
    assert_eq!(m.data, base.data, "the replay's record is the base model's");

    // Every round's episodes: two per proposal; the training part of each
    // (every second held out) is added to the data.
    let planner_train = |r: &mbrl_amortize::models::learned::weights::AggregationRound| -> usize { r.episodes.iter().step_by(2).map(|e| e.steps).sum() };
    for r in &rec.rounds {
        let names: Vec<&str> = r.episodes.iter().map(|e| e.proposal.as_str()).collect();
        assert_eq!(names, ["pretrained", "pretrained", "gaussian", "gaussian"]);
        assert!(r.episodes.iter().all(|e| e.steps > 0 && e.ret.is_finite()));
        assert!(r.loss_on_new.is_some_and(|l| l.is_finite() && l > 0.0));
        assert_eq!(r.curve.len(), 2, "the held-out loss every 3 of 6 steps");
        let finite = |x: Option<f64>| x.is_some_and(f64::is_finite);
        assert!(r.curve.iter().all(|p| p.train.is_finite() && finite(p.policy) && finite(p.planner)));
    }
    let (r1, r2) = (&rec.rounds[0], &rec.rounds[1]);
    assert_eq!((r1.learner_steps, r2.learner_steps), (6, 12));
    let policy_train = r1.train_steps - planner_train(r1);
    assert!(policy_train > 0 && policy_train <= 2 * 20, "two of the four policy episodes train: {policy_train}");
    assert_eq!(r2.train_steps, r1.train_steps + planner_train(r2), "round 2's episodes are added to round 1's");
    assert_eq!(m.data_steps, r2.train_steps);
    assert_eq!(m.learner_steps, base.learner_steps + 12);

    // The refit moves every weight of the dynamics groups.
    let (before, after) = (weights(&pretrained.join("ant_walk_forward/model.safetensors")), weights(&out.join("ant_walk_forward/model.safetensors")));
    let trained: Vec<&String> = after.keys().filter(|k| !k.contains(".scales.")).collect();
    assert!(trained.len() >= 4);
    for k in trained {
        assert_ne!(before[k], after[k], "{k} did not move");
    }

    // A rerun finds the checkpoint of both rounds and makes the same model;
    // a fresh one in another folder too (every draw is seeded).
    std::fs::remove_file(out.join("ant_walk_forward/model.json")).unwrap();
    let again = aggregate(&plan, None, &pretrained, &out, &results).unwrap().remove(0);
    assert_eq!(again.sha256, m.sha256);
    assert_eq!(again.aggregation, m.aggregation);
    // A one-round run continued by the two-round budget: the same model as
    // both rounds at once (every draw is seeded by the run, not its length).
    let short = Entry::parse(&ENTRY.replace("rounds: 2", "rounds: 1"), std::path::Path::new("tiny_aggregate.yaml")).unwrap();
    let other = dir.path().join("other");
    let one = aggregate(&short.plan("tiny").unwrap(), None, &pretrained, &other.join("out"), &other.join("results")).unwrap().remove(0);
    assert_eq!(one.aggregation.as_ref().unwrap().rounds.len(), 1);
    assert_ne!(one.config_hash, m.config_hash, "the model's hash holds its rounds");
    let continued = aggregate(&plan, None, &pretrained, &other.join("out"), &other.join("results")).unwrap().remove(0);
    assert_eq!(continued.sha256, m.sha256);
    assert_eq!(continued.aggregation, m.aggregation);
    // A shorter budget after a longer one is refused: its checkpoint holds more.
    std::fs::remove_file(other.join("out/ant_walk_forward/model.json")).unwrap();
    let err = aggregate(&short.plan("tiny").unwrap(), None, &pretrained, &other.join("out"), &other.join("results")).unwrap_err().to_string();
    assert!(err.contains("holds 2 rounds, more than the budget's 1"), "{err}");
}

#[test]
fn an_aggregate_block_that_cannot_run_is_refused_with_its_field() {
    let bad = ENTRY.replace("held_out_every: 2", "held_out_every: 1");
    let err = Entry::parse(&bad, std::path::Path::new("tiny_aggregate.yaml")).unwrap_err().to_string();
    assert!(err.contains("learning.budgets.tiny.aggregate.held_out_every"), "{err}");
    let bad = ENTRY.replace("columns: [ant_walk_forward]\n        rounds", "columns: [ant_gttp]\n        rounds");
    let err = Entry::parse(&bad, std::path::Path::new("tiny_aggregate.yaml")).unwrap_err().to_string();
    assert!(err.contains("aggregate.columns: no column `ant_gttp`"), "{err}");
}
