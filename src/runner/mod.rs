//! Runs a plan's jobs in parallel, one atomic results file per job; a rerun
//! resumes from whatever is already stored. One loop (`run_all`) serves
//! every kind of job: progress, panics caught, failure notes, shards. Each
//! kind's own work is read top to bottom in its file: `eval` (episodes of a
//! fixed agent), `train` (a training run).

pub mod aggregate;
mod eval;
pub mod pretrain;
pub mod pretrain_model;
pub mod tandem_model;
pub mod shard;
pub mod slurm;
pub mod train;
mod train_state;

pub use shard::Shard;

pub use eval::{run_episode, EPISODE_CHECKPOINT_S, EPISODE_CHECKPOINT_VAR};

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use sha2::{Digest, Sha256};

use crate::catalogue::{Jobs, Plan};
use crate::job::{Job, JobKind, EvalSpec};
use crate::results::{run_record, Claim, RunEntry, RunRecord, Store, StoredJob};
use crate::Error;

pub use crate::gemm_path::results_rev;

/// Set to a row id, makes every job of that row panic: fault injection for tests.
pub const INJECT_PANIC_VAR: &str = "MBRL_INJECT_PANIC";

/// Set to N, ends every training episode at its N-th step as a fall (a
/// terminal step): fault injection for tests of episodes shorter than a
/// replay sequence.
pub const INJECT_FALL_VAR: &str = "MBRL_INJECT_FALL_AFTER";

/// The step [`INJECT_FALL_VAR`] names, if set.
pub(crate) fn injected_fall_after() -> Option<usize> {
    std::env::var(INJECT_FALL_VAR).ok().and_then(|v| v.parse().ok())
}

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
pub fn episode_seed(job: &EvalSpec, k: usize) -> u64 {
    derive_seed(&[&job.entry, &job.seed.to_string(), &job.column, &k.to_string()])
}

/// The seed of the agent's random stream in episode `k` of `job` (its
/// planner's and proposal's draws): the job's own, unlike the initial state.
pub fn agent_seed(job: &EvalSpec, k: usize) -> u64 {
    derive_seed(&[&job.config_hash(), &k.to_string()])
}

/// Options of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub results_root: PathBuf,
    /// Show progress: bars on a terminal, else a line per finished job (off in tests).
    pub progress: bool,
    /// Run only this shard of the plan's jobs (`--shard I/N`).
    pub shard: Option<Shard>,
}

impl RunOptions {
    /// The jobs of `all` this run does: its shard's, or all.
    pub fn select<T: Clone>(&self, all: &[T]) -> Vec<T> {
        match &self.shard {
            Some(s) => s.select(all),
            None => all.to_vec(),
        }
    }
}

/// What a run did.
#[derive(Debug)]
pub struct RunSummary {
    pub kind: JobKind,
    pub jobs: usize,
    /// Jobs already complete before this run.
    pub skipped: usize,
    /// Jobs another runner held, left to it.
    pub held: usize,
    /// Episodes an evaluation run ran now.
    pub episodes_run: usize,
    /// (job label, error) of every job that failed.
    pub failures: Vec<(String, String)>,
}

impl std::fmt::Display for RunSummary {
    /// `6 evaluation jobs (2 already complete), 8 episodes run`
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kind = match self.kind {
            JobKind::Evaluation => "evaluation",
            JobKind::Training => "training",
        };
        write!(f, "{} {kind} jobs ({} already complete", self.jobs, self.skipped)?;
        if self.held > 0 {
            write!(f, ", {} held by another runner", self.held)?;
        }
        write!(f, ")")?;
        if self.kind == JobKind::Evaluation {
            write!(f, ", {} episodes run", self.episodes_run)?;
        }
        Ok(())
    }
}

/// What running one job did.
pub struct Ran<O> {
    /// The job's results, whole (those stored before included).
    pub output: O,
    /// Whether anything ran now (else the job was already complete).
    pub fresh: bool,
    /// Work units (episodes) done now.
    pub units_now: usize,
    /// What a progress line says of the job.
    pub summary: String,
}

/// Where a job runs: the store it writes to, and the bar it advances.
pub struct JobContext<'a> {
    pub store: &'a Store,
    /// Work units (episodes, or a training run's env steps) of the whole
    /// run; a job advances it as it goes.
    pub units: &'a ProgressBar,
    /// Print a line per training curve point (progress without a terminal).
    pub log_lines: bool,
}

/// Where a training run reports as it goes: the run's env-steps bar (whose
/// ETA is the run's), and a line per curve point where no terminal shows bars.
pub struct Watch<'a> {
    pub bar: &'a ProgressBar,
    pub lines: bool,
    /// `entry: series / column / variant / seed`.
    pub label: String,
}

impl Watch<'_> {
    /// Reports a new curve point: its env steps, returns, speed and the job's ETA.
    pub fn point(&self, job: &crate::job::TrainSpec, p: &crate::results::CurvePoint) {
        let rate = if p.wall_s > 0.0 { p.env_steps as f64 / p.wall_s } else { 0.0 };
        let left = job.length.env_steps.saturating_sub(p.env_steps) as f64;
        let eta = if rate > 0.0 { crate::text::duration(left / rate) } else { "?".into() };
        let actor = p.actor_return.map_or("-".to_string(), |r| format!("{r:.1}"));
        let line = format!(
            "{}: {}/{} env steps, actor return {actor}, policy mean {:.1}, {rate:.0} env steps/s, {} learner steps, eta {eta}",
            self.label, p.env_steps, job.length.env_steps, p.proposal_return, p.learner_steps
        );
        if self.lines {
            eprintln!("{line}");
        } else {
            self.bar.set_message(line);
        }
    }
}

/// A job the runner can run: each kind runs (or resumes) itself.
pub trait RunJob: StoredJob {
    /// What the job leaves besides its files, for the run's end (the
    /// episodes, for the combined file).
    type Output: Send;
    /// Work units the progress bar counts (episodes; none for a training run).
    fn units(&self) -> usize;
    /// Runs the job's missing part; returns the whole job's output.
    fn run(&self, ctx: &JobContext) -> Result<Ran<Self::Output>, Error>;
}

/// Runs every unfinished job of the plan (of its shard), then, for an
/// evaluation plan, writes the budget's combined episode file.
pub fn run(plan: &Plan, opts: &RunOptions) -> Result<RunSummary, Error> {
    let store = Store::new(&opts.results_root, plan.entry.store_name());
    let entry = &RunLabel { entry: plan.entry.id.clone(), budget: plan.budget.name().to_string(), overrides: plan.entry.overrides.iter().map(|o| o.to_string()).collect() };
    match &plan.jobs {
        Jobs::Evaluation(jobs) => {
            let summary = run_all(entry, &opts.select(jobs), &store, opts).0;
            // The combined file holds every stored episode of the budget as
            // the jobs' files give them: a part of it (`--rows`, `--set`)
            // leaves the file alone. Shards and runners beside this one run
            // other jobs, so it is merged from every job's file, under a lock:
            // whichever runner merges last has seen every job finished before.
            if plan.is_whole_budget() {
                let name = format!("episodes-{}", plan.budget.name());
                let _merging = store.lock_combined(&name)?;
                store.save_combined(&name, &store.load_episodes(jobs)?)?;
            }
            Ok(summary)
        }
        Jobs::Training(jobs) => Ok(run_all(entry, &opts.select(jobs), &store, opts).0),
    }
}

/// What plan a run's jobs come from, as their run records name it.
pub struct RunLabel {
    pub entry: String,
    pub budget: String,
    /// The `--set key=value` overrides the plan was read with.
    pub overrides: Vec<String>,
}

/// Adds this run of `job` to its record; a record that cannot be written is
/// reported, and the job's results stand.
fn record_run<J: Job>(label: &RunLabel, job: &J, store: &Store, started: (String, Instant), outcome: String) -> Result<(), Error> {
    let record = RunRecord { id: job.id(), entry: label.entry.clone(), budget: label.budget.clone(), overrides: label.overrides.clone(), config: job.config(), runs: vec![] };
    let run = RunEntry {
        started: started.0,
        finished: run_record::now(),
        seconds: started.1.elapsed().as_secs_f64(),
        outcome,
        host: run_record::host(),
        threads: rayon::current_num_threads(),
        gemm: Some(crate::gemm_path::current()),
        command: std::env::args().collect(),
        overrides: Some(label.overrides.clone()),
        build: run_record::Build::current(),
    };
    store.append_run(record, run)
}

/// Runs `jobs` on the rayon pool, each with its panics caught and its
/// failure noted (a success clears an old note), and its run recorded.
/// One line per finished job; on a terminal above the bars, without one
/// (CI logs, `| tee`) the lines alone.
pub fn run_all<J: RunJob>(label: &RunLabel, jobs: &[J], store: &Store, opts: &RunOptions) -> (RunSummary, Vec<J::Output>) {
    let (entry, run_label) = (&label.entry, label);
    let terminal = std::io::stderr().is_terminal();
    let log_lines = opts.progress && !terminal;
    let multi = MultiProgress::with_draw_target(if opts.progress && terminal { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() });
    let style = ProgressStyle::with_template("{prefix:>9} [{bar:30}] {pos}/{len} {elapsed_precise} (eta {eta}) {msg}")
        .expect("valid template")
        .progress_chars("=> ");
    let jobs_bar = multi.add(ProgressBar::new(jobs.len() as u64).with_style(style.clone()).with_prefix("jobs"));
    let total_units: usize = jobs.iter().map(J::units).sum();
    let unit_name = if J::KIND == JobKind::Training { "env steps" } else { "episodes" };
    let units = if total_units > 0 { multi.add(ProgressBar::new(total_units as u64).with_style(style).with_prefix(unit_name)) } else { ProgressBar::hidden() };
    let finished = AtomicUsize::new(0);
    let ctx = JobContext { store, units: &units, log_lines };
    let outcomes: Vec<JobOutcome<J::Output>> = jobs
        .par_iter()
        .map(|job| {
            let (label, started) = (job.label(), Instant::now());
            let outcome = claim_and_run(run_label, job, &ctx, &multi);
            jobs_bar.inc(1);
            let left = jobs.len() - 1 - finished.fetch_add(1, Ordering::SeqCst);
            if opts.progress {
                let what = match &outcome {
                    JobOutcome::Ran(ran) => ran.summary.clone(),
                    JobOutcome::Failed(_, e) => format!("FAILED: {e}"),
                    JobOutcome::Held(holder) => format!("held by {holder}, left to it"),
                };
                let line = format!("{entry}: {label}: {what}, {:.1} s, {left} jobs left", started.elapsed().as_secs_f64());
                // On a terminal the line goes above the bars, which redraw below it.
                match log_lines {
                    true => eprintln!("{line}"),
                    false => multi.suspend(|| eprintln!("{line}")),
                }
            }
            outcome
        })
        .collect();
    jobs_bar.finish();
    units.finish();
    let mut summary = RunSummary { kind: J::KIND, jobs: jobs.len(), skipped: 0, held: 0, episodes_run: 0, failures: vec![] };
    let mut outputs = Vec::with_capacity(jobs.len());
    for outcome in outcomes {
        match outcome {
            JobOutcome::Ran(ran) => {
                summary.skipped += usize::from(!ran.fresh);
                summary.episodes_run += if J::KIND == JobKind::Evaluation { ran.units_now } else { 0 };
                outputs.push(ran.output);
            }
            JobOutcome::Failed(label, error) => summary.failures.push((label, error)),
            JobOutcome::Held(_) => summary.held += 1,
        }
    }
    (summary, outputs)
}

/// What one job came to in this run.
enum JobOutcome<O> {
    Ran(Ran<O>),
    /// (job label, error).
    Failed(String, String),
    /// Another runner holds the job (`pid … on …`).
    Held(String),
}

/// Runs `job` under its lock, unless another runner holds it: its panics
/// caught, its failure noted (a success clears an old note), and its run
/// recorded.
fn claim_and_run<J: RunJob>(run_label: &RunLabel, job: &J, ctx: &JobContext, multi: &MultiProgress) -> JobOutcome<J::Output> {
    let (label, started, started_at, store) = (job.label(), Instant::now(), run_record::now(), ctx.store);
    let _lock = match store.claim_job(&job.id()) {
        Ok(Claim::Held(lock)) => lock,
        Ok(Claim::Busy(holder)) => return JobOutcome::Held(holder),
        Err(e) => return JobOutcome::Failed(label, e.to_string()),
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job.run(ctx))).unwrap_or_else(|panic| {
        let msg = panic.downcast_ref::<String>().cloned().or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()));
        Err(Error::Job(format!("panicked: {}", msg.unwrap_or_else(|| "panic".into()))))
    });
    // A job found complete ran nothing: its record stays the runs' that made it.
    let outcome_text = match &outcome {
        Ok(ran) if !ran.fresh => None,
        Ok(_) => Some("complete".to_string()),
        Err(e) => Some(format!("failed: {e}")),
    };
    if let Some(Err(e)) = outcome_text.map(|o| record_run(run_label, job, store, (started_at, started), o)) {
        multi.suspend(|| eprintln!("could not write the run record of {label}: {e}"));
    }
    match outcome {
        Ok(ran) => {
            store.clear_failure(job);
            JobOutcome::Ran(ran)
        }
        Err(e) => {
            multi.suspend(|| eprintln!("job {label} failed: {e}"));
            if let Err(w) = store.save_failure(job, &e.to_string()) {
                multi.suspend(|| eprintln!("could not record the failure: {w}"));
            }
            JobOutcome::Failed(label, e.to_string())
        }
    }
}
