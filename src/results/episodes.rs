//! Episode records: one row per finished evaluation episode of a job, in
//! `<entry>/jobs/<job-id>.parquet` (+ `.csv`), and every episode of a run in
//! `<entry>/episodes-<budget>.parquet`.

use std::path::PathBuf;

use polars::prelude::*;

use super::integrity::{read_checked, set_aside, set_aside_note, Fault};
use super::{io_err, write_frame, Store, Stored, StoredJob};
use crate::job::{EvalSpec, SettingValue};
use crate::planners::{KeyInfo, KeyType, KEYS};
use crate::Error;

/// Folder of the per-job episode files.
const JOBS_FOLDER: &str = "jobs";

/// One finished episode of one job.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeRecord {
    pub job_id: String,
    pub job: EvalSpec,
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

impl Store {
    /// The episode file of job `id`.
    pub fn job_path(&self, id: &str) -> PathBuf {
        self.job_file(JOBS_FOLDER, id)
    }

    /// The stored episodes of a job; empty when none. An unreadable file, or
    /// one whose rows belong to another configuration, is an error naming
    /// the file and the fix.
    pub fn load_job(&self, job: &EvalSpec) -> Result<Vec<EpisodeRecord>, Error> {
        let path = self.job_path(&job.id());
        read_job(&path, job).map_err(|f| f.into_error(&path))
    }

    /// [`Store::load_job`] for the runner: a damaged file is moved aside and
    /// the job has no episodes (it runs again); the note says what was set
    /// aside and why.
    pub fn load_job_or_set_aside(&self, job: &EvalSpec) -> Result<(Vec<EpisodeRecord>, Option<String>), Error> {
        let path = self.job_path(&job.id());
        self.read_or_set_aside(&path, || read_job(&path, job))
    }

    /// Writes a job's episodes atomically (temporary file, then rename), as Parquet and CSV.
    pub fn save_job(&self, job: &EvalSpec, records: &[EpisodeRecord]) -> Result<(), Error> {
        let path = self.job_path(&job.id());
        write_frame(&path, frame_of(records).map_err(|e| io_err(&path, e))?)
    }

    /// Writes every record of a run into `<dir>/<name>.parquet` and `.csv`.
    /// Nothing reads the file back, so a damaged one is found only here:
    /// it is set aside (and said so on stderr) rather than overwritten.
    pub fn save_combined(&self, name: &str, records: &[EpisodeRecord]) -> Result<PathBuf, Error> {
        let path = self.dir.join(format!("{name}.parquet"));
        if let Err(Fault::Damaged(why)) = read_checked(&path) {
            let aside = set_aside(&path)?;
            eprintln!("{}; writing it anew", set_aside_note(&path, &aside, &why));
        }
        write_frame(&path, frame_of(records).map_err(|e| io_err(&path, e))?)?;
        Ok(path)
    }

    /// The stored episodes of every one of `jobs`, at most each job's
    /// `episodes` (unfinished jobs give what they have; the report counts
    /// only complete jobs, see `report::Cell`).
    pub fn load_episodes(&self, jobs: &[EvalSpec]) -> Result<Vec<EpisodeRecord>, Error> {
        let mut out = vec![];
        for job in jobs {
            let mut records = self.load_job(job)?;
            records.truncate(job.episodes);
            out.extend(records);
        }
        Ok(out)
    }
}

impl StoredJob for EvalSpec {
    fn stored(&self, store: &Store) -> Result<Stored, Error> {
        Ok(match store.load_job(self)?.len() {
            // An episode cut short (its progress file) is a start too.
            0 if store.progress_path(&self.id()).exists() => Stored::Partial,
            0 => Stored::Nothing,
            n if n >= self.episodes => Stored::Complete,
            _ => Stored::Partial,
        })
    }
}

/// A kind's catalogue name, as serde writes it (`ground_truth`, `walk_forward`).
fn serde_name(kind: &impl serde::Serialize) -> String {
    serde_json::to_string(kind).expect("a kind serialises").trim_matches('"').to_string()
}

fn frame_of(records: &[EpisodeRecord]) -> PolarsResult<DataFrame> {
    let s = |f: &dyn Fn(&EpisodeRecord) -> String| records.iter().map(f).collect::<Vec<String>>();
    let mut cols = vec![
        Column::new("entry".into(), s(&|r| r.job.entry.clone())),
        Column::new("job_id".into(), s(&|r| r.job_id.clone())),
        Column::new("row".into(), s(&|r| r.job.row.clone())),
        Column::new("column".into(), s(&|r| r.job.column.clone())),
        Column::new("body".into(), s(&|r| serde_name(&r.job.body))),
        Column::new("task".into(), s(&|r| serde_name(&r.job.task))),
        Column::new("model".into(), s(&|r| serde_name(&r.job.model))),
        Column::new("planner".into(), s(&|r| serde_name(&r.job.planner()))),
        Column::new("proposal".into(), s(&|r| serde_name(&r.job.proposal))),
        Column::new("proposal_std".into(), records.iter().map(|r| r.job.params.proposal_std).collect::<Vec<f64>>()),
    ];
    cols.extend(KEYS.iter().map(|k| setting_column(k, records)));
    cols.extend([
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
    ]);
    DataFrame::new(records.len(), cols)
}

/// One planner key's column, typed as the key is, null where unset.
fn setting_column(key: &KeyInfo, records: &[EpisodeRecord]) -> Column {
    let values = records.iter().map(|r| r.job.params.get(key.key));
    match key.ty {
        KeyType::Count { .. } => Column::new(key.name.into(), values.map(|v| match v {
            Some(SettingValue::Count(n)) => Some(n as u64),
            _ => None,
        }).collect::<Vec<_>>()),
        KeyType::Positive | KeyType::Fraction => Column::new(key.name.into(), values.map(|v| match v {
            Some(SettingValue::Number(x)) => Some(x),
            _ => None,
        }).collect::<Vec<_>>()),
        KeyType::Flag => Column::new(key.name.into(), values.map(|v| match v {
            Some(SettingValue::Flag(b)) => Some(b),
            _ => None,
        }).collect::<Vec<_>>()),
    }
}

/// The episodes in the job file at `path`; rows that are not the job's, or
/// not whole, are damage.
fn read_job(path: &std::path::Path, job: &EvalSpec) -> Result<Vec<EpisodeRecord>, Fault> {
    match read_checked(path)? {
        None => Ok(vec![]),
        Some(df) => records_from_frame(&df, job).map_err(|e| Fault::Damaged(e.to_string())),
    }
}

/// Rows of a job file, checked to belong to `job` (same id) and to be whole.
fn records_from_frame(df: &DataFrame, job: &EvalSpec) -> PolarsResult<Vec<EpisodeRecord>> {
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
