//! The paper's claims as checks over result cells: pass, fail, or not runnable.

use std::fmt::Write as _;

use super::{best_cells, best_cells_by, Cell, CellKey};
use crate::catalogue::{Claim, ClaimKind, Entry};
use crate::runner::EpisodeRecord;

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

/// `a` beats `b` by `min_gap_per_step` per nominal step and `min_z` combined s.e.
fn gap_check(a: &Cell, b: &Cell, min_gap_per_step: f64, min_z: f64) -> (bool, String) {
    let gap = a.mean - b.mean;
    let se = (a.se * a.se + b.se * b.se).sqrt();
    let per_step = gap / a.episode_length as f64;
    let z = if se > 0.0 { gap / se } else if gap > 0.0 { f64::INFINITY } else { 0.0 };
    let ok = per_step >= min_gap_per_step && z >= min_z;
    let text = format!(
        "{:.1} ± {:.1} vs {:.1} ± {:.1}: gap {gap:.1} = {per_step:.3}/step (need ≥ {min_gap_per_step}), \
         {z:.1} s.e. (need ≥ {min_z}) → {}",
        a.mean,
        a.se,
        b.mean,
        b.se,
        if ok { "ok" } else { "FAIL" }
    );
    (ok, text)
}

fn check_one(entry: &Entry, claim: &Claim, records: &[EpisodeRecord]) -> (Verdict, Vec<String>) {
    let best = best_cells(records);
    let mut evidence = vec![];
    let mut pass = true;
    let missing = |row: &str, col: &str| Verdict::NotRunnable(format!("no results for {row} on {col}"));
    for col in &claim.columns {
        match claim.kind {
            ClaimKind::Beats => {
                let baseline = claim.baseline.as_deref().expect("validated");
                let Some(base) = best.get(&(baseline.to_string(), col.clone())) else {
                    return (missing(baseline, col), evidence);
                };
                for row in &claim.rows {
                    let Some(c) = best.get(&(row.clone(), col.clone())) else { return (missing(row, col), evidence) };
                    let (ok, text) = gap_check(c, base, claim.min_gap_per_step.unwrap(), claim.min_z.unwrap());
                    evidence.push(format!("{col}: {row} vs {baseline}: {text}"));
                    pass &= ok;
                }
            }
            ClaimKind::BelowNearOptimal => {
                let Some(near) = entry.column(col).and_then(|c| c.near_optimal) else {
                    return (Verdict::NotRunnable(format!("column {col} has no near_optimal value")), evidence);
                };
                let near_per_step = near / claim.paper_episode_length.unwrap();
                let limit = claim.max_fraction.unwrap() * near_per_step;
                for row in &claim.rows {
                    let Some(c) = best.get(&(row.clone(), col.clone())) else { return (missing(row, col), evidence) };
                    let per_step = c.mean / c.episode_length as f64;
                    let ok = per_step <= limit;
                    evidence.push(format!(
                        "{col}: {row} {:.1} ± {:.1} over {} steps = {per_step:.3}/step vs near-optimal {near_per_step:.3}/step: \
                         need ≤ {limit:.3} ({} of it) → {}",
                        c.mean,
                        c.se,
                        c.episode_length,
                        claim.max_fraction.unwrap(),
                        if ok { "ok" } else { "FAIL" }
                    ));
                    pass &= ok;
                }
            }
            ClaimKind::Ratio => {
                let baseline = claim.baseline.as_deref().expect("validated");
                let Some(base) = best.get(&(baseline.to_string(), col.clone())) else {
                    return (missing(baseline, col), evidence);
                };
                let (lo, hi) = (claim.min_ratio.unwrap(), claim.max_ratio.unwrap());
                for row in &claim.rows {
                    let Some(c) = best.get(&(row.clone(), col.clone())) else { return (missing(row, col), evidence) };
                    let ratio = c.mean / base.mean;
                    let ok = ratio >= lo && ratio <= hi;
                    evidence.push(format!(
                        "{col}: {row} {:.1} ± {:.1} / {baseline} {:.1} ± {:.1} = {ratio:.2} (need in [{lo}, {hi}]) → {}",
                        c.mean,
                        c.se,
                        base.mean,
                        base.se,
                        if ok { "ok" } else { "FAIL" }
                    ));
                    pass &= ok;
                }
            }
            ClaimKind::ReachedAtMost => {
                let limit = claim.max_fraction.unwrap();
                for row in &claim.rows {
                    let all: Vec<&EpisodeRecord> = records.iter().filter(|r| &r.job.row == row && &r.job.column == col).collect();
                    if all.is_empty() {
                        return (missing(row, col), evidence);
                    }
                    let reached = all.iter().filter(|r| r.targets > 0).count() as f64 / all.len() as f64;
                    let ok = reached <= limit;
                    evidence.push(format!(
                        "{col}: {row} reached a target in {:.1} % of {} episodes (every setting; need ≤ {:.1} %) → {}",
                        100.0 * reached,
                        all.len(),
                        100.0 * limit,
                        if ok { "ok" } else { "FAIL" }
                    ));
                    pass &= ok;
                }
            }
            ClaimKind::Increases => {
                let x = entry.figure.as_ref().expect("validated").x;
                let cells = best_cells_by(records, Some(x), None);
                for row in &claim.rows {
                    let line: Vec<(&CellKey, &Cell)> =
                        cells.iter().filter(|(k, _)| &k.row == row && &k.column == col && k.x.is_some()).collect();
                    if line.len() < 2 {
                        return (Verdict::NotRunnable(format!("fewer than two x values for {row} on {col}")), evidence);
                    }
                    let (lo_key, lo) = line.first().unwrap();
                    let (hi_key, hi) = line.last().unwrap();
                    let (ok, text) = gap_check(hi, lo, claim.min_gap_per_step.unwrap(), claim.min_z.unwrap());
                    let curve: Vec<String> =
                        line.iter().map(|(k, c)| format!("{}: {:.1}", k.x.unwrap(), c.mean)).collect();
                    evidence.push(format!(
                        "{col}: {row} at {x:?} = {} vs {}: {text} (curve {})",
                        hi_key.x.unwrap(),
                        lo_key.x.unwrap(),
                        curve.join(", ")
                    ));
                    pass &= ok;
                }
            }
        }
    }
    (if pass { Verdict::Pass } else { Verdict::Fail }, evidence)
}

/// What the rows and columns a claim is about need that this build lacks.
fn claim_needs(entry: &Entry, claim: &Claim) -> Vec<String> {
    let mut needs: Vec<String> = claim
        .rows
        .iter()
        .chain(claim.baseline.iter())
        .filter_map(|id| entry.row(id))
        .flat_map(Entry::row_needs)
        .chain(claim.columns.iter().filter_map(|id| entry.column(id)).flat_map(Entry::column_needs))
        .collect();
    needs.sort();
    needs.dedup();
    needs
}

/// Checks every claim of the entry over the best cells of `records`, run at `budget`.
pub fn check_claims(entry: &Entry, budget: &str, records: &[EpisodeRecord]) -> Vec<ClaimResult> {
    entry
        .claims
        .iter()
        .map(|claim| {
            // What the entry lacks comes first; then what the claim's own rows and columns lack.
            let needs = match entry.status() {
                crate::catalogue::Status::Needs(needs) => needs,
                crate::catalogue::Status::Runnable { .. } => claim_needs(entry, claim),
            };
            let (verdict, evidence) = match &claim.budgets {
                _ if !needs.is_empty() => (Verdict::NotRunnable(format!("needs {}", needs.join(", "))), vec![]),
                Some(at) if !at.iter().any(|b| b == budget) => {
                    (Verdict::NotRunnable(format!("meaningful at budget {} only", at.join(", "))), vec![])
                }
                _ => check_one(entry, claim, records),
            };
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

/// One line per claim of every entry: id, entry, verdict, from results
/// already checked by [`check_claims`].
pub fn claims_summary(budget: &str, checked: &[(&Entry, Vec<ClaimResult>)]) -> String {
    let mut md = format!("# Claims of the paper (budget `{budget}`)\n\n| claim | entry | verdict |\n|---|---|---|\n");
    for (entry, results) in checked {
        for r in results {
            let v = match &r.verdict {
                Verdict::Pass => "PASS".to_string(),
                Verdict::Fail => "**FAIL**".to_string(),
                Verdict::NotRunnable(why) => format!("not runnable yet: {why}"),
            };
            let _ = writeln!(md, "| {} | {} | {v} |", r.id, entry.entry);
        }
    }
    md
}
