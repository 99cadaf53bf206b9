//! The paper's claims as checks over result cells: pass, fail, or not runnable.

use std::fmt::Write as _;

use super::{best_cells, best_cells_by, Cell, CellKey};
use crate::catalogue::{Claim, ClaimKind, Entry};
use crate::results::EpisodeRecord;

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Verdict {
    Pass,
    Fail,
    /// A claim that passed on its own numbers, but whose positive control
    /// did not pass: a broken agent would have passed it too.
    Unsupported(String),
    NotRunnable(String),
    /// A failure the catalogue declares known at this budget, with its reason:
    /// reported as FAIL, but `check` does not exit non-zero for it.
    KnownFail(String),
}

impl Verdict {
    pub fn label(&self) -> String {
        match self {
            Verdict::Pass => "PASS".into(),
            Verdict::Fail => "FAIL".into(),
            Verdict::Unsupported(why) => format!("unsupported: {why}"),
            Verdict::NotRunnable(why) => format!("not runnable yet: {why}"),
            Verdict::KnownFail(why) => format!("FAIL (known at this budget: {why})"),
        }
    }
}

/// One claim's verdict with the numbers behind it.
#[derive(Clone, Debug)]
pub struct ClaimResult {
    pub id: String,
    pub text: String,
    pub verdict: Verdict,
    pub evidence: Vec<String>,
}

/// `a` beats `b` by `min_gap_per_step` per nominal step and `min_z` combined
/// s.e. Both cells are decided (complete, with a standard error).
fn gap_check(a: &Cell, b: &Cell, min_gap_per_step: f64, min_z: f64) -> (bool, String) {
    let gap = a.mean - b.mean;
    let (sa, sb) = (a.se.expect("decided cells have a s.e."), b.se.expect("decided cells have a s.e."));
    let se = (sa * sa + sb * sb).sqrt();
    let per_step = gap / a.episode_length as f64;
    // Identical episodes (s.e. 0 on both sides) show no evidence either way.
    let z = if se > 0.0 { gap / se } else { 0.0 };
    let ok = per_step >= min_gap_per_step && z >= min_z;
    let text = format!(
        "{} vs {}: gap {gap:.1} = {per_step:.3}/step (need ≥ {min_gap_per_step}), \
         {z:.1} s.e. (need ≥ {min_z}) → {}",
        a.mean_se_text(1),
        b.mean_se_text(1),
        if ok { "ok" } else { "FAIL" }
    );
    (ok, text)
}

/// Why a cell cannot decide a claim, if it cannot.
fn undecided(row: &str, col: &str, c: &Cell) -> Option<Verdict> {
    if !c.complete() {
        Some(Verdict::NotRunnable(format!(
            "{row} on {col} is partial: {} of {} episodes",
            c.episodes, c.planned_episodes
        )))
    } else if c.partial_settings > 0 {
        Some(Verdict::NotRunnable(format!("{row} on {col}: {} settings of the sweep are partial", c.partial_settings)))
    } else if c.se.is_none() {
        Some(Verdict::NotRunnable(format!("{row} on {col} has one episode: no standard error")))
    } else {
        None
    }
}

fn check_one(entry: &Entry, claim: &Claim, records: &[EpisodeRecord]) -> (Verdict, Vec<String>) {
    let best = best_cells(records);
    let mut evidence = vec![];
    let mut pass = true;
    let missing = |row: &str, col: &str| Verdict::NotRunnable(format!("no results for {row} on {col}"));
    for col in &claim.columns {
        match claim.kind {
            ClaimKind::Beats { ref baseline, min_gap_per_step, min_z } => {
                let Some(base) = best.get(&(baseline.to_string(), col.clone())) else {
                    return (missing(baseline, col), evidence);
                };
                if let Some(v) = undecided(baseline, col, base) {
                    return (v, evidence);
                }
                for row in &claim.rows {
                    let Some(c) = best.get(&(row.clone(), col.clone())) else { return (missing(row, col), evidence) };
                    if let Some(v) = undecided(row, col, c) {
                        return (v, evidence);
                    }
                    let (ok, text) = gap_check(c, base, min_gap_per_step, min_z);
                    evidence.push(format!("{col}: {row} vs {baseline}: {text}"));
                    pass &= ok;
                }
            }
            ClaimKind::BelowNearOptimal { max_fraction, paper_episode_length } => {
                let Some(near) = entry.column(col).and_then(|c| c.near_optimal) else {
                    return (Verdict::NotRunnable(format!("column {col} has no near_optimal value")), evidence);
                };
                let near_per_step = near / paper_episode_length;
                let limit = max_fraction * near_per_step;
                for row in &claim.rows {
                    let Some(c) = best.get(&(row.clone(), col.clone())) else { return (missing(row, col), evidence) };
                    if let Some(v) = undecided(row, col, c) {
                        return (v, evidence);
                    }
                    let per_step = c.mean / c.episode_length as f64;
                    let ok = per_step <= limit;
                    evidence.push(format!(
                        "{col}: {row} {} over {} steps = {per_step:.3}/step vs near-optimal {near_per_step:.3}/step: \
                         need ≤ {limit:.3} ({} of it) → {}",
                        c.mean_se_text(1),
                        c.episode_length,
                        max_fraction,
                        if ok { "ok" } else { "FAIL" }
                    ));
                    pass &= ok;
                }
            }
            ClaimKind::Ratio { ref baseline, min_ratio: lo, max_ratio: hi } => {
                let Some(base) = best.get(&(baseline.to_string(), col.clone())) else {
                    return (missing(baseline, col), evidence);
                };
                if let Some(v) = undecided(baseline, col, base) {
                    return (v, evidence);
                }
                for row in &claim.rows {
                    let Some(c) = best.get(&(row.clone(), col.clone())) else { return (missing(row, col), evidence) };
                    if let Some(v) = undecided(row, col, c) {
                        return (v, evidence);
                    }
                    let ratio = c.mean / base.mean;
                    let ok = ratio >= lo && ratio <= hi;
                    evidence.push(format!(
                        "{col}: {row} {} / {baseline} {} = {ratio:.2} (need in [{lo}, {hi}]) → {}",
                        c.mean_se_text(1),
                        base.mean_se_text(1),
                        if ok { "ok" } else { "FAIL" }
                    ));
                    pass &= ok;
                }
            }
            ClaimKind::ReachedAtMost { max_fraction: limit } => {
                for row in &claim.rows {
                    let all: Vec<&EpisodeRecord> = records.iter().filter(|r| &r.job.row == row && &r.job.column == col).collect();
                    if all.is_empty() {
                        return (missing(row, col), evidence);
                    }
                    // Partial or missing settings are caught by `unfinished_sweep`.
                    if all.len() < 2 {
                        return (Verdict::NotRunnable(format!("{row} on {col} has one episode: too few to judge a fraction")), evidence);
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
            ClaimKind::Increases { min_gap_per_step, min_z } => {
                let x = entry.figure.as_ref().expect("validated").x;
                let cells = best_cells_by(records, Some(x), None);
                for row in &claim.rows {
                    let line: Vec<(&CellKey, &Cell)> =
                        cells.iter().filter(|(k, _)| &k.row == row && &k.column == col && k.x.is_some()).collect();
                    if line.len() < 2 {
                        return (Verdict::NotRunnable(format!("fewer than two x values for {row} on {col}")), evidence);
                    }
                    if let Some((k, c)) = line.iter().find(|(_, c)| undecided(row, col, c).is_some()) {
                        let v = undecided(&format!("{row} at {x:?} = {}", k.x.unwrap()), col, c).unwrap();
                        return (v, evidence);
                    }
                    let (lo_key, lo) = line.first().unwrap();
                    let (hi_key, hi) = line.last().unwrap();
                    let (ok, text) = gap_check(hi, lo, min_gap_per_step, min_z);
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
        .rows_and_baseline()
        .filter_map(|id| entry.row(id))
        .flat_map(Entry::row_needs)
        .chain(claim.columns.iter().filter_map(|id| entry.column(id)).flat_map(Entry::column_needs))
        // A learning entry's claims name its series, which may need more than the entry does.
        .chain(
            entry
                .learning
                .iter()
                .flat_map(|l| &l.series)
                .filter(|s| claim.rows_and_baseline().any(|id| id == s.id))
                .filter_map(|s| s.needs().map(|n| format!("{}: {n}", s.id))),
        )
        .collect();
    needs.sort();
    needs.dedup();
    needs
}

/// Checks every claim of the entry over the best cells of `records`, run at
/// `budget`; a claim whose positive control does not pass is `Unsupported`.
pub fn check_claims(entry: &Entry, budget: &str, records: &[EpisodeRecord]) -> Vec<ClaimResult> {
    let mut results = check_each(entry, budget, records);
    // A control may have a control of its own: apply them until nothing
    // changes (at most once per claim, since a downgrade is never undone).
    for _ in 0..entry.claims.len() {
        let verdicts: Vec<(String, Verdict)> = results.iter().map(|r| (r.id.clone(), r.verdict.clone())).collect();
        let mut changed = false;
        for (claim, result) in entry.claims.iter().zip(results.iter_mut()) {
            let Some(control) = &claim.control else { continue };
            if result.verdict != Verdict::Pass {
                continue;
            }
            match verdicts.iter().find(|(id, _)| id == control).map(|(_, v)| v.clone()) {
                Some(Verdict::Pass) => {}
                other => {
                    let why = other.map_or("missing".to_string(), |v| v.label());
                    result.verdict = Verdict::Unsupported(format!("its positive control {control} is {why}"));
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    for (claim, result) in entry.claims.iter().zip(results.iter_mut()) {
        if let (Some(control), Verdict::Pass) = (&claim.control, &result.verdict) {
            result.evidence.push(format!("positive control {control}: PASS"));
        }
        if let (Some(why), Verdict::Fail) = (claim.known_failure.as_ref().and_then(|k| k.get(budget)), &result.verdict) {
            result.verdict = Verdict::KnownFail(why.clone());
        }
    }
    results
}

/// Why the claim's cells are not all finished, if they are not: every job
/// the budget expands to for the claim's rows and columns must have run all
/// its episodes (a job not started yet leaves no record, so the records
/// alone cannot tell).
fn unfinished_sweep(entry: &Entry, budget: &str, claim: &Claim, records: &[EpisodeRecord]) -> Option<String> {
    let jobs = entry.expand(budget).ok()?;
    let mut stored: std::collections::HashMap<&str, usize> = Default::default();
    for r in records {
        *stored.entry(r.job_id.as_str()).or_default() += 1;
    }
    let rows: Vec<&str> = claim.rows_and_baseline().collect();
    for col in &claim.columns {
        for row in &rows {
            let want: Vec<_> = jobs.iter().filter(|j| j.row == *row && &j.column == col).collect();
            let done = want.iter().filter(|j| stored.get(j.id().as_str()).copied().unwrap_or(0) >= j.episodes).count();
            if done < want.len() {
                return Some(format!(
                    "{row} on {col}: {done} of {} settings complete (the others partial or not run)",
                    want.len()
                ));
            }
        }
    }
    None
}

fn check_each(entry: &Entry, budget: &str, records: &[EpisodeRecord]) -> Vec<ClaimResult> {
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
                // Its numbers are learning curves, which the checks (over episode tables) do not read.
                _ if entry.kind == crate::catalogue::EntryKind::Learning => {
                    (Verdict::NotRunnable("checks of learning-curve claims are not built (see `mbrl figure` for the curves)".into()), vec![])
                }
                Some(at) if !at.iter().any(|b| b == budget) => {
                    (Verdict::NotRunnable(format!("meaningful at budget {} only", at.join(", "))), vec![])
                }
                _ => {
                    let (verdict, evidence) = check_one(entry, claim, records);
                    // A verdict over part of the sweep is no verdict.
                    match (&verdict, unfinished_sweep(entry, budget, claim, records)) {
                        (Verdict::Pass | Verdict::Fail, Some(why)) => (Verdict::NotRunnable(why), evidence),
                        _ => (verdict, evidence),
                    }
                }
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
            Verdict::NotRunnable(why) => format!("NOT RUNNABLE ({why})"),
            other => other.label(),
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
                Verdict::Fail => "**FAIL**".to_string(),
                Verdict::KnownFail(why) => format!("**FAIL** (known at this budget: {why})"),
                other => other.label(),
            };
            let _ = writeln!(md, "| {} | {} | {v} |", r.id, entry.entry);
        }
    }
    md
}
