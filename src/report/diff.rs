//! `mbrl diff`: what differs between two sets of results, as critcmp
//! compares two criterion baselines: two results folders at one budget (two
//! builds, two machines), or two budgets in one folder. It prints the table
//! cells, the learning curves' end points and the claim verdicts that
//! differ, each with both values, and counts the ones that agree.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::PathBuf;

use super::claims::check_entries;
use super::{best_cells_by, mean_se, revisions};
use crate::catalogue::{Entry, Jobs, Plan};
use crate::results::{curves, Store};
use crate::Error;

/// One side of a comparison: a results folder at a budget.
#[derive(Clone, Debug)]
pub struct Side {
    pub root: PathBuf,
    pub budget: String,
}

impl Side {
    fn label(&self) -> String {
        format!("{} @ {}", self.root.display(), self.budget)
    }
}

/// A number with its standard error, where there is one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Value {
    pub mean: f64,
    pub se: Option<f64>,
}

impl Value {
    fn text(v: Option<Value>) -> String {
        match v {
            None => "-".into(),
            Some(Value { mean, se: Some(se) }) => format!("{mean:.2} ± {se:.2}"),
            Some(Value { mean, se: None }) => format!("{mean:.2}"),
        }
    }
}

/// Whether two values differ beyond rounding.
fn differ(a: Option<Value>, b: Option<Value>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => (a.mean - b.mean).abs() > 1e-9 * a.mean.abs().max(b.mean.abs()).max(1.0),
        (None, None) => false,
        _ => true,
    }
}

/// The difference in standard errors, where both sides have one.
fn z(a: Option<Value>, b: Option<Value>) -> String {
    match (a, b) {
        (Some(Value { mean: ma, se: Some(sa) }), Some(Value { mean: mb, se: Some(sb) })) if sa > 0.0 || sb > 0.0 => format!("{:+.1}", (mb - ma) / (sa * sa + sb * sb).sqrt()),
        _ => String::new(),
    }
}

/// Each line a plan's results give, by a key naming it: a table or figure's
/// complete cells, a learning entry's mean final actor return per series,
/// column and variant, over its seeds with complete curves.
fn values(plan: &Plan, store: &Store) -> Result<BTreeMap<String, Value>, Error> {
    match &plan.jobs {
        Jobs::Evaluation(jobs) => {
            let (x, series) = plan.entry.figure().map_or((None, None), |f| (Some(f.x), f.series_by));
            let cells = best_cells_by(&store.load_episodes(jobs)?, x, series);
            Ok(cells
                .into_iter()
                .filter(|(_, c)| c.complete())
                .map(|(k, c)| {
                    let at = [k.x.map(|x| format!(" x={x}")), k.series.map(|s| format!(" series={s}"))].into_iter().flatten().collect::<String>();
                    (format!("{} / {}{at}", k.row, k.column), Value { mean: c.mean, se: c.se })
                })
                .collect())
        }
        Jobs::Training(jobs) => {
            let mut finals: BTreeMap<String, Vec<f64>> = BTreeMap::new();
            for job in jobs {
                let points = store.load_curve(job)?;
                if let (true, Some(r)) = (curves::complete(job, &points), points.last().and_then(|p| p.actor_return)) {
                    finals.entry(format!("{} / {} / {}", job.series, job.column, job.variant())).or_default().push(r);
                }
            }
            Ok(finals.into_iter().map(|(k, v)| (k, { let (mean, se) = mean_se(&v); Value { mean, se } })).collect())
        }
    }
}

/// The comparison of `entries` between `a` and `b`, as Markdown.
pub fn diff(entries: &[Entry], a: &Side, b: &Side) -> Result<String, Error> {
    for side in [a, b] {
        if !entries.iter().any(|e| e.has_budget(&side.budget)) {
            return Err(Error::Results(format!("{}: no entry has a budget `{}`, and it is not a results folder (fix: a folder, or a budget `mbrl list ENTRY` names)", side.root.display(), side.budget)));
        }
    }
    let mut out = format!("# Results: A = {}, B = {}\n\n", a.label(), b.label());
    let (mut same, mut compared) = (0usize, 0usize);
    let (mut lines, mut unrun) = (String::new(), vec![]);
    for entry in entries.iter().filter(|e| e.status().runnable() && e.has_budget(&a.budget) && e.has_budget(&b.budget)) {
        let (plan_a, plan_b) = (entry.plan(&a.budget)?, entry.plan(&b.budget)?);
        let (store_a, store_b) = (Store::new(&a.root, entry.store_name()), Store::new(&b.root, entry.store_name()));
        let (va, vb) = (values(&plan_a, &store_a)?, values(&plan_b, &store_b)?);
        // A side with nothing stored is said so, not compared cell by cell
        // as if every one of its cells differed.
        match (va.is_empty(), vb.is_empty()) {
            (true, true) => {
                unrun.push(entry.id.as_str());
                continue;
            }
            (false, false) => {}
            (a_empty, _) => {
                let ((name, side), other, n) = if a_empty { (("A", a), "B", vb.len()) } else { (("B", b), "A", va.len()) };
                let results = if a.root == b.root { String::new() } else { format!(" --results {}", side.root.display()) };
                let (id, label) = (&entry.id, side.label());
                // The entry by its file, so the command finds it from any folder and catalogue; its overrides with it.
                let set = crate::results::OverrideSet::of(&entry.overrides);
                let flags = if set.is_empty() { String::new() } else { format!(" {}", set.flags()) };
                let _ = writeln!(out, "- {id}: no results on {name} ({label}); its {n} values on {other} are not compared (fix: `mbrl{results} run {} --budget {}{flags}`)", entry.source.display(), side.budget);
                continue;
            }
        }
        let keys: BTreeSet<&String> = va.keys().chain(vb.keys()).collect();
        for k in keys {
            let (x, y) = (va.get(k).copied(), vb.get(k).copied());
            compared += 1;
            if differ(x, y) {
                let delta = match (x, y) {
                    (Some(x), Some(y)) => format!("{:+.2}", y.mean - x.mean),
                    _ => String::new(),
                };
                let _ = writeln!(lines, "| {} | {k} | {} | {} | {delta} | {} |", entry.id, Value::text(x), Value::text(y), z(x, y));
            } else {
                same += 1;
            }
        }
        let (ra, rb) = (revisions(&plan_a, &store_a)?, revisions(&plan_b, &store_b)?);
        if !ra.is_empty() && !rb.is_empty() && ra != rb {
            let _ = writeln!(out, "- {}: revisions A {}, B {}", entry.id, ra.join(", "), rb.join(", "));
        }
    }
    if !unrun.is_empty() {
        let _ = writeln!(out, "- no results on either side: {}", unrun.join(", "));
    }
    let _ = writeln!(out, "\n## Cells and curve end points\n\n{} of {compared} agree (a learning entry's line: the mean final actor return over its complete seeds).\n", same);
    if !lines.is_empty() {
        out += "| entry | cell | A | B | B − A | z |\n|---|---|---|---|---|---|\n";
        out += &lines;
    }
    out += &claims_diff(entries, a, b)?;
    Ok(out)
}

/// The claims whose verdicts differ between the two sides.
fn claims_diff(entries: &[Entry], a: &Side, b: &Side) -> Result<String, Error> {
    let verdicts = |side: &Side| -> Result<BTreeMap<(String, String), String>, Error> {
        let usable: Vec<Entry> = entries.iter().filter(|e| e.has_budget(&side.budget)).cloned().collect();
        let checked = check_entries(&usable, std::slice::from_ref(&side.budget), &side.root)?;
        Ok(checked.iter().flat_map(|c| c.results.iter().map(|(_, r)| ((c.entry.id.clone(), r.id.clone()), r.verdict.label()))).collect())
    };
    let (va, vb) = (verdicts(a)?, verdicts(b)?);
    let keys: BTreeSet<&(String, String)> = va.keys().chain(vb.keys()).collect();
    let mut lines = String::new();
    let mut same = 0;
    for k in &keys {
        let (x, y) = (va.get(*k), vb.get(*k));
        if x == y {
            same += 1;
        } else {
            let text = |v: Option<&String>| v.cloned().unwrap_or_else(|| "-".into());
            let _ = writeln!(lines, "| {} | {} | {} | {} |", k.0, k.1, text(x), text(y));
        }
    }
    let mut out = format!("\n## Claims\n\n{same} of {} verdicts agree.\n", keys.len());
    if !lines.is_empty() {
        out += "\n| entry | claim | A | B |\n|---|---|---|---|\n";
        out += &lines;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_differ_beyond_rounding_and_z_uses_both_errors() {
        let v = |mean, se| Some(Value { mean, se: Some(se) });
        assert!(!differ(v(100.0, 1.0), v(100.0 + 1e-12, 2.0)));
        assert!(differ(v(100.0, 1.0), v(101.0, 1.0)));
        assert!(differ(v(1.0, 1.0), None));
        assert_eq!(z(v(0.0, 3.0), v(5.0, 4.0)), "+1.0");
    }
}
