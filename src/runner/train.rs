//! A training run (Alg. 1), read top to bottom (CleanRL's shape): the actor
//! steps the environment with a policy sample, or with probability `p_plan`
//! with the planner's action through the learned model; replay cuts its
//! episodes into sequences; the learner steps (critic, policy, proposal, and
//! the model when the run plans) whenever the rate limiter says the actor is
//! ahead. Actor and learner interleave by the rate ratio in one process, so
//! a seed gives one curve, bit-identical on any thread count; a checkpoint
//! at an episode boundary makes a killed run resume onto the same curve.

use std::sync::Arc;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod lockstep;

pub use super::train_state::{checkpoint_dir, Seeds};
pub(crate) use super::train_state::{net_episode, NetEpisode};
use super::train_state::{measure, save, Accumulator, RunState, Saved};
use super::{JobContext, Ran, RunJob, Watch, results_rev};
use crate::bodies::Body;
use crate::env::Env;
use crate::job::TrainSpec;
use crate::learning::rng_state::RngState;
use crate::learning::{
    checkpoint, proprio_rows, Dims, Learner, ModelConfig, ModelLearner, PlanningActor, PlanningConfig, ProprioSequences, RateLimiter, Replay, SequenceShape, SequenceWriter,
    Transition, PLANNED_LOG_PROB,
};
use crate::models::learned::{DynamicsLayout, Scales};
use crate::proposals::mixture::Mixture;
use crate::results::{curves, CurvePoint, Store};
use crate::tasks::TaskKind;
use crate::Error;

/// A finished run, or (with `stop_after`) one cut short as by a kill.
pub struct Outcome {
    pub curve: Vec<CurvePoint>,
    pub learner: Learner,
    /// Whether the run reached its full length.
    pub complete: bool,
}

/// A network error of the learner, the model learner or the actor, as a job error.
fn learner_error(e: candle_core::Error) -> Error {
    Error::Job(format!("learner: {e}"))
}

/// Runs (or resumes from its checkpoint) a training job, writing its curve to
/// `store` at every checkpoint. `stop_after` ends it after that many episodes
/// (groups of episodes, for lockstep actors) of this call without saving, as
/// a kill would (tests of resume).
pub fn train(job: &TrainSpec, store: &Store, stop_after: Option<u64>) -> Result<Outcome, Error> {
    train_watched(job, store, stop_after, None)
}

/// [`train`], reporting each curve point and the env steps done to `watch`.
pub fn train_watched(job: &TrainSpec, store: &Store, stop_after: Option<u64>, watch: Option<&Watch>) -> Result<Outcome, Error> {
    let mut run = TrainingRun::start(job, store)?;
    run.watch = watch;
    // The live file starts again from the checkpoint's points.
    if let Err(e) = store.restart_live(job, &run.state.curve, results_rev()) {
        eprintln!("{}: the live curve was not written: {e}", job.id());
    }
    if let Some(w) = watch {
        w.bar.dec_length(run.state.env_steps.min(job.length.env_steps));
    }
    let mut episodes_now = 0;
    // Whether this call wrote a checkpoint, and with it the curve.
    let mut checkpointed = false;
    while run.state.env_steps < job.length.env_steps {
        run.measure_if_due()?;
        let before = run.state.env_steps;
        if run.lockstep() {
            run.lockstep_episodes()?;
        } else {
            run.actor_episode()?;
        }
        if let Some(w) = watch {
            w.bar.inc((run.state.env_steps.min(job.length.env_steps)).saturating_sub(before));
        }
        episodes_now += 1;
        let last = run.state.env_steps >= job.length.env_steps;
        if run.state.env_steps >= run.state.next_checkpoint || last {
            while run.state.next_checkpoint <= run.state.env_steps {
                run.state.next_checkpoint += job.length.checkpoint_every;
            }
            run.checkpoint()?;
            checkpointed = true;
        }
        // A kill: whatever came after the last checkpoint is lost.
        if stop_after == Some(episodes_now) && !last {
            return Ok(Outcome { curve: run.state.curve, learner: run.learner, complete: false });
        }
    }
    // The final point: after the last episode.
    if run.state.curve.last().map(|p| p.env_steps) != Some(run.state.env_steps) {
        // A view of the weights (a clone shares them).
        let policy = run.acting().policy.clone();
        let point = measure(&mut run.env, &policy, run.learner.steps(), &mut run.state, &job.length, &run.seeds, run.started).map_err(learner_error)?;
        run.push_point(point)?;
        run.checkpoint()?;
        checkpointed = true;
    }
    // A run resumed from a checkpoint at its end (killed, or out of disk,
    // between the checkpoint's swap and the curve's write; or its curve set
    // aside) trains no more and checkpoints nothing: its curve is written
    // again from the checkpoint's.
    if !checkpointed {
        store.save_curve(job, &run.state.curve, results_rev())?;
    }
    Ok(Outcome { curve: run.state.curve, learner: run.learner, complete: true })
}

/// Everything a run holds while it runs.
struct TrainingRun<'a> {
    job: &'a TrainSpec,
    store: &'a Store,
    started: Instant,
    seeds: Seeds,
    body: Arc<dyn Body>,
    env: Env,
    dims: Dims,
    shape: SequenceShape,
    learner: Learner,
    /// The planner's settings, for a run that plans.
    planning: Option<&'a PlanningConfig>,
    model_config: ModelConfig,
    with_kinematics: bool,
    /// The learned model and the planner exist once the learner starts (its
    /// input scales are fitted on the replay of that moment); before, the
    /// actor acts with the policy alone.
    model: Option<ModelLearner>,
    planner: Option<PlanningActor>,
    /// What the actor samples when it does not plan, and the planner's
    /// proposal: the policy, or (proposal transfer) the policy mixed with the
    /// source's task-agnostic proposal, whose weight anneals 1 → 0.
    behaviour: Mixture,
    replay: Replay,
    state: RunState,
    actor_rng: ChaCha8Rng,
    replay_rng: ChaCha8Rng,
    /// Lockstep actors (`actors: N`, N > 1), made at the first group.
    team: Option<lockstep::Team>,
    /// Where the run reports its points and progress, if anywhere.
    watch: Option<&'a Watch<'a>>,
}

impl<'a> TrainingRun<'a> {
    /// A fresh run, or the one its checkpoint holds.
    fn start(job: &'a TrainSpec, store: &'a Store) -> Result<Self, Error> {
        let (config, seeds) = (&job.learner, Seeds::of(job));
        let body = job.body.load_in(job.world.as_ref())?;
        let task = job.task.make(body.as_ref())?;
        let env = Env::new(body.clone(), task);
        let dims = Dims { obs: env.layout().len(), proprio: body.proprio_layout().len(), actions: body.action_len() };
        let shape = SequenceShape { steps: config.sequence, obs: dims.obs, actions: dims.actions };
        let device = job.device.open().map_err(Error::Device)?;
        let learner = Learner::on(&device, config.clone(), dims, seeds.learner).map_err(learner_error)?;
        let behaviour = match job.transfer.as_ref().filter(|t| t.anneal_steps.is_some()) {
            Some(t) => Mixture::with_reloaded(learner.policy.clone(), t.proposal(dims.proprio, dims.actions)?, dims.obs),
            None => Mixture::policy(learner.policy.clone(), dims.obs),
        };
        let state = RunState {
            env_steps: 0,
            episodes: 0,
            next_eval: 0,
            next_checkpoint: job.length.checkpoint_every,
            wall_s: 0.0,
            limiter: new_limiter(job),
            learner: learner.state(),
            actor_rng: RngState::of(&ChaCha8Rng::seed_from_u64(seeds.actor)),
            replay_rng: RngState::of(&ChaCha8Rng::seed_from_u64(seeds.replay)),
            acc: Accumulator::default(),
            curve: vec![],
            replay_kept: job.length.checkpoint_replay,
            actor_rngs: vec![],
            model_since: None,
            resumed_at: vec![],
        };
        let (actor_rng, replay_rng) = (state.actor_rng.restore(), state.replay_rng.restore());
        let mut run = TrainingRun {
            job,
            store,
            started: Instant::now(),
            seeds,
            body,
            env,
            dims,
            shape,
            learner,
            planning: job.planning.as_ref().filter(|_| job.p_plan > 0.0),
            model_config: job.model.clone().unwrap_or_default(),
            with_kinematics: job.task == TaskKind::Gttp,
            model: None,
            planner: None,
            behaviour,
            replay: Replay::new(shape, config.replay_capacity),
            state,
            actor_rng,
            replay_rng,
            team: None,
            watch: None,
        };
        run.resume()?;
        if run.lockstep() {
            // Where the learner is on a GPU, even the first curve point is measured with the actors' CPU copy.
            run.team = Some(lockstep::Team::new(&run)?);
        }
        Ok(run)
    }

    /// Whether actors step in lockstep beside the learner: N > 1 actors, or a
    /// learner on a GPU, whose actors act from a CPU copy of its weights.
    fn lockstep(&self) -> bool {
        self.job.length.actors > 1 || !self.learner.device().is_cpu()
    }

    /// The learner whose policy the actors and the evaluation use: the live
    /// one on the CPU; the actors' copy, refreshed every round, on a GPU.
    fn acting(&self) -> &Learner {
        match &self.team {
            Some(team) if !self.learner.device().is_cpu() => team.weights(),
            _ => &self.learner,
        }
    }

    /// Loads the job's checkpoint, if it has one: networks, replay (where
    /// kept), the model and planner (once made), the state and random streams.
    fn resume(&mut self) -> Result<(), Error> {
        let Some((tensors, saved)) = checkpoint::load_or_set_aside::<RunState>(&checkpoint_dir(self.store, self.job))? else { return Ok(()) };
        self.learner.load_from(&tensors).map_err(learner_error)?;
        if saved.replay_kept {
            self.replay.load_from(&tensors).map_err(learner_error)?;
        }
        self.learner.restore_state(&saved.learner);
        if self.job.model.is_some() && tensors.contains_key("model.steps") {
            let mut m = ModelLearner::load(&self.body, self.with_kinematics, &self.model_config, "model", &tensors).map_err(learner_error)?;
            if let Some(t) = &self.job.transfer {
                t.freeze(&mut m);
            }
            if let Some(p) = self.planning {
                self.planner = Some(PlanningActor::new(p, &self.learner, &m, &self.env, &self.behaviour)?);
            }
            self.model = Some(m);
        }
        let replay_kept = saved.replay_kept;
        self.state = saved;
        self.state.resumed_at.push(self.state.env_steps);
        if !replay_kept {
            // Replay starts empty again: warm it up before the learner resumes
            // (so such a resume is not bit-identical to an uninterrupted run).
            self.state.limiter = new_limiter(self.job);
        }
        (self.actor_rng, self.replay_rng) = (self.state.actor_rng.restore(), self.state.replay_rng.restore());
        Ok(())
    }

    /// A curve point, when the run has reached the next multiple of `eval_every`.
    fn measure_if_due(&mut self) -> Result<(), Error> {
        if self.state.env_steps < self.state.next_eval {
            return Ok(());
        }
        // A run extended past its old end has this point already.
        if self.state.curve.last().map(|p| p.env_steps) != Some(self.state.env_steps) {
            let policy = self.acting().policy.clone();
            let point = measure(&mut self.env, &policy, self.learner.steps(), &mut self.state, &self.job.length, &self.seeds, self.started).map_err(learner_error)?;
            self.push_point(point)?;
        }
        self.state.next_eval += self.job.length.eval_every;
        Ok(())
    }

    /// A new curve point: into the curve the next checkpoint stores, the
    /// live file, and the watcher's progress line.
    fn push_point(&mut self, point: CurvePoint) -> Result<(), Error> {
        // The live file is for watching; the checkpointed curve is the record.
        if let Err(e) = self.store.append_live(self.job, &point, results_rev()) {
            eprintln!("{}: the live curve was not written: {e}", self.job.id());
        }
        if let Some(w) = self.watch {
            w.point(self.job, &point);
        }
        self.state.curve.push(point);
        Ok(())
    }

    /// One actor episode; the learner steps whenever the actor is ahead.
    fn actor_episode(&mut self) -> Result<(), Error> {
        let mut obs = self.env.reset(self.seeds.episode(self.state.episodes)).to_vec();
        if let Some(p) = self.planner.as_mut() {
            p.reset();
        }
        let mut action = vec![0.0; self.dims.actions];
        let mut writer = SequenceWriter::new(self.shape);
        let mut ret = 0.0;
        let fall_after = super::injected_fall_after();
        for k in 0..self.job.length.episode_length {
            // The learner waits while replay holds nothing to sample (every
            // episode so far ended before its first sequence was written).
            while !self.state.limiter.can_insert() && !self.replay.is_empty() {
                self.learner_step()?;
                self.state.limiter.sample();
            }
            if let Some(t) = &self.job.transfer {
                let w = t.mixture_weight(self.learner.steps());
                self.behaviour.set_weight(w);
                if let Some(p) = self.planner.as_mut() {
                    p.set_mixture_weight(w);
                }
            }
            crate::fault::point(crate::fault::Phase::Act);
            let mut log_prob = 0.0;
            let planned = act(self.planner.as_mut(), self.job.p_plan, &self.behaviour, &self.env, &mut self.actor_rng, &mut action, &mut log_prob).map_err(learner_error)?;
            self.state.acc.planned += u64::from(planned);
            self.state.acc.acted += 1;
            let mut step = self.env.step(&action);
            if !step.reward.is_finite() || !self.env.obs().iter().all(|v| v.is_finite()) {
                return Err(Error::Job(format!("simulation diverged at env step {}", self.state.env_steps)));
            }
            step.terminated |= fall_after.is_some_and(|n| k + 1 >= n);
            let tr = Transition { obs: &obs, action: &action, behaviour_log_prob: log_prob, reward: step.reward, terminal: step.terminated, next_obs: self.env.obs() };
            if let Some(seq) = writer.push(&tr) {
                self.replay.insert(&seq);
            }
            self.state.limiter.insert();
            self.state.env_steps += 1;
            ret += step.reward;
            obs.clear();
            obs.extend_from_slice(self.env.obs());
            if step.terminated {
                break;
            }
        }
        if let Some(seq) = writer.finish() {
            self.replay.insert(&seq);
        }
        self.state.episodes += 1;
        self.state.acc.episodes += 1;
        self.state.acc.ret += ret;
        self.state.acc.targets += self.env.achieved() as f64;
        Ok(())
    }

    /// One learner step, and one of the model for a run that learns one (a
    /// run that plans, or one whose model trains in tandem), making the
    /// model, and for a run that plans the planner, at the first. The model
    /// trains on whole sequences only (a padded one has no dynamics past its
    /// end), so it waits until replay holds one.
    fn learner_step(&mut self) -> Result<(), Error> {
        let batch = self.replay.sample(self.job.learner.batch, &mut self.replay_rng).ok_or_else(|| Error::Job("the learner stepped on an empty replay".into()))?;
        let m = self.learner.step(&batch).map_err(learner_error)?;
        crate::fault::point(crate::fault::Phase::Learn);
        self.state.acc.add_metrics(&m);
        if self.job.model.is_none() || self.replay.whole_len() == 0 {
            return Ok(());
        }
        if self.model.is_none() {
            let m = match self.job.transfer.as_ref().filter(|t| t.model.is_some()) {
                Some(t) => t.model_learner(&self.body, self.with_kinematics, &self.model_config, self.seeds.learner)?,
                None => new_model(&self.body, self.with_kinematics, &self.model_config, &self.replay, self.dims, self.seeds.learner).map_err(learner_error)?,
            };
            if let Some(p) = self.planning {
                self.planner = Some(PlanningActor::new(p, &self.learner, &m, &self.env, &self.behaviour)?);
            }
            self.model = Some(m);
            self.state.model_since = Some(self.state.env_steps);
        }
        let m = self.model.as_mut().expect("made above");
        let dims = self.dims;
        // A batch of its own: the model's size (the paper's 256) need not be the small learner's;
        // an ensemble's members each their own (bootstrapped: drawn with replacement).
        let sequences: Vec<ProprioSequences> = (0..m.ensemble_size())
            .map(|_| ProprioSequences::of(&self.replay.sample_whole(self.model_config.batch, &mut self.replay_rng).expect("replay holds a whole sequence"), dims.obs, dims.proprio, dims.actions))
            .collect();
        let batches: Vec<_> = sequences.iter().map(|s| s.batch()).collect();
        let mm = m.step_ensemble(&batches.iter().collect::<Vec<_>>()).map_err(learner_error)?;
        if !mm.dynamics_loss.is_finite() {
            // Its weights are no longer numbers: planning with it would be noise.
            return Err(Error::Job(format!("the learned model diverged (loss {}) at learner step {}", mm.dynamics_loss, self.learner.steps())));
        }
        self.state.acc.model_loss += mm.dynamics_loss;
        self.state.acc.model_steps += 1;
        Ok(())
    }

    /// A checkpoint, and the curve so far beside it.
    fn checkpoint(&self) -> Result<(), Error> {
        let parts = Saved {
            state: &self.state,
            learner: &self.learner,
            model: self.model.as_ref(),
            replay: &self.replay,
            actor_rng: &self.actor_rng,
            replay_rng: &self.replay_rng,
        };
        save(&checkpoint_dir(self.store, self.job), parts, self.started)?;
        self.store.save_curve(self.job, &self.state.curve, results_rev())
    }
}

fn new_limiter(job: &TrainSpec) -> RateLimiter {
    let c = &job.learner;
    RateLimiter::new(1.0 / c.actor_steps_per_learner_step, c.min_replay_steps, c.rate_error_buffer)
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
        // The policy acts: a plan carried from step to step (MPPI, CEM's
        // warm start) would be a step behind at the next plan, so that
        // plan starts afresh. SMC keeps nothing between plans.
        p.reset();
    }
    let mut lp = [0.0];
    behaviour.sample_rows(env.obs(), rng, action, Some(&mut lp))?;
    *log_prob = lp[0];
    Ok(false)
}

/// A fresh learned model for a run, its input and rate scales fitted on
/// every real transition replay holds now (padding left out).
pub fn new_model(body: &Arc<dyn Body>, with_kinematics: bool, config: &ModelConfig, replay: &Replay, dims: Dims, seed: u64) -> candle_core::Result<ModelLearner> {
    let (o, p) = (dims.obs, dims.proprio);
    let sequences: Vec<(Vec<f64>, &[f32])> = replay.observations().map(|(seq, mask)| (proprio_rows(seq, o, p), mask)).collect();
    let pairs = sequences.iter().flat_map(|(s, mask)| (0..s.len() / p - 1).filter(|&t| mask[t] == 1.0).map(move |t| (&s[t * p..(t + 1) * p], &s[(t + 1) * p..(t + 2) * p])));
    let scales = Scales::fit(&DynamicsLayout::of(body.as_ref()), pairs);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6d6f_6465_6c00);
    ModelLearner::build(body, with_kinematics, scales, config, &mut rng)
}

impl RunJob for TrainSpec {
    type Output = ();

    /// Env steps: the bar shows the run's progress and its ETA.
    fn units(&self) -> usize {
        self.length.env_steps as usize
    }

    /// Trains the job unless its stored curve is complete.
    fn run(&self, ctx: &JobContext) -> Result<Ran<()>, Error> {
        let (curve, set_aside) = ctx.store.load_curve_or_set_aside(self)?;
        if let Some(note) = &set_aside {
            ctx.units.suspend(|| eprintln!("{note}; rerunning job {}", self.id()));
        }
        if curves::complete(self, &curve) {
            ctx.units.dec_length(self.length.env_steps);
            return Ok(Ran { output: (), fresh: false, units_now: 0, summary: "already complete".into() });
        }
        let watch = Watch { bar: ctx.units, lines: ctx.log_lines, label: format!("{}: {} / {} / {} / seed {}", self.entry, self.series, self.column, self.variant(), self.seed) };
        let outcome = train_watched(self, ctx.store, None, Some(&watch))?;
        let last = outcome.curve.last().cloned().unwrap_or_default();
        let summary = format!("policy-mean return {:.1} after {} env steps", last.proposal_return, last.env_steps);
        Ok(Ran { output: (), fresh: true, units_now: 0, summary })
    }
}
