//! `mbrl status`: how far a budget's jobs are, per row (or series) and
//! column, read from the results store alone: done (complete), started
//! (some episodes or curve points stored: running now, or interrupted),
//! failed (a failure note and not complete), left (nothing stored).

use crate::catalogue::{Entry, EntryKind};
use crate::results::curves::complete;
use crate::results::Store;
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
    pub fn total(&self) -> usize {
        self.done + self.started + self.failed + self.left
    }
}

/// Where each job of `budget` stands, per (row or series, column), in the catalogue's order.
pub fn progress(entry: &Entry, budget: &str, root: &std::path::Path) -> Result<Vec<((String, String), Progress)>, Error> {
    // Cells in the order the expansion first meets them.
    let mut cells: Vec<((String, String), Progress)> = vec![];
    let mut add = |key: (String, String), state: fn(&mut Progress)| {
        let at = cells.iter().position(|(k, _)| *k == key).unwrap_or_else(|| {
            cells.push((key, Progress::default()));
            cells.len() - 1
        });
        state(&mut cells[at].1);
    };
    if entry.kind == EntryKind::Learning {
        let store = Store::new(root, entry.store_name());
        for job in entry.expand_training(budget)? {
            let curve = store.load_curve(&job)?;
            let key = (job.series.clone(), job.column.clone());
            if complete(&job, &curve) {
                add(key, |p| p.done += 1);
            } else if store.training_failure(&job).is_some() {
                add(key, |p| p.failed += 1);
            } else if !curve.is_empty() {
                add(key, |p| p.started += 1);
            } else {
                add(key, |p| p.left += 1);
            }
        }
    } else {
        let store = Store::new(root, &entry.entry);
        for job in entry.expand(budget)? {
            let stored = store.load_job(&job)?.len();
            let key = (job.row.clone(), job.column.clone());
            if stored >= job.episodes {
                add(key, |p| p.done += 1);
            } else if store.failure(&job).is_some() {
                add(key, |p| p.failed += 1);
            } else if stored > 0 {
                add(key, |p| p.started += 1);
            } else {
                add(key, |p| p.left += 1);
            }
        }
    }
    Ok(cells)
}

/// The progress as a Markdown table, with a total line.
pub fn markdown(entry: &Entry, budget: &str, cells: &[((String, String), Progress)]) -> String {
    let mut out = format!("# {} at budget `{budget}`: job status\n\n| row | column | done | started | failed | left |\n|---|---|---|---|---|---|\n", entry.entry);
    let mut all = Progress::default();
    for ((row, col), p) in cells {
        out += &format!("| {row} | {col} | {} | {} | {} | {} |\n", p.done, p.started, p.failed, p.left);
        all.done += p.done;
        all.started += p.started;
        all.failed += p.failed;
        all.left += p.left;
    }
    out += &format!("| **all** | | {} | {} | {} | {} |\n", all.done, all.started, all.failed, all.left);
    out += "\n`started`: some results stored, not complete (running now, or interrupted: a rerun resumes it).\n";
    out
}
