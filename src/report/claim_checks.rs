//! Each claim kind's check over its cells: an evaluation entry's best cell
//! per (row, column), and a learning entry's cells over seeds of curves.
//! A check pushes one evidence line per compared cell, and stops at the
//! first cell that cannot decide (a verdict of its own).

use std::collections::BTreeMap;

use super::{best_cells_by, mean_se, Cell, CellKey};
use crate::catalogue::{Claim, ClaimKind, Entry};
use crate::job::TrainSpec;
use crate::learning::curve::Metric;
use crate::results::curves::{self, CurvePoint};
use crate::results::EpisodeRecord;

/// What a claim check decides.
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
    /// The verdict's kind, as JSON names it, and its reason where it has one.
    pub fn kind(&self) -> (&'static str, Option<&str>) {
        match self {
            Verdict::Pass => ("pass", None),
            Verdict::Fail => ("fail", None),
            Verdict::Unsupported(why) => ("unsupported", Some(why)),
            Verdict::NotRunnable(why) => ("not_runnable", Some(why)),
            Verdict::KnownFail(why) => ("known_fail", Some(why)),
        }
    }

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

/// The best cell of each (row, column).
pub(super) type BestCells = BTreeMap<(String, String), Cell>;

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
        Some(Verdict::NotRunnable(format!("{row} on {col} is partial: {} of {} episodes", c.episodes, c.planned_episodes)))
    } else if c.partial_settings > 0 {
        Some(Verdict::NotRunnable(format!("{row} on {col}: {} settings of the sweep are partial", c.partial_settings)))
    } else if c.se.is_none() {
        Some(Verdict::NotRunnable(format!("{row} on {col} has one episode: no standard error")))
    } else {
        None
    }
}

/// The decided cell of `row` on `col`, or the verdict that stops the claim.
fn decided<'a>(best: &'a BestCells, row: &str, col: &str) -> Result<&'a Cell, Verdict> {
    let c = best.get(&(row.to_string(), col.to_string())).ok_or_else(|| Verdict::NotRunnable(format!("no results for {row} on {col}")))?;
    undecided(row, col, c).map_or(Ok(c), Err)
}

fn ok_text(ok: bool) -> &'static str {
    if ok {
        "ok"
    } else {
        "FAIL"
    }
}

/// A claim over `best`, the best cell of each (row, column); the kinds that
/// read single episodes or an x axis read `records`.
pub(super) fn check_cells(entry: &Entry, claim: &Claim, best: &BestCells, records: &[EpisodeRecord]) -> (Verdict, Vec<String>) {
    let mut evidence = vec![];
    let mut pass = true;
    for col in &claim.columns {
        let outcome = match claim.kind {
            ClaimKind::Beats { ref baseline, min_gap_per_step, min_z } => beats(claim, col, best, baseline, (min_gap_per_step, min_z), &mut evidence),
            ClaimKind::BelowNearOptimal { max_fraction, paper_episode_length } => {
                below_near_optimal(entry, claim, col, best, max_fraction, paper_episode_length, &mut evidence)
            }
            ClaimKind::Ratio { ref baseline, min_ratio, max_ratio } => ratio(claim, col, best, baseline, (min_ratio, max_ratio), &mut evidence),
            ClaimKind::ReachedAtMost { max_fraction } => reached_at_most(claim, col, records, max_fraction, &mut evidence),
            ClaimKind::Increases { min_gap_per_step, min_z } => increases(entry, claim, col, records, (min_gap_per_step, min_z), &mut evidence),
        };
        match outcome {
            Ok(ok) => pass &= ok,
            Err(verdict) => return (verdict, evidence),
        }
    }
    (if pass { Verdict::Pass } else { Verdict::Fail }, evidence)
}

fn beats(claim: &Claim, col: &str, best: &BestCells, baseline: &str, (min_gap, min_z): (f64, f64), evidence: &mut Vec<String>) -> Result<bool, Verdict> {
    let base = decided(best, baseline, col)?;
    let mut pass = true;
    for row in &claim.rows {
        let c = decided(best, row, col)?;
        let (ok, text) = gap_check(c, base, min_gap, min_z);
        evidence.push(format!("{col}: {row} vs {baseline}: {text}"));
        pass &= ok;
    }
    Ok(pass)
}

fn below_near_optimal(entry: &Entry, claim: &Claim, col: &str, best: &BestCells, max_fraction: f64, paper_length: f64, evidence: &mut Vec<String>) -> Result<bool, Verdict> {
    let near = entry.column(col).and_then(|c| c.near_optimal).ok_or_else(|| Verdict::NotRunnable(format!("column {col} has no near_optimal value")))?;
    let near_per_step = near / paper_length;
    let limit = max_fraction * near_per_step;
    let mut pass = true;
    for row in &claim.rows {
        let c = decided(best, row, col)?;
        let per_step = c.mean / c.episode_length as f64;
        let ok = per_step <= limit;
        evidence.push(format!(
            "{col}: {row} {} over {} steps = {per_step:.3}/step vs near-optimal {near_per_step:.3}/step: \
             need ≤ {limit:.3} ({} of it) → {}",
            c.mean_se_text(1),
            c.episode_length,
            max_fraction,
            ok_text(ok)
        ));
        pass &= ok;
    }
    Ok(pass)
}

fn ratio(claim: &Claim, col: &str, best: &BestCells, baseline: &str, (lo, hi): (f64, f64), evidence: &mut Vec<String>) -> Result<bool, Verdict> {
    let base = decided(best, baseline, col)?;
    let mut pass = true;
    for row in &claim.rows {
        let c = decided(best, row, col)?;
        let ratio = c.mean / base.mean;
        let ok = ratio >= lo && ratio <= hi;
        evidence.push(format!("{col}: {row} {} / {baseline} {} = {ratio:.2} (need in [{lo}, {hi}]) → {}", c.mean_se_text(1), base.mean_se_text(1), ok_text(ok)));
        pass &= ok;
    }
    Ok(pass)
}

fn reached_at_most(claim: &Claim, col: &str, records: &[EpisodeRecord], limit: f64, evidence: &mut Vec<String>) -> Result<bool, Verdict> {
    let mut pass = true;
    for row in &claim.rows {
        let all: Vec<&EpisodeRecord> = records.iter().filter(|r| &r.job.row == row && r.job.column == col).collect();
        if all.is_empty() {
            return Err(Verdict::NotRunnable(format!("no results for {row} on {col}")));
        }
        // Partial or missing settings are caught by `unfinished_sweep`.
        if all.len() < 2 {
            return Err(Verdict::NotRunnable(format!("{row} on {col} has one episode: too few to judge a fraction")));
        }
        let reached = all.iter().filter(|r| r.targets > 0).count() as f64 / all.len() as f64;
        let ok = reached <= limit;
        evidence.push(format!(
            "{col}: {row} reached a target in {:.1} % of {} episodes (every setting; need ≤ {:.1} %) → {}",
            100.0 * reached,
            all.len(),
            100.0 * limit,
            ok_text(ok)
        ));
        pass &= ok;
    }
    Ok(pass)
}

fn increases(entry: &Entry, claim: &Claim, col: &str, records: &[EpisodeRecord], (min_gap, min_z): (f64, f64), evidence: &mut Vec<String>) -> Result<bool, Verdict> {
    let Some(x) = entry.figure().map(|f| f.x) else {
        return Err(Verdict::NotRunnable("an `increases` claim needs a figure entry".into()));
    };
    let cells = best_cells_by(records, Some(x), None);
    let mut pass = true;
    for row in &claim.rows {
        let line: Vec<(&CellKey, &Cell)> = cells.iter().filter(|(k, _)| &k.row == row && k.column == col && k.x.is_some()).collect();
        if line.len() < 2 {
            return Err(Verdict::NotRunnable(format!("fewer than two x values for {row} on {col}")));
        }
        if let Some((k, c)) = line.iter().find(|(_, c)| undecided(row, col, c).is_some()) {
            return Err(undecided(&format!("{row} at {x:?} = {}", k.x.unwrap_or_default()), col, c).unwrap_or(Verdict::Fail));
        }
        let ((lo_key, lo), (hi_key, hi)) = (line[0], line[line.len() - 1]);
        let (ok, text) = gap_check(hi, lo, min_gap, min_z);
        let curve: Vec<String> = line.iter().map(|(k, c)| format!("{}: {:.1}", k.x.unwrap_or_default(), c.mean)).collect();
        evidence.push(format!(
            "{col}: {row} at {x:?} = {} vs {}: {text} (curve {})",
            hi_key.x.unwrap_or_default(),
            lo_key.x.unwrap_or_default(),
            curve.join(", ")
        ));
        pass &= ok;
    }
    Ok(pass)
}

/// Per (series, column): the cell over seeds, and each seed's value.
pub(super) type CurveCells = BTreeMap<(String, String), (Cell, BTreeMap<u64, f64>)>;

/// Every row beats the baseline seed by seed: the mean per-seed gap is at
/// least `min_gap_per_step` per episode step and `min_z` standard errors of
/// the per-seed gaps.
pub(super) fn paired_beats(claim: &Claim, baseline: &str, min_gap_per_step: f64, min_z: f64, cells: &CurveCells) -> (Verdict, Vec<String>) {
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
                ok_text(ok)
            ));
            pass &= ok;
        }
    }
    (if pass { Verdict::Pass } else { Verdict::Fail }, evidence)
}

/// The cells a learning claim compares: per (series, column) of the claim,
/// the best variant's mean over seeds of each seed's windowed mean of the metric.
pub(super) fn curve_cells(claim: &Claim, runs: &[(TrainSpec, Vec<CurvePoint>)]) -> Result<CurveCells, String> {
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
            best.insert((row.to_string(), col.clone()), best_variant(claim, row, col, &jobs)?);
        }
    }
    Ok(best)
}

/// Of the swept settings (β; M of proposal transfer) of one (series, column), the best.
fn best_variant(claim: &Claim, row: &str, col: &str, jobs: &[&(TrainSpec, Vec<CurvePoint>)]) -> Result<(Cell, BTreeMap<u64, f64>), String> {
    let metric = claim.metric.unwrap_or(Metric::ActorReturn);
    let [lo, hi] = claim.env_steps.unwrap_or([0.0, f64::INFINITY]);
    let mut variants: Vec<String> = jobs.iter().map(|(j, _)| j.variant()).collect();
    variants.sort();
    variants.dedup();
    let mut cell: Option<(Cell, BTreeMap<u64, f64>)> = None;
    for variant in variants {
        let mut per_seed = vec![];
        let mut by_seed = BTreeMap::new();
        for (j, points) in jobs.iter().map(|r| (&r.0, &r.1)).filter(|(j, _)| j.variant() == variant) {
            let inside: Vec<f64> = points
                .iter()
                .filter(|p| (p.env_steps as f64) >= lo && (p.env_steps as f64) <= hi)
                .filter_map(|p| metric.of(p))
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
    cell.ok_or_else(|| format!("no runs of {row} on {col} at this budget"))
}
