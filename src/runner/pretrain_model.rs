//! `make pretrain`, second half: each column's learned model (Table 1's
//! "pre-trained model" rows), trained on data of the column's trained agent.
//! Read top to bottom: collect episodes with the exported policy (plus
//! action noise), fit the scales, train the dynamics (and, for
//! go-to-target-pose, the kinematics) networks by the multi-step loss,
//! measure the open-loop error on held-out episodes, save.
//!
//! A column whose `model.json` has this configuration's hash is done: it is
//! only evaluated again, so a killed run resumes at the first unfinished
//! column.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

use super::results_rev;
use crate::bodies::world::World;
use crate::bodies::{clip_unit, BodyKind};
use crate::catalogue::ModelPretraining;
use crate::catalogue::Column;
use crate::env::Env;
use crate::learning::{ModelBatch, ModelLearner};
use crate::models::learned::open_loop::{open_loop_error, Episode};
use crate::models::learned::weights::{load_model_manifest, save_model, ModelManifest, OpenLoopError, MODEL_MANIFEST_FILE};
use crate::models::learned::{DynamicsLayout, LearnedModel, Scales};
use crate::nets::GaussianNet;
use crate::proposals::network::{load_manifest, Manifest, POLICY_FILE};
use crate::tasks::TaskKind;
use crate::Error;

/// Bumped whenever a change makes earlier pre-trained models stale.
pub const MODEL_VERSION: u32 = 2;

/// What a pre-trained model's configuration hash reads.
#[derive(Serialize)]
pub(super) struct HashedConfig<'a> {
    pub version: u32,
    pub body: BodyKind,
    pub task: TaskKind,
    /// Absent for the open plane, where every model before worlds was trained.
    #[serde(skip_serializing_if = "crate::job::open_plane_or_none")]
    pub world: Option<World>,
    pub config: &'a ModelPretraining,
    pub data_policy_job: &'a str,
    /// A tandem model's: the checkpoint's env steps it was taken at (absent
    /// for a model trained on the policy's episodes, which keep their hashes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub run_env_steps: Option<u64>,
    /// [`TaskKind::task_revision`]; absent at 0, where models keep their hashes.
    #[serde(skip_serializing_if = "crate::job::is_zero")]
    pub task_revision: u32,
}

/// The settings `pretrain_column` cannot run with, named with the fix.
pub(super) fn validate(cfg: &ModelPretraining) -> Result<(), String> {
    let l = &cfg.learner;
    let checks = [
        (l.sequence >= 2, "learner.sequence: a window needs at least 2 states (the paper: 10)"),
        (l.batch >= 1, "learner.batch: at least 1 sequence per step"),
        (!l.hidden.is_empty() && !l.kinematics_hidden.is_empty(), "learner.hidden / kinematics_hidden: at least one layer width each"),
        (cfg.eval_horizon >= 1, "eval_horizon: at least 1 step"),
        (cfg.held_out >= 1 && (cfg.episodes > cfg.held_out || cfg.min_steps.is_some_and(|m| m > 0)), "held_out: at least 1 episode, and fewer than `episodes` (or set `min_steps`)"),
        (cfg.episode_length >= l.sequence, "episode_length: at least `learner.sequence` steps"),
    ];
    match checks.iter().find(|(ok, _)| !ok) {
        Some((_, msg)) => Err(msg.to_string()),
        None => Ok(()),
    }
}

pub(super) fn pretrain_column(entry: &str, budget: &str, cfg: &ModelPretraining, col: &Column, dir: &Path) -> Result<ModelManifest, Error> {
    let policy_manifest = load_manifest(dir)?;
    let world = col.task.paper_world(col.body);
    let hashed = HashedConfig { version: MODEL_VERSION, body: col.body, task: col.task, world, config: cfg, data_policy_job: &policy_manifest.job_id, run_env_steps: None, task_revision: col.task.task_revision(col.body) };
    let config_hash = crate::job::hash_of(&hashed);
    let done = load_model_manifest(dir).ok().filter(|m| m.config_hash == config_hash);
    let nn = |e: candle_core::Error| Error::Job(format!("{}: {e}", col.id));
    let body = col.body.load_in(world.as_ref())?;
    let task = col.task.make(body.as_ref())?;
    let mut env = Env::new(body.clone(), task);
    let full = env.layout().clone();
    let mut rng = ChaCha8Rng::seed_from_u64(u64::from_str_radix(&config_hash[..16.min(config_hash.len())], 16).unwrap_or(0));

    // 1. Data: the trained policy's samples, with extra action noise by episode.
    let policy = exported_policy(dir, &policy_manifest, full.len(), body.action_len())?;
    let mut episodes = collect_data(&mut env, &policy, cfg, &mut rng).map_err(nn)?;
    let held_out = cfg.held_out.min(episodes.len().saturating_sub(1));
    let test = episodes.split_off(episodes.len() - held_out);
    let train = episodes;
    let data_steps: usize = train.iter().map(Episode::steps).sum();

    // A model trained for this configuration: only its evaluation is redone
    // (on the same held-out episodes: the data above is seeded by the hash),
    // so the stored errors are always this build's measure.
    if let Some(mut m) = done {
        eprintln!("{}: model already trained ({}); evaluating it", col.id, dir.join(MODEL_MANIFEST_FILE).display());
        let mut model = LearnedModel::pretrained(dir, body.as_ref(), &full)?;
        m.eval = open_loop_error(&mut model, &full, &test, cfg.eval_horizon).map_err(|e| Error::Job(format!("{}: {e}", col.id)))?;
        return Ok(m);
    }

    // 2. Networks, with scales fitted on the training data.
    let layout = DynamicsLayout::of(body.as_ref());
    let p = layout.proprio_len;
    let pairs = train.iter().flat_map(|e| (0..e.steps()).map(move |t| (&e.proprio[t * p..(t + 1) * p], &e.proprio[(t + 1) * p..(t + 2) * p])));
    let scales = Scales::fit(&layout, pairs);
    let mut learner = ModelLearner::build(&body, col.task == TaskKind::Gttp, scales, &cfg.learner, &mut rng).map_err(nn)?;

    // 3. The multi-step loss over windows of T steps drawn uniformly.
    let t = cfg.learner.sequence;
    let windows = windows(&train, t);
    if windows.is_empty() {
        return Err(Error::Job(format!("{}: no training window of {t} steps in the data", col.id)));
    }
    let final_loss = train_model(&mut learner, cfg, &train, &windows, &layout, &col.id, &mut rng)?;

    // 4. Open-loop error on the held-out episodes, through the planners' model.
    let (steps, eval) = measure_and_save(learner, body.as_ref(), &full, &test, cfg.eval_horizon, &col.id, dir)?;
    let record = ModelRecord {
        data_policy_job: policy_manifest.job_id.clone(),
        data_episodes: train.len(),
        data_steps,
        learner_steps: steps,
        final_loss,
        hidden: cfg.learner.hidden.clone(),
        kinematics_hidden: (col.task == TaskKind::Gttp).then(|| cfg.learner.kinematics_hidden.clone()),
        eval,
        data: None,
        aggregation: None,
    };
    write_manifest(ManifestJob { entry, budget, column: &col.id, config_hash }, body.as_ref(), full.len(), record, dir)
}

/// A trained model's open-loop error on `test` (windows of `horizon` steps),
/// its networks then saved into `dir`: its learner steps and the error.
pub(super) fn measure_and_save(learner: ModelLearner, body: &dyn crate::bodies::Body, full: &crate::obs::ObsLayout, test: &[Episode], horizon: usize, column: &str, dir: &Path) -> Result<(u64, OpenLoopError), Error> {
    let failed = |e: String| Error::Job(format!("{column}: {e}"));
    let steps = learner.steps;
    let (dynamics, kinematics) = learner.into_nets();
    let mut model = LearnedModel::new(dynamics, kinematics, body, full).map_err(|e| failed(e.to_string()))?;
    let eval = open_loop_error(&mut model, full, test, horizon).map_err(failed)?;
    save_model(dir, model.dynamics(), model.kinematics())?;
    Ok((steps, eval))
}

/// The policy `make pretrain`'s first half exported into `dir`, its weights checked.
pub(super) fn exported_policy(dir: &Path, manifest: &Manifest, obs_len: usize, action_len: usize) -> Result<GaussianNet, Error> {
    let path = dir.join(POLICY_FILE);
    crate::pretrained::check_weights(&path, &manifest.sha256)?;
    let nn = |e: candle_core::Error| Error::Job(format!("{}: {e}", path.display()));
    let weights = candle_core::safetensors::load(&path, &crate::nets::DEVICE).map_err(nn)?;
    GaussianNet::saved(obs_len, &manifest.policy_hidden, action_len, "policy", &weights).map_err(nn)
}

/// The trained policy's episodes, with extra action noise by episode:
/// `episodes` of them, and with `min_steps`, more until the ones before the
/// held-out tail hold that many steps (at most 100 times as many).
pub(super) fn collect_data(env: &mut Env, policy: &GaussianNet, cfg: &ModelPretraining, rng: &mut ChaCha8Rng) -> candle_core::Result<Vec<Episode>> {
    let mut episodes: Vec<Episode> = vec![];
    let enough = |eps: &[Episode]| {
        let train: usize = eps.iter().rev().skip(cfg.held_out).map(Episode::steps).sum();
        eps.len() >= cfg.episodes && cfg.min_steps.is_none_or(|m| train >= m)
    };
    while !enough(&episodes) && episodes.len() < 100 * cfg.episodes {
        let k = episodes.len();
        let noise = cfg.action_noise.get(k % cfg.action_noise.len().max(1)).copied().unwrap_or(0.0);
        let seed = rng.random();
        episodes.push(collect(env, policy, seed, cfg.episode_length, noise, rng)?);
    }
    Ok(episodes)
}

/// Every window of `t` steps in `episodes`: (episode, first step).
pub(super) fn windows(episodes: &[Episode], t: usize) -> Vec<(usize, usize)> {
    episodes.iter().enumerate().flat_map(|(i, e)| (0..(e.steps() + 1).saturating_sub(t - 1)).map(move |s| (i, s))).collect()
}

/// The windows `picks` of `t` steps of `episodes`, as the model learner reads them.
pub(super) fn batch_of<'a>(episodes: &'a [Episode], picks: &[(usize, usize)], t: usize, layout: &DynamicsLayout) -> ModelBatch<'a> {
    let (p, a) = (layout.proprio_len, layout.action_len);
    ModelBatch {
        states: picks.iter().map(|&(i, s)| &episodes[i].proprio[s * p..(s + t) * p]).collect(),
        actions: picks.iter().map(|&(i, s)| &episodes[i].actions[s * a..(s + t - 1) * a]).collect(),
        steps: t,
    }
}

/// `cfg.steps` steps of the multi-step loss over windows of T steps drawn
/// uniformly; returns the mean loss of the last 100.
fn train_model(learner: &mut ModelLearner, cfg: &ModelPretraining, train: &[Episode], windows: &[(usize, usize)], layout: &DynamicsLayout, column: &str, rng: &mut ChaCha8Rng) -> Result<f64, Error> {
    let nn = |e: candle_core::Error| Error::Job(format!("{column}: {e}"));
    let t = cfg.learner.sequence;
    let mut recent = vec![];
    for step in 0..cfg.steps {
        let picks: Vec<(usize, usize)> = (0..cfg.learner.batch).map(|_| windows[rng.random_range(0..windows.len())]).collect();
        let m = learner.step(&batch_of(train, &picks, t, layout)).map_err(nn)?;
        recent.push(m.dynamics_loss);
        if recent.len() > 100 {
            recent.remove(0);
        }
        if (step + 1) % 1000 == 0 || step + 1 == cfg.steps {
            eprintln!(
                "{column}: model step {}/{}: multi-step loss {:.4}, kinematics {:.4} + {:.4}",
                step + 1,
                cfg.steps,
                m.dynamics_loss,
                m.kinematics_position_loss,
                m.kinematics_orientation_loss
            );
        }
    }
    Ok(recent.iter().sum::<f64>() / recent.len().max(1) as f64)
}

/// The job a model manifest names.
pub(super) struct ManifestJob<'a> {
    pub entry: &'a str,
    pub budget: &'a str,
    pub column: &'a str,
    pub config_hash: String,
}

/// What a model learned from and how far: the fields of a manifest each
/// writer fills its own way.
pub(super) struct ModelRecord {
    pub data_policy_job: String,
    pub data_episodes: usize,
    pub data_steps: usize,
    pub learner_steps: u64,
    pub final_loss: f64,
    pub hidden: Vec<usize>,
    pub kinematics_hidden: Option<Vec<usize>>,
    pub eval: OpenLoopError,
    pub data: Option<crate::models::learned::weights::ModelDataRecord>,
    pub aggregation: Option<crate::models::learned::weights::AggregationRecord>,
}

/// Writes the manifest of the model saved in `dir`: `job`, the results'
/// revision, `body`'s sizes beside the whole observation's `obs_len`, the
/// weights' sums and `record`. Written last: a model.json with this hash
/// means the weights beside it are complete. Says the model's error at 10
/// steps (or its longest).
pub(super) fn write_manifest(job: ManifestJob<'_>, body: &dyn crate::bodies::Body, obs_len: usize, record: ModelRecord, dir: &Path) -> Result<ModelManifest, Error> {
    let ModelRecord { data_policy_job, data_episodes, data_steps, learner_steps, final_loss, hidden, kinematics_hidden, eval, data, aggregation } = record;
    let manifest = ModelManifest {
        entry: job.entry.to_string(),
        budget: job.budget.to_string(),
        column: job.column.to_string(),
        config_hash: job.config_hash,
        git_rev: results_rev().to_string(),
        data_policy_job,
        data_episodes,
        data_steps,
        learner_steps,
        final_loss,
        obs_len,
        proprio_len: body.proprio_layout().len(),
        action_len: body.action_len(),
        hidden,
        kinematics_hidden,
        eval,
        sha256: crate::pretrained::weights_sums(dir, &[crate::models::learned::weights::MODEL_FILE])?,
        data,
        aggregation,
    };
    let text = serde_json::to_string_pretty(&manifest).expect("a manifest serialises");
    let tmp = dir.join(format!("{MODEL_MANIFEST_FILE}.tmp"));
    std::fs::write(&tmp, text + "\n").and_then(|_| std::fs::rename(&tmp, dir.join(MODEL_MANIFEST_FILE))).map_err(|e| Error::Results(format!("{}: {e}", dir.display())))?;
    let eval = &manifest.eval;
    let h = eval.horizons.iter().position(|&h| h == 10).unwrap_or(eval.horizons.len() - 1);
    eprintln!("{}: open-loop error at {} steps {:.3} (holding still: {:.3}) -> {}", manifest.column, eval.horizons[h], eval.learned[h], eval.hold_still[h], dir.display());
    Ok(manifest)
}

fn collect(env: &mut Env, policy: &GaussianNet, seed: u64, length: usize, noise: f64, rng: &mut ChaCha8Rng) -> candle_core::Result<Episode> {
    let (obs_len, p) = (env.layout().len(), env.body().proprio_layout().len());
    let mut action = vec![0.0; policy.actions()];
    let first = env.reset(seed).to_vec();
    let mut e = Episode { proprio: first[..p].to_vec(), obs: first, actions: vec![], achieved: vec![] };
    let normal = Normal::new(0.0, noise.max(1e-12)).expect("a finite std");
    for _ in 0..length {
        let obs = &e.obs[e.obs.len() - obs_len..];
        policy.act(obs, obs_len, rng, false, &mut action, None)?;
        if noise > 0.0 {
            action.iter_mut().for_each(|x| *x += normal.sample(rng));
        }
        clip_unit(&mut action);
        let step = env.step(&action);
        if step.warnings > 0 {
            // MuJoCo reset a diverging state: the jump is not dynamics to learn.
            break;
        }
        e.actions.extend_from_slice(&action);
        e.achieved.push(step.achieved);
        e.obs.extend_from_slice(env.obs());
        e.proprio.extend_from_slice(&env.obs()[..p]);
        if step.terminated {
            break;
        }
    }
    Ok(e)
}

