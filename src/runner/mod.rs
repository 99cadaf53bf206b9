//! Runs jobs in parallel, one atomic results file per job; a rerun resumes
//! from whatever is already stored. Each kind of job has its own loop, read
//! top to bottom: `eval` (episodes of a fixed agent).

mod eval;
pub mod pretrain;
pub mod pretrain_model;
pub mod shard;
pub mod slurm;
pub mod train;

pub use shard::Shard;

pub use eval::run_episode;

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use sha2::{Digest, Sha256};

use crate::catalogue::Entry;
use crate::job::JobSpec;
use crate::results::{EpisodeRecord, Store};
use crate::Error;

/// The git revision this binary was built from (`-dirty` with uncommitted changes).
pub const GIT_REV: &str = env!("MBRL_GIT_REV");

/// Set to a row id, makes every job of that row panic: fault injection for tests.
pub const INJECT_PANIC_VAR: &str = "MBRL_INJECT_PANIC";

/// A deterministic 64-bit seed from labelled parts.
pub fn derive_seed(parts: &[&str]) -> u64 {
    let mut h = Sha256::new();
    for p in parts {
        h.update(p.as_bytes());
        h.update([0u8]);
    }
    u64::from_le_bytes(h.finalize()[..8].try_into().unwrap())
}

/// The seed of episode `k`'s initial state: shared by every row of a column,
/// so rows are compared on the same starting states.
pub fn episode_seed(job: &JobSpec, k: usize) -> u64 {
    derive_seed(&[&job.entry, &job.seed.to_string(), &job.column, &k.to_string()])
}

/// Options of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub results_root: PathBuf,
    /// Show progress: bars on a terminal, else a line per finished job (off in tests).
    pub progress: bool,
    /// Run only this shard of the budget's jobs (`--shard I/N`).
    pub shard: Option<Shard>,
}

impl RunOptions {
    /// The jobs of `all` this run does: its shard's, or all.
    pub fn select<T: Clone>(&self, all: Vec<T>) -> Vec<T> {
        match &self.shard {
            Some(s) => s.select(&all),
            None => all,
        }
    }
}

/// What a run did.
#[derive(Debug, Default)]
pub struct RunSummary {
    pub jobs: usize,
    /// Jobs already complete before this run.
    pub skipped: usize,
    pub episodes_run: usize,
    pub failures: Vec<(String, String)>,
    pub records: Vec<EpisodeRecord>,
}

/// Runs every job of `budget` that is not finished yet.
pub fn run(entry: &Entry, budget: &str, opts: &RunOptions) -> Result<RunSummary, Error> {
    let jobs = opts.select(entry.expand(budget)?);
    let store = Store::new(&opts.results_root, &entry.entry);
    let total_episodes: usize = jobs.iter().map(|j| j.episodes).sum();
    // Bars on a terminal; without one (CI logs, `| tee`) one line per finished job.
    let terminal = std::io::stderr().is_terminal();
    let log_lines = opts.progress && !terminal;
    let multi = MultiProgress::with_draw_target(if opts.progress && terminal {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let finished = AtomicUsize::new(0);
    let style = ProgressStyle::with_template("{prefix:>9} [{bar:30}] {pos}/{len} {elapsed_precise} (eta {eta}) {msg}")
        .expect("valid template")
        .progress_chars("=> ");
    let jobs_bar = multi.add(ProgressBar::new(jobs.len() as u64).with_style(style.clone()).with_prefix("jobs"));
    let eps_bar = multi.add(ProgressBar::new(total_episodes as u64).with_style(style).with_prefix("episodes"));

    let outcomes: Vec<Result<(Vec<EpisodeRecord>, usize), (String, String)>> = jobs
        .par_iter()
        .map(|job| {
            let id = job.id();
            let label = format!("{} / {} [{id}]", job.row, job.column);
            let started = Instant::now();
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| eval::run_job(job, &store, &eps_bar)))
                .unwrap_or_else(|panic| {
                    let msg = panic
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_else(|| "panic".into());
                    Err(Error::Job(format!("panicked: {msg}")))
                });
            jobs_bar.inc(1);
            let left = jobs.len() - 1 - finished.fetch_add(1, Ordering::SeqCst);
            if log_lines {
                let what = match &outcome {
                    Ok((records, 0)) => format!("already complete ({} episodes)", records.len()),
                    Ok((records, _)) => {
                        let mean = records.iter().map(|r| r.ret).sum::<f64>() / records.len().max(1) as f64;
                        format!("return {mean:.1} over {} episodes", records.len())
                    }
                    Err(e) => format!("FAILED: {e}"),
                };
                eprintln!("{}: {label}: {what}, {:.1} s, {left} jobs left", entry.entry, started.elapsed().as_secs_f64());
            }
            match &outcome {
                Ok(_) => store.clear_failure(job),
                Err(e) => {
                    multi.suspend(|| eprintln!("job {label} failed: {e}"));
                    if let Err(w) = store.save_failure(job, &e.to_string()) {
                        multi.suspend(|| eprintln!("could not record the failure: {w}"));
                    }
                }
            }
            outcome.map_err(|e| (label, e.to_string()))
        })
        .collect();
    jobs_bar.finish();
    eps_bar.finish();

    let mut summary = RunSummary { jobs: jobs.len(), ..Default::default() };
    for outcome in outcomes {
        match outcome {
            Ok((records, ran)) => {
                summary.skipped += usize::from(ran == 0);
                summary.episodes_run += ran;
                summary.records.extend(records);
            }
            Err(failure) => summary.failures.push(failure),
        }
    }
    // The combined file holds every stored episode of the budget: a shard
    // has run only its own jobs, so it reads the others' from their files.
    let stored;
    let combined = match opts.shard {
        None => &summary.records,
        Some(_) => {
            stored = store.load_episodes(&entry.expand(budget)?)?;
            &stored
        }
    };
    store.save_combined(&format!("episodes-{budget}"), combined)?;
    Ok(summary)
}
