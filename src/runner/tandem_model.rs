//! `make pretrain`, second half, for `model.data: agent_replay`: the learned
//! model a column's agent trained in tandem with its policy and critic, on
//! its own replay over the whole run (the paper's pre-trained model, App.
//! E), taken from the run's checkpoint as it stands. Read top to bottom:
//! load the model from the checkpoint, measure its open-loop error on fresh
//! episodes of the exported policy, save it with the record of its data.
//!
//! A column whose `model.json` has this configuration's hash (which holds
//! the checkpoint's env steps) is only evaluated again, so a run continued
//! past its export gives a new model.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::pretrain_model::{collect_data, exported_policy, measure_and_save, write_manifest, HashedConfig, ManifestJob, ModelRecord, MODEL_VERSION};
use crate::catalogue::{Column, ModelPretraining};
use crate::env::Env;
use crate::job::TrainSpec;
use crate::learning::{checkpoint, ModelLearner};
use crate::models::learned::weights::{load_model_manifest, ModelData, ModelDataRecord, ModelManifest, MODEL_MANIFEST_FILE};
use crate::models::learned::open_loop::open_loop_error;
use crate::models::learned::LearnedModel;
use crate::proposals::network::load_manifest;
use crate::tasks::TaskKind;
use crate::Error;

/// The parts of a training checkpoint's state this export reads.
#[derive(serde::Deserialize)]
struct RunCounters {
    env_steps: u64,
    episodes: u64,
    #[serde(default)]
    model_since: Option<u64>,
    #[serde(default)]
    resumed_at: Vec<u64>,
    #[serde(default)]
    curve: Vec<crate::learning::curve::CurvePoint>,
}

/// Exports column `col`'s tandem model into `dir` (which holds the exported
/// policy and its manifest), from the checkpoint under `checkpoints` of the
/// run among `jobs` that the manifest names, with that run's model settings.
pub fn export_column(entry: &str, budget: &str, cfg: &ModelPretraining, jobs: &[TrainSpec], col: &Column, dir: &Path, checkpoints: &Path) -> Result<ModelManifest, Error> {
    let policy_manifest = load_manifest(dir)?;
    let run = &policy_manifest.job_id;
    let job = jobs.iter().find(|j| j.id() == *run).ok_or_else(|| {
        Error::Job(format!("{}: the exported policy is from run {run}, which is not one of this budget's jobs (fix: `make pretrain` with this budget exports its own first)", dir.display()))
    })?;
    let tandem = match &job.model {
        Some(m) if !m.stochastic && m.ensemble <= 1 => m,
        Some(_) => return Err(Error::Job(format!("{}: run {run} learned a stochastic or ensemble model; the pre-trained model is one deterministic network (fix: `learned_model` without `stochastic` or `ensemble`)", dir.display()))),
        None => return Err(Error::Job(format!("{}: run {run} learns no model (fix: `model_in_tandem: true` in its budget, then rerun the agent; or `model.data: policy_episodes`)", dir.display()))),
    };
    let ckpt = checkpoints.join(run);
    let (tensors, state) = checkpoint::load::<RunCounters>(&ckpt)?
        .ok_or_else(|| Error::Job(format!("{}: no checkpoint of the agent's run {run} (fix: `make pretrain` trains it first)", ckpt.display())))?;
    if !tensors.contains_key("model.steps") {
        return Err(Error::Job(format!(
            "{}: the agent's run trained no model in tandem (fix: `model_in_tandem: true` in its budget, then rerun the agent; or `model.data: policy_episodes`)",
            ckpt.display()
        )));
    }
    let world = col.task.paper_world(col.body);
    let hashed = HashedConfig { version: MODEL_VERSION, body: col.body, task: col.task, world, config: cfg, data_policy_job: run, run_env_steps: Some(state.env_steps), task_revision: col.task.task_revision(col.body) };
    let config_hash = crate::job::hash_of(&hashed);
    let done = load_model_manifest(dir).ok().filter(|m| m.config_hash == config_hash);
    let failed = |e: String| Error::Job(format!("{}: {e}", col.id));
    let nn = |e: candle_core::Error| failed(e.to_string());
    let body = col.body.load_in(world.as_ref())?;
    let mut env = Env::new(body.clone(), col.task.make(body.as_ref())?);
    let full = env.layout().clone();

    // Fresh episodes of the exported policy (seeded by the hash): the
    // open-loop error's data, as the policy-episode models are measured.
    let policy = exported_policy(dir, &policy_manifest, full.len(), body.action_len())?;
    let mut rng = ChaCha8Rng::seed_from_u64(u64::from_str_radix(&config_hash[..16.min(config_hash.len())], 16).unwrap_or(0));
    let fresh = ModelPretraining { episodes: cfg.held_out, held_out: 0, min_steps: None, ..cfg.clone() };
    let test = collect_data(&mut env, &policy, &fresh, &mut rng).map_err(nn)?;
    if let Some(mut m) = done {
        eprintln!("{}: tandem model already exported ({}); evaluating it", col.id, dir.join(MODEL_MANIFEST_FILE).display());
        let mut model = LearnedModel::pretrained(dir, body.as_ref(), &full)?;
        m.eval = open_loop_error(&mut model, &full, &test, cfg.eval_horizon).map_err(failed)?;
        return Ok(m);
    }

    let learner = ModelLearner::load(&body, col.task == TaskKind::Gttp, tandem, "model", &tensors).map_err(nn)?;
    let (steps, eval) = measure_and_save(learner, body.as_ref(), &full, &test, cfg.eval_horizon, &col.id, dir)?;
    // Replay offered the run's steps as they came (the oldest evicted past
    // its capacity: 1M steps at the strong budget) to a model made at
    // `model_from`; at a resume without replay it started empty again.
    let model_from = state.model_since.unwrap_or(0);
    let record = ModelRecord {
        data_policy_job: run.clone(),
        data_episodes: state.episodes as usize,
        data_steps: state.env_steps as usize,
        learner_steps: steps,
        final_loss: state.curve.iter().rev().find_map(|p| p.model_loss).unwrap_or(f64::NAN),
        hidden: tandem.hidden.clone(),
        kinematics_hidden: (col.task == TaskKind::Gttp).then(|| tandem.kinematics_hidden.clone()),
        eval,
        data: Some(ModelDataRecord {
            source: ModelData::AgentReplay,
            run_job: run.clone(),
            env_steps: [0, state.env_steps],
            model_from,
            resumed_at: state.resumed_at.clone(),
            replay_kept: job.length.checkpoint_replay,
            batch: tandem.batch,
            sequence: job.learner.sequence,
        }),
        aggregation: None,
    };
    write_manifest(ManifestJob { entry, budget, column: &col.id, config_hash }, body.as_ref(), full.len(), record, dir)
}
