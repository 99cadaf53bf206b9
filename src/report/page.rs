//! `make report`: one HTML page (`results/index.html`) of everything stored,
//! in the manner of criterion's reports: a coloured count of the claims'
//! verdicts first, then each entry's section: per budget with results, a
//! table's chart of ours against the paper's and the table (its best
//! settings folded away), or a figure drawn from the results; then every
//! other figure and the agent clips, captioned; the run records behind each
//! budget. Every image the page shows is copied (or drawn) into `report/`
//! beside it and every link is relative and inside the page's folder, so
//! the results folder can be zipped and opened elsewhere.

use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

use super::claims::check_entries;
use super::output::{Png, Reports};
use super::status::progress;
use super::{best_cells, page_chart, page_claims, page_clips};
use crate::catalogue::{Budget, Entry, Jobs, Override, Plan};
use crate::job::Job;
use crate::results::{OverrideSet, RunRecord, Store};
use crate::text::html_escape as escape;
use crate::Error;

/// The folder beside the page that holds every image it shows.
pub const ASSETS: &str = "report";

/// What the page shows and where it goes.
pub struct PageOptions<'a> {
    pub entries: &'a [Entry],
    pub results: &'a Path,
    pub figures: &'a Path,
    /// The budgets shown, where an entry has results at them; claims are
    /// decided at the first of them that decides each.
    pub budgets: &'a [String],
    pub out: &'a Path,
}

/// What the page holds: the images and clips it shows, inside its folder.
#[derive(Debug, Default)]
pub struct Page {
    pub sections: usize,
    pub images: Vec<PathBuf>,
    pub clips: Vec<PathBuf>,
}

/// Where the page writes and what it has put there.
struct Writer<'a> {
    opts: &'a PageOptions<'a>,
    page_dir: PathBuf,
    page: Page,
    /// Entries whose figure the page drew itself (their copies in `figures/` are not shown again).
    drawn: Vec<String>,
}

fn html(markdown: &str) -> String {
    let mut out = String::new();
    let parser = pulldown_cmark::Parser::new_ext(markdown, pulldown_cmark::Options::ENABLE_TABLES);
    pulldown_cmark::html::push_html(&mut out, parser);
    out
}

/// A rendered report's Markdown under an entry's budget heading: without
/// its own title (the section's heading says it), headings two levels down.
fn nested(markdown: &str) -> String {
    let body = match markdown.strip_prefix("# ") {
        Some(rest) => rest.split_once('\n').map_or("", |(_, b)| b),
        None => markdown,
    };
    body.lines().map(|l| if l.starts_with('#') { format!("##{l}") } else { l.to_string() }).collect::<Vec<_>>().join("\n")
}

/// `target` relative to the page's folder, if it lies inside it.
fn inside(page_dir: &Path, target: &Path) -> Option<String> {
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let rel = pathdiff::diff_paths(abs(target), abs(page_dir))?;
    let within = !rel.as_os_str().is_empty() && rel.components().all(|c| matches!(c, Component::Normal(_)));
    within.then(|| escape(&rel.to_string_lossy().replace('\\', "/")))
}

const STYLE: &str = "body{font-family:DejaVu Sans,Arial,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:13px}td,th{border:1px solid #ccc;padding:3px 6px;text-align:left;vertical-align:top}\
th{background:#f0f0f0}img,video{max-width:100%;border:1px solid #ddd;margin:.5em 0}h2{border-bottom:2px solid #ccc;margin-top:2em}\
table.claims td:last-child{font-size:12px;color:#333}figure{margin:1em 0}figcaption{font-size:13px;color:#444}details{margin:.5em 0}summary{cursor:pointer;color:#1565c0}\
.records,.note{font-size:13px;color:#555}code{background:#f4f4f4}nav a{margin-right:.3em}.clips{display:flex;flex-wrap:wrap;gap:16px}\
.clips figure{max-width:400px}";

/// Writes the page; what it holds.
pub fn write(opts: &PageOptions) -> Result<Page, Error> {
    let page_dir = opts.out.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf();
    let mut w = Writer { opts, page_dir, page: Page::default(), drawn: vec![] };
    let checked = check_entries(opts.entries, opts.budgets, opts.results)?;
    let claims = page_claims::shown_claims(&checked, opts.budgets, opts.results)?;
    let mut body = page_claims::section(&claims, opts.budgets);
    let mut contents = vec![("claims".to_string(), "Claims".to_string())];
    for entry in opts.entries.iter().filter(|e| e.status().runnable()) {
        let section = w.entry_section(entry)?;
        if !section.is_empty() {
            w.page.sections += 1;
            contents.push((entry.id.clone(), entry.id.clone()));
            let _ = write!(body, "<section id=\"{}\"><h2>{}: {}</h2>\n{section}</section>\n", escape(&entry.id), escape(&entry.id), escape(&entry.title));
        }
    }
    for (id, name, section) in [("figures", "Other figures", w.other_figures()?), ("clips", "Agent clips", w.clips()?)] {
        if !section.is_empty() {
            contents.push((id.to_string(), name.to_string()));
            let _ = write!(body, "<section id=\"{id}\"><h2>{name}</h2>\n{section}</section>\n");
        }
    }
    let nav = contents.iter().map(|(id, name)| format!("<a href=\"#{}\">{}</a>", escape(id), escape(name))).collect::<Vec<_>>().join(" · ");
    let text = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>mbrl-amortize results</title><style>{STYLE}{}</style></head><body>\n\
         <h1>mbrl-amortize: results</h1>\n<p>Reproducing Byravan et al. (ICLR 2022). Budgets shown: {}. Page written {} by revision <code>{}</code>.</p>\n<nav>{nav}</nav>\n{body}</body></html>\n",
        page_claims::STYLE,
        escape(&opts.budgets.join(", ")),
        crate::results::run_record::now(),
        crate::build_info::GIT_REV
    );
    let io = |p: &Path, e: std::io::Error| Error::Results(format!("{}: {e}", p.display()));
    std::fs::create_dir_all(&w.page_dir).map_err(|e| io(&w.page_dir, e))?;
    let tmp = opts.out.with_extension(format!("html.{}.tmp", std::process::id()));
    std::fs::write(&tmp, text).map_err(|e| io(&tmp, e))?;
    std::fs::rename(&tmp, opts.out).map_err(|e| io(opts.out, e))?;
    Ok(w.page)
}

impl Writer<'_> {
    fn assets(&self) -> PathBuf {
        self.page_dir.join(ASSETS)
    }

    /// `<img>` of a file the page put in its assets folder.
    fn img(&mut self, path: PathBuf, alt: &str) -> String {
        let src = inside(&self.page_dir, &path).unwrap_or_default();
        self.page.images.push(path);
        format!("<img src=\"{src}\" alt=\"{}\">", escape(alt))
    }

    /// Copies `file` into the assets folder's `sub` folder; the copy.
    fn copy(&self, file: &Path, sub: &str) -> Result<PathBuf, Error> {
        let dir = self.assets().join(sub);
        std::fs::create_dir_all(&dir).map_err(|e| Error::Results(format!("{}: {e}", dir.display())))?;
        let to = dir.join(file.file_name().unwrap_or_default());
        std::fs::copy(file, &to).map_err(|e| Error::Results(format!("copying {} to {}: {e}", file.display(), to.display())))?;
        Ok(to)
    }

    /// An entry's charts, tables, figures and run records at every shown budget with results.
    fn entry_section(&mut self, entry: &Entry) -> Result<String, Error> {
        let store = Store::new(self.opts.results, entry.store_name());
        let mut out = String::new();
        for budget in self.opts.budgets.iter().filter(|b| entry.has_budget(b)) {
            let sets = store.override_sets(&entry.id, budget)?;
            let plain = self.budget_part(entry, budget, &store)?;
            if plain.is_none() && sets.is_empty() {
                continue;
            }
            let _ = writeln!(out, "<h3>Budget <code>{}</code></h3>", escape(budget));
            out += &plain.unwrap_or_else(|| note("nothing stored without overrides"));
            // Each override set is a run of its own, shown under the plain one.
            for set in sets {
                let _ = writeln!(out, "<h4>Under <code>{}</code> ({})</h4>", escape(&set.flags()), set.jobs_text());
                let overridden = set.overrides.iter().map(|o| o.parse()).collect::<Result<Vec<Override>, String>>().map_err(Error::Results).and_then(|o| Entry::load_with(&entry.source, std::slice::from_ref(budget), &o));
                out += &match overridden {
                    Ok(e) => self.budget_part(&e, budget, &store)?.unwrap_or_else(|| note("nothing stored under these overrides")),
                    Err(e) => note(&format!("these overrides no longer read against the catalogue: {e}")),
                };
            }
        }
        Ok(out)
    }

    /// `entry` at `budget` (read with its overrides), or none when nothing of it is stored.
    fn budget_part(&mut self, entry: &Entry, budget: &str, store: &Store) -> Result<Option<String>, Error> {
        let plan = entry.plan(budget)?;
        let cells = progress(&plan, store)?;
        if cells.iter().all(|(_, p)| p.done + p.started == 0) {
            return Ok(None);
        }
        let mut out = match &plan.jobs {
            Jobs::Evaluation(jobs) if entry.kind() == crate::catalogue::EntryKind::Table => self.table_part(&plan, jobs, store)?,
            _ => self.figure_part(&plan, store),
        };
        out += &self.records_line(plan.jobs.len(), &job_ids(&plan), store);
        Ok(Some(out))
    }

    /// A table at one budget: its chart, the table, its best settings folded away.
    fn table_part(&mut self, plan: &Plan, jobs: &[crate::job::EvalSpec], store: &Store) -> Result<String, Error> {
        let (entry, budget) = (plan.entry, plan.budget.name());
        let Budget::Evaluation(b) = plan.budget else {
            return Err(Error::Results(format!("{}: a table's plan without an evaluation budget", entry.id)));
        };
        let records = store.load_episodes(jobs)?;
        let table = super::table::render(plan, &records, &store.failures(jobs))?;
        let (main, best) = table.markdown.split_once("\n## Best settings\n").unwrap_or((&table.markdown, ""));
        let mut out = String::new();
        match page_chart::figure(page_chart::panels(entry, b.spec, &best_cells(&records))) {
            Ok(Some(chart)) => {
                let name = OverrideSet::of(&entry.overrides).file_stem(&format!("{}_{budget}", entry.id));
                match Reports::new(vec![Box::new(Png(self.assets()))]).figure(&name, &chart) {
                    Ok(files) => {
                        let alt = format!("{} at budget {budget}: our best cell of each row against the paper's, per column, ±1 s.e.", entry.id);
                        let img = self.img(files[0].clone(), &alt);
                        let _ = writeln!(out, "<figure>{img}<figcaption>Ours (filled) against the paper's (hollow), ±1 standard error; the paper's returns scaled to this budget's episode length where the two differ.</figcaption></figure>");
                    }
                    Err(e) => out += &note(&format!("chart not drawn: {e}")),
                }
            }
            Ok(None) => out += &note("no complete cell to chart yet"),
            Err(e) => out += &note(&format!("chart not drawn: {e}")),
        }
        out += &html(&nested(main));
        if !best.is_empty() {
            let n = best.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| Row ")).count();
            let _ = writeln!(out, "<details><summary>Best settings ({n} cells)</summary>\n{}</details>", html(best));
        }
        out += &html(&super::revisions_note(&super::episode_revisions(&records)));
        Ok(out)
    }

    /// A figure or learning entry at one budget, drawn from its results
    /// into the assets folder, its numbers folded away.
    fn figure_part(&mut self, plan: &Plan, store: &Store) -> String {
        let (entry, budget) = (plan.entry, plan.budget.name());
        let figure = match super::figure(plan, store) {
            Ok(f) => f,
            Err(e) => return note(&format!("no figure at this budget: {e}")),
        };
        let mut out = String::new();
        let name = OverrideSet::of(&entry.overrides).file_stem(&format!("{}_{budget}", entry.id));
        match Reports::new(vec![Box::new(Png(self.assets()))]).figure(&name, &figure) {
            Ok(files) => {
                self.drawn.push(entry.id.clone());
                let img = self.img(files[0].clone(), &format!("{} at budget {budget}: {}", entry.id, entry.title));
                let _ = writeln!(out, "<figure>{img}</figure>");
            }
            Err(e) => out += &note(&format!("figure not drawn: {e}")),
        }
        let numbers = nested(&figure.markdown);
        let (intro, rest) = numbers.split_once("\n|").map_or((numbers.as_str(), String::new()), |(a, b)| (a, format!("|{b}")));
        out += &html(intro);
        if !rest.is_empty() {
            let _ = writeln!(out, "<details><summary>The numbers behind the figure</summary>\n{}</details>", html(&rest));
        }
        out
    }

    /// Every PNG of the figures folder that no entry section drew, copied
    /// beside the page. An entry's own figure (`<id>.png`, or `<id>@<set>.png`
    /// under overrides) is left out once the page drew that entry from its
    /// results: the file does not say which budget it was drawn at, and the
    /// page's own drawing shows each budget it has.
    fn other_figures(&mut self) -> Result<String, Error> {
        let drawn = |p: &Path| {
            let stem = p.file_stem().unwrap_or_default().to_string_lossy();
            let entry_part = stem.split_once('@').map_or(&*stem, |(id, _)| id);
            self.drawn.iter().any(|id| entry_part == id.as_str() || self.opts.budgets.iter().any(|b| entry_part == format!("{id}_{b}")))
        };
        let others: Vec<PathBuf> = files(self.opts.figures, &["png"]).into_iter().filter(|p| !drawn(p)).collect();
        let mut out = String::new();
        for p in others {
            let stem = p.file_stem().unwrap_or_default().to_string_lossy().to_string();
            let copy = self.copy(&p, "figures")?;
            let img = self.img(copy, &format!("figure {stem}"));
            let _ = writeln!(out, "<figure>{img}<figcaption><code>{}</code></figcaption></figure>", escape(&stem));
        }
        Ok(out)
    }

    /// Every clip of `figures/clips/`, copied beside the page and captioned.
    fn clips(&mut self) -> Result<String, Error> {
        let clips = files(&self.opts.figures.join("clips"), &["gif", "mp4"]);
        if clips.is_empty() {
            return Ok(String::new());
        }
        let mut out = "<p class=\"note\">Each clip plays an episode of its agent's job (its first seconds, where the clip is shorter); the return is what the agent earned over the clip, from the record beside it, or for a clip without one the stored return of its episode 0.</p>\n<div class=\"clips\">\n".to_string();
        for c in clips {
            let stem = c.file_stem().unwrap_or_default().to_string_lossy().to_string();
            let caption = page_clips::caption(&c, self.opts.entries, self.opts.budgets, self.opts.results);
            let copy = self.copy(&c, "clips")?;
            let src = inside(&self.page_dir, &copy).unwrap_or_default();
            let alt = escape(&format!("clip {stem}"));
            let media = match c.extension().is_some_and(|e| e == "mp4") {
                true => format!("<video controls loop src=\"{src}\" title=\"{alt}\"></video>"),
                false => format!("<img src=\"{src}\" alt=\"{alt}\">"),
            };
            let _ = writeln!(out, "<figure>{media}<figcaption>{caption}</figcaption></figure>");
            self.page.clips.push(copy);
        }
        Ok(out + "</div>\n")
    }

    /// The run records behind a budget: how many of its jobs have one, from
    /// which revisions and hosts, over what span of time.
    fn records_line(&self, jobs: usize, ids: &[String], store: &Store) -> String {
        let records: Vec<RunRecord> = ids.iter().filter_map(|id| store.run_record(id).ok().flatten()).collect();
        if records.is_empty() {
            return format!("<p class=\"records\">Run records: none of the {jobs} jobs has one (results written before run records were kept).</p>\n");
        }
        let runs: Vec<_> = records.iter().flat_map(|r| &r.runs).collect();
        let sorted = |mut v: Vec<&str>| {
            v.sort();
            v.dedup();
            escape(&v.join(", "))
        };
        let (revs, hosts) = (sorted(runs.iter().map(|r| r.build.git_rev.as_str()).collect()), sorted(runs.iter().map(|r| r.host.as_str()).collect()));
        let first = runs.iter().map(|r| r.started.as_str()).min().unwrap_or_default();
        let last = runs.iter().map(|r| r.finished.as_str()).max().unwrap_or_default();
        // A results folder outside the page's gets no link (it would not travel with the page).
        let folder = match inside(&self.page_dir, &store.runs_dir()) {
            Some(href) => format!(" (<a href=\"{href}\">runs/</a>)"),
            None => String::new(),
        };
        format!(
            "<p class=\"records\">Run records{folder}: {} of {jobs} jobs, {} runs, revisions {revs}, hosts {hosts}, {first} to {last}.</p>\n",
            records.len(),
            runs.len()
        )
    }
}

fn note(text: &str) -> String {
    format!("<p class=\"note\">{}</p>\n", escape(text))
}

fn job_ids(plan: &Plan) -> Vec<String> {
    match &plan.jobs {
        Jobs::Evaluation(j) => j.iter().map(Job::id).collect(),
        Jobs::Training(j) => j.iter().map(Job::id).collect(),
    }
}

/// The files of `dir` with one of `extensions`, sorted.
fn files(dir: &Path, extensions: &[&str]) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| extensions.iter().any(|e| x == *e))).collect())
        .unwrap_or_default();
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_link_is_relative_and_inside_the_page_folder_or_none() {
        let dir = Path::new("/tmp/x/results");
        assert_eq!(inside(dir, &dir.join("report/a b.png")).as_deref(), Some("report/a b.png"));
        assert_eq!(inside(dir, Path::new("/tmp/x/figures/a.png")), None, "outside the folder");
        assert_eq!(inside(dir, dir), None, "the folder itself is no file");
    }

    #[test]
    fn a_nested_report_loses_its_title_and_its_headings_go_down() {
        assert_eq!(nested("# t — title\n\nBudget.\n## Failed jobs\nx"), "\nBudget.\n#### Failed jobs\nx");
        assert_eq!(nested("no title\n# h"), "no title\n### h");
    }
}
