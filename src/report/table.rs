//! Table 1 style tables: our best-of-sweep value per cell beside the paper's.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::output::{csv_text, Table};
use super::{best_cells, Cell};
use crate::catalogue::{column_needs, Budget, Entry, EvalBudget, Named, Plan, Reported, ReportedMarker, Row};
use crate::job::{ModelKind, ProposalKind};
use crate::results::{EpisodeRecord, Failure};
use crate::Error;

/// A table entry's Markdown and LaTeX from its results and failure notes.
pub fn render(plan: &Plan, records: &[EpisodeRecord], failures: &[Failure]) -> Result<Table, Error> {
    let Budget::Evaluation(budget) = plan.budget else {
        return Err(Error::Results(format!("{} is a learning entry: it has curves, not a table (fix: `mbrl figure`)", plan.entry.id)));
    };
    // The best cells and their texts once, for every format.
    let (entry, best) = (plan.entry, best_cells(records));
    let texts = cell_texts(entry, budget, &best, failures);
    Ok(Table {
        markdown: markdown_table(entry, budget, &best, &texts, failures),
        latex: latex_table(entry, budget.name, &texts),
        csv: csv_table(entry, &texts, &best),
    })
}

/// One line per (row, column): our best cell's numbers (empty where there
/// is none, with why), the paper's.
fn csv_table(entry: &Entry, texts: &[Vec<(Ours, String)>], best: &BTreeMap<(String, String), Cell>) -> String {
    let header = ["row", "column", "mean", "se", "episodes", "planned_episodes", "warnings", "setting", "job_id", "ours", "paper_mean", "paper_se"];
    let mut rows = vec![];
    for (row, cells) in entry.rows().iter().zip(texts) {
        for (col, (ours, _)) in entry.columns.iter().zip(cells) {
            let c = best.get(&(row.id.clone(), col.id.clone())).filter(|_| matches!(ours, Ours::Measured(_)));
            let num = |f: &dyn Fn(&Cell) -> String| c.map(f).unwrap_or_default();
            let (paper_mean, paper_se) = match row.paper.get(&col.id) {
                Some(Reported::MeanSe([m, s])) => (m.to_string(), s.to_string()),
                Some(Reported::Marker(ReportedMarker::NumericalIssues)) => ("*".to_string(), String::new()),
                None => Default::default(),
            };
            rows.push(vec![
                row.id.clone(),
                col.id.clone(),
                num(&|c| c.mean.to_string()),
                num(&|c| c.se.map_or(String::new(), |s| s.to_string())),
                num(&|c| c.episodes.to_string()),
                num(&|c| c.planned_episodes.to_string()),
                num(&|c| c.warnings.to_string()),
                num(&|c| c.setting.clone()),
                num(&|c| c.job_id.clone()),
                match ours {
                    Ours::Measured(text) | Ours::Unavailable(text) => text.clone(),
                },
                paper_mean,
                paper_se,
            ]);
        }
    }
    csv_text(&header, rows)
}

fn kind_name(row: &Row) -> [String; 3] {
    let model = match row.model {
        ModelKind::None => "–",
        ModelKind::GroundTruth => "ground truth",
        ModelKind::Pretrained => "pre-trained",
        ModelKind::Aggregated => "pre-trained + aggregated",
    };
    let planner = row.planner.label();
    let proposal = match row.proposal {
        ProposalKind::Gaussian => "Gaussian",
        ProposalKind::Pretrained => "pre-trained",
    };
    [model.into(), planner.into(), proposal.into()]
}

fn paper_text(r: Option<&Reported>) -> String {
    match r {
        Some(Reported::MeanSe([m, s])) => format!("{m:.0} ± {s:.0}"),
        Some(Reported::Marker(ReportedMarker::NumericalIssues)) => "*".into(),
        None => "–".into(),
    }
}

/// Our side of a table cell.
enum Ours {
    /// `mean ± s.e.`, with `*` for numerical warnings.
    Measured(String),
    /// Why there is no number: what is missing, or that it was not run.
    Unavailable(String),
}

/// Text of every cell: ours and the paper's. A cell with a failed job is
/// marked `†` (or shows the failure when nothing else ran).
fn cell_texts(entry: &Entry, budget: Named<'_, EvalBudget>, best: &BTreeMap<(String, String), Cell>, failures: &[Failure]) -> Vec<Vec<(Ours, String)>> {
    let Named { name: budget, spec: b } = budget;
    let run_cols: Vec<&str> = entry.budget_columns(b).iter().map(|c| c.id.as_str()).collect();
    entry
        .rows()
        .iter()
        .map(|row| {
            entry
                .columns
                .iter()
                .map(|col| {
                    let needs = column_needs(col);
                    let failed = failures.iter().find(|(r, c, _)| *r == row.id && *c == col.id);
                    let cell = best.get(&(row.id.clone(), col.id.clone()));
                    let ours = if let Some(needs) = needs {
                        Ours::Unavailable(format!("needs {needs}"))
                    } else if !row.runs_on(&col.id) {
                        Ours::Unavailable("n/a".into())
                    } else if let Some(c) = cell.filter(|c| !c.complete()) {
                        // A partial job never stands as a result: say how far it got.
                        Ours::Unavailable(format!("partial: {} of {} episodes", c.episodes, c.planned_episodes))
                    } else if let Some(c) = cell {
                        let star = if c.warnings > 0 { "*" } else { "" };
                        let dagger = if failed.is_some() { " †" } else { "" };
                        let unfinished = if c.partial_settings > 0 { " ‡" } else { "" };
                        Ours::Measured(format!("{}{star}{dagger}{unfinished}", c.mean_se_text(0)))
                    } else if let Some((_, _, err)) = failed {
                        Ours::Unavailable(format!("failed: {err}"))
                    } else if !run_cols.contains(&col.id.as_str()) {
                        Ours::Unavailable(format!("not in budget `{budget}`"))
                    } else {
                        Ours::Unavailable("not run yet".into())
                    };
                    (ours, paper_text(row.paper.get(&col.id)))
                })
                .collect()
        })
        .collect()
}

/// Table 1 in Markdown: our value per cell with the paper's beside it.
fn markdown_table(entry: &Entry, budget: Named<'_, EvalBudget>, best: &BTreeMap<(String, String), Cell>, texts: &[Vec<(Ours, String)>], failures: &[Failure]) -> String {
    let Named { name: budget, spec: b } = budget;
    let mut md = String::new();
    let _ = writeln!(md, "# {} — {}\n", entry.id, entry.title);
    let lengths: Vec<String> = entry
        .budget_columns(b)
        .iter()
        .filter(|c| b.per_column.get(&c.id).is_some_and(|p| p.episode_length.is_some()))
        .map(|c| format!("{} on {}", b.episode_length_for(&c.id), c.label))
        .collect();
    let length = if lengths.is_empty() { format!("{}", b.episode_length) } else { format!("{} ({})", b.episode_length, lengths.join(", ")) };
    let _ = writeln!(
        md,
        "Budget `{budget}`: {} Each cell: **ours** (mean ± s.e. over {} episodes of {length} steps, best setting of \
         the sweep, complete jobs only) and the paper's value (100 episodes, H = 30, S = 2000). `*`: MuJoCo raised \
         numerical warnings (bad qacc/qpos/qvel) while the agent planned or acted. `‡`: some settings of the \
         sweep are still partial, so the best of the sweep may change. A job with only some of its episodes is \
         shown as partial and never counts.\n",
        b.description, b.episodes
    );
    let _ = write!(md, "| Model | Planner | Proposal |");
    for c in &entry.columns {
        let _ = write!(md, " {} |", c.label);
    }
    let _ = write!(md, "\n|---|---|---|");
    for _ in &entry.columns {
        let _ = write!(md, "---|");
    }
    let _ = write!(md, "\n| near-optimal agent (paper) | – | – |");
    for c in &entry.columns {
        let _ = write!(md, " {} |", c.near_optimal.map_or("–".into(), |v| format!("≈{v:.0}")));
    }
    md.push('\n');
    for (row, cells) in entry.rows().iter().zip(texts) {
        let [m, p, q] = kind_name(row);
        let _ = write!(md, "| {m} | {p} | {q} |");
        for (ours, paper) in cells {
            let ours = match ours {
                Ours::Measured(text) => format!("**{text}**"),
                Ours::Unavailable(why) => why.clone(),
            };
            let _ = write!(md, " {ours} (paper {paper}) |");
        }
        md.push('\n');
    }
    if !failures.is_empty() {
        let _ = writeln!(md, "\n## Failed jobs (†)\n\nRerun `run` to retry them.\n");
        for (row, col, err) in failures {
            let _ = writeln!(md, "- {row} / {col}: {err}");
        }
    }
    let _ = writeln!(md, "\n## Best settings\n\n| Row | Column | Setting | Episodes | Warnings | Job |\n|---|---|---|---|---|---|");
    for ((row, col), c) in best {
        let partial = if c.complete() { String::new() } else { format!(" (partial, of {})", c.planned_episodes) };
        let _ = writeln!(md, "| {row} | {col} | {} | {}{partial} | {} | `{}` |", c.setting, c.episodes, c.warnings, c.job_id);
    }
    md
}

fn tex_escape(s: &str) -> String {
    s.replace('±', "$\\pm$").replace('≈', "$\\approx$").replace('–', "--").replace('_', "\\_").replace('*', "$^*$")
}

/// The same table as a LaTeX `tabular`.
fn latex_table(entry: &Entry, budget: &str, texts: &[Vec<(Ours, String)>]) -> String {
    let mut tex = String::new();
    let _ = writeln!(tex, "% {} ({}), budget `{budget}`; each cell: ours / paper", entry.id, entry.title);
    let _ = writeln!(tex, "\\begin{{tabular}}{{lll{}}}\n\\toprule", "c".repeat(entry.columns.len()));
    let _ = write!(tex, "Model & Planner & Proposal");
    for c in &entry.columns {
        let _ = write!(tex, " & {}", tex_escape(&c.label));
    }
    let _ = writeln!(tex, " \\\\\n\\midrule");
    for (row, cells) in entry.rows().iter().zip(texts) {
        let [m, p, q] = kind_name(row);
        let _ = write!(tex, "{} & {} & {}", tex_escape(&m), tex_escape(&p), tex_escape(&q));
        for (ours, paper) in cells {
            let ours = match ours {
                Ours::Measured(text) => text.clone(),
                Ours::Unavailable(_) => "n/a".to_string(),
            };
            let _ = write!(tex, " & {} / {}", tex_escape(&ours), tex_escape(paper));
        }
        let _ = writeln!(tex, " \\\\");
    }
    let _ = writeln!(tex, "\\bottomrule\n\\end{{tabular}}");
    tex
}

