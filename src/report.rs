//! Reading the results store into tables (Markdown, LaTeX) and checking the
//! paper's claims over them. The report knows results, not planners.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::catalogue::{ClaimKind, Entry, ModelKind, PlannerKind, ProposalKind, Reported, ReportedMarker, Row};
use crate::runner::EpisodeRecord;

/// Mean, standard error and warning count of one job's episodes.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    pub job_id: String,
    pub mean: f64,
    pub se: f64,
    pub episodes: usize,
    pub episode_length: usize,
    pub warnings: u64,
    /// Hyper-parameters of the best setting, as `key=value` text.
    pub setting: String,
}

/// Mean and standard error (sample std / sqrt(n); 0 for one value).
pub fn mean_se(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

fn setting_text(r: &EpisodeRecord) -> String {
    let p = &r.job.params;
    let mut parts = vec![format!("σ={}", p.proposal_std)];
    let mut opt = |k: &str, v: Option<String>| {
        if let Some(v) = v {
            parts.push(format!("{k}={v}"));
        }
    };
    opt("H", p.horizon.map(|v| v.to_string()));
    opt("S", p.samples.map(|v| v.to_string()));
    opt("τ", p.temperature.map(|v| v.to_string()));
    opt("E", p.elite_fraction.map(|v| v.to_string()));
    opt("I", p.iterations.map(|v| v.to_string()));
    opt("σ_init", p.init_std.map(|v| v.to_string()));
    parts.join(" ")
}

/// The best setting of every (row, column) cell, as the paper reports it:
/// the job with the highest mean return over the sweep.
pub fn best_cells(records: &[EpisodeRecord]) -> BTreeMap<(String, String), Cell> {
    let mut by_job: BTreeMap<&str, Vec<&EpisodeRecord>> = BTreeMap::new();
    for r in records {
        by_job.entry(&r.job_id).or_default().push(r);
    }
    let mut best: BTreeMap<(String, String), Cell> = BTreeMap::new();
    for (id, rs) in by_job {
        let returns: Vec<f64> = rs.iter().map(|r| r.ret).collect();
        let (mean, se) = mean_se(&returns);
        let first = rs[0];
        let cell = Cell {
            job_id: id.to_string(),
            mean,
            se,
            episodes: rs.len(),
            episode_length: first.length,
            warnings: rs.iter().map(|r| r.warnings).sum(),
            setting: setting_text(first),
        };
        let key = (first.job.row.clone(), first.job.column.clone());
        if best.get(&key).is_none_or(|b| cell.mean > b.mean) {
            best.insert(key, cell);
        }
    }
    best
}

fn kind_name(row: &Row) -> [String; 3] {
    let model = match row.model {
        ModelKind::None => "–",
        ModelKind::GroundTruth => "ground truth",
        ModelKind::Pretrained => "pre-trained",
    };
    let planner = match row.planner {
        PlannerKind::None => "–",
        PlannerKind::Smc => "SMC",
        PlannerKind::Cem => "CEM",
    };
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

/// Text of every cell: ours and the paper's.
fn cell_texts(entry: &Entry, budget: &str, best: &BTreeMap<(String, String), Cell>) -> Vec<Vec<(Ours, String)>> {
    let b = entry.budget(budget).expect("budget was checked by the caller");
    let run_cols: Vec<&str> = entry.budget_columns(b).iter().map(|c| c.id.as_str()).collect();
    entry
        .rows
        .iter()
        .map(|row| {
            entry
                .columns
                .iter()
                .map(|col| {
                    let mut needs = Entry::row_needs(row);
                    needs.extend(Entry::column_needs(col));
                    let ours = if !needs.is_empty() {
                        Ours::Unavailable(format!("needs {}", needs.join(" + ")))
                    } else if let Some(c) = best.get(&(row.id.clone(), col.id.clone())) {
                        let star = if c.warnings > 0 { "*" } else { "" };
                        Ours::Measured(format!("{:.0} ± {:.0}{star}", c.mean, c.se))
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
pub fn markdown_table(entry: &Entry, budget: &str, records: &[EpisodeRecord]) -> String {
    let best = best_cells(records);
    let b = entry.budget(budget).expect("budget was checked by the caller");
    let texts = cell_texts(entry, budget, &best);
    let mut md = String::new();
    let _ = writeln!(md, "# {} — {}\n", entry.entry, entry.title);
    let _ = writeln!(
        md,
        "Budget `{budget}`: {} Each cell: **ours** (mean ± s.e. over {} episodes of {} steps, best setting of the sweep) \
         and the paper's value (100 episodes, H = 30, S = 2000). `*`: MuJoCo raised numerical warnings \
         (bad qacc/qpos/qvel) while the agent planned or acted.\n",
        b.description, b.episodes, b.episode_length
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
    for (row, cells) in entry.rows.iter().zip(&texts) {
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
    let _ = writeln!(md, "\n## Best settings\n\n| Row | Column | Setting | Episodes | Warnings | Job |\n|---|---|---|---|---|---|");
    for ((row, col), c) in &best {
        let _ = writeln!(md, "| {row} | {col} | {} | {} | {} | `{}` |", c.setting, c.episodes, c.warnings, c.job_id);
    }
    md
}

fn tex_escape(s: &str) -> String {
    s.replace('±', "$\\pm$").replace('≈', "$\\approx$").replace('–', "--").replace('_', "\\_").replace('*', "$^*$")
}

/// The same table as a LaTeX `tabular`.
pub fn latex_table(entry: &Entry, budget: &str, records: &[EpisodeRecord]) -> String {
    let best = best_cells(records);
    let texts = cell_texts(entry, budget, &best);
    let mut tex = String::new();
    let _ = writeln!(tex, "% {} ({}), budget `{budget}`; each cell: ours / paper", entry.entry, entry.title);
    let _ = writeln!(tex, "\\begin{{tabular}}{{lll{}}}\n\\toprule", "c".repeat(entry.columns.len()));
    let _ = write!(tex, "Model & Planner & Proposal");
    for c in &entry.columns {
        let _ = write!(tex, " & {}", tex_escape(&c.label));
    }
    let _ = writeln!(tex, " \\\\\n\\midrule");
    for (row, cells) in entry.rows.iter().zip(&texts) {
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

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Verdict {
    Pass,
    Fail,
    NotRunnable(String),
}

/// One claim's verdict with the numbers behind it.
#[derive(Clone, Debug)]
pub struct ClaimResult {
    pub id: String,
    pub text: String,
    pub verdict: Verdict,
    pub evidence: Vec<String>,
}

/// Checks every claim of the entry over the best cells of `records`.
pub fn check_claims(entry: &Entry, records: &[EpisodeRecord]) -> Vec<ClaimResult> {
    let best = best_cells(records);
    entry
        .claims
        .iter()
        .map(|claim| {
            let ClaimKind::Beats = claim.kind;
            let (rows, baseline, columns) = (&claim.rows, &claim.baseline, &claim.columns);
            let (min_gap_per_step, min_z) = (&claim.min_gap_per_step, claim.min_z);
            let mut evidence = vec![];
            let mut verdict = Verdict::Pass;
            'outer: for col in columns {
                let Some(base) = best.get(&(baseline.clone(), col.clone())) else {
                    verdict = Verdict::NotRunnable(format!("no results for {baseline} on {col}"));
                    break;
                };
                for row in rows {
                    let Some(c) = best.get(&(row.clone(), col.clone())) else {
                        verdict = Verdict::NotRunnable(format!("no results for {row} on {col}"));
                        break 'outer;
                    };
                    let gap = c.mean - base.mean;
                    let se = (c.se * c.se + base.se * base.se).sqrt();
                    let per_step = gap / c.episode_length as f64;
                    let ok = per_step >= *min_gap_per_step && gap >= min_z * se;
                    evidence.push(format!(
                        "{col}: {row} {:.1} ± {:.1} vs {baseline} {:.1} ± {:.1}: gap {gap:.1} = {per_step:.3}/step \
                         (need ≥ {min_gap_per_step}), {:.1} s.e. (need ≥ {min_z}) → {}",
                        c.mean,
                        c.se,
                        base.mean,
                        base.se,
                        if se > 0.0 { gap / se } else { f64::INFINITY },
                        if ok { "ok" } else { "FAIL" }
                    ));
                    if !ok {
                        verdict = Verdict::Fail;
                    }
                }
            }
            ClaimResult { id: claim.id.clone(), text: claim.text.clone(), verdict, evidence }
        })
        .collect()
}

/// Markdown report of claim results.
pub fn claims_markdown(entry: &Entry, budget: &str, results: &[ClaimResult]) -> String {
    let mut md = format!("# Claims of {} (budget `{budget}`)\n\n", entry.entry);
    for r in results {
        let v = match &r.verdict {
            Verdict::Pass => "PASS".to_string(),
            Verdict::Fail => "FAIL".to_string(),
            Verdict::NotRunnable(why) => format!("NOT RUNNABLE ({why})"),
        };
        let _ = writeln!(md, "## {} — {v}\n\n{}\n", r.id, r.text);
        for e in &r.evidence {
            let _ = writeln!(md, "- {e}");
        }
        md.push('\n');
    }
    md
}
