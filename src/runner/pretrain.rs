//! `make pretrain`: trains a learning entry's agents (one per column), then
//! exports each column's task-agnostic proposal (proprioception → Gaussian,
//! distilled by BC alongside the agent) and policy with a manifest, under
//! `assets/pretrained/<column>/`, for Table 1's "pre-trained proposal" rows;
//! then each column's learned model (`pretrain_models`): trained on the
//! exported policy's episodes (`pretrain_model`) or taken from the agent's
//! run, which trained it in tandem (`tandem_model`).

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::train::{checkpoint_dir, net_episode, NetEpisode, Seeds};
use super::{RunOptions, results_rev};
use crate::catalogue::{Budget, Column, Jobs, Named, Plan};
use crate::env::Env;
use crate::job::TrainSpec;
use crate::learning::checkpoint;
use crate::nets::GaussianNet;
use crate::proposals::network::{EvalSummary, Manifest, MANIFEST_FILE, POLICY_FILE, PROPOSAL_FILE};
use crate::models::learned::weights::{ModelData, ModelManifest};
use crate::results::model_error::ALL_GROUPS;
use crate::results::{curves, ModelErrorRecord, Store};
use crate::Error;

/// Trains (or resumes) every job of `budget`, then exports, per column, the
/// seed whose final policy-mean return is highest.
pub fn pretrain(plan: &Plan, opts: &RunOptions, out: &Path, eval_episodes: usize) -> Result<Vec<Manifest>, Error> {
    let Jobs::Training(jobs) = &plan.jobs else {
        return Err(plan.entry.error("pre-training needs a learning entry (fix: experiments/pretrain.yaml)".into()));
    };
    let summary = super::run(plan, opts)?;
    if let Some((job, e)) = summary.failures.first() {
        return Err(Error::Job(format!("pre-training {job} failed: {e}")));
    }
    let budget = plan.budget.name();
    let store = Store::new(&opts.results_root, plan.entry.store_name());
    let mut columns: Vec<&str> = jobs.iter().map(|j| j.column.as_str()).collect();
    columns.dedup();
    let mut manifests = vec![];
    for col in columns {
        let mut best: Option<(&TrainSpec, f64)> = None;
        for job in jobs.iter().filter(|j| j.column == col) {
            let curve = store.load_curve(job)?;
            if !curves::complete(job, &curve) {
                return Err(Error::Job(format!("{col}: job {} has no complete curve; rerun `make pretrain`", job.id())));
            }
            let last = curve.last().expect("complete").proposal_return;
            if best.is_none_or(|(_, b)| last > b) {
                best = Some((job, last));
            }
        }
        let (job, _) = best.expect("a column has jobs");
        let m = export(job, &store, budget, &out.join(col), eval_episodes)?;
        let lengths = |e: &Option<EvalSummary>| e.as_ref().map_or(String::new(), |e| format!(" ({:.0} steps, {:.2} targets)", e.steps[0], e.targets[0]));
        eprintln!(
            "{col}: proposal {:.1} ± {:.1}{}, policy mean {:.1} ± {:.1}{} over {} episodes of {} steps -> {}",
            m.proposal_return[0],
            m.proposal_return[1],
            lengths(&m.proposal_eval),
            m.policy_mean_return[0],
            m.policy_mean_return[1],
            lengths(&m.policy_mean_eval),
            m.eval_episodes,
            m.eval_episode_length,
            out.join(col).display()
        );
        manifests.push(m);
    }
    Ok(manifests)
}

fn export(job: &TrainSpec, store: &Store, budget: &str, dir: &Path, eval_episodes: usize) -> Result<Manifest, Error> {
    let ckpt = checkpoint_dir(store, job);
    let (tensors, state) = checkpoint::load::<serde_json::Value>(&ckpt)?
        .ok_or_else(|| Error::Job(format!("{}: no checkpoint to export", ckpt.display())))?;
    let nn = |e: candle_core::Error| Error::Job(format!("{}: {e}", ckpt.display()));
    let body = job.body.load_in(job.world.as_ref())?;
    let task = job.task.make(body.as_ref())?;
    let mut env = Env::new(body.clone(), task);
    let (obs_len, proprio_len, action_len) = (env.layout().len(), body.proprio_layout().len(), body.action_len());
    let proposal = GaussianNet::saved(proprio_len, &job.learner.proposal_hidden, action_len, "proposal", &tensors).map_err(nn)?;
    let policy = GaussianNet::saved(obs_len, &job.learner.policy_hidden, action_len, "policy", &tensors).map_err(nn)?;

    let seeds = Seeds::of(job);
    let length = job.length.episode_length;
    let mut eval = |net: &GaussianNet, sample: bool| -> Result<Vec<NetEpisode>, Error> {
        let mut rng = ChaCha8Rng::seed_from_u64(seeds.learner ^ 0xe7a1);
        (0..eval_episodes).map(|k| net_episode(&mut env, net, seeds.eval_episode(1000 + k as u64), length, &mut rng, sample).map_err(nn)).collect()
    };
    let proposal_eval = summary(&eval(&proposal, true)?);
    let policy_eval = summary(&eval(&policy, false)?);

    std::fs::create_dir_all(dir).map_err(|e| Error::Results(format!("{}: {e}", dir.display())))?;
    let mut prop_map = std::collections::HashMap::new();
    proposal.params.save_into("proposal", &mut prop_map).map_err(nn)?;
    candle_core::safetensors::save(&prop_map, dir.join(PROPOSAL_FILE)).map_err(nn)?;
    let mut pol_map = std::collections::HashMap::new();
    policy.params.save_into("policy", &mut pol_map).map_err(nn)?;
    candle_core::safetensors::save(&pol_map, dir.join(POLICY_FILE)).map_err(nn)?;
    let counter = |k: &str| state.get(k).and_then(|v| v.as_u64()).unwrap_or(0);
    let manifest = Manifest {
        entry: job.entry.clone(),
        budget: budget.to_string(),
        column: job.column.clone(),
        series: job.series.clone(),
        bc_weight: job.learner.bc_weight,
        seed: job.seed,
        job_id: job.id(),
        config_hash: job.config_hash(),
        git_rev: results_rev().to_string(),
        env_steps: counter("env_steps"),
        learner_steps: state.pointer("/learner/steps").and_then(|v| v.as_u64()).unwrap_or(0),
        obs_len,
        proprio_len,
        action_len,
        proposal_hidden: job.learner.proposal_hidden.clone(),
        policy_hidden: job.learner.policy_hidden.clone(),
        eval_episodes,
        eval_episode_length: length,
        proposal_return: proposal_eval.ret,
        policy_mean_return: policy_eval.ret,
        proposal_eval: Some(proposal_eval),
        policy_mean_eval: Some(policy_eval),
        sha256: crate::pretrained::weights_sums(dir, &[PROPOSAL_FILE, POLICY_FILE])?,
    };
    let text = serde_json::to_string_pretty(&manifest).expect("a manifest serialises");
    // Written last and whole (a rename): a manifest names complete weights.
    let tmp = dir.join(format!("{MANIFEST_FILE}.tmp"));
    std::fs::write(&tmp, text + "\n").and_then(|_| std::fs::rename(&tmp, dir.join(MANIFEST_FILE))).map_err(|e| Error::Results(format!("{}: {e}", dir.display())))?;
    Ok(manifest)
}

/// Trains (or finds done) every column's model of `budget` into
/// `out/<column>/`, and stores their open-loop errors in the results store
/// (`<results>/<entry>/model_error.*`, what `mbrl model-error` draws).
pub fn pretrain_models(plan: &Plan, out: &Path, results_root: &Path) -> Result<Vec<ModelManifest>, Error> {
    let (entry, budget) = (plan.entry, plan.budget.name());
    let Budget::Learning(Named { spec: b, .. }) = plan.budget else {
        return Err(entry.error("pre-training needs a learning entry (fix: experiments/pretrain.yaml)".into()));
    };
    let Some(cfg) = &b.model else {
        return Ok(vec![]);
    };
    let columns: Vec<&Column> = entry.columns.iter().filter(|c| b.columns.as_ref().is_none_or(|ids| ids.contains(&c.id))).collect();
    let bad = columns.iter().find_map(|c| super::pretrain_model::validate(&cfg.for_column(&c.id)).err().map(|e| (c.id.clone(), e)));
    if let Some((col, msg)) = bad {
        return Err(Error::Catalogue { file: entry.source.display().to_string(), msg: format!("learning.budgets.{budget}.model.{msg} (column {col})") });
    }
    let checkpoints = Store::new(results_root, entry.store_name()).dir().join("checkpoints");
    let Jobs::Training(jobs) = &plan.jobs else {
        return Err(entry.error("pre-training needs a learning entry (fix: experiments/pretrain.yaml)".into()));
    };
    let manifests: Vec<ModelManifest> = columns
        .par_iter()
        .map(|col| {
            let (cfg, dir) = (cfg.for_column(&col.id), out.join(&col.id));
            match cfg.data {
                ModelData::PolicyEpisodes => super::pretrain_model::pretrain_column(&entry.id, budget, &cfg, col, &dir),
                ModelData::AgentReplay => super::tandem_model::export_column(&entry.id, budget, &cfg, jobs, col, &dir, &checkpoints),
            }
        })
        .collect::<Result<_, _>>()?;
    let mut records = vec![];
    for (m, col) in manifests.iter().zip(&columns) {
        let e = &m.eval;
        let all = std::iter::once((ALL_GROUPS, &e.learned, &e.hold_still)).chain(e.groups.iter().map(|g| (g.name.as_str(), &g.learned, &g.hold_still)));
        for (group, learned, still) in all {
            for (k, &h) in e.horizons.iter().enumerate() {
                records.push(ModelErrorRecord {
                    column: col.id.clone(),
                    body: col.body.name().to_string(),
                    task: col.task.name().to_string(),
                    group: group.to_string(),
                    horizon: h as u64,
                    learned: learned[k],
                    hold_still: still[k],
                    windows: e.windows as u64,
                    git_rev: m.git_rev.clone(),
                });
            }
        }
    }
    Store::new(results_root, entry.store_name()).save_model_error(&records)?;
    Ok(manifests)
}

/// Return, length and targets of evaluation episodes, each as mean and s.e.
fn summary(episodes: &[NetEpisode]) -> EvalSummary {
    let of = |f: fn(&NetEpisode) -> f64| mean_se(&episodes.iter().map(f).collect::<Vec<_>>());
    EvalSummary { ret: of(|e| e.ret), steps: of(|e| e.steps as f64), targets: of(|e| e.targets as f64) }
}

/// Mean and standard error (0 for a single value).
fn mean_se(xs: &[f64]) -> [f64; 2] {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    if xs.len() < 2 {
        return [mean, 0.0];
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    [mean, (var / n).sqrt()]
}

