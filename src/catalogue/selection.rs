//! A subset of a plan (`--rows`, `--columns`, `--series`, `--seeds`): one
//! cell, one seed, one series, for a quick rerun or a look at one curve.
//! Every name is checked against the plan, so a typo is refused with the
//! names that exist rather than silently selecting nothing.

use std::collections::BTreeSet;

use super::plan::{Jobs, Plan};
use crate::job::{EvalSpec, TrainSpec};
use crate::text::known_names;
use crate::Error;

/// What to keep of a plan; `None` keeps every value of that key.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Selection {
    pub rows: Option<Vec<String>>,
    pub columns: Option<Vec<String>>,
    pub series: Option<Vec<String>>,
    /// Seed indices (0 is the entry's first seed).
    pub seeds: Option<Vec<u64>>,
}

impl Selection {
    pub fn is_all(&self) -> bool {
        *self == Selection::default()
    }
}

/// `0,2,5` or `0-3` (inclusive), or both: `0-1,4`.
pub fn parse_seeds(s: &str) -> Result<Vec<u64>, String> {
    let bad = |part: &str| format!("--seeds {s}: `{part}` is not a seed index or a range (fix: e.g. --seeds 0,2 or --seeds 0-3)");
    let mut seeds = BTreeSet::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b): (u64, u64) = (a.trim().parse().map_err(|_| bad(part))?, b.trim().parse().map_err(|_| bad(part))?);
                if a > b || b - a > 100_000 {
                    return Err(bad(part));
                }
                seeds.extend(a..=b);
            }
            None => {
                seeds.insert(part.parse().map_err(|_| bad(part))?);
            }
        }
    }
    if seeds.is_empty() {
        return Err(bad(s));
    }
    Ok(seeds.into_iter().collect())
}

impl<'a> Plan<'a> {
    /// The plan's jobs that `selection` keeps, in the plan's order.
    pub fn select(mut self, selection: &Selection) -> Result<Self, Error> {
        if selection.is_all() {
            return Ok(self);
        }
        let entry = self.entry;
        let err = |msg: String| entry.error(format!("budget `{}`: {msg}", self.budget.name()));
        self.jobs = match self.jobs {
            Jobs::Evaluation(jobs) => {
                if selection.series.is_some() {
                    return Err(err("--series: a table or figure has rows, not series (fix: --rows)".into()));
                }
                if selection.seeds.is_some() {
                    return Err(err("--seeds: a table's or figure's jobs draw every episode from one seed (fix: --set episodes=N)".into()));
                }
                let keep_rows = checked("--rows", &selection.rows, jobs.iter().map(|j| j.row.as_str())).map_err(err)?;
                let keep_cols = checked("--columns", &selection.columns, jobs.iter().map(|j| j.column.as_str())).map_err(err)?;
                Jobs::Evaluation(jobs.into_iter().filter(|j| keeps(&keep_rows, &j.row) && keeps(&keep_cols, &j.column)).collect::<Vec<EvalSpec>>())
            }
            Jobs::Training(jobs) => {
                if selection.rows.is_some() {
                    return Err(err("--rows: a learning entry has series, not rows (fix: --series)".into()));
                }
                let keep_series = checked("--series", &selection.series, jobs.iter().map(|j| j.series.as_str())).map_err(err)?;
                let keep_cols = checked("--columns", &selection.columns, jobs.iter().map(|j| j.column.as_str())).map_err(err)?;
                let index = |j: &TrainSpec| j.seed.wrapping_sub(entry.seed);
                if let Some(seeds) = &selection.seeds {
                    let count = jobs.iter().map(|j| index(j) + 1).max().unwrap_or(0);
                    if let Some(s) = seeds.iter().find(|s| **s >= count) {
                        return Err(err(format!("--seeds: seed index {s} is past the budget's {count} seeds (indices 0-{})", count.saturating_sub(1))));
                    }
                }
                let keep_seed = |j: &TrainSpec| selection.seeds.as_ref().is_none_or(|s| s.contains(&index(j)));
                Jobs::Training(jobs.into_iter().filter(|j| keeps(&keep_series, &j.series) && keeps(&keep_cols, &j.column) && keep_seed(j)).collect())
            }
        };
        if self.jobs.is_empty() {
            return Err(err("the selection keeps no job (fix: `mbrl jobs` lists the plan's rows, series and columns)".into()));
        }
        self.selected = true;
        Ok(self)
    }

    /// The one evaluation job of (`row`, `column`) with a single setting;
    /// an unknown row or column is named with the plan's, and the nearest.
    pub fn cell_job(&self, row: &str, column: &str) -> Result<&EvalSpec, Error> {
        let jobs = self.jobs.evaluation().ok_or_else(|| self.entry.error("a learning entry has no planning rows".into()))?;
        let budget = self.budget.name();
        let rows: BTreeSet<&str> = jobs.iter().map(|j| j.row.as_str()).collect();
        let columns: BTreeSet<&str> = jobs.iter().map(|j| j.column.as_str()).collect();
        let (rows, columns): (Vec<&str>, Vec<&str>) = (rows.into_iter().collect(), columns.into_iter().collect());
        if !rows.contains(&row) {
            return Err(self.entry.error(format!("--row: no row `{row}` at budget `{budget}` {} (its columns: {})", known_names(row, "rows", &rows), columns.join(", "))));
        }
        if !columns.contains(&column) {
            return Err(self.entry.error(format!("--column: no column `{column}` at budget `{budget}` {}", known_names(column, "columns", &columns))));
        }
        let mut cell = jobs.iter().filter(|j| j.row == row && j.column == column);
        let job = cell.next().ok_or_else(|| {
            let runs_on: Vec<&str> = jobs.iter().filter(|j| j.row == row).map(|j| j.column.as_str()).collect::<BTreeSet<_>>().into_iter().collect();
            self.entry.error(format!("row `{row}` does not run on column `{column}` at budget `{budget}` (fix: one of its columns: {})", runs_on.join(", ")))
        })?;
        if cell.next().is_some() {
            return Err(self.entry.error(format!("row `{row}` on `{column}` sweeps several settings at budget `{budget}`; pick one (fix: --set sweep.<key>=[value])")));
        }
        Ok(job)
    }
}

/// The values `wanted` names, each checked against the plan's `present` ones.
fn checked<'s>(flag: &str, wanted: &Option<Vec<String>>, present: impl Iterator<Item = &'s str>) -> Result<Option<Vec<String>>, String> {
    let Some(wanted) = wanted else { return Ok(None) };
    let present: BTreeSet<&str> = present.collect();
    if let Some(w) = wanted.iter().find(|w| !present.contains(w.as_str())) {
        let present: Vec<&str> = present.into_iter().collect();
        return Err(format!("{flag}: `{w}` is not in the plan {}", known_names(w, "it has", &present)));
    }
    Ok(Some(wanted.clone()))
}

fn keeps(keep: &Option<Vec<String>>, value: &str) -> bool {
    keep.as_ref().is_none_or(|k| k.iter().any(|v| v == value))
}

#[cfg(test)]
mod tests {
    use super::parse_seeds;

    #[test]
    fn seeds_are_lists_and_inclusive_ranges() {
        assert_eq!(parse_seeds("0-2,5").unwrap(), vec![0, 1, 2, 5]);
        assert_eq!(parse_seeds("3").unwrap(), vec![3]);
        assert!(parse_seeds("2-1").is_err());
        assert!(parse_seeds("x").unwrap_err().contains("--seeds 0,2"));
        assert!(parse_seeds("").is_err());
    }
}
