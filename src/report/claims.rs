//! The paper's claims as checks over result cells: pass, fail, or not runnable.

use std::fmt::Write as _;

use std::collections::BTreeMap;

use super::{best_cells, best_cells_by, mean_se, Cell, CellKey};
use crate::catalogue::{Claim, ClaimKind, Entry};
use crate::job::TrainSpec;
use crate::results::curves::{self, CurvePoint};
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
    /// Set where the budget is not one the claim is meaningful at: the
    /// verdict is decided over the numbers all the same, but only indicates
    /// (a FAIL there does not fail `check`).
    pub indicative: Option<String>,
}

impl ClaimResult {
    /// The evidence in brief: each line's numbers without its thresholds,
    /// settings and per-seed detail (the details section has them).
    pub fn key_numbers(&self) -> String {
        self.evidence.iter().map(|l| compact(l)).collect::<Vec<_>>().join("; ")
    }
}

/// One evidence line in brief: without `(need …)`, `(β=…)`-style settings,
/// per-seed lists and the trailing `→ ok`.
fn compact(line: &str) -> String {
    const DROP: [&str; 6] = ["(need", "(β=", "(every setting", "(curve", "(known", "(fix"];
    let line = line.strip_suffix(" → ok").or_else(|| line.strip_suffix(" → FAIL")).unwrap_or(line);
    let (mut out, mut rest) = (String::new(), line);
    while let Some(i) = rest.find(" (") {
        out.push_str(&rest[..i]);
        let group = &rest[i + 1..];
        if DROP.iter().any(|d| group.starts_with(d)) {
            // Skip to the matching parenthesis.
            let mut depth = 0;
            let end = group.char_indices().find_map(|(k, c)| {
                match c {
                    '(' => depth += 1,
                    ')' => depth -= 1,
                    _ => {}
                }
                (depth == 0).then_some(k + 1)
            });
            rest = &group[end.unwrap_or(group.len())..];
        } else {
            out.push_str(" (");
            rest = &group[1..];
        }
    }
    out.push_str(rest);
    // Paired gaps: keep the mean, not the list.
    if let (Some(a), Some(b)) = (out.find("per-seed gaps "), out.find(" → mean ")) {
        if a < b {
            out.replace_range(a..b + " → ".len(), "");
        }
    }
    out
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
    check_cells(entry, claim, &best_cells(records), records)
}

/// A claim over `best`, the best cell of each (row, column); the kinds that
/// read single episodes or an x axis read `records`.
fn check_cells(entry: &Entry, claim: &Claim, best: &BTreeMap<(String, String), Cell>, records: &[EpisodeRecord]) -> (Verdict, Vec<String>) {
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
    let results = check_each(entry, budget, |claim| {
        if entry.kind == crate::catalogue::EntryKind::Learning {
            // Its numbers are learning curves: `check_learning_claims` reads them.
            return (Verdict::NotRunnable("a learning entry's claims are checked over its curves".into()), vec![]);
        }
        let (verdict, evidence) = check_one(entry, claim, records);
        // A verdict over part of the sweep is no verdict.
        match (&verdict, unfinished_sweep(entry, budget, claim, records)) {
            (Verdict::Pass | Verdict::Fail, Some(why)) => (Verdict::NotRunnable(why), evidence),
            _ => (verdict, evidence),
        }
    });
    apply_controls(entry, budget, results)
}

/// Checks a learning entry's claims over the curves of `budget`'s training
/// jobs (`runs`: every job with its stored curve, empty when not run). A
/// (series, column) cell is, per seed, the mean of the claim's metric over
/// the curve points inside its `env_steps` window, then the mean ± s.e. over
/// seeds; of a BC series the best β counts. Any job of a cell with an
/// unfinished curve leaves the claim undecided. Seed k of every series
/// shares its initial networks and episodes (common random numbers), so
/// `beats` compares seed with seed: the gap is the mean of the per-seed
/// differences, its standard error theirs.
///
/// A budget that runs only some columns decides a claim on those of its
/// columns it runs, and says which it left out; on none, the claim is not
/// runnable there.
pub fn check_learning_claims(entry: &Entry, budget: &str, runs: &[(TrainSpec, Vec<CurvePoint>)]) -> Vec<ClaimResult> {
    let run_columns = entry.learning_budget(budget).ok().and_then(|b| b.columns.clone());
    let results = check_each(entry, budget, |claim| {
        let mut claim = claim.clone();
        let mut left_out = vec![];
        if let Some(run) = &run_columns {
            let (kept, out): (Vec<String>, Vec<String>) = claim.columns.iter().cloned().partition(|c| run.contains(c));
            if kept.is_empty() {
                return (Verdict::NotRunnable(format!("budget {budget} runs none of its columns {:?}", claim.columns)), vec![]);
            }
            claim.columns = kept;
            left_out = out;
        }
        let claim = &claim;
        let (verdict, mut evidence) = match (&claim.kind, curve_cells(claim, runs)) {
            (_, Err(why)) if matches!(claim.kind, ClaimKind::Beats { .. } | ClaimKind::Ratio { .. }) => (Verdict::NotRunnable(why), vec![]),
            (ClaimKind::Beats { baseline, min_gap_per_step, min_z }, Ok(cells)) => paired_beats(claim, baseline, *min_gap_per_step, *min_z, &cells),
            (ClaimKind::Ratio { .. }, Ok(cells)) => {
                let best = cells.into_iter().map(|(k, (cell, _))| (k, cell)).collect();
                check_cells(entry, claim, &best, &[])
            }
            _ => (Verdict::NotRunnable(format!("a `{}` claim is not defined over learning curves", claim.kind.name())), vec![]),
        };
        if !left_out.is_empty() && !matches!(verdict, Verdict::NotRunnable(_)) {
            evidence.push(format!("decided on {} only: budget {budget} does not run {}", claim.columns.join(", "), left_out.join(", ")));
        }
        (verdict, evidence)
    });
    apply_controls(entry, budget, results)
}

/// Every row beats the baseline seed by seed: the mean per-seed gap is at
/// least `min_gap_per_step` per episode step and `min_z` standard errors of
/// the per-seed gaps.
fn paired_beats(claim: &Claim, baseline: &str, min_gap_per_step: f64, min_z: f64, cells: &CurveCells) -> (Verdict, Vec<String>) {
    let (mut pass, mut evidence) = (true, vec![]);
    for col in &claim.columns {
        let (base, base_seeds) = &cells[&(baseline.to_string(), col.clone())];
        for row in &claim.rows {
            let (cell, seeds) = &cells[&(row.clone(), col.clone())];
            let gaps: Vec<f64> = seeds.iter().filter_map(|(k, v)| base_seeds.get(k).map(|b| v - b)).collect();
            if gaps.len() < 2 {
                return (Verdict::NotRunnable(format!("{row} and {baseline} on {col} share {} seeds: no standard error of their gap", gaps.len())), evidence);
            }
            let (gap, se) = mean_se(&gaps);
            let se = se.expect("two or more gaps");
            let per_step = gap / cell.episode_length as f64;
            let z = if se > 0.0 { gap / se } else if gap > 0.0 { f64::INFINITY } else { 0.0 };
            let ok = per_step >= min_gap_per_step && z >= min_z;
            evidence.push(format!(
                "{col}: {row} {} vs {baseline} {} ({}): per-seed gaps {} → mean {gap:.1} = {per_step:.3}/step (need ≥ {min_gap_per_step}), \
                 {z:.1} s.e. (need ≥ {min_z}) → {}",
                cell.mean_se_text(1),
                base.mean_se_text(1),
                cell.setting,
                gaps.iter().map(|g| format!("{g:.1}")).collect::<Vec<_>>().join(", "),
                if ok { "ok" } else { "FAIL" }
            ));
            pass &= ok;
        }
    }
    (if pass { Verdict::Pass } else { Verdict::Fail }, evidence)
}

/// Per (series, column): the cell over seeds, and each seed's value.
type CurveCells = BTreeMap<(String, String), (Cell, BTreeMap<u64, f64>)>;

/// The cells a learning claim compares: per (series, column) of the claim,
/// the best β's mean over seeds of each seed's windowed mean of the metric.
fn curve_cells(claim: &Claim, runs: &[(TrainSpec, Vec<CurvePoint>)]) -> Result<CurveCells, String> {
    let metric = claim.metric.as_deref().unwrap_or("actor_return");
    let [lo, hi] = claim.env_steps.unwrap_or([0.0, f64::INFINITY]);
    let mut best = BTreeMap::new();
    for col in &claim.columns {
        for row in claim.rows_and_baseline() {
            let jobs: Vec<&(TrainSpec, Vec<CurvePoint>)> = runs.iter().filter(|(j, _)| j.series == row && &j.column == col).collect();
            if jobs.is_empty() {
                return Err(format!("no runs of {row} on {col} at this budget"));
            }
            if let Some((j, c)) = jobs.iter().find(|(j, c)| !curves::complete(j, c)) {
                return Err(match c.last() {
                    None => format!("{row} on {col}, seed {}: not run yet", j.seed),
                    Some(p) => format!("{row} on {col}, seed {}: {} of {} env steps", j.seed, p.env_steps, j.length.env_steps),
                });
            }
            // The swept settings (β; M of proposal transfer): the best counts.
            let mut variants: Vec<String> = jobs.iter().map(|(j, _)| j.variant()).collect();
            variants.sort();
            variants.dedup();
            let mut cell: Option<(Cell, BTreeMap<u64, f64>)> = None;
            for variant in variants {
                let mut per_seed = vec![];
                let mut by_seed = BTreeMap::new();
                for (j, points) in jobs.iter().filter(|(j, _)| j.variant() == variant) {
                    let inside: Vec<f64> = points
                        .iter()
                        .filter(|p| (p.env_steps as f64) >= lo && (p.env_steps as f64) <= hi)
                        .filter_map(|p| curves::metric(p, metric))
                        .filter(|v| v.is_finite())
                        .collect();
                    if inside.is_empty() {
                        return Err(format!("{row} on {col}, seed {}: no `{metric}` point within env steps [{lo}, {hi}]", j.seed));
                    }
                    per_seed.push(inside.iter().sum::<f64>() / inside.len() as f64);
                    by_seed.insert(j.seed, per_seed[per_seed.len() - 1]);
                }
                let (mean, se) = mean_se(&per_seed);
                let c = Cell {
                    job_id: format!("{row}/{col}/{variant}"),
                    mean,
                    se,
                    episodes: per_seed.len(),
                    planned_episodes: per_seed.len(),
                    partial_settings: 0,
                    episode_length: jobs[0].0.length.episode_length,
                    warnings: 0,
                    targets_mean: 0.0,
                    targets_se: 0.0,
                    reached_fraction: 0.0,
                    setting: format!("{variant}, {} seeds, mean of `{metric}` over env steps [{lo}, {hi}]", per_seed.len()),
                };
                if cell.as_ref().is_none_or(|(b, _)| c.mean > b.mean) {
                    cell = Some((c, by_seed));
                }
            }
            best.insert((row.to_string(), col.clone()), cell.expect("at least one setting"));
        }
    }
    Ok(best)
}

/// Downgrades a pass whose positive control did not pass, and marks the
/// failures the catalogue declares known at `budget`.
fn apply_controls(entry: &Entry, budget: &str, mut results: Vec<ClaimResult>) -> Vec<ClaimResult> {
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
        if let (Some(why), Verdict::Fail) = (&result.indicative, &result.verdict) {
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

/// Every claim's verdict: what the build lacks, or a budget the claim is not
/// meaningful at, first; else `check`'s verdict over the numbers.
fn check_each(entry: &Entry, budget: &str, check: impl Fn(&Claim) -> (Verdict, Vec<String>)) -> Vec<ClaimResult> {
    entry
        .claims
        .iter()
        .map(|claim| {
            // What the entry lacks comes first; then what the claim's own rows and columns lack.
            let needs = match entry.status() {
                crate::catalogue::Status::Needs(needs) => needs,
                crate::catalogue::Status::Runnable { .. } => claim_needs(entry, claim),
            };
            let indicative = claim
                .budgets
                .as_ref()
                .filter(|at| !at.iter().any(|b| b == budget))
                .map(|at| format!("meaningful at budget {}; at {budget} it only indicates", at.join(", ")));
            let (verdict, evidence) = if needs.is_empty() { check(claim) } else { (Verdict::NotRunnable(format!("needs {}", needs.join(", "))), vec![]) };
            ClaimResult { id: claim.id.clone(), text: claim.text.clone(), verdict, evidence, indicative }
        })
        .collect()
}

/// Markdown report of claim results, each at the budget it was decided at.
pub fn claims_markdown(entry: &Entry, results: &[(String, ClaimResult)]) -> String {
    let mut md = format!("# Claims of {}\n\n", entry.entry);
    for (budget, r) in results {
        let v = match &r.verdict {
            Verdict::NotRunnable(why) => format!("NOT RUNNABLE ({why})"),
            other => other.label(),
        };
        let _ = writeln!(md, "## {} — {v} (budget `{budget}`)\n\n{}\n", r.id, r.text);
        if let Some(why) = &r.indicative {
            let _ = writeln!(md, "- indicative only: {why}");
        }
        for e in &r.evidence {
            let _ = writeln!(md, "- {e}");
        }
        md.push('\n');
    }
    md
}

/// One line per claim of every entry, each at the budget it was decided
/// at: id, entry, budget, verdict and the key numbers.
pub fn claims_summary(budgets: &[String], checked: &[(&Entry, String, ClaimResult)]) -> String {
    let mut md = format!(
        "# Claims of the paper\n\nEach claim at the first of the budgets {} that decides it (details below).\n\n\
         | claim | entry | budget | verdict | key numbers |\n|---|---|---|---|---|\n",
        budgets.iter().map(|b| format!("`{b}`")).collect::<Vec<_>>().join(", ")
    );
    for (entry, budget, r) in checked {
        let mut v = match &r.verdict {
            Verdict::Fail => "**FAIL**".to_string(),
            Verdict::KnownFail(_) if r.indicative.is_some() => "**FAIL** (indicative: not the budget it is meaningful at)".to_string(),
            Verdict::KnownFail(_) => "**FAIL** (known at this budget, reason below)".to_string(),
            other => other.label(),
        };
        if r.indicative.is_some() && r.verdict == Verdict::Pass {
            v.push_str(" (indicative: not the budget it is meaningful at)");
        }
        let key = r.key_numbers().replace('|', "/");
        let _ = writeln!(md, "| {} | {} | {budget} | {v} | {key} |", r.id, entry.entry);
    }
    md
}
