//! `mbrl status`: how far a budget's jobs are, per row (or series) and
//! column, read from the results store alone: done (complete), started
//! (some episodes or curve points stored: running now, or interrupted),
//! failed (a failure note and not complete), left (nothing stored).

use crate::catalogue::{Jobs, Plan};
use crate::results::{Store, Stored, StoredJob};
use crate::Error;

/// Job counts of one (row, column) cell.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Progress {
    pub done: usize,
    pub started: usize,
    pub failed: usize,
    pub left: usize,
}

impl Progress {
    /// The cell's counts as JSON, under its row (`label` `row`) or series
    /// (`series`) and its column.
    fn json(&self, label: &str, row: &str, column: &str) -> serde_json::Value {
        serde_json::json!({label: row, "column": column, "done": self.done, "started": self.started, "failed": self.failed, "left": self.left})
    }

    pub fn total(&self) -> usize {
        self.done + self.started + self.failed + self.left
    }
}

/// Where each job of the plan stands, per (row or series, column), in the plan's order.
pub fn progress(plan: &Plan, store: &Store) -> Result<Vec<((String, String), Progress)>, Error> {
    match &plan.jobs {
        Jobs::Evaluation(jobs) => progress_of(jobs, store),
        Jobs::Training(jobs) => progress_of(jobs, store),
    }
}

fn progress_of<J: StoredJob>(jobs: &[J], store: &Store) -> Result<Vec<((String, String), Progress)>, Error> {
    // Cells in the order the plan first meets them.
    let mut cells: Vec<((String, String), Progress)> = vec![];
    for job in jobs {
        let (row, column) = job.cell();
        let key = (row.to_string(), column.to_string());
        let at = cells.iter().position(|(k, _)| *k == key).unwrap_or_else(|| {
            cells.push((key, Progress::default()));
            cells.len() - 1
        });
        let p = &mut cells[at].1;
        match job.stored(store)? {
            Stored::Complete => p.done += 1,
            _ if store.failure(job).is_some() => p.failed += 1,
            Stored::Partial => p.started += 1,
            Stored::Nothing => p.left += 1,
        }
    }
    Ok(cells)
}

/// The progress as a Markdown table, with a total line.
pub fn markdown(plan: &Plan, cells: &[((String, String), Progress)]) -> String {
    let (entry, budget) = (&plan.entry.id, plan.budget.name());
    let mut out = format!("# {entry} at budget `{budget}`: job status\n\n| row | column | done | started | failed | left |\n|---|---|---|---|---|---|\n");
    let mut all = Progress::default();
    for ((row, col), p) in cells {
        out += &format!("| {row} | {col} | {} | {} | {} | {} |\n", p.done, p.started, p.failed, p.left);
        all.done += p.done;
        all.started += p.started;
        all.failed += p.failed;
        all.left += p.left;
    }
    out += &format!("| **all** | | {} | {} | {} | {} |\n", all.done, all.started, all.failed, all.left);
    out += "\n`started`: some results stored (finished episodes, or an episode in progress), not complete: running now, or interrupted (a rerun resumes it).\n";
    out
}

/// The progress as JSON: the entry, the budget, each cell's counts (under
/// `row` for a table or figure, `series` for a learning entry) and the totals.
pub fn json(plan: &Plan, cells: &[((String, String), Progress)]) -> serde_json::Value {
    let label = match plan.jobs {
        Jobs::Evaluation(_) => "row",
        Jobs::Training(_) => "series",
    };
    let mut all = Progress::default();
    for (_, p) in cells {
        all.done += p.done;
        all.started += p.started;
        all.failed += p.failed;
        all.left += p.left;
    }
    serde_json::json!({
        "entry": plan.entry.id,
        "budget": plan.budget.name(),
        "cells": cells.iter().map(|((r, c), p)| p.json(label, r, c)).collect::<Vec<_>>(),
        "all": {"done": all.done, "started": all.started, "failed": all.failed, "left": all.left, "jobs": all.total()},
    })
}
