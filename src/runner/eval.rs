//! Evaluation jobs: a fixed agent (proposal alone, or MPC) run for the job's
//! episodes, one record per finished episode, stored after each.

use std::time::Instant;

use indicatif::ProgressBar;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{derive_seed, episode_seed, GIT_REV, INJECT_PANIC_VAR};
use crate::agents::Agent;
use crate::env::Env;
use crate::job::JobSpec;
use crate::results::{EpisodeRecord, Store};
use crate::Error;

/// Runs episode `k` of `job`; a simulation that diverges (non-finite reward
/// or observation) is an error, not a result.
pub fn run_episode(job: &JobSpec, job_id: &str, env: &mut Env, agent: &mut Agent, k: usize) -> Result<EpisodeRecord, Error> {
    let start = Instant::now();
    let seed = episode_seed(job, k);
    let mut agent_rng = ChaCha8Rng::seed_from_u64(derive_seed(&[&job.config_hash(), &k.to_string()]));
    env.reset(seed);
    agent.reset();
    let mut action = vec![0.0; env.body().action_len()];
    let (mut ret, mut warnings, mut length) = (0.0, 0, 0);
    while length < job.episode_length {
        warnings += agent.act(env, &mut agent_rng, &mut action);
        let step = env.step(&action);
        if !step.reward.is_finite() || !env.obs().iter().all(|v| v.is_finite()) {
            return Err(Error::Job(format!("simulation diverged (non-finite state) at step {length} of episode {k}")));
        }
        ret += step.reward;
        warnings += step.warnings;
        length += 1;
        if step.terminated {
            break;
        }
    }
    Ok(EpisodeRecord {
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
    })
}

/// Runs the missing episodes of one job; returns all its records and how many ran now.
pub(super) fn run_job(job: &JobSpec, store: &Store, eps_bar: &ProgressBar) -> Result<(Vec<EpisodeRecord>, usize), Error> {
    let id = job.id();
    let mut records = store.load_job(job).unwrap_or_else(|e| {
        eps_bar.suspend(|| eprintln!("{e}; rerunning job {id}"));
        vec![]
    });
    records.truncate(job.episodes);
    eps_bar.inc(records.len() as u64);
    let done_before = records.len();
    if done_before == job.episodes {
        return Ok((records, 0));
    }
    if std::env::var(INJECT_PANIC_VAR).is_ok_and(|row| row == job.row) {
        panic!("injected fault ({INJECT_PANIC_VAR}={})", job.row);
    }
    let body = job.body.load()?;
    let task = job.task.make(body.as_ref())?;
    let mut env = Env::new(body, task);
    let mut agent = Agent::for_job(job, &env)?;
    for k in done_before..job.episodes {
        records.push(run_episode(job, &id, &mut env, &mut agent, k)?);
        store.save_job(job, &records)?;
        eps_bar.inc(1);
    }
    Ok((records, job.episodes - done_before))
}
