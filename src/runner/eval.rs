//! Evaluation jobs: a fixed agent (proposal alone, or MPC) run for the job's
//! episodes, one record per finished episode, stored after each. An episode
//! in progress is saved as it goes (`results::EpisodeProgress`), so that a
//! killed run finishes it rather than plans it again from its first step.

use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{agent_seed, episode_seed, JobContext, Ran, RunJob, results_rev, INJECT_PANIC_VAR};
use crate::env::{Env, Step};
use crate::evaluation_agent::EvaluationAgent;
use crate::gemm_path::path_of_revision;
use crate::job::EvalSpec;
use crate::results::traces::TraceStep;
use crate::results::{EpisodeProgress, EpisodeRecord, Store};
use crate::Error;

/// Seconds of wall time between saves of an episode in progress (`0`: after
/// every step); unset, [`EPISODE_CHECKPOINT_S`].
pub const EPISODE_CHECKPOINT_VAR: &str = "MBRL_EPISODE_CHECKPOINT_S";
/// A minute of planning at most is lost to a kill; a save costs milliseconds.
pub const EPISODE_CHECKPOINT_S: f64 = 60.0;

/// Runs episode `k` of `job`; a simulation that diverges (non-finite reward
/// or observation) is an error, not a result.
pub fn run_episode(job: &EvalSpec, job_id: &str, env: &mut Env, agent: &mut EvaluationAgent, k: usize) -> Result<EpisodeRecord, Error> {
    run_episode_traced(job, job_id, env, agent, k).map(|(record, _)| record)
}

/// [`run_episode`], with the episode's per-step trace.
pub fn run_episode_traced(job: &EvalSpec, job_id: &str, env: &mut Env, agent: &mut EvaluationAgent, k: usize) -> Result<(EpisodeRecord, Vec<TraceStep>), Error> {
    EpisodeRun::start(job, env, agent, k).finish_episode(job, job_id, env, agent, k, None)
}

/// Where an episode in progress is saved, and how often.
struct Checkpoints<'a> {
    store: &'a Store,
    every: Duration,
}

impl Checkpoints<'_> {
    fn every_from_env() -> Duration {
        let seconds = std::env::var(EPISODE_CHECKPOINT_VAR).ok().and_then(|v| v.parse::<f64>().ok()).filter(|s| s.is_finite() && *s >= 0.0);
        Duration::from_secs_f64(seconds.unwrap_or(EPISODE_CHECKPOINT_S))
    }
}

/// One episode as it runs: what its record, its trace and its progress file are made of.
struct EpisodeRun {
    seed: u64,
    rng: ChaCha8Rng,
    trace: Vec<TraceStep>,
    actions: Vec<f64>,
    ret: f64,
    warnings: u64,
    /// Wall time of earlier sittings (each up to its last save), and when this one's planning began.
    wall_before: f64,
    start: Instant,
    /// The revision the record names: this build's, or `<first>..<this>`
    /// for an episode that builds took in turn.
    revision: String,
    upright_at: Option<usize>,
}

impl EpisodeRun {
    /// Resets the environment, the agent and the agent's random stream for episode `k`.
    fn start(job: &EvalSpec, env: &mut Env, agent: &mut EvaluationAgent, k: usize) -> Self {
        let seed = episode_seed(job, k);
        env.reset(seed);
        agent.reset();
        EpisodeRun {
            seed,
            rng: ChaCha8Rng::seed_from_u64(agent_seed(job, k)),
            trace: Vec::with_capacity(job.episode_length),
            actions: Vec::with_capacity(job.episode_length * env.body().action_len()),
            ret: 0.0,
            warnings: 0,
            wall_before: 0.0,
            start: Instant::now(),
            upright_at: env.layout().find("world_z_axis").map(|r| r.start + 2),
            revision: results_rev().to_string(),
        }
    }

    /// Takes the saved steps again in the simulator, without planning, and
    /// puts the agent where it was. The replay must earn the saved rewards
    /// bit for bit; where it does not (another build, another CPU), the
    /// error says at which step, and the episode is to start over.
    fn replay(&mut self, job: &EvalSpec, env: &mut Env, agent: &mut EvaluationAgent, saved: &EpisodeProgress) -> Result<(), String> {
        let al = env.body().action_len();
        if saved.actions.len() != saved.steps() * al {
            return Err(format!("it holds {} actions for {} steps of {al}", saved.actions.len(), saved.steps()));
        }
        if saved.steps() >= job.episode_length {
            return Err(format!("it holds {} steps of an episode of {}", saved.steps(), job.episode_length));
        }
        if path_of_revision(&saved.git_rev) != path_of_revision(results_rev()) {
            return Err(format!("its steps were planned by `{}`, on the other matrix-product path than this run's `{}`", saved.git_rev, results_rev()));
        }
        let word_pos: u128 = saved.rng_word_pos.parse().map_err(|_| format!("its rng_word_pos `{}` is not a number", saved.rng_word_pos))?;
        for (t, (action, &reward)) in saved.actions.chunks(al).zip(&saved.rewards).enumerate() {
            let step = env.step(action);
            if step.reward.to_bits() != reward.to_bits() || step.terminated {
                return Err(format!("its step {t} replays to reward {} (saved: {reward}){}", step.reward, if step.terminated { ", and ends the episode" } else { "" }));
            }
            self.record(env, action, &step);
        }
        self.rng.set_word_pos(word_pos);
        agent.restore(&saved.planner);
        self.warnings = saved.warnings;
        self.wall_before = saved.wall_s;
        self.start = Instant::now();
        if saved.git_rev != results_rev() {
            self.revision = format!("{}..{}", saved.git_rev.split("..").next().unwrap_or_default(), results_rev());
        }
        Ok(())
    }

    fn record(&mut self, env: &Env, action: &[f64], step: &Step) {
        self.ret += step.reward;
        self.warnings += step.warnings;
        self.actions.extend_from_slice(action);
        // Body 1 is the root body of every scene here (the world is body 0).
        let root = env.data().xpos()[1];
        let upright = self.upright_at.map_or(f64::NAN, |i| env.obs()[i]);
        let action_rms = (action.iter().map(|a| a.clamp(-1.0, 1.0).powi(2)).sum::<f64>() / action.len().max(1) as f64).sqrt();
        self.trace.push(TraceStep { reward: step.reward, upright, x: root[0], y: root[1], z: root[2], action_rms });
    }

    fn wall_s(&self) -> f64 {
        self.wall_before + self.start.elapsed().as_secs_f64()
    }

    fn progress(&self, job_id: &str, k: usize, agent: &EvaluationAgent) -> EpisodeProgress {
        EpisodeProgress {
            job_id: job_id.to_string(),
            episode: k,
            git_rev: self.revision.clone(),
            actions: self.actions.clone(),
            rewards: self.trace.iter().map(|s| s.reward).collect(),
            rng_word_pos: self.rng.get_word_pos().to_string(),
            planner: agent.carried(),
            warnings: self.warnings,
            wall_s: self.wall_s(),
        }
    }

    /// Acts from the current step to the episode's end, saving its progress
    /// on `checkpoints`' clock.
    fn finish_episode(
        mut self,
        job: &EvalSpec,
        job_id: &str,
        env: &mut Env,
        agent: &mut EvaluationAgent,
        k: usize,
        checkpoints: Option<&Checkpoints>,
    ) -> Result<(EpisodeRecord, Vec<TraceStep>), Error> {
        let mut action = vec![0.0; env.body().action_len()];
        let mut saved_at = Instant::now();
        while self.trace.len() < job.episode_length {
            crate::fault::point(crate::fault::Phase::Act);
            self.warnings += agent.act(env, &mut self.rng, &mut action);
            let step = env.step(&action);
            if !step.reward.is_finite() || !env.obs().iter().all(|v| v.is_finite()) {
                return Err(Error::Job(format!("simulation diverged (non-finite state) at step {} of episode {k}", self.trace.len())));
            }
            self.record(env, &action, &step);
            if step.terminated {
                break;
            }
            if let Some(c) = checkpoints.filter(|c| saved_at.elapsed() >= c.every && self.trace.len() < job.episode_length) {
                // A save that fails (a full disk) costs the next kill its progress, not the episode.
                if let Err(e) = c.store.save_progress(&self.progress(job_id, k, agent)) {
                    eprintln!("warning: episode {k} of job {job_id} goes on unsaved: {e}");
                }
                saved_at = Instant::now();
            }
        }
        let record = EpisodeRecord {
            job_id: job_id.to_string(),
            job: job.clone(),
            episode: k,
            seed: self.seed,
            ret: self.ret,
            length: self.trace.len(),
            targets: env.achieved(),
            warnings: self.warnings,
            wall_s: self.wall_s(),
            git_rev: self.revision,
        };
        Ok((record, self.trace))
    }
}

/// Episode `k` of `job`, from its saved progress if the store holds any
/// that replays on this build; notes say what was set aside and why.
fn run_episode_resuming(job: &EvalSpec, id: &str, env: &mut Env, agent: &mut EvaluationAgent, k: usize, ctx: &JobContext) -> Result<(EpisodeRecord, Vec<TraceStep>), Error> {
    let note = |line: String| ctx.units.suspend(|| eprintln!("{line}"));
    let (saved, removed) = ctx.store.take_progress(id, k);
    if let Some(line) = removed {
        note(line);
    }
    let mut run = EpisodeRun::start(job, env, agent, k);
    if let Some(saved) = saved {
        match run.replay(job, env, agent, &saved) {
            Ok(()) => note(format!("job {id}: episode {k} resumes at step {} of {}", saved.steps(), job.episode_length)),
            Err(why) => {
                note(format!("{}: removed, {why}; episode {k} of job {id} starts over", ctx.store.progress_path(id).display()));
                ctx.store.remove_progress(id);
                run = EpisodeRun::start(job, env, agent, k);
            }
        }
    }
    let checkpoints = Checkpoints { store: ctx.store, every: Checkpoints::every_from_env() };
    run.finish_episode(job, id, env, agent, k, Some(&checkpoints))
}

impl RunJob for EvalSpec {
    type Output = Vec<EpisodeRecord>;

    fn units(&self) -> usize {
        self.episodes
    }

    /// Runs the missing episodes, storing the job's file after each.
    fn run(&self, ctx: &JobContext) -> Result<Ran<Vec<EpisodeRecord>>, Error> {
        let (job, id) = (self, self.id());
        let (mut records, set_aside) = ctx.store.load_job_or_set_aside(job)?;
        if let Some(note) = set_aside {
            ctx.units.suspend(|| eprintln!("{note}; rerunning job {id}"));
        }
        records.truncate(job.episodes);
        ctx.units.inc(records.len() as u64);
        let done_before = records.len();
        if done_before == job.episodes {
            ctx.store.remove_progress(&id);
            let summary = format!("already complete ({} episodes)", records.len());
            return Ok(Ran { output: records, fresh: false, units_now: 0, summary });
        }
        if std::env::var(INJECT_PANIC_VAR).is_ok_and(|row| row == job.row) {
            panic!("injected fault ({INJECT_PANIC_VAR}={})", job.row);
        }
        let body = job.body.load_in(job.world.as_ref())?;
        let task = job.task.make(body.as_ref())?;
        let mut env = Env::new(body, task);
        let mut agent = EvaluationAgent::for_job(job, &env)?;
        for k in done_before..job.episodes {
            let (record, trace) = run_episode_resuming(job, &id, &mut env, &mut agent, k, ctx)?;
            ctx.store.save_trace(&id, k, &trace)?;
            records.push(record);
            ctx.store.save_job(job, &records)?;
            ctx.store.remove_progress(&id);
            ctx.units.inc(1);
        }
        let mean = records.iter().map(|r| r.ret).sum::<f64>() / records.len().max(1) as f64;
        let summary = format!("return {mean:.1} over {} episodes", records.len());
        Ok(Ran { output: records, fresh: true, units_now: job.episodes - done_before, summary })
    }
}
