//! Job ids seed every random stream and name every results file: a
//! refactor must leave them alone. These ids were computed by the build
//! before the catalogue and the jobs were restructured (one pipeline), from
//! the same YAML; a change here changes every stored number, so it must be
//! deliberate (a `RESULTS_VERSION` or `TRAINING_VERSION` bump, results
//! regenerated).
//!
//! The world joined the hash when the corridor and the dm_control arena's
//! floor were built (docs/world.md): a job hashes its world unless it is the
//! open plane every job had before, so the open plane's jobs keep the ids
//! pinned here before, and only the jobs whose world changed have new ones.
//!
//! A task's revision for a body (`TaskKind::task_revision`) joined it the
//! same way: the GTTP jobs' first target moved under the agent (the text's
//! phase 0) and the OP3 walking reward's pose term became positive, so
//! those jobs have new ids (the OP3 GTTP ones here were ce0a7626d4077765,
//! b9be98dc38889d34 and 0053daa9694009f6) and every other job keeps its own.

use std::path::Path;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::job::Job;

const EVALUATION: &str = r#"
entry: pinned
title: job ids pinned across builds
seed: 7
columns: [{id: fwd, label: Ant fwd, body: ant, task: walk_forward}, {id: gttp, label: OP3 GTTP, body: op3, task: gttp}]
rows:
  [{id: gaussian, model: none, planner: none, proposal: gaussian}, {id: smc, model: ground_truth, planner: smc, proposal: gaussian},
   {id: cem, model: ground_truth, planner: cem, proposal: gaussian}]
sweep: {horizon: [5], samples: [20], proposal_std: [0.5], temperature: [0.1], elite_fraction: [0.25], iterations: [2], init_std: [1.0]}
budgets:
  tiny:
    description: tiny
    episodes: 2
    episode_length: 10
    per_row: {cem: {warm_start: [true], fall_termination: [false]}}
    per_column: {fwd: {world: {walls: none, floor: body, solver: default}}}
  tiny_paper_world:
    description: tiny, in the paper's world
    episodes: 2
    episode_length: 10
    per_row: {cem: {warm_start: [true], fall_termination: [false]}}
"#;

const LEARNING: &str = r#"
entry: pinned_learning
title: training job ids pinned across builds
kind: learning
needs: [learning]
seed: 11
columns:
  - {id: fwd, label: Ant fwd, body: ant, task: walk_forward}
learning:
  x: env_steps
  metrics: [actor_return]
  seeds: 1
  series:
    - {id: mpo, label: MPO, settings: {alpha: 1, beta: 0, p_plan: 0}}
    - {id: mpc_mpo_bc, label: MPC+MPO+BC, settings: {beta: [0.1], p_plan: 0.5, samples: 50}}
  budgets:
    tiny:
      description: tiny
      seeds: 1
      env_steps: 1000
      episode_length: 50
      eval_every: 500
      checkpoint_every: 500
      learner: {batch: 8, policy_hidden: [16]}
      planner: {horizon: 5}
"#;

#[test]
fn evaluation_job_ids_and_hashed_settings_are_the_pinned_ones() {
    let entry = Entry::parse(EVALUATION, Path::new("pinned.yaml")).unwrap();
    let plan = entry.plan("tiny").unwrap();
    let lines = plan.jobs.describe();
    let want = [
        r#"fd6e66c8127e72b8 gaussian fwd {"proposal_std":0.5,"horizon":null,"samples":null,"temperature":null,"elite_fraction":null,"iterations":null,"init_std":null}"#,
        r#"4088345b038d1732 smc fwd {"proposal_std":0.5,"horizon":5,"samples":20,"temperature":0.1,"elite_fraction":null,"iterations":null,"init_std":null}"#,
        r#"d0aa71d52cb74784 cem fwd {"proposal_std":0.5,"horizon":5,"samples":20,"temperature":null,"elite_fraction":0.25,"iterations":2,"init_std":1.0,"warm_start":true,"fall_termination":false}"#,
        r#"1c9cc5d9e05d9673 gaussian gttp {"proposal_std":0.5,"horizon":null,"samples":null,"temperature":null,"elite_fraction":null,"iterations":null,"init_std":null}"#,
        r#"ddf2801e90d75805 smc gttp {"proposal_std":0.5,"horizon":5,"samples":20,"temperature":0.1,"elite_fraction":null,"iterations":null,"init_std":null}"#,
        r#"3d6852d8c92d8376 cem gttp {"proposal_std":0.5,"horizon":5,"samples":20,"temperature":null,"elite_fraction":0.25,"iterations":2,"init_std":1.0,"warm_start":true,"fall_termination":false}"#,
    ];
    assert_eq!(lines, want);
    // The Ant walking in the corridor on the arena's floor: new ids; the OP3's
    // GTTP world is the open plane, whose ids are the plain budget's.
    let paper = entry.plan("tiny_paper_world").unwrap().jobs.describe();
    let ids: Vec<&str> = paper.iter().map(|l| l.split(' ').next().unwrap()).collect();
    assert_eq!(ids, ["63e77c4dfb3a278b", "882d177b268c87b2", "63ebf228d6e04dd3", "1c9cc5d9e05d9673", "ddf2801e90d75805", "3d6852d8c92d8376"]);
}

#[test]
fn training_job_ids_are_the_pinned_ones() {
    let entry = Entry::parse(LEARNING, Path::new("pinned_learning.yaml")).unwrap();
    let plan = entry.plan("tiny").unwrap();
    let ids: Vec<String> = plan.jobs.training().unwrap().iter().map(Job::id).collect();
    // Ant walking trains in the corridor: ids new with the world (were
    // 23f96411381837dd and 0eba4e7516b49e82 on the open plane).
    assert_eq!(ids, ["592b483e6143441a", "1f8f74c8d9e6934e"]);
}

/// The strong pre-training runs' checkpoints and curves are committed under
/// `results/pretrain/` so that a later run continues them. The first six
/// were trained on the open plane without a learned model; the strong runs
/// now train their model in tandem (`model_in_tandem`), and five of the six
/// are in a new world (the Ant's arena floor, the walking corridors), so
/// every id is new and no old checkpoint is resumed into a run it is not.
/// The Ant walking runs of the new ids are committed as they go. The other
/// four changed again with their tasks' revision (`TaskKind::task_revision`:
/// the GTTP first target, the OP3 walking pose term; they were
/// 9372eb7642983327, ff45344a685474ad, 1f638fbcc9eeae97 and
/// e2cb4e188327aee6, none of them committed); the Ant walking runs' did not.
/// The three OP3 runs changed once more with their policy head's start
/// (`learner_per_column`: acme's small head; they were 53f8801e093fe7bc,
/// whose 120k checkpoint stays committed as the record, 77fdd29638d59c8b
/// and 10a1f634f38b0508), and again with that head's σ (0.02 where it was
/// 0.05: 6c308a66a71ff0d7, whose 100k checkpoint stays committed as the
/// record, 1cebcb1800670a7c and acaf377514770496, never started).
#[test]
fn the_strong_pretraining_jobs_resume_only_the_checkpoints_of_their_own_runs() {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/pretrain.yaml"));
    let entry = Entry::parse(&std::fs::read_to_string(path).unwrap(), path).unwrap();
    let plan = entry.plan("strong").unwrap();
    let jobs = plan.jobs.training().unwrap();
    let ids: Vec<String> = jobs.iter().map(Job::id).collect();
    assert_eq!(ids, ["76417d372445878b", "80acd13c8c628ac8", "7f0a5bc8f6543e1b", "76a7f766d6d44db2", "0d9faae3bc6f5811", "a544448063110c42"]);
    assert!(jobs.iter().all(|j| j.model.is_some() && j.planning.is_none()), "every strong run learns its model in tandem, and none plans");
    let open_plane = ["d4cbf2bebb3db2ba", "fa6e766d798ba149", "87a0a287278b19f8", "97268553725a42f6", "70aaf24aa3aebedc", "e27ea46dc9959c83"];
    for id in open_plane {
        let ckpt = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/pretrain/checkpoints").join(id);
        assert!(ckpt.join("state.json").is_file() && ckpt.join("tensors.safetensors").is_file(), "{} is not committed", ckpt.display());
    }
    assert!(ids.iter().all(|id| !open_plane.contains(&id.as_str())), "no open-plane, model-free checkpoint resumes a tandem run");
}
