//! The pre-trained model learned in tandem (`model_in_tandem`, `model.data:
//! agent_replay`): a model-free agent's learner trains the model beside its
//! policy and critic from the first whole sequence in replay on, through a
//! kill and a resume; `make pretrain` exports that model with the record of
//! its data; one model step moves every trained parameter.

mod common;

use std::collections::HashMap;

use candle_core::Tensor;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use mbrl_amortize::bodies::BodyKind;
use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::job::TrainSpec;
use mbrl_amortize::learning::{checkpoint, ModelBatch, ModelConfig, ModelLearner};
use mbrl_amortize::models::learned::weights::{load_model_manifest, ModelData};
use mbrl_amortize::models::learned::{DynamicsLayout, Scales};
use mbrl_amortize::proposals::network::load_manifest;
use mbrl_amortize::results::Store;
use mbrl_amortize::runner::train::{checkpoint_dir, train};
use mbrl_amortize::runner::{self, RunOptions};

const ENTRY: &str = r#"
entry: tiny_tandem
title: Tiny tandem runs
kind: learning
needs: [learning]
columns:
  - {id: ant_walk_forward, label: Ant fwd, body: ant, task: walk_forward}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return]
  seeds: 1
  series:
    - {id: mpo, label: MPO, settings: {alpha: 1, beta: 0, p_plan: 0}}
  budgets:
    tiny:
      description: 400 steps, checkpoints every 200, replay left out of them.
      seeds: 1
      env_steps: 400
      episode_length: 100
      eval_every: 200
      eval_episodes: 1
      checkpoint_every: 200
      checkpoint_replay: false
      model_in_tandem: true
      learned_model: {hidden: [16], kinematics_hidden: [16], batch: 4}
      learner: &learner
        policy_hidden: [16]
        critic_hidden: [16]
        proposal_hidden: [16]
        batch: 4
        action_samples: 4
        min_replay_steps: 100
        replay_capacity: 1000
        actor_steps_per_learner_step: 4
      model: {data: agent_replay, episodes: 2, held_out: 1, episode_length: 30, action_noise: [0.0], steps: 0, eval_horizon: 5}
    model_free:
      description: The same without a model.
      seeds: 1
      env_steps: 200
      episode_length: 100
      eval_every: 200
      eval_episodes: 1
      checkpoint_every: 200
      learner: *learner
"#;

fn entry(yaml: &str) -> Result<Entry, String> {
    Entry::parse(yaml, std::path::Path::new("tiny_tandem.yaml")).map_err(|e| e.to_string())
}

fn job(budget: &str) -> TrainSpec {
    entry(ENTRY).unwrap().plan(budget).unwrap().jobs.training().unwrap()[0].clone()
}

fn saved(store: &Store, job: &TrainSpec) -> (HashMap<String, Tensor>, serde_json::Value) {
    checkpoint::load::<serde_json::Value>(&checkpoint_dir(store, job)).unwrap().expect("a checkpoint")
}

fn count(tensors: &HashMap<String, Tensor>, key: &str) -> u64 {
    checkpoint::read_u64(tensors, key).unwrap()
}

#[test]
fn a_model_free_agent_trains_its_model_in_tandem_through_a_kill_and_a_resume() {
    let (tandem, free) = (job("tiny"), job("model_free"));
    assert!(tandem.model.is_some() && tandem.planning.is_none() && tandem.p_plan == 0.0);
    let dir = common::tempdir().unwrap();
    let free_store = Store::new(&dir.path().join("free"), &free.entry);
    train(&free, &free_store, None).unwrap();
    assert!(!saved(&free_store, &free).0.contains_key("model.steps"), "a model-free budget learns no model");

    let store = Store::new(&dir.path().join("tandem"), &tandem.entry);
    assert!(!train(&tandem, &store, Some(2)).unwrap().complete, "killed after 2 episodes");
    let done = train(&tandem, &store, None).unwrap();
    assert!(done.complete);
    let (tensors, state) = saved(&store, &tandem);
    let since = state["model_since"].as_u64().expect("the run records where the model's data began");
    assert!((100..=200).contains(&since), "the model starts with the learner, once replay holds 100 steps: {since}");
    assert_eq!(state["resumed_at"], serde_json::json!([200]), "the resume is recorded");
    // One model step per learner step from the model's first on: the learner
    // steps before it are those made before replay held a whole sequence.
    let (model_steps, learner_steps) = (count(&tensors, "model.steps"), state["learner"]["steps"].as_u64().unwrap());
    assert!(model_steps > 0 && learner_steps - model_steps <= 1, "model {model_steps}, learner {learner_steps}");
    assert!(done.curve.last().unwrap().model_loss.is_some_and(f64::is_finite));
}

#[test]
fn make_pretrain_exports_the_tandem_model_with_the_record_of_its_data() {
    let e = entry(ENTRY).unwrap();
    let plan = e.plan("tiny").unwrap();
    let dir = common::tempdir().unwrap();
    let (results, out) = (dir.path().join("results"), dir.path().join("assets"));
    let opts = RunOptions { results_root: results.clone(), progress: false, shard: None };
    let agents = runner::pretrain::pretrain(&plan, &opts, &out, 1).unwrap();
    // The agent's manifest records its evaluation episodes' lengths and targets beside their return.
    let agent = load_manifest(&out.join("ant_walk_forward")).unwrap();
    assert_eq!(agent, agents[0]);
    for (ret, eval) in [(agent.policy_mean_return, &agent.policy_mean_eval), (agent.proposal_return, &agent.proposal_eval)] {
        let eval = eval.as_ref().expect("an evaluation summary");
        assert_eq!(eval.ret, ret);
        assert!(eval.steps[0] >= 1.0 && eval.steps[0] <= 100.0 && eval.targets == [0.0, 0.0], "{eval:?}");
    }
    let manifests = runner::pretrain::pretrain_models(&plan, &out, &results).unwrap();
    let job = &plan.jobs.training().unwrap()[0];
    let (tensors, state) = saved(&Store::new(&results, &job.entry), job);
    let m = load_model_manifest(&out.join("ant_walk_forward")).unwrap();
    assert_eq!(m, manifests[0]);
    let data = m.data.expect("the data's record");
    assert_eq!(data.source, ModelData::AgentReplay);
    assert_eq!((data.run_job.as_str(), m.data_policy_job.as_str()), (job.id().as_str(), job.id().as_str()));
    assert_eq!(data.env_steps, [0, 400], "replay's steps, the run's first to its last");
    assert_eq!(data.model_from, state["model_since"].as_u64().unwrap());
    assert!(data.model_from > 0 && data.model_from <= 200 && !data.replay_kept);
    assert_eq!(m.learner_steps, count(&tensors, "model.steps"));
    assert_eq!((data.batch, data.sequence, m.hidden.as_slice()), (4, 10, &[16][..]));
    assert!(m.eval.windows > 0 && m.eval.learned.iter().all(|x| x.is_finite()));
    // The exported weights are the checkpoint's model.
    let path = out.join("ant_walk_forward/model.safetensors");
    let exported = candle_core::safetensors::load(&path, &mbrl_amortize::nets::DEVICE).unwrap();
    let bits = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let weights: Vec<&String> = exported.keys().filter(|k| !k.contains(".scales.")).collect();
    assert!(weights.len() >= 4);
    for k in weights {
        assert_eq!(bits(&exported[k]), bits(&tensors[&format!("model.{k}")]), "{k} is not the checkpoint's");
    }
    // Exported again from the same checkpoint, it is only evaluated: the file is not rewritten.
    let written = std::fs::metadata(&path).unwrap().modified().unwrap();
    let again = runner::pretrain::pretrain_models(&plan, &out, &results).unwrap();
    assert_eq!((again[0].config_hash.as_str(), std::fs::metadata(&path).unwrap().modified().unwrap()), (m.config_hash.as_str(), written));
}

#[test]
fn agent_replay_without_a_model_in_tandem_is_refused_with_the_fix() {
    let yaml = ENTRY.replacen("      model_in_tandem: true\n", "", 1);
    let err = entry(&yaml).and_then(|e| e.plan("tiny").map(|_| ()).map_err(|e| e.to_string())).err().expect("refused");
    assert!(err.contains("model.data") && err.contains("model_in_tandem: true"), "{err}");
}

/// A frozen layer once went unseen: after one step of the multi-step loss,
/// every weight of every dynamics group and of both forward-kinematics
/// networks has moved (the input scales are fitted, not trained).
#[test]
fn one_model_learner_step_moves_every_trained_parameter() {
    let body = BodyKind::Ant.load().unwrap();
    let layout = DynamicsLayout::of(body.as_ref());
    let config = ModelConfig { hidden: vec![16, 16], kinematics_hidden: vec![16, 16], batch: 4, ..ModelConfig::default() };
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut learner = ModelLearner::build(&body, true, Scales::unit(layout.proprio_len), &config, &mut rng).unwrap();
    let (p, a, t) = (layout.proprio_len, layout.action_len, config.sequence);
    let mut u = |n: usize| (0..n).map(|_| rng.random_range(-0.5..0.5)).collect::<Vec<f64>>();
    let states: Vec<Vec<f64>> = (0..4).map(|_| u((t + 1) * p)).collect();
    let actions: Vec<Vec<f64>> = (0..4).map(|_| u(t * a)).collect();
    let batch = ModelBatch { states: states.iter().map(Vec::as_slice).collect(), actions: actions.iter().map(Vec::as_slice).collect(), steps: t + 1 };
    let weights = |l: &ModelLearner| {
        let mut map = HashMap::new();
        l.save_into("model", &mut map).unwrap();
        map.into_iter()
            .filter(|(k, _)| (k.starts_with("model.dynamics.") || k.starts_with("model.kinematics.")) && !k.contains(".scales."))
            .map(|(k, v)| (k, v.flatten_all().unwrap().to_dtype(candle_core::DType::F64).unwrap().to_vec1::<f64>().unwrap()))
            .collect::<HashMap<String, Vec<f64>>>()
    };
    let before = weights(&learner);
    learner.step(&batch).unwrap();
    let after = weights(&learner);
    let kinematics = before.keys().filter(|k| k.starts_with("model.kinematics.")).count();
    assert!(kinematics >= 2 && before.len() - kinematics >= 2, "{:?}", before.keys().collect::<Vec<_>>());
    let still: Vec<&String> = before.keys().filter(|k| before[*k] == after[*k]).collect();
    assert!(still.is_empty(), "not moved by a step: {still:?}");
}
