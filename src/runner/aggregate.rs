//! `mbrl aggregate`: data aggregation for the pre-trained model, a
//! deviation from the paper (whose model learns from its agent's replay
//! alone; docs/deviations.md). Per column, read top to bottom: start from
//! the committed model (`make pretrain`'s), collect fresh episodes of the
//! exported policy (the agent's replay is not kept), then per round plan
//! with SMC over the current model in the simulator, one batch of episodes
//! per proposal, add them to the data, and refit by the multi-step loss,
//! measuring the held-out loss as it trains. Every round ends in a
//! checkpoint, so a killed run resumes at its first unfinished round.

use std::collections::HashMap;
use std::path::Path;

use candle_core::Tensor;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::pretrain_model::{batch_of, collect_data, exported_policy, windows, write_manifest, ManifestJob, ModelRecord};
use crate::bodies::{clip_unit, Body};
use crate::catalogue::{Aggregation, Budget, Column, ModelPretraining, Named, Plan};
use crate::results::Store;
use rayon::prelude::*;
use crate::env::Env;
use crate::evaluation_agent::EvaluationAgent;
use crate::job::{Key, ProposalKind, SettingValue, Settings};
use crate::learning::{checkpoint, ModelConfig, ModelLearner};
use crate::models::learned::open_loop::{open_loop_error, Episode};
use crate::models::learned::weights::{load_model_manifest, read_nets, save_model, AggregationRecord, AggregationRound, HeldOutPoint, ModelManifest, PlannerEpisode};
use crate::models::learned::LearnedModel;
use crate::proposals::network::{load_manifest, NetworkProposal};
use crate::proposals::{Gaussian, Proposal};
use crate::tasks::TaskKind;
use crate::Error;

/// Bumped whenever a change makes earlier aggregated models stale.
pub const AGGREGATION_VERSION: u32 = 1;

/// What an aggregated model's configuration hash reads.
#[derive(Serialize)]
struct HashedConfig<'a> {
    version: u32,
    column: &'a str,
    base_model: &'a str,
    policy_job: &'a str,
    config: &'a Aggregation,
    /// [`crate::tasks::TaskKind::task_revision`]: its episodes are collected
    /// under the current task; absent at 0, where models keep their hashes.
    #[serde(skip_serializing_if = "crate::job::is_zero")]
    task_revision: u32,
}

/// The checkpoint's state: the rounds done, for the run's hash.
#[derive(Serialize, Deserialize)]
struct RoundsDone {
    config_hash: String,
    rounds: Vec<AggregationRound>,
}

/// The data: the policy's episodes and every round's planner episodes,
/// each split into training and held-out ones.
struct Data {
    train: Vec<Episode>,
    held_policy: Vec<Episode>,
    held_planner: Vec<Episode>,
    /// Planner episodes in the order collected (what the checkpoint keeps).
    planner: Vec<Episode>,
}

impl Data {
    /// Every `every`-th episode of `episodes` (the last of each `every`) is held out.
    fn split(episodes: Vec<Episode>, every: usize) -> (Vec<Episode>, Vec<Episode>) {
        let (mut train, mut held) = (vec![], vec![]);
        for (k, e) in episodes.into_iter().enumerate() {
            if k % every == every - 1 { held.push(e) } else { train.push(e) }
        }
        (train, held)
    }

    fn add_planner(&mut self, episodes: Vec<Episode>, every: usize) {
        self.planner.extend(episodes.iter().cloned());
        let (train, held) = Self::split(episodes, every);
        self.train.extend(train);
        self.held_planner.extend(held);
    }
}

/// `plan`'s budget's `aggregate:` block.
fn block<'a>(plan: &Plan<'a>) -> Result<&'a Aggregation, Error> {
    let (entry, budget) = (plan.entry, plan.budget.name());
    let Budget::Learning(Named { spec: b, .. }) = plan.budget else {
        return Err(entry.error("data aggregation needs a learning entry (fix: experiments/pretrain.yaml)".into()));
    };
    b.aggregate.as_ref().ok_or_else(|| entry.error(format!("learning.budgets.{budget}.aggregate: absent, so there is nothing to aggregate (fix: the `strong` budget has one)")))
}

/// The columns `plan`'s budget's `aggregate:` block names.
pub fn block_columns(plan: &Plan) -> Result<Vec<String>, Error> {
    Ok(block(plan)?.columns.clone())
}

/// Refits the pre-trained model of every column that `plan`'s budget's
/// `aggregate:` block names (or of `only` among them), from
/// `pretrained/<column>/` into `out/<column>/`, each column's rounds
/// checkpointed under the entry's results, `aggregate/<column>`.
pub fn aggregate(plan: &Plan, only: Option<&[String]>, pretrained: &Path, out: &Path, results_root: &Path) -> Result<Vec<ModelManifest>, Error> {
    let (entry, budget) = (plan.entry, plan.budget.name());
    let cfg = block(plan)?;
    if let Some(c) = only.into_iter().flatten().find(|c| !cfg.columns.contains(c)) {
        return Err(entry.error(format!("learning.budgets.{budget}.aggregate.columns: `{c}` is not one of them ({})", cfg.columns.join(", "))));
    }
    let work = Store::new(results_root, entry.store_name()).dir().join("aggregate");
    let columns: Vec<&Column> = entry.columns.iter().filter(|c| cfg.columns.contains(&c.id) && only.is_none_or(|o| o.contains(&c.id))).collect();
    columns
        .par_iter()
        .map(|col| aggregate_column(&entry.id, budget, cfg, col, &pretrained.join(&col.id), &out.join(&col.id), &work.join(&col.id)))
        .collect()
}

/// Refits column `col`'s pre-trained model (in `pretrained`) by `cfg`,
/// checkpointing each round under `work`, and saves it into `out` with its
/// manifest. A column whose manifest in `out` has this configuration's hash
/// is done.
pub fn aggregate_column(entry: &str, budget: &str, cfg: &Aggregation, col: &Column, pretrained: &Path, out: &Path, work: &Path) -> Result<ModelManifest, Error> {
    let base = load_model_manifest(pretrained)?;
    let policy_manifest = load_manifest(pretrained)?;
    let hashed = |config: &Aggregation| crate::job::hash_of(&HashedConfig { version: AGGREGATION_VERSION, column: &col.id, base_model: &base.config_hash, policy_job: &policy_manifest.job_id, config, task_revision: col.task.task_revision(col.body) });
    // The model's hash holds every setting; the run's leaves out `rounds`,
    // so that a budget with more rounds continues a shorter run's checkpoint
    // (its draws are seeded by the run's hash, as a shorter run's were).
    let config_hash = hashed(cfg);
    let run_hash = hashed(&Aggregation { rounds: 0, ..cfg.clone() });
    if let Some(done) = load_model_manifest(out).ok().filter(|m| m.config_hash == config_hash) {
        eprintln!("{}: aggregated model already made ({})", col.id, out.display());
        return Ok(done);
    }
    let failed = |e: String| Error::Job(format!("{}: {e}", col.id));
    let nn = |e: candle_core::Error| failed(e.to_string());
    let world = col.task.paper_world(col.body);
    let body = col.body.load_in(world.as_ref())?;
    let mut env = Env::new(body.clone(), col.task.make(body.as_ref())?);
    let full = env.layout().clone();
    let seed = u64::from_str_radix(&run_hash[..16], 16).unwrap_or(0);

    // 1. The policy's episodes, seeded by the hash (so a resume draws them again).
    let policy = exported_policy(pretrained, &policy_manifest, full.len(), body.action_len())?;
    let policy_cfg = ModelPretraining {
        data: Default::default(),
        episodes: cfg.policy_episodes,
        held_out: 0,
        episode_length: cfg.policy_episode_length,
        action_noise: cfg.action_noise.clone(),
        steps: 0,
        eval_horizon: cfg.eval_horizon,
        learner: ModelConfig::default(),
        min_steps: None,
        per_column: Default::default(),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let policy_episodes = collect_data(&mut env, &policy, &policy_cfg, &mut rng).map_err(nn)?;
    let policy_count = policy_episodes.len();
    let (train, held_policy) = Data::split(policy_episodes, cfg.held_out_every);
    let mut data = Data { train, held_policy, held_planner: vec![], planner: vec![] };

    // 2. The committed model, or the last round's checkpoint.
    let config = ModelConfig {
        hidden: base.hidden.clone(),
        kinematics_hidden: base.kinematics_hidden.clone().unwrap_or_default(),
        learning_rate: cfg.learning_rate,
        batch: cfg.batch,
        sequence: cfg.sequence,
        stochastic: false,
        ensemble: 1,
    };
    let gttp = col.task == TaskKind::Gttp;
    let (mut learner, mut rounds) = match checkpoint::load::<RoundsDone>(work)? {
        Some((_, state)) if state.config_hash == run_hash && state.rounds.len() > cfg.rounds => {
            return Err(failed(format!(
                "{}: the checkpoint holds {} rounds, more than the budget's {} (fix: `rounds: {}` or more, or remove that folder to start again)",
                work.display(),
                state.rounds.len(),
                cfg.rounds,
                state.rounds.len()
            )));
        }
        Some((tensors, state)) if state.config_hash == run_hash => {
            let learner = ModelLearner::load(&body, gttp, &config, "model", &tensors).map_err(nn)?;
            let episodes = read_episodes(&tensors, state.rounds.iter().map(|r| r.episodes.len()).sum()).map_err(nn)?;
            data.add_planner(episodes, cfg.held_out_every);
            eprintln!("{}: resuming after round {}", col.id, state.rounds.len());
            (learner, state.rounds)
        }
        _ => {
            let (dynamics, kinematics) = read_nets(pretrained, &base, body.as_ref())?;
            (ModelLearner::from_nets(&body, dynamics, kinematics, &config).map_err(nn)?, vec![])
        }
    };

    // 3. The rounds: plan over the model, add the episodes, refit.
    for round in rounds.len()..cfg.rounds {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (round as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15));
        let mut record = AggregationRound { round: round + 1, ..Default::default() };
        let mut new = vec![];
        for &kind in &cfg.proposals {
            let proposal: Box<dyn Proposal> = match kind {
                ProposalKind::Pretrained => Box::new(NetworkProposal::pretrained(pretrained, full.len())?),
                ProposalKind::Gaussian => Box::new(Gaussian::new(cfg.proposal_std, &body.action_range())),
            };
            let mut agent = smc_agent(cfg, &learner, body.as_ref(), &env, proposal).map_err(failed)?;
            for _ in 0..cfg.episodes {
                let (episode, ret) = plan_episode(&mut env, &mut agent, rng.random(), cfg.episode_length, &mut rng);
                record.episodes.push(PlannerEpisode { proposal: proposal_name(kind).into(), ret, steps: episode.steps() });
                new.push(episode);
            }
        }
        record.loss_on_new = held_out_loss(&learner, &new, cfg, seed).map_err(nn)?;
        data.add_planner(new, cfg.held_out_every);
        record.curve = refit(&mut learner, &data, cfg, &mut rng, &col.id).map_err(nn)?;
        record.learner_steps = learner.steps;
        record.train_steps = data.train.iter().map(Episode::steps).sum();
        eprintln!("{}: round {} of {}: returns {:?}; loss on its episodes before the refit {:?}", col.id, round + 1, cfg.rounds, record.returns(), record.loss_on_new);
        rounds.push(record);
        let mut tensors = HashMap::new();
        learner.save_into("model", &mut tensors).map_err(nn)?;
        write_episodes(&data.planner, &mut tensors).map_err(nn)?;
        checkpoint::save(work, &tensors, &RoundsDone { config_hash: run_hash.clone(), rounds: rounds.clone() })?;
    }

    // 4. The refit model, measured on the policy's held-out episodes as `make pretrain` measures.
    let (dynamics, kinematics) = learner.into_nets();
    let mut model = LearnedModel::new(dynamics, kinematics, body.as_ref(), &full).map_err(|e| failed(e.to_string()))?;
    let eval = open_loop_error(&mut model, &full, &data.held_policy, cfg.eval_horizon).map_err(failed)?;
    save_model(out, model.dynamics(), model.kinematics())?;
    let final_loss = rounds.last().and_then(|r| r.curve.last()).map_or(f64::NAN, |p| p.train);
    let record = ModelRecord {
        data_policy_job: policy_manifest.job_id.clone(),
        data_episodes: data.train.len(),
        data_steps: data.train.iter().map(Episode::steps).sum(),
        learner_steps: base.learner_steps + rounds.last().map_or(0, |r| r.learner_steps),
        final_loss,
        hidden: base.hidden.clone(),
        kinematics_hidden: base.kinematics_hidden.clone(),
        eval,
        data: base.data.clone(),
        aggregation: Some(AggregationRecord {
            base_model: base.config_hash.clone(),
            base_learner_steps: base.learner_steps,
            policy_episodes: policy_count,
            config: serde_json::to_value(cfg).expect("the block serialises"),
            rounds,
        }),
    };
    write_manifest(ManifestJob { entry, budget, column: &col.id, config_hash }, body.as_ref(), full.len(), record, out)
}

fn proposal_name(kind: ProposalKind) -> &'static str {
    match kind {
        ProposalKind::Pretrained => "pretrained",
        ProposalKind::Gaussian => "gaussian",
    }
}

/// SMC at `cfg`'s settings over the learner's current networks (which it
/// shares: the learner does not step while the agent plans).
fn smc_agent(cfg: &Aggregation, learner: &ModelLearner, body: &dyn Body, env: &Env, proposal: Box<dyn Proposal>) -> Result<EvaluationAgent, String> {
    let settings = Settings::default()
        .with(Key::Horizon, SettingValue::Count(cfg.horizon))
        .with(Key::Samples, SettingValue::Count(cfg.samples))
        .with(Key::Temperature, SettingValue::Number(cfg.temperature));
    let info = crate::planners::PlannerKind::named("smc").and_then(|p| p.info()).ok_or("no planner `smc` registered")?;
    let planner = (info.build)(&settings, &body.action_range())?;
    let model = LearnedModel::new(learner.dynamics.clone(), learner.kinematics().cloned(), body, env.layout()).map_err(|e| e.to_string())?;
    Ok(EvaluationAgent::Mpc { planner, model: Box::new(model), proposal, reward: env.task().planner_reward(), root: vec![], physics: vec![] })
}

/// One episode of `agent` in the simulator from `seed`: its data (states
/// and the clipped actions taken) and its return.
fn plan_episode(env: &mut Env, agent: &mut EvaluationAgent, seed: u64, length: usize, rng: &mut ChaCha8Rng) -> (Episode, f64) {
    let p = env.body().proprio_layout().len();
    let first = env.reset(seed).to_vec();
    agent.reset();
    let mut e = Episode { proprio: first[..p].to_vec(), obs: vec![], actions: vec![], achieved: vec![] };
    let mut action = vec![0.0; env.body().action_len()];
    let mut ret = 0.0;
    for _ in 0..length {
        agent.act(env, rng, &mut action);
        clip_unit(&mut action);
        let step = env.step(&action);
        if step.warnings > 0 || !step.reward.is_finite() {
            // MuJoCo reset a diverging state: the jump is not dynamics to learn.
            break;
        }
        ret += step.reward;
        e.actions.extend_from_slice(&action);
        e.achieved.push(step.achieved);
        e.proprio.extend_from_slice(&env.obs()[..p]);
        if step.terminated {
            break;
        }
    }
    (e, ret)
}

/// The multi-step loss on up to `eval_windows` windows of `episodes`, the
/// same windows for the same episodes (drawn from `seed`), in batches.
fn held_out_loss(learner: &ModelLearner, episodes: &[Episode], cfg: &Aggregation, seed: u64) -> candle_core::Result<Option<f64>> {
    let (t, layout) = (cfg.sequence, learner.dynamics.layout());
    let mut all = windows(episodes, t);
    if all.is_empty() {
        return Ok(None);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let keep = cfg.eval_windows.min(all.len());
    for k in 0..keep {
        let j = rng.random_range(k..all.len());
        all.swap(k, j);
    }
    let (mut sum, mut n) = (0.0, 0);
    for chunk in all[..keep].chunks(cfg.batch.max(1)) {
        sum += learner.loss(&batch_of(episodes, chunk, t, layout))? * chunk.len() as f64;
        n += chunk.len();
    }
    Ok(Some(sum / n as f64))
}

/// `cfg.steps` learner steps on windows drawn uniformly from the training
/// episodes; the held-out loss every `eval_every` steps.
fn refit(learner: &mut ModelLearner, data: &Data, cfg: &Aggregation, rng: &mut ChaCha8Rng, column: &str) -> candle_core::Result<Vec<HeldOutPoint>> {
    let (t, layout) = (cfg.sequence, learner.dynamics.layout().clone());
    let all = windows(&data.train, t);
    if all.is_empty() {
        return Err(candle_core::Error::Msg(format!("no training window of {t} steps in the data")));
    }
    let mut curve = vec![];
    let mut recent = vec![];
    for step in 0..cfg.steps {
        let picks: Vec<(usize, usize)> = (0..cfg.batch).map(|_| all[rng.random_range(0..all.len())]).collect();
        let m = learner.step(&batch_of(&data.train, &picks, t, &layout))?;
        recent.push(m.dynamics_loss);
        if (step + 1) % cfg.eval_every == 0 || step + 1 == cfg.steps {
            let train = recent.iter().sum::<f64>() / recent.len() as f64;
            recent.clear();
            let point = HeldOutPoint {
                step: learner.steps,
                train,
                policy: held_out_loss(learner, &data.held_policy, cfg, 1)?,
                planner: held_out_loss(learner, &data.held_planner, cfg, 2)?,
            };
            let shown = |x: Option<f64>| x.map_or("–".to_string(), |x| format!("{x:.4}"));
            eprintln!("{column}: model step {}: train {:.4}, held out: policy {}, planner {}", point.step, point.train, shown(point.policy), shown(point.planner));
            curve.push(point);
        }
    }
    Ok(curve)
}

/// The planner episodes into checkpoint tensors (`agg.<k>.proprio|actions|achieved`).
fn write_episodes(episodes: &[Episode], map: &mut HashMap<String, Tensor>) -> candle_core::Result<()> {
    let dev = &crate::nets::DEVICE;
    for (k, e) in episodes.iter().enumerate() {
        map.insert(format!("agg.{k}.proprio"), Tensor::from_slice(&e.proprio, e.proprio.len(), dev)?);
        map.insert(format!("agg.{k}.actions"), Tensor::from_slice(&e.actions, e.actions.len(), dev)?);
        let achieved: Vec<u8> = e.achieved.iter().map(|&b| u8::from(b)).collect();
        map.insert(format!("agg.{k}.achieved"), Tensor::from_slice(&achieved, achieved.len(), dev)?);
    }
    Ok(())
}

fn read_episodes(map: &HashMap<String, Tensor>, n: usize) -> candle_core::Result<Vec<Episode>> {
    let get = |k: usize, part: &str| map.get(&format!("agg.{k}.{part}")).ok_or_else(|| candle_core::Error::Msg(format!("the checkpoint lacks episode {k}'s {part}")));
    (0..n)
        .map(|k| {
            Ok(Episode {
                obs: vec![],
                proprio: get(k, "proprio")?.to_vec1::<f64>()?,
                actions: get(k, "actions")?.to_vec1::<f64>()?,
                achieved: get(k, "achieved")?.to_vec1::<u8>()?.into_iter().map(|b| b != 0).collect(),
            })
        })
        .collect()
}
