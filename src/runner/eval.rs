//! Evaluation jobs: a fixed agent (proposal alone, or MPC) run for the job's
//! episodes, one record per finished episode, stored after each.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{agent_seed, episode_seed, JobContext, Ran, RunJob, GIT_REV, INJECT_PANIC_VAR};
use crate::evaluation_agent::EvaluationAgent;
use crate::env::Env;
use crate::job::EvalSpec;
use crate::results::traces::TraceStep;
use crate::results::EpisodeRecord;
use crate::Error;

/// Runs episode `k` of `job`; a simulation that diverges (non-finite reward
/// or observation) is an error, not a result.
pub fn run_episode(job: &EvalSpec, job_id: &str, env: &mut Env, agent: &mut EvaluationAgent, k: usize) -> Result<EpisodeRecord, Error> {
    run_episode_traced(job, job_id, env, agent, k).map(|(record, _)| record)
}

/// [`run_episode`], with the episode's per-step trace.
pub fn run_episode_traced(job: &EvalSpec, job_id: &str, env: &mut Env, agent: &mut EvaluationAgent, k: usize) -> Result<(EpisodeRecord, Vec<TraceStep>), Error> {
    let start = Instant::now();
    let upright_at = env.layout().find("world_z_axis").map(|r| r.start + 2);
    let mut trace = Vec::with_capacity(job.episode_length);
    let seed = episode_seed(job, k);
    let mut agent_rng = ChaCha8Rng::seed_from_u64(agent_seed(job, k));
    env.reset(seed);
    agent.reset();
    let mut action = vec![0.0; env.body().action_len()];
    let (mut ret, mut warnings, mut length) = (0.0, 0, 0);
    while length < job.episode_length {
        crate::fault::point(crate::fault::Phase::Act);
        warnings += agent.act(env, &mut agent_rng, &mut action);
        let step = env.step(&action);
        if !step.reward.is_finite() || !env.obs().iter().all(|v| v.is_finite()) {
            return Err(Error::Job(format!("simulation diverged (non-finite state) at step {length} of episode {k}")));
        }
        ret += step.reward;
        warnings += step.warnings;
        length += 1;
        // Body 1 is the root body of every scene here (the world is body 0).
        let root = env.data().xpos()[1];
        let upright = upright_at.map_or(f64::NAN, |i| env.obs()[i]);
        let action_rms = (action.iter().map(|a| a.clamp(-1.0, 1.0).powi(2)).sum::<f64>() / action.len().max(1) as f64).sqrt();
        trace.push(TraceStep { reward: step.reward, upright, x: root[0], y: root[1], z: root[2], action_rms });
        if step.terminated {
            break;
        }
    }
    let record = EpisodeRecord {
        job_id: job_id.to_string(),
        job: job.clone(),
        episode: k,
        seed,
        ret,
        length,
        targets: env.achieved(),
        warnings,
        wall_s: start.elapsed().as_secs_f64(),
        git_rev: GIT_REV.to_string(),
    };
    Ok((record, trace))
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
            let (record, trace) = run_episode_traced(job, &id, &mut env, &mut agent, k)?;
            ctx.store.save_trace(&id, k, &trace)?;
            records.push(record);
            ctx.store.save_job(job, &records)?;
            ctx.units.inc(1);
        }
        let mean = records.iter().map(|r| r.ret).sum::<f64>() / records.len().max(1) as f64;
        let summary = format!("return {mean:.1} over {} episodes", records.len());
        Ok(Ran { output: records, fresh: true, units_now: job.episodes - done_before, summary })
    }
}
