//! The results store: one folder per catalogue entry, one atomic file per job
//! and record kind, plus failure notes. Record kinds live in their own files
//! (`episodes`: one row per finished evaluation episode; `curves`: one row
//! per evaluation point of a training job; `run_record`: what each job is
//! and each time it ran); each turns its
//! records into a table and back, and leaves files and folders to this module.

pub mod clip_record;
pub mod curves;
pub mod episode_progress;
pub mod episodes;
pub(crate) mod integrity;
pub mod live_curves;
pub mod lock;
pub mod model_error;
pub mod override_sets;
pub mod run_record;
pub mod traces;

pub use clip_record::ClipRecord;
pub use curves::CurvePoint;
pub use episode_progress::EpisodeProgress;
pub use episodes::EpisodeRecord;
pub use lock::{Claim, Lock};
pub use model_error::ModelErrorRecord;
pub use override_sets::OverrideSet;
pub use run_record::{RunEntry, RunRecord};

use std::io::Write;
use std::path::{Path, PathBuf};

use polars::prelude::*;

use integrity::Fault;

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
    /// Written whole or not at all, like every results file.
    pub fn save_failure<J: Job>(&self, job: &J, error: &str) -> Result<(), Error> {
        let path = self.failure_path(&job.id());
        let dir = path.parent().expect("has a folder");
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        let text = format!("{}error: {error}\n", job.note_header());
        integrity::write_atomically(&path, |file| file.write_all(text.as_bytes()).map_err(|e| e.to_string()))
    }

    /// The recorded error of a failed job, if any. A note that is there but
    /// holds no error line (cut off, emptied, not text) still marks the job
    /// failed, with an error naming the note: the job has no results, and
    /// its next run replaces the note.
    pub fn failure<J: Job>(&self, job: &J) -> Option<String> {
        let path = self.failure_path(&job.id());
        let bytes = std::fs::read(&path).ok()?;
        let error = std::str::from_utf8(&bytes).ok().and_then(|text| text.lines().find_map(|l| l.strip_prefix("error: ")));
        Some(error.map(str::to_string).unwrap_or_else(|| {
            format!("the failure note {} is damaged: no `error: ` line (fix: rerun the job, which writes the note anew or clears it)", path.display())
        }))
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
/// temporary file of the writer's own, then renamed (see
/// `integrity::write_atomically`), so a killed run leaves the old file or the
/// new one, never half of one. The Parquet carries the checksum of its
/// content. The CSV goes first: readers trust the Parquet, so a kill between
/// the two renames leaves a CSV one write ahead of the record, never a whole
/// record beside a stale CSV.
fn write_frame(path: &Path, mut df: DataFrame) -> Result<(), Error> {
    let dir = path.parent().expect("results paths have a folder");
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    integrity::sweep_stale_once(dir);
    let csv = integrity::csv_bytes(&mut df).map_err(|e| io_err(path, e))?;
    let metadata = integrity::checksum_metadata(&integrity::sha256_hex(&csv));
    integrity::write_atomically(&path.with_extension("csv"), |file| file.write_all(&csv).map_err(|e| e.to_string()))?;
    integrity::write_atomically(&path.with_extension("parquet"), |file| {
        // Serially: a write from inside a job would otherwise wait on
        // polars' own thread pool, and rayon lets the waiting thread take
        // up another job meanwhile, so a job's file appeared only once
        // every job stacked on top of it had finished.
        let writer = ParquetWriter::new(file).set_parallel(false).with_key_value_metadata(Some(metadata));
        writer.finish(&mut df).map(|_| ()).map_err(|e| e.to_string())
    })
}

/// The table stored at `path`, checked against its checksum; `None` when
/// there is no file. A damaged file is an error naming it and the fix.
fn read_frame(path: &Path) -> Result<Option<DataFrame>, Error> {
    integrity::read_checked(path).map_err(|f| f.into_error(path))
}

impl Store {
    /// Reads the file at `path` with `read`; a damaged one is moved aside
    /// (never deleted) and reads as `T::default()` (no results: the job
    /// runs again), with a note saying what was set aside and why. A file
    /// that cannot be read at all stays, and is an error.
    fn read_or_set_aside<T: Default>(&self, path: &Path, read: impl FnOnce() -> Result<T, Fault>) -> Result<(T, Option<String>), Error> {
        match read() {
            Ok(v) => Ok((v, None)),
            Err(Fault::Refused(e)) => Err(e),
            Err(Fault::Damaged(why)) => {
                let aside = integrity::set_aside(path)?;
                Ok((T::default(), Some(integrity::set_aside_note(path, &aside, &why))))
            }
        }
    }
}
