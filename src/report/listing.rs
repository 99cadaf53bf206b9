//! `mbrl list`: the catalogue's entries with their status, or one entry's
//! budgets with their descriptions, job counts and estimated cost (the dry
//! run's, from the rates `make bench` stored), as text or JSON.

use serde::Serialize;

use super::cost::{plan_cost, wall_on, Rates};
use crate::catalogue::{Entry, Status};
use crate::Error;

/// One entry of the catalogue.
#[derive(Clone, Debug, Serialize)]
pub struct EntryLine {
    pub id: String,
    pub kind: String,
    pub title: String,
    pub file: String,
    /// `runnable now`, or what the build leaves out.
    pub status: String,
    pub budgets: Vec<String>,
}

pub fn entries(entries: &[Entry]) -> Vec<EntryLine> {
    entries
        .iter()
        .map(|entry| {
            let status = match entry.status() {
                Status::Runnable { partial } if partial.is_empty() => "runnable now".to_string(),
                Status::Runnable { partial } => format!("runnable now (leaves out {})", partial.join(", ")),
                Status::Needs(needs) => format!("not runnable: every column is left out ({})", needs.join(", ")),
            };
            EntryLine {
                id: entry.id.clone(),
                kind: format!("{:?}", entry.kind()).to_lowercase(),
                title: entry.title.clone(),
                file: entry.source.display().to_string(),
                status,
                budgets: entry.budget_names().into_iter().map(str::to_string).collect(),
            }
        })
        .collect()
}

/// One line per entry: id, kind, title, status.
pub fn entries_text(lines: &[EntryLine]) -> String {
    lines.iter().map(|l| format!("{:<8} {:<10} {:<62} {}\n", l.id, l.kind, l.title, l.status)).collect()
}

/// One budget of an entry.
#[derive(Clone, Debug, Serialize)]
pub struct BudgetLine {
    pub name: String,
    pub description: String,
    pub jobs: usize,
    pub env_steps: u64,
    pub learner_steps: u64,
    /// Estimated wall time on this machine's cores and on a 16-core node,
    /// of the parts `make bench` measured a rate for; none (JSON `null`)
    /// where it measured none.
    pub seconds_here: Option<f64>,
    pub seconds_16_cores: Option<f64>,
    /// Whether every part of every job had a rate (else the estimates are lower bounds).
    pub fully_measured: bool,
}

/// Every budget of `entry`, with its jobs and cost at `rates` on `cores` cores.
pub fn budgets(entry: &Entry, rates: &Rates, cores: usize) -> Result<Vec<BudgetLine>, Error> {
    let mut lines = vec![];
    for name in entry.budget_names() {
        let plan = entry.plan(name)?;
        let costs = plan_cost(&plan, rates)?;
        // Nothing measured is no estimate, not an estimate of 0 s.
        let measured = costs.iter().any(|c| c.seconds > 0.0) || costs.iter().all(|c| c.unmeasured.is_empty());
        let wall = |cores: usize| measured.then(|| wall_on(&costs, cores));
        lines.push(BudgetLine {
            name: name.to_string(),
            description: plan.budget.description().split_whitespace().collect::<Vec<_>>().join(" "),
            jobs: plan.jobs.len(),
            env_steps: costs.iter().map(|c| c.env_steps).sum(),
            learner_steps: costs.iter().map(|c| c.learner_steps).sum(),
            seconds_here: wall(cores),
            seconds_16_cores: wall(16),
            fully_measured: costs.iter().all(|c| c.unmeasured.is_empty()),
        });
    }
    Ok(lines)
}

/// The budgets as a Markdown table, then each description.
pub fn budgets_text(entry: &Entry, lines: &[BudgetLine], cores: usize) -> String {
    let cost = |s: Option<f64>, full: bool| match (s, full) {
        (None, _) => "not measured".to_string(),
        (Some(s), true) => crate::text::duration(s),
        (Some(s), false) => format!("≥ {}", crate::text::duration(s)),
    };
    let mut out = format!("# {}: {}\n\nFile: {}\n\n| budget | jobs | env steps | learner steps | est. here ({cores} cores) | est. 16 cores |\n|---|---|---|---|---|---|\n", entry.id, entry.title, entry.source.display());
    for l in lines {
        out += &format!("| {} | {} | {} | {} | {} | {} |\n", l.name, l.jobs, l.env_steps, l.learner_steps, cost(l.seconds_here, l.fully_measured), cost(l.seconds_16_cores, l.fully_measured));
    }
    out += "\nEstimates: `mbrl run --dry-run`'s, from the one-thread rates `make bench` stored in the results folder (`≥`: some parts have no rate).\n\n";
    for l in lines {
        out += &format!("- `{}`: {}\n", l.name, l.description);
    }
    out
}
