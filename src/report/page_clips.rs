//! The report page's clip captions: which agent, task and budget a clip in
//! `figures/clips/` shows and what the agent earned over it, from the
//! record `mbrl render` writes beside it (`results::ClipRecord`). A clip
//! without one (made before records were written) is read from its file
//! name, with the return of the episode it plays from its job's stored
//! results.
//!
//! Names: `<column>_<row>[_<budget>]` (`make clip`'s) or `mbrl render`'s
//! default `<entry>_<row>_<column>`; a name that is neither is captioned
//! by the name alone.

use std::path::Path;

use crate::catalogue::Entry;
use crate::results::{ClipRecord, OverrideSet, Store};

/// The episode `mbrl render` plays unless `--episode` says otherwise.
const RENDER_EPISODE: usize = 0;

/// What a clip's name says it shows.
#[derive(Clone, Debug)]
pub struct ClipOf<'a> {
    pub entry: &'a Entry,
    pub row: String,
    pub column: String,
    /// The budget, where the name says it (`mbrl render --budget` names none).
    pub budget: Option<String>,
}

/// The clip of `stem`, if its name is one of the two forms: a table entry
/// first where several entries have the row and column.
pub fn parse<'a>(stem: &str, entries: &'a [Entry]) -> Option<ClipOf<'a>> {
    let mut grids: Vec<&Entry> = entries.iter().filter(|e| e.grid().is_some()).collect();
    grids.sort_by_key(|e| e.kind() != crate::catalogue::EntryKind::Table);
    for entry in &grids {
        // `<entry>_<row>_<column>`.
        let Some(rest) = stem.strip_prefix(&format!("{}_", entry.id)) else { continue };
        for col in &entry.columns {
            if let Some(row) = rest.strip_suffix(&format!("_{}", col.id)).filter(|r| entry.row(r).is_some()) {
                return Some(ClipOf { entry, row: row.into(), column: col.id.clone(), budget: None });
            }
        }
    }
    for entry in &grids {
        // `<column>_<row>[_<budget>]`.
        for col in &entry.columns {
            let Some(rest) = stem.strip_prefix(&format!("{}_", col.id)) else { continue };
            if entry.row(rest).is_some() {
                return Some(ClipOf { entry, row: rest.into(), column: col.id.clone(), budget: None });
            }
            let with_budget = rest.rsplit_once('_').filter(|(row, b)| entry.row(row).is_some() && entry.has_budget(b));
            if let Some((row, budget)) = with_budget {
                return Some(ClipOf { entry, row: row.into(), column: col.id.clone(), budget: Some(budget.into()) });
            }
        }
    }
    None
}

/// The return of the episode the clip plays at `budget`, over how many
/// steps; or why it is not known.
pub fn episode_return(clip: &ClipOf, budget: &str, results: &Path) -> Result<(f64, usize), String> {
    let plan = clip.entry.plan(budget).map_err(|e| e.to_string())?;
    let jobs: Vec<_> = plan.jobs.evaluation().into_iter().flatten().filter(|j| j.row == clip.row && j.column == clip.column).collect();
    let job = match jobs.as_slice() {
        [job] => *job,
        [] => return Err(format!("no job of {} on {} at budget {budget}", clip.row, clip.column)),
        many => return Err(format!("the cell sweeps {} settings and the name does not say which one the clip plays", many.len())),
    };
    let records = Store::new(results, clip.entry.store_name()).load_job(job).map_err(|e| e.to_string())?;
    records.iter().find(|r| r.episode == RENDER_EPISODE).map(|r| (r.ret, r.length)).ok_or_else(|| format!("episode {RENDER_EPISODE} of its job at this budget's settings is not stored"))
}

/// The caption of a clip: agent, task, budget and return where they are
/// known. A name without its budget gets the stored return at each of
/// `budgets` that has one, and says that the name does not tell which.
pub fn caption(clip_file: &Path, entries: &[Entry], budgets: &[String], results: &Path) -> String {
    use crate::text::html_escape as escape;
    match ClipRecord::load_beside(clip_file) {
        Ok(Some(r)) => {
            let set = OverrideSet::of(&r.overrides);
            let under = if set.is_empty() { String::new() } else { format!(" under <code>{}</code>", escape(&set.flags())) };
            return format!(
                "Agent <b>{}</b> on <b>{}</b> ({}), budget <code>{}</code>{under}: return <b>{:.0}</b> over the clip's {} steps (episode {})",
                escape(&r.agent_label),
                escape(&r.task_label),
                escape(&r.entry),
                escape(&r.budget),
                r.ret,
                r.steps,
                r.episode
            );
        }
        Ok(None) => {}
        Err(e) => return format!("{} (its record is not this clip's: {})", by_name(clip_file, entries, budgets, results), escape(&e.to_string())),
    }
    by_name(clip_file, entries, budgets, results)
}

/// The caption of a clip without a record: read from its name, the return
/// from its job's stored episode.
fn by_name(clip_file: &Path, entries: &[Entry], budgets: &[String], results: &Path) -> String {
    use crate::text::html_escape as escape;
    let stem = clip_file.file_stem().unwrap_or_default().to_string_lossy().to_string();
    let Some(clip) = parse(&stem, entries) else {
        return format!("<code>{}</code> (a name that says neither agent nor task)", escape(&stem));
    };
    let task = clip.entry.column(&clip.column).map_or(clip.column.clone(), |c| c.label.clone());
    let of = |ret: f64, steps: usize| format!("<b>{ret:.0}</b> over {steps} steps");
    let (budget, ret) = match &clip.budget {
        Some(b) => (
            format!("budget <code>{}</code>", escape(b)),
            match episode_return(&clip, b, results) {
                Ok((ret, steps)) => format!("return {} (episode {RENDER_EPISODE} of its job, as stored)", of(ret, steps)),
                Err(why) => format!("return not recorded: {}", escape(&why)),
            },
        ),
        None => {
            let known: Vec<String> = budgets
                .iter()
                .filter(|b| clip.entry.has_budget(b))
                .filter_map(|b| episode_return(&clip, b, results).ok().map(|(r, s)| format!("{} at <code>{}</code>", of(r, s), escape(b))))
                .collect();
            let ret = match known.is_empty() {
                true => "return not recorded: no stored episode of its job at the budgets shown".to_string(),
                false => format!("stored return of episode {RENDER_EPISODE}: {}", known.join(", ")),
            };
            ("budget not in the file name".to_string(), ret)
        }
    };
    format!("Agent <b>{}</b> on <b>{}</b> ({}), {budget}: {ret}", escape(&clip.row), escape(&task), escape(&clip.entry.id))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clip_name_gives_its_row_column_and_budget() {
        let entries = Entry::load_dir(&Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments")).unwrap();
        let clip = parse("ant_walk_forward_gt_cem_gaussian_medium", &entries).unwrap();
        assert_eq!((clip.entry.id.as_str(), clip.row.as_str(), clip.column.as_str(), clip.budget.as_deref()), ("table1", "gt_cem_gaussian", "ant_walk_forward", Some("medium")));
        let clip = parse("ant_gttp_gt_smc_pretrained", &entries).unwrap();
        assert_eq!((clip.entry.id.as_str(), clip.row.as_str(), clip.column.as_str(), clip.budget), ("table1", "gt_smc_pretrained", "ant_gttp", None));
        let clip = parse("table1_gaussian_op3_gttp", &entries).unwrap();
        assert_eq!((clip.row.as_str(), clip.column.as_str()), ("gaussian", "op3_gttp"));
        assert!(parse("holiday", &entries).is_none());
    }
}
