//! The report page's claims: a coloured count of every verdict at the top,
//! the decided claims in one table, and the undecided ones grouped by why
//! (jobs still to run; a budget that can never decide them; columns this
//! build leaves out), each group said once, not in every row.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use super::claims::{CheckedEntry, ClaimResult, Verdict};
use crate::text::html_escape as escape;
use super::status::{progress, Progress};
use crate::catalogue::{column_needs, Claim, Entry};
use crate::results::Store;
use crate::Error;

/// Where a claim stands on the page: its verdict, and for a claim no shown
/// budget decided, whether running more jobs could decide it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Standing {
    Pass,
    Fail,
    /// A FAIL at a budget the claim is not declared meaningful at: `check`
    /// does not fail on it, so it is not counted with the failures.
    IndicativeFail,
    KnownFail,
    Unsupported,
    /// Jobs its cells need at a shown budget are still to run (or partial, or failed).
    NotRunYet,
    /// Every job of its cells at the shown budgets has run (or the budgets
    /// run none of them), and still nothing decides it: another budget must.
    NeverAtTheseBudgets,
    /// Its columns are left out of this build.
    NotInThisBuild,
}

impl Standing {
    pub const ALL: [Standing; 8] =
        [Standing::Pass, Standing::Fail, Standing::IndicativeFail, Standing::KnownFail, Standing::Unsupported, Standing::NotRunYet, Standing::NeverAtTheseBudgets, Standing::NotInThisBuild];

    /// The words the page shows.
    pub fn label(self) -> &'static str {
        match self {
            Standing::Pass => "pass",
            Standing::Fail => "fail",
            Standing::IndicativeFail => "fail, indicative only",
            Standing::KnownFail => "known failure",
            Standing::Unsupported => "unsupported",
            Standing::NotRunYet => "not run yet",
            Standing::NeverAtTheseBudgets => "not decidable at these budgets",
            Standing::NotInThisBuild => "not in this build",
        }
    }

    /// The CSS class (and `data-kind`) of its badge.
    pub fn class(self) -> &'static str {
        match self {
            Standing::Pass => "pass",
            Standing::Fail => "fail",
            Standing::IndicativeFail => "indicative-fail",
            Standing::KnownFail => "known",
            Standing::Unsupported => "unsupported",
            Standing::NotRunYet => "pending",
            Standing::NeverAtTheseBudgets => "never",
            Standing::NotInThisBuild => "build",
        }
    }

    fn decided(self) -> bool {
        matches!(self, Standing::Pass | Standing::Fail | Standing::IndicativeFail | Standing::KnownFail | Standing::Unsupported)
    }
}

/// The badges' colours (text, background).
pub const STYLE: &str = ".badge{display:inline-block;border-radius:4px;padding:1px 7px;font-size:12px;font-weight:bold;white-space:nowrap}\
.pass{color:#1b5e20;background:#c8e6c9}.fail{color:#fff;background:#c62828}.indicative-fail{color:#8a1c1c;background:#f8d7d7}.known{color:#7a3e00;background:#ffe0b2}\
.unsupported{color:#4a148c;background:#e1bee7}.pending{color:#0d47a1;background:#bbdefb}.never,.build{color:#424242;background:#e0e0e0}\
.verdicts{display:flex;flex-wrap:wrap;gap:10px;margin:1em 0}.verdicts .count{border-radius:6px;padding:8px 14px;min-width:90px;text-align:center}\
.verdicts .count b{display:block;font-size:26px}.indicative{color:#666;font-size:12px}";

/// One claim as the page shows it.
pub struct ShownClaim<'a> {
    pub entry: &'a Entry,
    pub budget: String,
    pub result: ClaimResult,
    pub standing: Standing,
    /// For a claim not decidable at the shown budgets: the entry's other
    /// budgets whose plans run every cell it compares.
    pub runs_at: Vec<String>,
}

/// The jobs' progress per (entry, budget), read once for all claims.
struct ProgressCache<'r> {
    root: &'r Path,
    cells: BTreeMap<(String, String), Vec<((String, String), Progress)>>,
}

impl ProgressCache<'_> {
    fn cells(&mut self, entry: &Entry, budget: &str) -> Result<&[((String, String), Progress)], Error> {
        let key = (entry.id.clone(), budget.to_string());
        if !self.cells.contains_key(&key) {
            let plan = entry.plan(budget)?;
            let cells = progress(&plan, &Store::new(self.root, entry.store_name()))?;
            self.cells.insert(key.clone(), cells);
        }
        Ok(&self.cells[&key])
    }
}

/// The (row or series, column) cells a claim compares.
fn claim_cells(claim: &Claim) -> Vec<(String, String)> {
    claim.columns.iter().flat_map(|c| claim.rows_and_baseline().map(move |r| (r.to_string(), c.clone()))).collect()
}

/// Every claim of `checked` with where it stands.
pub fn shown_claims<'a>(checked: &[CheckedEntry<'a>], budgets: &[String], root: &Path) -> Result<Vec<ShownClaim<'a>>, Error> {
    let mut cache = ProgressCache { root, cells: BTreeMap::new() };
    let mut out = vec![];
    for c in checked {
        for (claim, (budget, result)) in c.entry.claims.iter().zip(&c.results) {
            let (standing, runs_at) = standing(c.entry, claim, result, budgets, &mut cache)?;
            out.push(ShownClaim { entry: c.entry, budget: budget.clone(), result: result.clone(), standing, runs_at });
        }
    }
    Ok(out)
}

fn standing(entry: &Entry, claim: &Claim, result: &ClaimResult, budgets: &[String], cache: &mut ProgressCache) -> Result<(Standing, Vec<String>), Error> {
    let standing = match result.verdict {
        Verdict::Pass => Standing::Pass,
        Verdict::Fail if result.indicative.is_some() => Standing::IndicativeFail,
        Verdict::Fail => Standing::Fail,
        Verdict::KnownFail(_) => Standing::KnownFail,
        Verdict::Unsupported(_) => Standing::Unsupported,
        Verdict::NotRunnable(_) => undecided(entry, claim, budgets, cache)?,
    };
    if standing != Standing::NeverAtTheseBudgets {
        return Ok((standing, vec![]));
    }
    // The entry's other budgets whose plans hold every cell the claim compares.
    let mut runs_at = vec![];
    for b in entry.budget_names().into_iter().filter(|b| !budgets.iter().any(|s| s == b)) {
        // A budget whose plan cannot be made here (e.g. one whose assets are
        // missing) runs nothing here either: it is left out, not an error.
        let Ok(cells) = cache.cells(entry, b) else { continue };
        if claim_cells(claim).iter().all(|want| cells.iter().any(|(k, p)| k == want && p.total() > 0)) {
            runs_at.push(b.to_string());
        }
    }
    Ok((standing, runs_at))
}

/// Why no shown budget decided the claim: jobs still to run at one of them,
/// columns this build leaves out, or budgets that cannot decide it.
fn undecided(entry: &Entry, claim: &Claim, budgets: &[String], cache: &mut ProgressCache) -> Result<Standing, Error> {
    let left_out = claim.columns.iter().filter_map(|id| entry.column(id)).any(|c| column_needs(c).is_some());
    if !entry.status().runnable() || left_out {
        return Ok(Standing::NotInThisBuild);
    }
    let wanted = claim_cells(claim);
    for b in budgets.iter().filter(|b| entry.has_budget(b)) {
        let cells = cache.cells(entry, b)?;
        if cells.iter().any(|(k, p)| wanted.contains(k) && p.done < p.total()) {
            return Ok(Standing::NotRunYet);
        }
    }
    Ok(Standing::NeverAtTheseBudgets)
}

/// How many claims stand each way, in [`Standing::ALL`]'s order.
pub fn counts(claims: &[ShownClaim]) -> Vec<(Standing, usize)> {
    Standing::ALL.iter().map(|s| (*s, claims.iter().filter(|c| c.standing == *s).count())).collect()
}

fn badge(s: Standing) -> String {
    format!("<span class=\"badge {}\">{}</span>", s.class(), s.label())
}

/// The claims section: counts, the decided claims, then each undecided group once.
pub fn section(claims: &[ShownClaim], budgets: &[String]) -> String {
    let shown = budgets.iter().map(|b| format!("<code>{}</code>", escape(b))).collect::<Vec<_>>().join(", ");
    let mut out = format!("<section id=\"claims\"><h2>Claims of the paper</h2>\n<div class=\"verdicts\">");
    for (s, n) in counts(claims).into_iter().filter(|(_, n)| *n > 0) {
        let _ = write!(out, "<div class=\"count {}\" data-kind=\"{}\"><b>{n}</b>{}</div>", s.class(), s.class(), s.label());
    }
    let _ = writeln!(out, "</div>\n<p>{} claims; each at the first of the budgets {shown} that decides it.</p>", claims.len());
    out += &decided_table(claims);
    out += &undecided_groups(claims, shown);
    out + "</section>\n"
}

fn decided_table(claims: &[ShownClaim]) -> String {
    let decided: Vec<&ShownClaim> = claims.iter().filter(|c| c.standing.decided()).collect();
    if decided.is_empty() {
        return "<p>No claim is decided yet.</p>\n".into();
    }
    let mut out = "<table class=\"claims\"><tr><th>claim</th><th>entry</th><th>budget</th><th>verdict</th><th>key numbers</th></tr>\n".to_string();
    for c in decided {
        let mut verdict = badge(c.standing);
        if let Some(why) = &c.result.indicative {
            let _ = write!(verdict, "<div class=\"indicative\">indicative: {}</div>", escape(why));
        }
        if let (Verdict::KnownFail(why) | Verdict::Unsupported(why), None) = (&c.result.verdict, &c.result.indicative) {
            let _ = write!(verdict, "<details><summary>why</summary>{}</details>", escape(why));
        }
        let _ = writeln!(
            out,
            "<tr><td title=\"{}\">{}</td><td><a href=\"#{}\">{}</a></td><td>{}</td><td>{verdict}</td><td>{}</td></tr>",
            escape(&c.result.text),
            escape(&c.result.id),
            escape(&c.entry.id),
            escape(&c.entry.id),
            escape(&c.budget),
            escape(&c.result.key_numbers())
        );
    }
    out + "</table>\n"
}

/// The undecided claims by standing, then entry: one line per entry.
fn undecided_groups(claims: &[ShownClaim], shown: String) -> String {
    let mut out = String::new();
    for standing in [Standing::NotRunYet, Standing::NeverAtTheseBudgets, Standing::NotInThisBuild] {
        let group: Vec<&ShownClaim> = claims.iter().filter(|c| c.standing == standing).collect();
        if group.is_empty() {
            continue;
        }
        let intro = match standing {
            Standing::NotRunYet => format!("{} claims wait for jobs still to run (or partial) at {shown}:", group.len()),
            Standing::NeverAtTheseBudgets => {
                format!("{} claims cannot be decided at {shown}: every job they need there has run, or these budgets run none of them; another budget must decide them:", group.len())
            }
            _ => format!("{} claims compare columns this build leaves out:", group.len()),
        };
        let _ = writeln!(out, "<h3>{} {}</h3>\n<p>{intro}</p>\n<table class=\"claims\">", badge(standing), group.len());
        let mut by_entry: Vec<(&Entry, Vec<&ShownClaim>)> = vec![];
        for c in group {
            match by_entry.iter_mut().find(|(e, _)| e.id == c.entry.id) {
                Some((_, v)) => v.push(c),
                None => by_entry.push((c.entry, vec![c])),
            }
        }
        for (entry, cs) in by_entry {
            let ids = cs.iter().map(|c| escape(&c.result.id)).collect::<Vec<_>>().join(", ");
            let why = match standing {
                Standing::NeverAtTheseBudgets => runs_at_text(&cs),
                _ => first_reason(&cs),
            };
            let _ = writeln!(out, "<tr><td><a href=\"#{}\">{}</a></td><td>{ids}</td><td>{}</td></tr>", escape(&entry.id), escape(&entry.id), escape(&why));
        }
        out += "</table>\n";
    }
    out
}

/// The budgets that run a group's cells, once for the group where they agree.
fn runs_at_text(cs: &[&ShownClaim]) -> String {
    let list = |v: &[String]| if v.is_empty() { "no budget of the entry runs all its cells".to_string() } else { format!("cells run at {}", v.join(", ")) };
    if cs.iter().all(|c| c.runs_at == cs[0].runs_at) {
        return list(&cs[0].runs_at);
    }
    cs.iter().map(|c| format!("{}: {}", c.result.id, list(&c.runs_at))).collect::<Vec<_>>().join("; ")
}

/// The first claim's reason (what is missing), with how many more share the group.
fn first_reason(cs: &[&ShownClaim]) -> String {
    let why = match &cs[0].result.verdict {
        Verdict::NotRunnable(why) => why.clone(),
        other => other.label(),
    };
    match cs.len() {
        1 => why,
        n => format!("{why} (first of {n})"),
    }
}
