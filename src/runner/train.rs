//! A training run (Alg. 1), read top to bottom (CleanRL's shape): the actor
//! steps the environment with a policy sample, or with probability `p_plan`
//! with the planner's action through the learned model; replay cuts its
//! episodes into sequences; the learner steps (critic, policy, proposal, and
//! the model when the run plans) whenever the rate limiter says the actor is
//! ahead. Actor and learner interleave by
//! the rate ratio in one process, so a seed gives one curve, bit-identical
//! on any thread count; a checkpoint at an episode boundary makes a killed
//! run resume onto the same curve.

use std::path::PathBuf;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{derive_seed, GIT_REV};
use crate::env::Env;
use crate::job::{RunLength, TrainSpec};
use crate::learning::checkpoint;
use crate::learning::learner::LearnerState;
use crate::learning::rng_state::RngState;
use crate::learning::{
    Dims, Learner, LearnerMetrics, ModelConfig, ModelLearner, PlanningActor, ProprioSequences, proprio_rows, RateLimiter, Replay, SequenceShape, SequenceWriter,
    Transition, PLANNED_LOG_PROB,
};
use crate::models::learned::{DynamicsLayout, Scales};
use crate::proposals::mixture::Mixture;
use crate::tasks::TaskKind;
use crate::results::{CurvePoint, Store};
use crate::Error;

/// Sums since the last curve point.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Accumulator {
    episodes: u64,
    ret: f64,
    targets: f64,
    steps: u64,
    metrics: Vec<f64>,
    /// The model's multi-step loss summed over its steps; actor steps, and those the planner chose.
    #[serde(default)]
    model_loss: f64,
    #[serde(default)]
    model_steps: u64,
    #[serde(default)]
    acted: u64,
    #[serde(default)]
    planned: u64,
}

impl Accumulator {
    fn add_metrics(&mut self, m: &LearnerMetrics) {
        let v = metric_values(m);
        self.metrics.resize(v.len(), 0.0);
        self.metrics.iter_mut().zip(v).for_each(|(a, b)| *a += b);
        self.steps += 1;
    }

    fn mean_metrics(&self) -> Option<LearnerMetrics> {
        if self.steps == 0 {
            return None;
        }
        let v: Vec<f64> = self.metrics.iter().map(|x| x / self.steps as f64).collect();
        Some(LearnerMetrics {
            critic_loss: v[0],
            policy_loss: v[1],
            bc_loss: v[2],
            proposal_bc_loss: v[3],
            kl_mean: v[4],
            kl_cov: v[5],
            temperature: v[6],
            alpha_mean: v[7],
            alpha_cov: v[8],
            q_mean: v[9],
        })
    }
}

fn metric_values(m: &LearnerMetrics) -> Vec<f64> {
    vec![m.critic_loss, m.policy_loss, m.bc_loss, m.proposal_bc_loss, m.kl_mean, m.kl_cov, m.temperature, m.alpha_mean, m.alpha_cov, m.q_mean]
}

/// Everything of a run that is not a tensor, as a checkpoint keeps it.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct RunState {
    env_steps: u64,
    episodes: u64,
    next_eval: u64,
    next_checkpoint: u64,
    wall_s: f64,
    limiter: RateLimiter,
    learner: LearnerState,
    actor_rng: RngState,
    replay_rng: RngState,
    acc: Accumulator,
    curve: Vec<CurvePoint>,
    replay_kept: bool,
}

/// A finished run, or (with `stop_after`) one cut short as by a kill.
pub struct Outcome {
    pub curve: Vec<CurvePoint>,
    pub learner: Learner,
    /// Whether the run reached its full length.
    pub complete: bool,
}

/// The seeds of a run, derived from its configuration hash.
pub struct Seeds {
    pub learner: u64,
    pub actor: u64,
    pub replay: u64,
    /// Episode `k`'s initial state and goals: `episode(k)`.
    pub episode_base: u64,
}

impl Seeds {
    /// Common random numbers: seed k of a column draws the same initial
    /// networks (of the same sizes), the same episodes and the same actor
    /// noise in every series and entry, so series differ by what they do,
    /// not by their draws, and a learning claim can compare seed with seed.
    pub fn of(job: &TrainSpec) -> Self {
        let (body, task) = (serde_json::to_string(&job.body).unwrap_or_default(), serde_json::to_string(&job.task).unwrap_or_default());
        Self::from(derive_seed(&["training", &body, &task, &job.seed.to_string()]))
    }

    pub fn from(base: u64) -> Self {
        let mix = |k: u64| base.wrapping_mul(0x9e37_79b9_7f4a_7c15).wrapping_add(k.wrapping_mul(0xbf58_476d_1ce4_e5b9));
        Self { learner: mix(1), actor: mix(2), replay: mix(3), episode_base: mix(4) }
    }

    fn episode(&self, k: u64) -> u64 {
        self.episode_base ^ k.wrapping_mul(0x94d0_49bb_1331_11eb)
    }

    /// Evaluation episodes: their own seeds, the same at every point of the curve.
    pub fn eval_episode(&self, k: u64) -> u64 {
        self.episode(u64::MAX - k)
    }
}

/// Where a training job keeps its checkpoint: `<entry>/checkpoints/<id>`.
pub fn checkpoint_dir(store: &Store, job: &TrainSpec) -> PathBuf {
    store.dir().join("checkpoints").join(job.id())
}

/// Runs (or resumes from its checkpoint) a training job, writing its curve to
/// `store` at every checkpoint. `stop_after` ends it after that many episodes
/// of this call without saving, as a kill would (tests of resume).
pub fn train(job: &TrainSpec, store: &Store, stop_after: Option<u64>) -> Result<Outcome, Error> {
    let started = Instant::now();
    let nn = |e: candle_core::Error| Error::Job(format!("learner: {e}"));
    let (config, length, seeds) = (&job.learner, &job.length, &Seeds::of(job));
    let checkpoint_dir = &checkpoint_dir(store, job);
    let body = job.body.load()?;
    let task = job.task.make(body.as_ref())?;
    let mut env = Env::new(body.clone(), task);
    let dims = Dims { obs: env.layout().len(), proprio: body.proprio_layout().len(), actions: body.action_len() };
    let shape = SequenceShape { steps: config.sequence, obs: dims.obs, actions: dims.actions };
    let mut learner = Learner::new(config.clone(), dims, seeds.learner).map_err(nn)?;
    // The learned model and the planner exist once the learner starts (its
    // input scales are fitted on the replay of that moment); before, the
    // actor acts with the policy alone.
    let planning = job.planning.as_ref().filter(|_| job.p_plan > 0.0);
    let model_config = job.model.clone().unwrap_or_default();
    let with_kinematics = job.task == TaskKind::Gttp;
    let mut model: Option<ModelLearner> = None;
    let mut planner: Option<PlanningActor> = None;
    // What the actor samples when it does not plan, and the planner's
    // proposal: the policy, or (proposal transfer) the policy mixed with the
    // source's task-agnostic proposal, whose weight anneals 1 → 0.
    let transfer = job.transfer.as_ref();
    let mut behaviour = match transfer.filter(|t| t.anneal_steps.is_some()) {
        Some(t) => Mixture::with_reloaded(learner.policy.clone(), t.proposal(dims.proprio, dims.actions)?, dims.obs),
        None => Mixture::policy(learner.policy.clone(), dims.obs),
    };
    let mut replay = Replay::new(shape, config.replay_capacity);
    let mut state = RunState {
        env_steps: 0,
        episodes: 0,
        next_eval: 0,
        next_checkpoint: length.checkpoint_every,
        wall_s: 0.0,
        limiter: RateLimiter::new(1.0 / config.actor_steps_per_learner_step, config.min_replay_steps, config.rate_error_buffer),
        learner: learner.state(),
        actor_rng: RngState::of(&ChaCha8Rng::seed_from_u64(seeds.actor)),
        replay_rng: RngState::of(&ChaCha8Rng::seed_from_u64(seeds.replay)),
        acc: Accumulator::default(),
        curve: vec![],
        replay_kept: length.checkpoint_replay,
    };
    if let Some((tensors, saved)) = checkpoint::load::<RunState>(checkpoint_dir)? {
        learner.load_from(&tensors).map_err(nn)?;
        if saved.replay_kept {
            replay.load_from(&tensors).map_err(nn)?;
        }
        learner.restore_state(&saved.learner);
        if let (Some(p), true) = (planning, tensors.contains_key("model.steps")) {
            let mut m = ModelLearner::load(&body, with_kinematics, &model_config, "model", &tensors).map_err(nn)?;
            if let Some(t) = transfer {
                t.freeze(&mut m);
            }
            planner = Some(PlanningActor::new(p, &learner, &m, &env, &behaviour)?);
            model = Some(m);
        }
        let replay_kept = saved.replay_kept;
        state = saved;
        if !replay_kept {
            // Replay starts empty again: warm it up before the learner resumes
            // (so such a resume is not bit-identical to an uninterrupted run).
            state.limiter = RateLimiter::new(1.0 / config.actor_steps_per_learner_step, config.min_replay_steps, config.rate_error_buffer);
        }
    }
    let (mut actor_rng, mut replay_rng) = (state.actor_rng.restore(), state.replay_rng.restore());
    let mut obs = vec![];
    let mut action = vec![0.0; dims.actions];
    let mut log_prob = [0.0];
    let mut episodes_now = 0;

    while state.env_steps < length.env_steps {
        if state.env_steps >= state.next_eval {
            // A run extended past its old end has this point already.
            if state.curve.last().map(|p| p.env_steps) != Some(state.env_steps) {
                let point = measure(&mut env, &learner, &mut state, length, seeds, started).map_err(nn)?;
                state.curve.push(point);
            }
            state.next_eval += length.eval_every;
        }

        // One actor episode; the learner steps whenever the actor is ahead.
        obs.clear();
        obs.extend_from_slice(env.reset(seeds.episode(state.episodes)));
        let mut writer = SequenceWriter::new(shape);
        let mut ret = 0.0;
        for _ in 0..length.episode_length {
            while !state.limiter.can_insert() {
                let batch = replay.sample(config.batch, &mut replay_rng);
                let m = learner.step(&batch).map_err(nn)?;
                state.acc.add_metrics(&m);
                if let Some(p) = planning {
                    if model.is_none() {
                        let m = match transfer.filter(|t| t.model.is_some()) {
                            Some(t) => t.model_learner(&body, with_kinematics, &model_config, seeds.learner)?,
                            None => new_model(&body, with_kinematics, &model_config, &replay, dims, seeds.learner).map_err(nn)?,
                        };
                        planner = Some(PlanningActor::new(p, &learner, &m, &env, &behaviour)?);
                        model = Some(m);
                    }
                    let m = model.as_mut().expect("made above");
                    // A batch of its own: the model's size (the paper's 256) need not be the small learner's;
                    // an ensemble's members each their own (bootstrapped: drawn with replacement).
                    let sequences: Vec<ProprioSequences> = (0..m.ensemble_size())
                        .map(|_| ProprioSequences::of(&replay.sample(model_config.batch, &mut replay_rng), dims.obs, dims.proprio, dims.actions))
                        .collect();
                    let batches: Vec<_> = sequences.iter().map(|s| s.batch()).collect();
                    let mm = m.step_ensemble(&batches.iter().collect::<Vec<_>>()).map_err(nn)?;
                    if !mm.dynamics_loss.is_finite() {
                        // Its weights are no longer numbers: planning with it would be noise.
                        return Err(Error::Job(format!("the learned model diverged (loss {}) at learner step {}", mm.dynamics_loss, learner.steps())));
                    }
                    state.acc.model_loss += mm.dynamics_loss;
                    state.acc.model_steps += 1;
                }
                state.limiter.sample();
            }
            if let Some(t) = transfer {
                let w = t.mixture_weight(learner.steps());
                behaviour.set_weight(w);
                if let Some(p) = planner.as_mut() {
                    p.set_mixture_weight(w);
                }
            }
            let planned = act(planner.as_mut(), job.p_plan, &behaviour, &env, &mut actor_rng, &mut action, &mut log_prob[0]).map_err(nn)?;
            state.acc.planned += u64::from(planned);
            state.acc.acted += 1;
            let step = env.step(&action);
            if !step.reward.is_finite() || !env.obs().iter().all(|v| v.is_finite()) {
                return Err(Error::Job(format!("simulation diverged at env step {}", state.env_steps)));
            }
            let tr = Transition { obs: &obs, action: &action, behaviour_log_prob: log_prob[0], reward: step.reward, terminal: step.terminated, next_obs: env.obs() };
            if let Some(seq) = writer.push(&tr) {
                replay.insert(&seq);
            }
            state.limiter.insert();
            state.env_steps += 1;
            ret += step.reward;
            obs.clear();
            obs.extend_from_slice(env.obs());
            if step.terminated {
                break;
            }
        }
        if let Some(seq) = writer.finish() {
            replay.insert(&seq);
        }
        state.episodes += 1;
        state.acc.episodes += 1;
        state.acc.ret += ret;
        state.acc.targets += env.achieved() as f64;
        episodes_now += 1;

        let last = state.env_steps >= length.env_steps;
        if state.env_steps >= state.next_checkpoint || last {
            while state.next_checkpoint <= state.env_steps {
                state.next_checkpoint += length.checkpoint_every;
            }
            save(checkpoint_dir, &state, &learner, model.as_ref(), &replay, &actor_rng, &replay_rng, started)?;
            store.save_curve(job, &state.curve, GIT_REV)?;
        }
        // A kill: whatever came after the last checkpoint is lost.
        if stop_after == Some(episodes_now) && !last {
            return Ok(Outcome { curve: state.curve, learner, complete: false });
        }
    }
    // The final point: after the last episode.
    if state.curve.last().map(|p| p.env_steps) != Some(state.env_steps) {
        let point = measure(&mut env, &learner, &mut state, length, seeds, started).map_err(nn)?;
        state.curve.push(point);
        save(checkpoint_dir, &state, &learner, model.as_ref(), &replay, &actor_rng, &replay_rng, started)?;
        store.save_curve(job, &state.curve, GIT_REV)?;
    }
    Ok(Outcome { curve: state.curve, learner, complete: true })
}

fn save(
    dir: &std::path::Path,
    state: &RunState,
    learner: &Learner,
    model: Option<&ModelLearner>,
    replay: &Replay,
    actor_rng: &ChaCha8Rng,
    replay_rng: &ChaCha8Rng,
    started: Instant,
) -> Result<(), Error> {
    let nn = |e: candle_core::Error| Error::Job(format!("checkpoint: {e}"));
    let mut tensors = std::collections::HashMap::new();
    learner.save_into(&mut tensors).map_err(nn)?;
    if let Some(m) = model {
        m.save_into("model", &mut tensors).map_err(nn)?;
    }
    if state.replay_kept {
        replay.save_into(&mut tensors).map_err(nn)?;
    }
    let mut saved = state.clone();
    saved.learner = learner.state();
    saved.actor_rng = RngState::of(actor_rng);
    saved.replay_rng = RngState::of(replay_rng);
    saved.wall_s = state.wall_s + started.elapsed().as_secs_f64();
    checkpoint::save(dir, &tensors, &saved)
}

/// One actor step of Alg. 1 for `env`'s current state: with probability
/// `p_plan` (once there is a planner) the planner's action, whose behaviour
/// log-probability is [`PLANNED_LOG_PROB`]; otherwise a sample of
/// `behaviour` (the policy, or the transfer mixture) and its
/// log-probability. Returns whether the planner chose.
pub fn act(
    planner: Option<&mut PlanningActor>,
    p_plan: f64,
    behaviour: &Mixture,
    env: &Env,
    rng: &mut ChaCha8Rng,
    action: &mut [f64],
    log_prob: &mut f64,
) -> candle_core::Result<bool> {
    if let Some(p) = planner {
        if rng.random::<f64>() < p_plan {
            p.plan(env, rng, action);
            *log_prob = PLANNED_LOG_PROB;
            return Ok(true);
        }
    }
    let mut lp = [0.0];
    behaviour.sample_rows(env.obs(), rng, action, Some(&mut lp))?;
    *log_prob = lp[0];
    Ok(false)
}

/// A fresh learned model for a run, its input and rate scales fitted on
/// every transition replay holds now.
pub fn new_model(body: &std::sync::Arc<dyn crate::bodies::Body>, with_kinematics: bool, config: &ModelConfig, replay: &Replay, dims: Dims, seed: u64) -> candle_core::Result<ModelLearner> {
    let (o, p) = (dims.obs, dims.proprio);
    let sequences: Vec<Vec<f64>> = replay.observations().map(|seq| proprio_rows(seq, o, p)).collect();
    let pairs = sequences.iter().flat_map(|s| (0..s.len() / p - 1).map(move |t| (&s[t * p..(t + 1) * p], &s[(t + 1) * p..(t + 2) * p])));
    let scales = Scales::fit(&DynamicsLayout::of(body.as_ref()), pairs);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6d6f_6465_6c00);
    ModelLearner::build(body, with_kinematics, scales, config, &mut rng)
}

/// The curve point now: the actor's and learner's means since the last
/// point, and an evaluation of the policy's mean action.
fn measure(env: &mut Env, learner: &Learner, state: &mut RunState, length: &RunLength, seeds: &Seeds, started: Instant) -> candle_core::Result<CurvePoint> {
    let (ret, targets) = evaluate(env, learner, length, seeds)?;
    let acc = std::mem::take(&mut state.acc);
    let n = acc.episodes.max(1) as f64;
    let m = acc.mean_metrics();
    Ok(CurvePoint {
        env_steps: state.env_steps,
        learner_steps: learner.steps(),
        episodes: state.episodes,
        actor_return: (acc.episodes > 0).then(|| acc.ret / n),
        actor_targets: (acc.episodes > 0).then(|| acc.targets / n),
        proposal_return: ret,
        proposal_targets: targets,
        critic_loss: m.map(|m| m.critic_loss),
        policy_loss: m.map(|m| m.policy_loss),
        bc_loss: m.map(|m| m.bc_loss),
        proposal_bc_loss: m.map(|m| m.proposal_bc_loss),
        kl_mean: m.map(|m| m.kl_mean),
        kl_cov: m.map(|m| m.kl_cov),
        temperature: m.map(|m| m.temperature),
        q_mean: m.map(|m| m.q_mean),
        model_loss: (acc.model_steps > 0).then(|| acc.model_loss / acc.model_steps as f64),
        planned_fraction: (acc.acted > 0).then(|| acc.planned as f64 / acc.acted as f64),
        wall_s: state.wall_s + started.elapsed().as_secs_f64(),
    })
}

/// Mean return and targets of the policy's mean action over the evaluation episodes.
fn evaluate(env: &mut Env, learner: &Learner, length: &RunLength, seeds: &Seeds) -> candle_core::Result<(f64, f64)> {
    let mut unused = ChaCha8Rng::seed_from_u64(0);
    let (mut total, mut targets) = (0.0, 0.0);
    for k in 0..length.eval_episodes {
        let (ret, reached) = net_episode(env, &learner.policy, seeds.eval_episode(k as u64), length.episode_length, &mut unused, false)?;
        total += ret;
        targets += reached as f64;
    }
    let n = length.eval_episodes.max(1) as f64;
    Ok((total / n, targets / n))
}

/// One episode of `net` acting alone from the reset of `seed`: its mean
/// action, or (`sample`) draws from its Gaussian. Returns the return and the
/// targets reached.
pub(crate) fn net_episode(
    env: &mut Env,
    net: &crate::nets::GaussianNet,
    seed: u64,
    episode_length: usize,
    rng: &mut ChaCha8Rng,
    sample: bool,
) -> candle_core::Result<(f64, usize)> {
    let obs_len = env.layout().len();
    let mut action = vec![0.0; net.actions()];
    let mut obs = env.reset(seed).to_vec();
    let mut ret = 0.0;
    for _ in 0..episode_length {
        net.act(&obs, obs_len, rng, !sample, &mut action, None)?;
        let step = env.step(&action);
        ret += step.reward;
        obs.clear();
        obs.extend_from_slice(env.obs());
        if step.terminated {
            break;
        }
    }
    Ok((ret, env.achieved()))
}


/// What a training run of an entry did.
#[derive(Debug, Default)]
pub struct TrainSummary {
    pub jobs: usize,
    /// Jobs whose curve was already complete.
    pub skipped: usize,
    pub failures: Vec<(String, String)>,
}

/// Runs every unfinished training job of `budget`, two at a time on two
/// cores (each job is one thread: actor and learner interleaved).
pub fn run_training(entry: &crate::catalogue::Entry, budget: &str, opts: &super::RunOptions) -> Result<TrainSummary, Error> {
    use rayon::prelude::*;
    let jobs = opts.select(entry.expand_training(budget)?);
    let store = Store::new(&opts.results_root, entry.store_name());
    let outcomes: Vec<Result<bool, (String, String)>> = jobs
        .par_iter()
        .map(|job| {
            let label = format!("{} / {} / {} / seed {} [{}]", job.series, job.column, job.variant(), job.seed, job.id());
            let started = Instant::now();
            let done = store.load_curve(job).map(|c| crate::results::curves::complete(job, &c)).unwrap_or(false);
            let outcome = if done {
                Ok(false)
            } else {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| train(job, &store, None)))
                    .unwrap_or_else(|panic| {
                        let msg = panic.downcast_ref::<String>().cloned().or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()));
                        Err(Error::Job(format!("the training run panicked: {}", msg.unwrap_or_default())))
                    })
                    .map(|_| true)
            };
            match &outcome {
                Err(e) => {
                    let _ = store.save_training_failure(job, &e.to_string());
                }
                Ok(_) => store.clear_training_failure(job),
            }
            if opts.progress {
                let what = match &outcome {
                    Ok(false) => "already complete".to_string(),
                    Ok(true) => {
                        let curve = store.load_curve(job).unwrap_or_default();
                        let last = curve.last().cloned().unwrap_or_default();
                        format!("policy-mean return {:.1} after {} env steps", last.proposal_return, last.env_steps)
                    }
                    Err(e) => format!("FAILED: {e}"),
                };
                eprintln!("{}: {label}: {what}, {:.0} s", entry.entry, started.elapsed().as_secs_f64());
            }
            outcome.map_err(|e| (label, e.to_string()))
        })
        .collect();
    let mut summary = TrainSummary { jobs: jobs.len(), ..Default::default() };
    for o in outcomes {
        match o {
            Ok(ran) => summary.skipped += usize::from(!ran),
            Err(f) => summary.failures.push(f),
        }
    }
    Ok(summary)
}
