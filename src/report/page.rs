//! `make report`: one HTML page (`results/index.html`) of everything stored:
//! the claims with their verdicts and numbers, each entry's tables beside
//! the paper's numbers, its figures, the agent clips, and the run records
//! behind each budget (how many jobs ran, from which revisions, on which
//! hosts, when). Every link is relative to the page, so the folder can be
//! copied or served as it is.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::claims::{check_entries, claims_summary};
use super::status::progress;
use crate::catalogue::{Entry, EntryKind};
use crate::job::Job;
use crate::results::{RunRecord, Store};
use crate::Error;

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

/// What the page holds.
#[derive(Debug, Default)]
pub struct Page {
    pub sections: usize,
    pub images: Vec<PathBuf>,
    pub clips: Vec<PathBuf>,
}

/// A report's Markdown inside an entry's section: its headings two levels down.
fn nested(markdown: &str) -> String {
    markdown.lines().map(|l| if l.starts_with('#') { format!("##{l}") } else { l.to_string() }).collect::<Vec<_>>().join("\n")
}

fn html(markdown: &str) -> String {
    let mut out = String::new();
    let parser = pulldown_cmark::Parser::new_ext(markdown, pulldown_cmark::Options::ENABLE_TABLES);
    pulldown_cmark::html::push_html(&mut out, parser);
    out
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// `target` as a link from the page's folder.
fn link(page_dir: &Path, target: &Path) -> String {
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let rel = pathdiff::diff_paths(abs(target), abs(page_dir)).unwrap_or_else(|| target.to_path_buf());
    escape(&rel.to_string_lossy())
}

const STYLE: &str = "body{font-family:DejaVu Sans,Arial,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:13px}td,th{border:1px solid #ccc;padding:3px 6px;text-align:left}\
th{background:#f0f0f0}img,video{max-width:100%;border:1px solid #ddd;margin:.5em 0}h2{border-bottom:2px solid #ccc;margin-top:2em}\
.records{font-size:13px;color:#555}code{background:#f4f4f4}";

/// Writes the page; what it holds.
pub fn write(opts: &PageOptions) -> Result<Page, Error> {
    let page_dir = opts.out.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut page = Page::default();
    let mut body = String::new();
    let checked = check_entries(opts.entries, opts.budgets, opts.results)?;
    let rows: Vec<_> = checked.iter().flat_map(|c| c.results.iter().map(|(b, r)| (c.entry, b.clone(), r.clone()))).collect();
    let _ = write!(body, "<div id=\"claims\">{}</div>\n", html(&claims_summary(opts.budgets, &rows)));
    let mut shown: Vec<PathBuf> = vec![];
    for entry in opts.entries.iter().filter(|e| e.status().runnable()) {
        let section = entry_section(entry, opts, page_dir, &mut shown)?;
        if !section.is_empty() {
            page.sections += 1;
            let _ = write!(body, "<h2 id=\"{}\">{}: {}</h2>\n{section}", escape(&entry.id), escape(&entry.id), escape(&entry.title));
        }
    }
    let mut others: Vec<PathBuf> = files(opts.figures, &["png"]).into_iter().filter(|p| !shown.contains(p)).collect();
    others.sort();
    if !others.is_empty() {
        body += "<h2 id=\"figures\">Other figures</h2>\n";
        for p in &others {
            let _ = writeln!(body, "<p><img src=\"{}\" alt=\"{}\"></p>", link(page_dir, p), escape(&p.display().to_string()));
        }
    }
    shown.extend(others);
    let clips = files(&opts.figures.join("clips"), &["gif", "mp4"]);
    if !clips.is_empty() {
        body += "<h2 id=\"clips\">Agent clips</h2>\n";
        for c in &clips {
            let (src, name) = (link(page_dir, c), escape(&c.file_name().unwrap_or_default().to_string_lossy()));
            if c.extension().is_some_and(|e| e == "mp4") {
                let _ = writeln!(body, "<p>{name}<br><video controls loop src=\"{src}\"></video></p>");
            } else {
                let _ = writeln!(body, "<p>{name}<br><img src=\"{src}\" alt=\"{name}\"></p>");
            }
        }
    }
    page.images = shown;
    page.clips = clips;
    let mut contents = vec![("claims".to_string(), "Claims".to_string())];
    contents.extend(opts.entries.iter().filter(|e| body.contains(&format!("<h2 id=\"{}\">", escape(&e.id)))).map(|e| (e.id.clone(), e.id.clone())));
    contents.extend([("figures", "Other figures"), ("clips", "Agent clips")].into_iter().filter(|(id, _)| body.contains(&format!("<h2 id=\"{id}\">"))).map(|(a, b)| (a.to_string(), b.to_string())));
    let nav = contents.iter().map(|(id, name)| format!("<a href=\"#{}\">{}</a>", escape(id), escape(name))).collect::<Vec<_>>().join(" · ");
    let body = format!("<p>{nav}</p>\n{body}");
    let text = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>mbrl-amortize results</title><style>{STYLE}</style></head><body>\n\
         <h1>mbrl-amortize: results</h1>\n<p>Reproducing Byravan et al. (ICLR 2022). Budgets shown: {}. Page written {} by revision <code>{}</code>.</p>\n{body}</body></html>\n",
        escape(&opts.budgets.join(", ")),
        crate::results::run_record::now(),
        crate::build_info::GIT_REV
    );
    std::fs::create_dir_all(page_dir).map_err(|e| Error::Results(format!("{}: {e}", page_dir.display())))?;
    let tmp = opts.out.with_extension(format!("html.{}.tmp", std::process::id()));
    std::fs::write(&tmp, text).map_err(|e| Error::Results(format!("{}: {e}", tmp.display())))?;
    std::fs::rename(&tmp, opts.out).map_err(|e| Error::Results(format!("{}: {e}", opts.out.display())))?;
    Ok(page)
}

/// An entry's tables, figures and run records at every shown budget with results.
fn entry_section(entry: &Entry, opts: &PageOptions, page_dir: &Path, shown: &mut Vec<PathBuf>) -> Result<String, Error> {
    let store = Store::new(opts.results, entry.store_name());
    let mut out = String::new();
    for budget in opts.budgets.iter().filter(|b| entry.has_budget(b)) {
        let plan = entry.plan(budget)?;
        let cells = progress(&plan, &store)?;
        let (done, started) = cells.iter().fold((0, 0), |(d, s), (_, p)| (d + p.done, s + p.started));
        if done + started == 0 {
            continue;
        }
        let _ = writeln!(out, "<h3>Budget <code>{}</code></h3>", escape(budget));
        if entry.kind() == EntryKind::Table {
            out += &html(&nested(&super::table(&plan, &store)?.markdown));
        }
        out += &records_line(plan.jobs.len(), &job_ids(&plan), &store, page_dir);
    }
    if entry.kind() != EntryKind::Table && !out.is_empty() {
        let png = opts.figures.join(format!("{}.png", entry.id));
        if png.exists() {
            let _ = writeln!(out, "<p><img src=\"{}\" alt=\"{}\"></p>", link(page_dir, &png), escape(&entry.id));
            shown.push(png);
        }
        if let Ok(md) = std::fs::read_to_string(opts.figures.join(format!("{}.md", entry.id))) {
            out += &html(&nested(&md));
        }
    }
    Ok(out)
}

fn job_ids(plan: &crate::catalogue::Plan) -> Vec<String> {
    match &plan.jobs {
        crate::catalogue::Jobs::Evaluation(j) => j.iter().map(Job::id).collect(),
        crate::catalogue::Jobs::Training(j) => j.iter().map(Job::id).collect(),
    }
}

/// The run records behind a budget: how many of its jobs have one, from
/// which revisions and hosts, over what span of time.
fn records_line(jobs: usize, ids: &[String], store: &Store, page_dir: &Path) -> String {
    let records: Vec<RunRecord> = ids.iter().filter_map(|id| store.run_record(id).ok().flatten()).collect();
    if records.is_empty() {
        return format!("<p class=\"records\">Run records: none of the {jobs} jobs has one (results written before run records were kept).</p>\n");
    }
    let runs: Vec<_> = records.iter().flat_map(|r| &r.runs).collect();
    let mut revs: Vec<&str> = runs.iter().map(|r| r.build.git_rev.as_str()).collect();
    let mut hosts: Vec<&str> = runs.iter().map(|r| r.host.as_str()).collect();
    revs.sort();
    revs.dedup();
    hosts.sort();
    hosts.dedup();
    let first = runs.iter().map(|r| r.started.as_str()).min().unwrap_or_default();
    let last = runs.iter().map(|r| r.finished.as_str()).max().unwrap_or_default();
    format!(
        "<p class=\"records\">Run records (<a href=\"{}\">runs/</a>): {} of {jobs} jobs, {} runs, revisions {}, hosts {}, {first} to {last}.</p>\n",
        link(page_dir, &store.dir().join("runs")),
        records.len(),
        runs.len(),
        escape(&revs.join(", ")),
        escape(&hosts.join(", "))
    )
}

/// The files of `dir` with one of `extensions`, sorted.
fn files(dir: &Path, extensions: &[&str]) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| extensions.iter().any(|e| x == *e))).collect())
        .unwrap_or_default();
    out.sort();
    out
}
