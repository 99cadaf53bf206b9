//! Run records: beside each job's results, `runs/<id>.yaml` holds the job's
//! resolved configuration (the `--set` overrides it was planned with
//! included) and one entry per time it ran: when, where, on how many
//! threads, with what command, from which git revision, against which
//! MuJoCo, candle and rustc. A resumed or retried job lists each run; a record is
//! written whole to a temporary file and renamed, like every results file.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::{io_err, Store};
use crate::Error;

/// What built this binary: its git revision and the versions it runs on.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Build {
    pub git_rev: String,
    pub mujoco: String,
    pub candle: String,
    pub rustc: String,
}

impl Build {
    /// This binary's.
    pub fn current() -> Self {
        // SAFETY: a static NUL-terminated string owned by libmujoco.
        let mujoco = unsafe { std::ffi::CStr::from_ptr(mujoco_rs::mujoco_c::mj_versionString()) }.to_string_lossy().into_owned();
        Build { git_rev: crate::build_info::GIT_REV.into(), mujoco, candle: env!("MBRL_CANDLE_VERSION").into(), rustc: env!("MBRL_RUSTC_VERSION").into() }
    }
}

/// One time a job ran.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunEntry {
    /// RFC 3339, UTC.
    pub started: String,
    pub finished: String,
    pub seconds: f64,
    /// `complete`, or `failed: <error>` (a job found complete runs nothing and adds no entry).
    pub outcome: String,
    pub host: String,
    pub threads: usize,
    /// The matrix products' path (`--gemm`); none in records written before it could be chosen (native).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gemm: Option<crate::gemm_path::GemmPath>,
    pub command: Vec<String>,
    /// The `--set key=value` this run's plan was read with: a job that
    /// several override sets plan alike (those that do not change it) is
    /// one of each set it ran under. None in records written before runs
    /// kept their own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub overrides: Option<Vec<String>>,
    #[serde(flatten)]
    pub build: Build,
}

/// A job's record: what it is, and each time it ran.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub id: String,
    pub entry: String,
    pub budget: String,
    /// The command line's `--set key=value` the plan of its first run was read with.
    #[serde(default)]
    pub overrides: Vec<String>,
    /// The resolved job, as its configuration hash reads it (plus its
    /// results version and pre-trained assets).
    pub config: serde_yaml::Value,
    pub runs: Vec<RunEntry>,
}

/// The host's name, from the kernel.
pub fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname").map(|h| h.trim().to_string()).unwrap_or_else(|_| "unknown".into())
}

/// Now, RFC 3339 to the second, UTC.
pub fn now() -> String {
    humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string()
}

impl Store {
    /// `<dir>/runs/`: one record per job.
    pub fn runs_dir(&self) -> PathBuf {
        self.dir().join("runs")
    }

    fn record_path(&self, id: &str) -> PathBuf {
        self.runs_dir().join(format!("{id}.yaml"))
    }

    /// The job's record, if one is stored; an unreadable one is an error
    /// naming the file (it is never counted as a run).
    pub fn run_record(&self, id: &str) -> Result<Option<RunRecord>, Error> {
        let path = self.record_path(id);
        let fix = "fix: move it aside; the job's next run sets it aside itself and starts a new record";
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io_err(&path, format!("{e} ({fix})"))),
        };
        serde_yaml::from_str(&text).map(Some).map_err(|e| io_err(&path, format!("{e} ({fix})")))
    }

    /// Adds `run` to the job's record (made from `record` where none is
    /// stored). A stored record that cannot be read is set aside, not
    /// overwritten: the runs it listed stay there to be read by hand.
    pub fn append_run(&self, record: RunRecord, run: RunEntry) -> Result<(), Error> {
        let path = self.record_path(&record.id);
        let stored = match self.run_record(&record.id) {
            Ok(stored) => stored,
            Err(e) => {
                let aside = super::integrity::set_aside(&path)?;
                eprintln!("{}; starting the record anew", super::integrity::set_aside_note(&path, &aside, &e.to_string()));
                None
            }
        };
        let mut stored = stored.unwrap_or(RunRecord { runs: vec![], ..record });
        stored.runs.push(run);
        let text = serde_yaml::to_string(&stored).map_err(|e| io_err(&path, e))?;
        let dir = path.parent().expect("has a folder");
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        super::integrity::write_atomically(&path, |file| std::io::Write::write_all(file, text.as_bytes()).map_err(|e| e.to_string()))
    }
}
