//! Reading the results store into tables (Markdown, LaTeX), figures (PNG,
//! SVG) and claim checks, each from a [`Plan`]. The report knows results,
//! not planners.

pub mod aggregation_figure;
mod claim_checks;
pub mod claims;
pub mod cost;
pub mod diff;
pub mod figure;
pub mod layout;
pub mod learning_curves;
pub mod listing;
pub mod metric_plot;
pub mod model_error_figure;
pub mod output;
pub mod page;
mod page_chart;
pub mod page_claims;
mod page_clips;
pub mod status;
pub mod table;
pub mod traces;

pub use claims::{check, check_curves, check_episodes, check_without_results, claims_markdown, claims_summary, ClaimResult, Verdict};
pub use output::{Chart, Figure, Report, Reports, Table};

use crate::catalogue::{Content, Jobs, Plan};
use crate::results::{OverrideSet, Store};
use crate::Error;

/// The git revisions whose stored results a plan's reports combine, sorted.
pub fn revisions(plan: &Plan, store: &Store) -> Result<Vec<String>, Error> {
    match &plan.jobs {
        Jobs::Evaluation(jobs) => Ok(episode_revisions(&store.load_episodes(jobs)?)),
        Jobs::Training(jobs) => {
            let mut revs: Vec<String> = jobs.iter().map(|j| store.curve_revision(j)).collect::<Result<Vec<_>, _>>()?.into_iter().flatten().collect();
            revs.sort();
            revs.dedup();
            Ok(revs)
        }
    }
}

/// The revisions of episodes already read, sorted.
pub(crate) fn episode_revisions(records: &[EpisodeRecord]) -> Vec<String> {
    let mut revs: Vec<String> = records.iter().map(|r| r.git_rev.clone()).collect();
    revs.sort();
    revs.dedup();
    revs
}

/// The line a table, figure or claims report ends with: the revision its
/// results come from, or a warning where they come from several (a change
/// between them may have changed the numbers).
pub fn revisions_note(revs: &[String]) -> String {
    let list = revs.iter().map(|r| format!("`{r}`")).collect::<Vec<_>>().join(", ");
    match revs.len() {
        0 => String::new(),
        1 => format!("
Results from revision {list}.
"),
        n => format!("
**Warning: these results combine {n} revisions** ({list}); numbers from different builds may not be comparable (fix: rerun the older jobs, or `mbrl diff` the two).
"),
    }
}

/// An evaluation plan's table, from its stored episodes and failure notes.
pub fn table(plan: &Plan, store: &Store) -> Result<Table, Error> {
    match &plan.jobs {
        Jobs::Evaluation(jobs) => {
            let records = store.load_episodes(jobs)?;
            let mut table = table::render(plan, &records, &store.failures(jobs))?;
            table.markdown += &revisions_note(&episode_revisions(&records));
            let set = OverrideSet::of(&plan.entry.overrides);
            if !set.is_empty() {
                table.markdown = with_overrides_line(&table.markdown, &set);
                table.latex = format!("% Overrides: {}\n{}", set.flags(), table.latex);
            }
            Ok(table)
        }
        Jobs::Training(_) => Err(Error::Results(format!("{} is a learning entry: it has curves, not a table (fix: `mbrl figure`)", plan.entry.id))),
    }
}

/// A plan's figure: a figure entry's cells against its x axis, or a
/// learning entry's curves.
pub fn figure(plan: &Plan, store: &Store) -> Result<Figure, Error> {
    let (mut figure, revs) = match (&plan.entry.content, &plan.jobs) {
        (Content::Figure { .. }, Jobs::Evaluation(jobs)) => {
            let records = store.load_episodes(jobs)?;
            (figure::render(plan, &records)?, episode_revisions(&records))
        }
        (Content::Learning(_) | Content::Panels { .. }, _) => (learning_curves::render(plan, store)?, revisions(plan, store)?),
        _ => return Err(Error::Results(format!("{} is a table: it has no figure (fix: `mbrl table`)", plan.entry.id))),
    };
    figure.markdown += &revisions_note(&revs);
    figure.markdown = with_overrides_line(&figure.markdown, &OverrideSet::of(&plan.entry.overrides));
    Ok(figure)
}

/// `markdown` with the line naming `set` after its title (its first
/// paragraph); unchanged for no overrides.
pub fn with_overrides_line(markdown: &str, set: &OverrideSet) -> String {
    let at = markdown.find("\n\n").map_or(0, |i| i + 2);
    format!("{}{}{}", &markdown[..at], set.header_line(), &markdown[at..])
}

use std::collections::BTreeMap;

use crate::catalogue::Param;
use crate::results::EpisodeRecord;

/// Statistics of one job's episodes.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    pub job_id: String,
    pub mean: f64,
    /// Standard error of the mean; none for a single episode.
    pub se: Option<f64>,
    pub episodes: usize,
    /// Episodes the budget asks of the job; the cell is complete when all ran.
    pub planned_episodes: usize,
    /// Other jobs (settings) of the same cell that have only some of their
    /// episodes: while any has, the best of the sweep is not known yet.
    pub partial_settings: usize,
    /// The job's nominal episode length (episodes may end earlier on a fall).
    pub episode_length: usize,
    pub warnings: u64,
    /// Targets reached per episode, mean and s.e.
    pub targets_mean: f64,
    pub targets_se: f64,
    /// Fraction of episodes that reached at least one target.
    pub reached_fraction: f64,
    /// Hyper-parameters of the best setting, as `key=value` text.
    pub setting: String,
}

impl Cell {
    /// Every episode of the budget ran.
    pub fn complete(&self) -> bool {
        self.episodes >= self.planned_episodes
    }

    /// `mean ± s.e.` (`mean ± n/a` for one episode), with `decimals` decimals.
    pub fn mean_se_text(&self, decimals: usize) -> String {
        match self.se {
            Some(se) => format!("{:.decimals$} ± {se:.decimals$}", self.mean),
            None => format!("{:.decimals$} ± n/a", self.mean),
        }
    }
}

/// Where a cell sits: its row and column, and for figures its x value and series.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct CellKey {
    pub row: String,
    pub column: String,
    pub x: Option<i64>,
    pub series: Option<i64>,
}

/// Mean and standard error (sample std / sqrt(n)); one value has no standard error.
pub fn mean_se(values: &[f64]) -> (f64, Option<f64>) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, None);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, Some((var / n).sqrt()))
}

fn setting_text(r: &EpisodeRecord) -> String {
    let p = &r.job.params;
    let parts = std::iter::once(format!("σ={}", p.proposal_std));
    parts.chain(p.settings.entries().filter_map(|(k, v)| v.map(|v| format!("{}={v}", k.symbol)))).collect::<Vec<_>>().join(" ")
}

fn cell_of(id: &str, rs: &[&EpisodeRecord]) -> Cell {
    let returns: Vec<f64> = rs.iter().map(|r| r.ret).collect();
    let targets: Vec<f64> = rs.iter().map(|r| r.targets as f64).collect();
    let (mean, se) = mean_se(&returns);
    let (targets_mean, targets_se) = mean_se(&targets);
    let first = rs[0];
    Cell {
        job_id: id.to_string(),
        mean,
        se,
        episodes: rs.len(),
        planned_episodes: first.job.episodes,
        partial_settings: 0,
        episode_length: first.job.episode_length,
        warnings: rs.iter().map(|r| r.warnings).sum(),
        targets_mean,
        targets_se: targets_se.unwrap_or(0.0),
        reached_fraction: rs.iter().filter(|r| r.targets > 0).count() as f64 / rs.len() as f64,
        setting: setting_text(first),
    }
}

/// The best setting of every cell, as the paper reports it: the job with the
/// highest mean return over the sweep. With `x` (and `series`) given, the
/// cells are split by that hyper-parameter's value, for figures.
///
/// Only complete jobs (every episode of the budget) compete: a partial job
/// never wins over a complete one, and a cell with no complete job shows its
/// best partial job, marked as such (`Cell::complete` is false). Each cell
/// counts the partial jobs beside it (`Cell::partial_settings`).
pub fn best_cells_by(records: &[EpisodeRecord], x: Option<Param>, series: Option<Param>) -> BTreeMap<CellKey, Cell> {
    let mut by_job: BTreeMap<&str, Vec<&EpisodeRecord>> = BTreeMap::new();
    for r in records {
        by_job.entry(&r.job_id).or_default().push(r);
    }
    let mut best: BTreeMap<CellKey, Cell> = BTreeMap::new();
    let mut partial: BTreeMap<CellKey, usize> = BTreeMap::new();
    for (id, rs) in by_job {
        let cell = cell_of(id, &rs);
        let job = &rs[0].job;
        let key = CellKey {
            row: job.row.clone(),
            column: job.column.clone(),
            x: x.and_then(|p| p.value(&job.params)),
            series: series.and_then(|p| p.value(&job.params)),
        };
        if !cell.complete() {
            *partial.entry(key.clone()).or_default() += 1;
        }
        // Complete beats partial; among equals, the higher mean.
        if best.get(&key).is_none_or(|b| (cell.complete(), cell.mean) > (b.complete(), b.mean)) {
            best.insert(key, cell);
        }
    }
    for (key, cell) in best.iter_mut() {
        let own = usize::from(!cell.complete());
        cell.partial_settings = partial.get(key).copied().unwrap_or(0) - own;
    }
    best
}

/// The best setting of every (row, column) cell.
pub fn best_cells(records: &[EpisodeRecord]) -> BTreeMap<(String, String), Cell> {
    best_cells_by(records, None, None).into_iter().map(|(k, c)| ((k.row, k.column), c)).collect()
}
