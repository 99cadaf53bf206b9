//! Runs jobs in parallel, one row per finished episode in an atomic results
//! file per job; a rerun resumes from whatever episodes are already stored.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use polars::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use sha2::{Digest, Sha256};

use crate::agents::Agent;
use crate::bodies::{ant::Ant, op3::Op3, Body};
use crate::catalogue::{Entry, JobSpec};
use crate::env::Env;
use crate::Error;

/// One finished episode of one job.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeRecord {
    pub job_id: String,
    pub job: JobSpec,
    pub episode: usize,
    pub seed: u64,
    pub ret: f64,
    /// Steps taken: the episode length, or fewer when the body fell.
    pub length: usize,
    /// Goals achieved (targets reached on go-to-target-pose; 0 for walking).
    pub targets: usize,
    pub warnings: u64,
    pub wall_s: f64,
    /// The git revision of the build that ran the episode.
    pub git_rev: String,
}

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

/// Builds a body by name.
pub fn make_body(name: &str) -> Result<Arc<dyn Body>, Error> {
    match name {
        "ant" => Ok(Arc::new(Ant::load()?)),
        "op3" => Ok(Arc::new(Op3::load()?)),
        other => Err(Error::NotBuilt(format!("the {other} body"))),
    }
}

/// Runs episode `k` of `job` with an existing env and agent.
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

/// Where an entry's results live: `<root>/<entry>/`.
pub struct Store {
    dir: PathBuf,
}

impl Store {
    pub fn new(root: &Path, entry: &str) -> Self {
        Self { dir: root.join(entry) }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn job_path(&self, id: &str) -> PathBuf {
        self.dir.join("jobs").join(format!("{id}.parquet"))
    }

    /// The stored episodes of a job; empty when none. An unreadable file, or
    /// one whose rows belong to another configuration, is an error.
    pub fn load_job(&self, job: &JobSpec) -> Result<Vec<EpisodeRecord>, Error> {
        let path = self.job_path(&job.id());
        if !path.exists() {
            return Ok(vec![]);
        }
        let file = std::fs::File::open(&path).map_err(|e| Error::Results(format!("{}: {e}", path.display())))?;
        let df = ParquetReader::new(file)
            .read_parallel(ParallelStrategy::None)
            .finish()
            .map_err(|e| Error::Results(format!("{}: {e}", path.display())))?;
        records_from_frame(&df, job).map_err(|e| Error::Results(format!("{}: {e}", path.display())))
    }

    /// Writes a job's episodes atomically (temporary file, then rename), as Parquet and CSV.
    pub fn save_job(&self, job: &JobSpec, records: &[EpisodeRecord]) -> Result<(), Error> {
        let path = self.job_path(&job.id());
        write_frame(&path, records)
    }

    fn failure_path(&self, id: &str) -> PathBuf {
        self.dir.join("failures").join(format!("{id}.txt"))
    }

    /// Records why a job failed; the table marks its cell and a rerun retries it.
    pub fn save_failure(&self, job: &JobSpec, error: &str) -> Result<(), Error> {
        let path = self.failure_path(&job.id());
        let dir = path.parent().expect("has a folder");
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        let text = format!("row: {}\ncolumn: {}\nparams: {}\nerror: {error}\n", job.row, job.column, serde_json::to_string(&job.params).unwrap());
        std::fs::write(&path, text).map_err(|e| io_err(&path, e))
    }

    pub fn clear_failure(&self, job: &JobSpec) {
        let _ = std::fs::remove_file(self.failure_path(&job.id()));
    }

    /// The recorded error of a failed job, if any.
    pub fn failure(&self, job: &JobSpec) -> Option<String> {
        let text = std::fs::read_to_string(self.failure_path(&job.id())).ok()?;
        text.lines().find_map(|l| l.strip_prefix("error: ")).map(str::to_string)
    }

    /// Writes every record of a run into `<dir>/<name>.parquet` and `.csv`.
    pub fn save_combined(&self, name: &str, records: &[EpisodeRecord]) -> Result<PathBuf, Error> {
        let path = self.dir.join(format!("{name}.parquet"));
        write_frame(&path, records)?;
        Ok(path)
    }
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Results(format!("{}: {e}", path.display()))
}

/// Atomic write of `records` to `path` (Parquet) and its `.csv` sibling.
fn write_frame(path: &Path, records: &[EpisodeRecord]) -> Result<(), Error> {
    let dir = path.parent().expect("results paths have a folder");
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let mut df = frame_of(records).map_err(|e| io_err(path, e))?;
    for (ext, parquet) in [("parquet", true), ("csv", false)] {
        let target = path.with_extension(ext);
        let tmp = path.with_extension(format!("{ext}.tmp"));
        let file = std::fs::File::create(&tmp).map_err(|e| io_err(&tmp, e))?;
        if parquet {
            // Serially: a write from inside a job would otherwise wait on
            // polars' own thread pool, and rayon lets the waiting thread take
            // up another job meanwhile, so a job's file appeared only once
            // every job stacked on top of it had finished.
            ParquetWriter::new(file).set_parallel(false).finish(&mut df).map_err(|e| io_err(&tmp, e))?;
        } else {
            CsvWriter::new(file).n_threads(1).finish(&mut df).map_err(|e| io_err(&tmp, e))?;
        }
        std::fs::rename(&tmp, &target).map_err(|e| io_err(&target, e))?;
    }
    Ok(())
}

fn frame_of(records: &[EpisodeRecord]) -> PolarsResult<DataFrame> {
    let s = |f: &dyn Fn(&EpisodeRecord) -> String| records.iter().map(f).collect::<Vec<String>>();
    let job_str = |f: fn(&JobSpec) -> String| records.iter().map(|r| f(&r.job)).collect::<Vec<String>>();
    let kind = |v: String| v.trim_matches('"').to_string();
    let cols = vec![
        Column::new("entry".into(), job_str(|j| j.entry.clone())),
        Column::new("job_id".into(), s(&|r| r.job_id.clone())),
        Column::new("row".into(), job_str(|j| j.row.clone())),
        Column::new("column".into(), job_str(|j| j.column.clone())),
        Column::new("body".into(), job_str(|j| j.body.clone())),
        Column::new("task".into(), job_str(|j| j.task.clone())),
        Column::new("model".into(), records.iter().map(|r| kind(serde_json::to_string(&r.job.model).unwrap())).collect::<Vec<_>>()),
        Column::new("planner".into(), records.iter().map(|r| kind(serde_json::to_string(&r.job.planner).unwrap())).collect::<Vec<_>>()),
        Column::new("proposal".into(), records.iter().map(|r| kind(serde_json::to_string(&r.job.proposal).unwrap())).collect::<Vec<_>>()),
        Column::new("proposal_std".into(), records.iter().map(|r| r.job.params.proposal_std).collect::<Vec<f64>>()),
        Column::new("horizon".into(), records.iter().map(|r| r.job.params.horizon.map(|v| v as u64)).collect::<Vec<_>>()),
        Column::new("samples".into(), records.iter().map(|r| r.job.params.samples.map(|v| v as u64)).collect::<Vec<_>>()),
        Column::new("temperature".into(), records.iter().map(|r| r.job.params.temperature).collect::<Vec<_>>()),
        Column::new("elite_fraction".into(), records.iter().map(|r| r.job.params.elite_fraction).collect::<Vec<_>>()),
        Column::new("iterations".into(), records.iter().map(|r| r.job.params.iterations.map(|v| v as u64)).collect::<Vec<_>>()),
        Column::new("init_std".into(), records.iter().map(|r| r.job.params.init_std).collect::<Vec<_>>()),
        Column::new("warm_start".into(), records.iter().map(|r| r.job.params.warm_start).collect::<Vec<_>>()),
        Column::new("fall_termination".into(), records.iter().map(|r| r.job.params.fall_termination).collect::<Vec<_>>()),
        Column::new("episode_length".into(), records.iter().map(|r| r.job.episode_length as u64).collect::<Vec<_>>()),
        Column::new("base_seed".into(), records.iter().map(|r| r.job.seed).collect::<Vec<_>>()),
        Column::new("episode".into(), records.iter().map(|r| r.episode as u64).collect::<Vec<_>>()),
        Column::new("seed".into(), records.iter().map(|r| r.seed).collect::<Vec<_>>()),
        Column::new("return".into(), records.iter().map(|r| r.ret).collect::<Vec<_>>()),
        Column::new("length".into(), records.iter().map(|r| r.length as u64).collect::<Vec<_>>()),
        Column::new("targets".into(), records.iter().map(|r| r.targets as u64).collect::<Vec<_>>()),
        Column::new("warnings".into(), records.iter().map(|r| r.warnings).collect::<Vec<_>>()),
        Column::new("wall_s".into(), records.iter().map(|r| r.wall_s).collect::<Vec<_>>()),
        Column::new("git_rev".into(), records.iter().map(|r| r.git_rev.clone()).collect::<Vec<_>>()),
    ];
    DataFrame::new(records.len(), cols)
}

/// Rows of a job file, checked to belong to `job` (same id) and to be whole.
fn records_from_frame(df: &DataFrame, job: &JobSpec) -> PolarsResult<Vec<EpisodeRecord>> {
    let id = job.id();
    let ids = df.column("job_id")?.str()?;
    let episode = df.column("episode")?.u64()?;
    let seed = df.column("seed")?.u64()?;
    let ret = df.column("return")?.f64()?;
    let length = df.column("length")?.u64()?;
    let targets = df.column("targets")?.u64()?;
    let warnings = df.column("warnings")?.u64()?;
    let wall = df.column("wall_s")?.f64()?;
    let rev = df.column("git_rev")?.str()?;
    let mut out = Vec::with_capacity(df.height());
    for i in 0..df.height() {
        let missing = || polars_err!(ComputeError: "row {i} has a missing value");
        if ids.get(i) != Some(id.as_str()) {
            polars_bail!(ComputeError: "row {i} belongs to job {:?}, not {id}", ids.get(i));
        }
        out.push(EpisodeRecord {
            job_id: id.clone(),
            job: job.clone(),
            episode: episode.get(i).ok_or_else(missing)? as usize,
            seed: seed.get(i).ok_or_else(missing)?,
            ret: ret.get(i).ok_or_else(missing)?,
            length: length.get(i).ok_or_else(missing)? as usize,
            targets: targets.get(i).ok_or_else(missing)? as usize,
            warnings: warnings.get(i).ok_or_else(missing)?,
            wall_s: wall.get(i).ok_or_else(missing)?,
            git_rev: rev.get(i).ok_or_else(missing)?.to_string(),
        });
    }
    // Episodes must be 0..n in order: anything else means a damaged file.
    if out.iter().enumerate().any(|(k, r)| r.episode != k) {
        polars_bail!(ComputeError: "episodes are not numbered 0..{}", out.len());
    }
    Ok(out)
}

/// Options of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub results_root: PathBuf,
    /// Show progress: bars on a terminal, else a line per finished job (off in tests).
    pub progress: bool,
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
    let jobs = entry.expand(budget)?;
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
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_job(job, &store, &eps_bar)))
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
    store.save_combined(&format!("episodes-{budget}"), &summary.records)?;
    Ok(summary)
}

/// Runs the missing episodes of one job; returns all its records and how many ran now.
fn run_job(job: &JobSpec, store: &Store, eps_bar: &ProgressBar) -> Result<(Vec<EpisodeRecord>, usize), Error> {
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
    let body = make_body(&job.body)?;
    let task = crate::tasks::make(&job.task, body.as_ref())?;
    let mut env = Env::new(body, task);
    let mut agent = Agent::for_job(job, &env)?;
    for k in done_before..job.episodes {
        records.push(run_episode(job, &id, &mut env, &mut agent, k)?);
        store.save_job(job, &records)?;
        eps_bar.inc(1);
    }
    Ok((records, job.episodes - done_before))
}

/// Loads the stored records of every job of `budget` (unfinished jobs give
/// what they have; the report counts only complete jobs, see `report::Cell`).
pub fn load_results(entry: &Entry, budget: &str, results_root: &Path) -> Result<Vec<EpisodeRecord>, Error> {
    let store = Store::new(results_root, &entry.entry);
    let mut out = vec![];
    for job in entry.expand(budget)? {
        let mut records = store.load_job(&job)?;
        records.truncate(job.episodes);
        out.extend(records);
    }
    Ok(out)
}

/// The recorded failures of the budget's jobs: (row, column, error).
pub fn load_failures(entry: &Entry, budget: &str, results_root: &Path) -> Result<Vec<(String, String, String)>, Error> {
    let store = Store::new(results_root, &entry.entry);
    Ok(entry
        .expand(budget)?
        .into_iter()
        .filter_map(|job| store.failure(&job).map(|e| (job.row, job.column, e)))
        .collect())
}
