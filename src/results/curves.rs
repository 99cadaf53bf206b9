//! Learning curves: one row per evaluation point of a training job, in
//! `<entry>/curves/<job-id>.parquet` (+ `.csv`). A job's file is rewritten
//! at each checkpoint, so a killed run leaves the curve up to its last one.

use std::path::PathBuf;

use polars::prelude::*;

pub use crate::learning::curve::{CurvePoint, Metric};
use crate::learning::metrics::{LearnerMeans, LearnerMetric};

use super::integrity::{read_checked, Fault};
use super::{io_err, read_frame, write_frame, Store, Stored, StoredJob};
use crate::job::TrainSpec;
use crate::Error;

const CURVES_FOLDER: &str = "curves";

impl Store {
    pub fn curve_path(&self, id: &str) -> PathBuf {
        self.job_file(CURVES_FOLDER, id)
    }

    /// Writes a training job's curve so far, atomically, as Parquet and CSV.
    pub fn save_curve(&self, job: &TrainSpec, points: &[CurvePoint], git_rev: &str) -> Result<(), Error> {
        let path = self.curve_path(&job.id());
        write_frame(&path, frame_of(job, points, git_rev).map_err(|e| io_err(&path, e))?)
    }

    /// The stored curve of a job, up to the job's length; empty when none.
    /// A run a longer budget extended has the same id: its points after the
    /// first at or past this job's `env_steps` belong to that budget.
    pub fn load_curve(&self, job: &TrainSpec) -> Result<Vec<CurvePoint>, Error> {
        let path = self.curve_path(&job.id());
        read_curve(&path, job).map_err(|f| f.into_error(&path))
    }

    /// [`Store::load_curve`] for the runner: a damaged file is moved aside
    /// and the job has no curve stored; the note says what and why.
    pub fn load_curve_or_set_aside(&self, job: &TrainSpec) -> Result<(Vec<CurvePoint>, Option<String>), Error> {
        let path = self.curve_path(&job.id());
        self.read_or_set_aside(&path, || read_curve(&path, job))
    }
}

fn read_curve(path: &std::path::Path, job: &TrainSpec) -> Result<Vec<CurvePoint>, Fault> {
    let mut points = match read_checked(path)? {
        None => vec![],
        Some(df) => points_from_frame(&df, &job.id()).map_err(|e| Fault::Damaged(e.to_string()))?,
    };
    if let Some(end) = points.iter().position(|p| p.env_steps >= job.length.env_steps) {
        points.truncate(end + 1);
    }
    Ok(points)
}

impl Store {
    /// The git revision that wrote a job's stored curve, if one is stored
    /// (a resumed run rewrites the whole file under its own revision).
    pub fn curve_revision(&self, job: &TrainSpec) -> Result<Option<String>, Error> {
        let path = self.curve_path(&job.id());
        let Some(df) = read_frame(&path)? else { return Ok(None) };
        let rev = df.column("git_rev").and_then(|c| c.str().map(|s| s.get(0).map(str::to_string))).map_err(|e| io_err(&path, e))?;
        Ok(rev)
    }
}

impl StoredJob for TrainSpec {
    fn stored(&self, store: &Store) -> Result<Stored, Error> {
        let curve = store.load_curve(self)?;
        Ok(if complete(self, &curve) {
            Stored::Complete
        } else if curve.is_empty() {
            Stored::Nothing
        } else {
            Stored::Partial
        })
    }
}

/// The step a curve point stands for: points are measured at the first
/// episode end at or past each multiple of `eval_every`, and the last at
/// the run's end, so a point is its multiple (or the run's length).
pub fn nominal_step(job: &TrainSpec, p: &CurvePoint) -> u64 {
    if p.env_steps >= job.length.env_steps {
        job.length.env_steps
    } else {
        p.env_steps / job.length.eval_every * job.length.eval_every
    }
}

/// Whether a stored curve covers the job's whole run.
pub fn complete(job: &TrainSpec, points: &[CurvePoint]) -> bool {
    points.last().is_some_and(|p| p.env_steps >= job.length.env_steps)
}

pub(super) fn frame_of(job: &TrainSpec, points: &[CurvePoint], git_rev: &str) -> PolarsResult<DataFrame> {
    let n = points.len();
    let same = |v: String| vec![v; n];
    let name = |k: &dyn erased::Named| k.serde_name();
    let opt = |f: fn(&CurvePoint) -> Option<f64>| points.iter().map(f).collect::<Vec<_>>();
    let mut cols = vec![
        Column::new("entry".into(), same(job.entry.clone())),
        Column::new("job_id".into(), same(job.id())),
        Column::new("series".into(), same(job.series.clone())),
        Column::new("column".into(), same(job.column.clone())),
        Column::new("body".into(), same(name(&job.body))),
        Column::new("task".into(), same(name(&job.task))),
        Column::new("seed".into(), vec![job.seed; n]),
        Column::new("p_plan".into(), vec![job.p_plan; n]),
        Column::new("bc_weight".into(), vec![job.learner.bc_weight; n]),
        Column::new("env_steps".into(), points.iter().map(|p| p.env_steps).collect::<Vec<_>>()),
        Column::new("learner_steps".into(), points.iter().map(|p| p.learner_steps).collect::<Vec<_>>()),
        Column::new("episodes".into(), points.iter().map(|p| p.episodes).collect::<Vec<_>>()),
        Column::new("actor_return".into(), opt(|p| p.actor_return)),
        Column::new("actor_targets".into(), opt(|p| p.actor_targets)),
        Column::new("proposal_return".into(), points.iter().map(|p| p.proposal_return).collect::<Vec<_>>()),
        Column::new("proposal_targets".into(), points.iter().map(|p| p.proposal_targets).collect::<Vec<_>>()),
    ];
    for &m in LearnerMetric::ALL {
        cols.push(Column::new(m.name().into(), points.iter().map(|p| p.learner.get(m)).collect::<Vec<_>>()));
    }
    cols.extend([
        Column::new("model_loss".into(), opt(|p| p.model_loss)),
        Column::new("planned_fraction".into(), opt(|p| p.planned_fraction)),
        Column::new("wall_s".into(), points.iter().map(|p| p.wall_s).collect::<Vec<_>>()),
        Column::new("git_rev".into(), same(git_rev.to_string())),
    ]);
    DataFrame::new(n, cols)
}

/// Kinds written by their serde names.
mod erased {
    pub trait Named {
        fn serde_name(&self) -> String;
    }

    impl<T: serde::Serialize> Named for T {
        fn serde_name(&self) -> String {
            serde_json::to_string(self).expect("a kind serialises").trim_matches('"').to_string()
        }
    }
}

fn points_from_frame(df: &DataFrame, id: &str) -> PolarsResult<Vec<CurvePoint>> {
    let ids = df.column("job_id")?.str()?;
    let u = |name: &str| -> PolarsResult<Vec<u64>> {
        let c = df.column(name)?.u64()?;
        Ok((0..c.len()).map(|i| c.get(i).unwrap_or(0)).collect())
    };
    let f = |name: &str| -> PolarsResult<Vec<Option<f64>>> {
        let c = df.column(name)?.f64()?;
        Ok((0..c.len()).map(|i| c.get(i)).collect())
    };
    let (env_steps, learner_steps, episodes) = (u("env_steps")?, u("learner_steps")?, u("episodes")?);
    let (actor_return, actor_targets) = (f("actor_return")?, f("actor_targets")?);
    let (proposal_return, proposal_targets) = (f("proposal_return")?, f("proposal_targets")?);
    let wall_s = f("wall_s")?;
    // Columns newer than some stored curves: absent means not measured.
    let optional = |name: &str| if df.column(name).is_ok() { f(name) } else { Ok(vec![None; df.height()]) };
    let (model_loss, planned_fraction) = (optional("model_loss")?, optional("planned_fraction")?);
    let learner = LearnerMetric::ALL.iter().map(|&m| Ok((m, optional(m.name())?))).collect::<PolarsResult<Vec<_>>>()?;
    let mut out = Vec::with_capacity(df.height());
    for i in 0..df.height() {
        if ids.get(i) != Some(id) {
            polars_bail!(ComputeError: "row {i} belongs to job {:?}, not {id}", ids.get(i));
        }
        out.push(CurvePoint {
            env_steps: env_steps[i],
            learner_steps: learner_steps[i],
            episodes: episodes[i],
            actor_return: actor_return[i],
            actor_targets: actor_targets[i],
            proposal_return: proposal_return[i].unwrap_or(f64::NAN),
            proposal_targets: proposal_targets[i].unwrap_or(f64::NAN),
            learner: learner_means(&learner, i),
            model_loss: model_loss[i],
            planned_fraction: planned_fraction[i],
            wall_s: wall_s[i].unwrap_or(0.0),
        });
    }
    Ok(out)
}

fn learner_means(columns: &[(LearnerMetric, Vec<Option<f64>>)], row: usize) -> LearnerMeans {
    let mut means = LearnerMeans::default();
    for (m, values) in columns {
        means.set(*m, values[row]);
    }
    means
}
