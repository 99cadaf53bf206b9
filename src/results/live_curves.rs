//! Live curves: a training job appends each evaluation point, with the
//! learner's scalars and its speed, to `live/<id>.csv` as it measures it,
//! so a run can be watched (`mbrl plot`, `tail -f`) between checkpoints.
//! The checkpointed curve (`curves/`) stays the record results are read
//! from; at every start the live file is rewritten from it, so a resumed run
//! never repeats the points measured after its last checkpoint.

use std::path::PathBuf;

use polars::prelude::*;

use super::curves::frame_of;
use super::{io_err, read_frame, Store};
use super::CurvePoint;
use crate::job::TrainSpec;
use crate::Error;

const LIVE_FOLDER: &str = "live";

/// A curve's frame with the run's speed beside its scalars.
fn live_frame(job: &TrainSpec, points: &[CurvePoint], git_rev: &str) -> PolarsResult<DataFrame> {
    let mut df = frame_of(job, points, git_rev)?;
    let per_s = |n: fn(&CurvePoint) -> u64| points.iter().map(|p| if p.wall_s > 0.0 { n(p) as f64 / p.wall_s } else { 0.0 }).collect::<Vec<_>>();
    df.with_column(Column::new("env_steps_per_s".into(), per_s(|p| p.env_steps)))?;
    df.with_column(Column::new("learner_steps_per_s".into(), per_s(|p| p.learner_steps)))?;
    Ok(df)
}

/// A curve's numbers, by their column names: every column but the labels.
/// One never measured (a series that does not plan has no model loss) reads
/// as text from CSV, and is a number all the same.
fn numeric_columns(df: &DataFrame) -> Vec<String> {
    const LABELS: [&str; 7] = ["entry", "job_id", "series", "column", "body", "task", "git_rev"];
    df.get_column_names().iter().map(|c| c.to_string()).filter(|c| !LABELS.contains(&c.as_str())).collect()
}

/// The metrics this build stores of a training job (`mbrl plot --metric`):
/// its live file's numeric columns.
pub fn metric_names(job: &TrainSpec) -> Vec<String> {
    live_frame(job, &[], "").map(|df| numeric_columns(&df)).unwrap_or_default()
}

impl Store {
    pub fn live_path(&self, id: &str) -> PathBuf {
        self.dir.join(LIVE_FOLDER).join(format!("{id}.csv"))
    }

    /// Rewrites a job's live file with `points` (its checkpoint's), header first.
    pub fn restart_live(&self, job: &TrainSpec, points: &[CurvePoint], git_rev: &str) -> Result<(), Error> {
        let path = self.live_path(&job.id());
        let dir = path.parent().expect("has a folder");
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        let mut df = live_frame(job, points, git_rev).map_err(|e| io_err(&path, e))?;
        super::integrity::write_atomically(&path, |file| CsvWriter::new(file).n_threads(1).finish(&mut df).map_err(|e| e.to_string()))
    }

    /// Appends one point to a job's live file (made by [`Store::restart_live`]).
    pub fn append_live(&self, job: &TrainSpec, point: &CurvePoint, git_rev: &str) -> Result<(), Error> {
        let path = self.live_path(&job.id());
        let mut df = live_frame(job, std::slice::from_ref(point), git_rev).map_err(|e| io_err(&path, e))?;
        let file = std::fs::OpenOptions::new().append(true).open(&path).map_err(|e| io_err(&path, e))?;
        CsvWriter::new(file).include_header(false).n_threads(1).finish(&mut df).map_err(|e| io_err(&path, e))
    }

    /// One stored metric of a job against env steps, up to the job's length:
    /// from its live file where it has one, else its checkpointed curve;
    /// empty when neither exists. An unknown metric is refused with the names there are.
    pub fn metric(&self, job: &TrainSpec, metric: &str) -> Result<Vec<(f64, f64)>, Error> {
        let live = self.live_path(&job.id());
        let (df, path) = if live.exists() {
            let mut text = std::fs::read(&live).map_err(|e| io_err(&live, e))?;
            // A run killed while appending leaves a cut-off last line: not a point.
            let whole = text.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
            text.truncate(whole);
            let reader = CsvReadOptions::default().with_infer_schema_length(None).into_reader_with_file_handle(std::io::Cursor::new(text));
            // The live file is for watching, the checkpointed curve is the
            // record: a damaged one is rewritten from it at the job's next start.
            let fix = |e: PolarsError| io_err(&live, format!("{e} (fix: `mbrl run` rewrites the live file from the checkpointed curve when the job next starts; or move the file aside to plot the curve)"));
            (reader.finish().map_err(fix)?, live)
        } else {
            let path = self.curve_path(&job.id());
            match read_frame(&path)? {
                Some(df) => (df, path),
                None => return Ok(vec![]),
            }
        };
        let numeric = numeric_columns(&df);
        if !numeric.iter().any(|n| n == metric) {
            return Err(Error::Results(format!("{}: no metric `{metric}` {}", path.display(), crate::text::known_names(metric, "metrics", &numeric))));
        }
        let column = |name: &str| -> PolarsResult<Vec<Option<f64>>> {
            let c = df.column(name)?.cast_with_options(&DataType::Float64, polars::chunked_array::cast::CastOptions::NonStrict)?;
            let c = c.f64()?;
            Ok((0..c.len()).map(|i| c.get(i)).collect())
        };
        let (xs, ys) = (column("env_steps").map_err(|e| io_err(&path, e))?, column(metric).map_err(|e| io_err(&path, e))?);
        let mut points = vec![];
        for (x, y) in xs.into_iter().zip(ys) {
            let Some(x) = x else { continue };
            if let Some(y) = y.filter(|y| y.is_finite()) {
                points.push((x, y));
            }
            // Points past the job's end belong to a longer budget's run of the same job.
            if x >= job.length.env_steps as f64 {
                break;
            }
        }
        Ok(points)
    }
}
