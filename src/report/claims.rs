//! The paper's claims as checks over a plan's stored results: pass, fail,
//! unsupported (a negative claim whose positive control fails), or not
//! runnable; over several budgets, each claim at the first that decides it.

use std::fmt::Write as _;
use std::path::Path;

use super::best_cells;
use super::claim_checks::{check_cells, curve_cells, paired_beats};
pub use super::claim_checks::Verdict;
use crate::catalogue::{column_needs, Budget, Claim, Named, ClaimKind, Entry, Jobs, Plan, Status};
use crate::job::{EvalSpec, TrainSpec};
use crate::results::curves::CurvePoint;
use crate::results::{EpisodeRecord, Store};
use crate::Error;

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

/// What a plan's claims are checked over.
enum Evidence<'a> {
    /// Episodes, and the jobs they should cover (none without a plan).
    Episodes { records: &'a [EpisodeRecord], jobs: Option<&'a [EvalSpec]> },
    /// Training jobs with their curves, and the columns the budget runs (all when none).
    Curves { runs: &'a [(TrainSpec, Vec<CurvePoint>)], run_columns: Option<&'a [String]> },
}

/// Checks every claim of the plan's entry over the results `store` holds for its jobs.
pub fn check(plan: &Plan, store: &Store) -> Result<Vec<ClaimResult>, Error> {
    match &plan.jobs {
        Jobs::Evaluation(jobs) => check_episodes(plan, &store.load_episodes(jobs)?),
        Jobs::Training(jobs) => {
            let runs = jobs.iter().map(|j| Ok((j.clone(), store.load_curve(j)?))).collect::<Result<Vec<_>, Error>>()?;
            check_curves(plan, &runs)
        }
    }
}

/// Checks an evaluation plan's claims over `records` (its stored episodes).
pub fn check_episodes(plan: &Plan, records: &[EpisodeRecord]) -> Result<Vec<ClaimResult>, Error> {
    let Jobs::Evaluation(jobs) = &plan.jobs else {
        return Err(Error::Results(format!("{}: a learning entry's claims are checked over its curves (`check_curves`)", plan.entry.id)));
    };
    Ok(check_evidence(plan.entry, plan.budget.name(), Evidence::Episodes { records, jobs: Some(jobs) }))
}

/// Checks a learning plan's claims over `runs`: every job with its stored
/// curve. A (series, column) cell is, per seed, the mean of the claim's
/// metric over the curve points inside its `env_steps` window, then the
/// mean ± s.e. over seeds; of a swept setting (β, M) the best counts. Any
/// job of a cell with an unfinished curve leaves the claim undecided. Seed
/// k of every series shares its initial networks and episodes (common
/// random numbers), so `beats` compares seed with seed.
///
/// A budget that runs only some columns decides a claim on those of its
/// columns it runs, and says which it left out; on none, the claim is not
/// runnable there.
pub fn check_curves(plan: &Plan, runs: &[(TrainSpec, Vec<CurvePoint>)]) -> Result<Vec<ClaimResult>, Error> {
    let Budget::Learning(Named { name, spec }) = plan.budget else {
        return Err(Error::Results(format!("{}: an evaluation entry's claims are checked over its episodes (`check_episodes`)", plan.entry.id)));
    };
    Ok(check_evidence(plan.entry, name, Evidence::Curves { runs, run_columns: spec.columns.as_deref() }))
}

/// The verdicts at a budget the entry has no plan for (not one of its
/// budgets, or an entry none of whose columns runs): every claim over no results.
pub fn check_without_results(entry: &Entry, budget: &str) -> Vec<ClaimResult> {
    let evidence = match entry.learning() {
        Some(_) => Evidence::Curves { runs: &[], run_columns: None },
        None => Evidence::Episodes { records: &[], jobs: None },
    };
    check_evidence(entry, budget, evidence)
}

fn check_evidence(entry: &Entry, budget: &str, evidence: Evidence) -> Vec<ClaimResult> {
    let results = check_each(entry, budget, |claim| match &evidence {
        Evidence::Episodes { records, jobs } => {
            let (verdict, evidence) = check_cells(entry, claim, &best_cells(records), records);
            // A verdict over part of the sweep is no verdict.
            match (&verdict, unfinished_sweep(*jobs, claim, records)) {
                (Verdict::Pass | Verdict::Fail, Some(why)) => (Verdict::NotRunnable(why), evidence),
                _ => (verdict, evidence),
            }
        }
        Evidence::Curves { runs, run_columns } => check_curve_claim(entry, budget, claim, runs, *run_columns),
    });
    apply_controls(entry, budget, results)
}

/// One learning claim, over the columns the budget runs.
fn check_curve_claim(entry: &Entry, budget: &str, claim: &Claim, runs: &[(TrainSpec, Vec<CurvePoint>)], run_columns: Option<&[String]>) -> (Verdict, Vec<String>) {
    let mut claim = claim.clone();
    let mut left_out = vec![];
    if let Some(run) = run_columns {
        let (kept, out): (Vec<String>, Vec<String>) = claim.columns.iter().cloned().partition(|c| run.contains(c));
        if kept.is_empty() {
            return (Verdict::NotRunnable(format!("budget {budget} runs none of its columns {:?}", claim.columns)), vec![]);
        }
        claim.columns = kept;
        left_out = out;
    }
    let (verdict, mut evidence) = match (&claim.kind, curve_cells(&claim, runs)) {
        (_, Err(why)) if matches!(claim.kind, ClaimKind::Beats { .. } | ClaimKind::Ratio { .. }) => (Verdict::NotRunnable(why), vec![]),
        (ClaimKind::Beats { baseline, min_gap_per_step, min_z }, Ok(cells)) => paired_beats(&claim, baseline, *min_gap_per_step, *min_z, &cells),
        (ClaimKind::Ratio { .. }, Ok(cells)) => {
            let best = cells.into_iter().map(|(k, (cell, _))| (k, cell)).collect();
            check_cells(entry, &claim, &best, &[])
        }
        _ => (Verdict::NotRunnable(format!("a `{}` claim is not defined over learning curves", claim.kind.name())), vec![]),
    };
    if !left_out.is_empty() && !matches!(verdict, Verdict::NotRunnable(_)) {
        evidence.push(format!("decided on {} only: budget {budget} does not run {}", claim.columns.join(", "), left_out.join(", ")));
    }
    (verdict, evidence)
}

/// Why the claim's cells are not all finished, if they are not: every job
/// of the plan for the claim's rows and columns must have run all its
/// episodes (a job not started yet leaves no record, so the records alone
/// cannot tell). Without the plan's jobs, nothing is finished.
fn unfinished_sweep(jobs: Option<&[EvalSpec]>, claim: &Claim, records: &[EpisodeRecord]) -> Option<String> {
    let Some(jobs) = jobs else { return Some("no jobs at this budget".into()) };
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
                return Some(format!("{row} on {col}: {done} of {} settings complete (the others partial or not run)", want.len()));
            }
        }
    }
    None
}

/// Every claim's verdict: columns the build leaves out, or a budget the
/// claim is not meaningful at, first; else `check`'s verdict over the numbers.
fn check_each(entry: &Entry, budget: &str, check: impl Fn(&Claim) -> (Verdict, Vec<String>)) -> Vec<ClaimResult> {
    entry
        .claims
        .iter()
        .map(|claim| {
            let needs = match entry.status() {
                Status::Needs(needs) => needs,
                Status::Runnable { .. } => {
                    let mut needs: Vec<String> = claim.columns.iter().filter_map(|id| entry.column(id)).filter_map(column_needs).collect();
                    needs.sort();
                    needs.dedup();
                    needs
                }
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

/// One entry's claims, each at the budget that decided it.
pub struct CheckedEntry<'a> {
    pub entry: &'a Entry,
    pub results: Vec<(String, ClaimResult)>,
    /// The git revisions of the results the verdicts were decided over.
    pub revisions: Vec<String>,
}

/// Checks every claim of `entries` over the results under `root`, each at
/// the first of `budgets` that decides it (the first budget always: its
/// verdicts stand where none decides; the others where the entry has them).
pub fn check_entries<'a>(entries: &'a [Entry], budgets: &[String], root: &Path) -> Result<Vec<CheckedEntry<'a>>, Error> {
    let mut checked = vec![];
    for entry in entries {
        let tried: Vec<&String> = budgets.iter().enumerate().filter(|(i, b)| *i == 0 || entry.has_budget(b)).map(|(_, b)| b).collect();
        // Per budget tried: its verdicts, and the revisions of its results.
        let mut per_budget: Vec<(String, Vec<ClaimResult>, Vec<String>)> = vec![];
        for b in tried {
            let (results, revs) = if entry.has_budget(b) && entry.status().runnable() {
                let (plan, store) = (entry.plan(b)?, Store::new(root, entry.store_name()));
                (check(&plan, &store)?, super::revisions(&plan, &store)?)
            } else {
                (check_without_results(entry, b), vec![])
            };
            per_budget.push((b.clone(), results, revs));
        }
        let results: Vec<(String, ClaimResult)> = (0..entry.claims.len())
            .map(|k| {
                let decided = per_budget.iter().find(|(_, rs, _)| !matches!(rs[k].verdict, Verdict::NotRunnable(_)));
                let (b, rs, _) = decided.unwrap_or(&per_budget[0]);
                (b.clone(), rs[k].clone())
            })
            .collect();
        // The revisions of the budgets that decided a claim, not of every budget tried.
        let mut revisions: Vec<String> = per_budget.iter().filter(|(b, _, _)| results.iter().any(|(d, _)| d == b)).flat_map(|(_, _, revs)| revs.clone()).collect();
        revisions.sort();
        revisions.dedup();
        checked.push(CheckedEntry { entry, results, revisions });
    }
    Ok(checked)
}

/// What `check --strict` refuses in an entry's results, if anything: the
/// results of several builds, or of a build with uncommitted changes (its
/// revision names no code one can check out).
pub fn revision_problem(checked: &CheckedEntry) -> Option<String> {
    let (id, revs) = (&checked.entry.id, &checked.revisions);
    let list = revs.iter().map(|r| format!("`{r}`")).collect::<Vec<_>>().join(", ");
    if revs.len() > 1 {
        return Some(format!("{id}: the verdicts combine the results of {} builds ({list}); fix: rerun the older jobs with this build (set their files aside), or compare the two with `mbrl diff`", revs.len()));
    }
    revs.iter().find(|r| r.contains("-dirty")).map(|r| {
        format!("{id}: the results come from `{r}`, a build with uncommitted changes; fix: commit, rebuild and rerun, so the revision names the code that made them")
    })
}

/// Every checked claim as JSON: entry, claim, budget, verdict and its
/// reason, whether it only indicates, the evidence and the claim's text.
pub fn json(checked: &[CheckedEntry]) -> serde_json::Value {
    let claims: Vec<serde_json::Value> = checked
        .iter()
        .flat_map(|c| c.results.iter().map(move |(budget, r)| (c.entry, budget, r)))
        .map(|(entry, budget, r)| {
            let (verdict, reason) = r.verdict.kind();
            serde_json::json!({
                "entry": entry.id, "claim": r.id, "budget": budget, "verdict": verdict, "reason": reason,
                "indicative": r.indicative, "evidence": r.evidence, "text": r.text,
            })
        })
        .collect();
    let revisions: serde_json::Map<String, serde_json::Value> = checked.iter().map(|c| (c.entry.id.clone(), c.revisions.clone().into())).collect();
    serde_json::json!({ "claims": claims, "revisions": revisions, "failed": any_failed(checked) })
}

/// Whether any claim failed where that fails `check` (not known, not indicative).
pub fn any_failed(checked: &[CheckedEntry]) -> bool {
    checked.iter().flat_map(|c| &c.results).any(|(_, r)| r.verdict == Verdict::Fail)
}

/// Writes `<root>/<entry>/claims.md` for a runnable entry that was named
/// (not `summary`) or has results under `root`, and with `summary` (a folder
/// was checked) `<root>/claims.md`: the one-line-per-claim summary, then
/// every entry's claims. An entry of a folder with nothing run gets no
/// folder of its own. Returns the Markdown of all, and the files written.
pub fn write_claims(checked: &[CheckedEntry], budgets: &[String], root: &Path, summary: bool) -> Result<(String, Vec<std::path::PathBuf>), Error> {
    let io = |p: &Path, e: std::io::Error| Error::Results(format!("{}: {e}", p.display()));
    let (mut all, mut written) = (String::new(), vec![]);
    for c in checked {
        let set = crate::results::OverrideSet::of(&c.entry.overrides);
        let md = super::with_overrides_line(&claims_markdown(c.entry, &c.results), &set) + &super::revisions_note(&c.revisions);
        let has_results = root.join(c.entry.store_name()).is_dir();
        if c.entry.status().runnable() && (!summary || has_results) {
            let dir = root.join(&c.entry.id);
            std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
            // A check under overrides writes beside the plain one, not over it.
            let path = dir.join(set.file_stem("claims") + ".md");
            std::fs::write(&path, &md).map_err(|e| io(&path, e))?;
            written.push(path);
        }
        all.push_str(&md);
    }
    if summary {
        std::fs::create_dir_all(root).map_err(|e| io(root, e))?;
        let rows: Vec<(&Entry, String, ClaimResult)> = checked.iter().flat_map(|c| c.results.iter().map(|(b, r)| (c.entry, b.clone(), r.clone()))).collect();
        all = format!("{}\n{all}", claims_summary(budgets, &rows));
        let path = root.join("claims.md");
        std::fs::write(&path, &all).map_err(|e| io(&path, e))?;
        written.push(path);
    }
    Ok((all, written))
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

/// Markdown report of claim results, each at the budget it was decided at.
pub fn claims_markdown(entry: &Entry, results: &[(String, ClaimResult)]) -> String {
    let mut md = format!("# Claims of {}\n\n", entry.id);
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
        let _ = writeln!(md, "| {} | {} | {budget} | {v} | {key} |", r.id, entry.id);
    }
    md
}
