//! The results store: one folder per catalogue entry, one atomic file per job
//! and record kind, plus failure notes. Record kinds live in their own files
//! (`episodes`: one row per finished evaluation episode; `curves`: one row
//! per evaluation point of a training job; `run_record`: what each job is
//! and each time it ran); each turns its
//! records into a table and back, and leaves files and folders to this module.

pub mod curves;
pub mod episodes;
pub mod live_curves;
pub mod lock;
pub mod model_error;
pub mod run_record;

pub use curves::CurvePoint;
pub use episodes::EpisodeRecord;
pub use lock::{Claim, Lock};
pub use model_error::ModelErrorRecord;
pub use run_record::{RunEntry, RunRecord};

use std::path::{Path, PathBuf};

use polars::prelude::*;

use crate::job::Job;
use crate::Error;

/// A failed job: (row or series, column, error).
pub type Failure = (String, String, String);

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

    /// `<dir>/<folder>/<id>.parquet`: a job's file of one record kind.
    fn job_file(&self, folder: &str, id: &str) -> PathBuf {
        self.dir.join(folder).join(format!("{id}.parquet"))
    }

    fn failure_path(&self, id: &str) -> PathBuf {
        self.dir.join("failures").join(format!("{id}.txt"))
    }

    /// Records why `job` failed: a note naming the job, then the error. The
    /// table marks its cell, `status` counts it, and a rerun retries it.
    pub fn save_failure<J: Job>(&self, job: &J, error: &str) -> Result<(), Error> {
        let path = self.failure_path(&job.id());
        let dir = path.parent().expect("has a folder");
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        std::fs::write(&path, format!("{}error: {error}\n", job.note_header())).map_err(|e| io_err(&path, e))
    }

    /// The recorded error of a failed job, if any.
    pub fn failure<J: Job>(&self, job: &J) -> Option<String> {
        let text = std::fs::read_to_string(self.failure_path(&job.id())).ok()?;
        text.lines().find_map(|l| l.strip_prefix("error: ")).map(str::to_string)
    }

    pub fn clear_failure<J: Job>(&self, job: &J) {
        let _ = std::fs::remove_file(self.failure_path(&job.id()));
    }

    /// The recorded failures of `jobs`, by cell.
    pub fn failures<J: Job>(&self, jobs: &[J]) -> Vec<Failure> {
        jobs.iter()
            .filter_map(|job| {
                let (row, column) = job.cell();
                self.failure(job).map(|e| (row.to_string(), column.to_string(), e))
            })
            .collect()
    }
}

/// How much of a job the store holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stored {
    Nothing,
    /// Some results: running now, or interrupted (a rerun resumes it).
    Partial,
    Complete,
}

/// A job whose results the store can read back: each job kind knows its
/// own files (episodes, a curve).
pub trait StoredJob: Job {
    /// How much of the job is stored; an unreadable file is an error.
    fn stored(&self, store: &Store) -> Result<Stored, Error>;
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Results(format!("{}: {e}", path.display()))
}

/// Atomic write of `df` to `path` (Parquet) and its `.csv` sibling: each to a
/// temporary file first, then renamed, so a killed run leaves the old file or
/// the new one, never half of one. The temporary file's name is the
/// writer's own (process id and a counter): shards of one sweep on a
/// cluster write the same combined file at the same moment, and a shared
/// temporary name let one shard rename away the other's half-written file.
fn write_frame(path: &Path, mut df: DataFrame) -> Result<(), Error> {
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let dir = path.parent().expect("results paths have a folder");
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    for (ext, parquet) in [("parquet", true), ("csv", false)] {
        let target = path.with_extension(ext);
        let write = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp = path.with_extension(format!("{ext}.{}-{write}.tmp", std::process::id()));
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

/// The table stored at `path`; `None` when there is no file.
fn read_frame(path: &Path) -> Result<Option<DataFrame>, Error> {
    if !path.exists() {
        return Ok(None);
    }
    let file = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
    let df = ParquetReader::new(file).read_parallel(ParallelStrategy::None).finish().map_err(|e| io_err(path, e))?;
    Ok(Some(df))
}
