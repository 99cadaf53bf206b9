//! The learned models' open-loop prediction error against horizon, one row
//! per column, observation group and horizon: `<root>/pretrain/model_error.parquet` (+ `.csv`).

use polars::prelude::*;

use super::{io_err, read_frame, write_frame, Store};
use crate::Error;

/// The group name of the whole observation.
pub const ALL_GROUPS: &str = "all";

#[derive(Clone, Debug, PartialEq)]
pub struct ModelErrorRecord {
    pub column: String,
    pub body: String,
    pub task: String,
    /// An observation group, or [`ALL_GROUPS`].
    pub group: String,
    pub horizon: u64,
    /// Mean squared error per number, in units of its held-out standard deviation.
    pub learned: f64,
    /// The same for a model that predicts no change.
    pub hold_still: f64,
    pub windows: u64,
    pub git_rev: String,
}

impl Store {
    fn model_error_path(&self) -> std::path::PathBuf {
        self.dir().join("model_error.parquet")
    }

    pub fn save_model_error(&self, records: &[ModelErrorRecord]) -> Result<(), Error> {
        let path = self.model_error_path();
        let s = |f: fn(&ModelErrorRecord) -> &str| records.iter().map(|r| f(r).to_string()).collect::<Vec<_>>();
        let cols = vec![
            Column::new("column".into(), s(|r| &r.column)),
            Column::new("body".into(), s(|r| &r.body)),
            Column::new("task".into(), s(|r| &r.task)),
            Column::new("group".into(), s(|r| &r.group)),
            Column::new("horizon".into(), records.iter().map(|r| r.horizon).collect::<Vec<_>>()),
            Column::new("learned".into(), records.iter().map(|r| r.learned).collect::<Vec<_>>()),
            Column::new("hold_still".into(), records.iter().map(|r| r.hold_still).collect::<Vec<_>>()),
            Column::new("windows".into(), records.iter().map(|r| r.windows).collect::<Vec<_>>()),
            Column::new("git_rev".into(), s(|r| &r.git_rev)),
        ];
        write_frame(&path, DataFrame::new(records.len(), cols).map_err(|e| io_err(&path, e))?)
    }

    /// The stored records; empty when none.
    pub fn load_model_error(&self) -> Result<Vec<ModelErrorRecord>, Error> {
        let path = self.model_error_path();
        let Some(df) = read_frame(&path)? else { return Ok(vec![]) };
        let read = || -> PolarsResult<Vec<ModelErrorRecord>> {
            let s = |n: &str| -> PolarsResult<Vec<String>> {
                let c = df.column(n)?.str()?;
                Ok((0..c.len()).map(|i| c.get(i).unwrap_or("").to_string()).collect())
            };
            let u = |n: &str| -> PolarsResult<Vec<u64>> {
                let c = df.column(n)?.u64()?;
                Ok((0..c.len()).map(|i| c.get(i).unwrap_or(0)).collect())
            };
            let f = |n: &str| -> PolarsResult<Vec<f64>> {
                let c = df.column(n)?.f64()?;
                Ok((0..c.len()).map(|i| c.get(i).unwrap_or(f64::NAN)).collect())
            };
            let (column, body, task, group, git_rev) = (s("column")?, s("body")?, s("task")?, s("group")?, s("git_rev")?);
            let (horizon, windows, learned, hold_still) = (u("horizon")?, u("windows")?, f("learned")?, f("hold_still")?);
            Ok((0..df.height())
                .map(|i| ModelErrorRecord {
                    column: column[i].clone(),
                    body: body[i].clone(),
                    task: task[i].clone(),
                    group: group[i].clone(),
                    horizon: horizon[i],
                    learned: learned[i],
                    hold_still: hold_still[i],
                    windows: windows[i],
                    git_rev: git_rev[i].clone(),
                })
                .collect())
        };
        read().map_err(|e| io_err(&path, e))
    }
}
