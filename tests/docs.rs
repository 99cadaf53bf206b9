//! The documentation: the README stays short, every relative Markdown link
//! in README.md, CHANGELOG.md and docs/*.md points at a file or folder that
//! exists, and the README shows `make test` as a command in a code block
//! (CI reads the test command from there). Standard library only.

use std::fs;
use std::path::{Path, PathBuf};

const README_MAX_LINES: usize = 200;
/// Five minutes of reading at about 230 words a minute.
const README_MAX_WORDS: usize = 1150;
/// The opening paragraph says what the harness is in at most this many sentences.
const README_OPENING_SENTENCES: usize = 2;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// README.md, CHANGELOG.md and every docs/*.md, in a fixed order.
fn documents() -> Vec<PathBuf> {
    let root = root();
    let mut docs: Vec<PathBuf> = Vec::new();
    let dir = root.join("docs");
    let entries = fs::read_dir(&dir).unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()));
    for entry in entries {
        let path = entry.unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display())).path();
        if path.is_file() && path.extension().map_or(false, |ext| ext == "md") {
            docs.push(path);
        }
    }
    docs.sort();
    let mut all = vec![root.join("README.md"), root.join("CHANGELOG.md")];
    all.extend(docs);
    all
}

/// The path of `path` relative to the repository root, for messages.
fn shown(path: &Path) -> String {
    let root = root();
    path.strip_prefix(&root).unwrap_or(path).display().to_string()
}

/// Whether a line opens or closes a fenced code block.
fn is_fence(line: &str) -> bool {
    let trimmed = line.trim_start();
    trimmed.starts_with("```") || trimmed.starts_with("~~~")
}

/// The line with its inline code spans (`...`) removed, so that text quoted
/// as code is never read as a link.
fn without_code_spans(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut in_code = false;
    for c in line.chars() {
        if c == '`' {
            in_code = !in_code;
            continue;
        }
        if !in_code {
            out.push(c);
        }
    }
    out
}

/// The targets of the Markdown links `[text](target)` and images
/// `![alt](target)` of a document, outside code blocks and code spans, with
/// the line each is on (1-based). A target is what stands between `](` and
/// the closing `)`, up to a title (`"..."`) if any; `<target>` is unwrapped.
fn link_targets(text: &str) -> Vec<(usize, String)> {
    let mut targets = Vec::new();
    let mut in_fence = false;
    for (index, line) in text.lines().enumerate() {
        if is_fence(line) {
            in_fence = !in_fence;
            continue;
        }
        if in_fence {
            continue;
        }
        let line = without_code_spans(line);
        let mut rest = line.as_str();
        while let Some(start) = rest.find("](") {
            let after = &rest[start + 2..];
            let Some(end) = after.find(')') else { break };
            let inside = after[..end].trim();
            let target = inside
                .strip_prefix('<')
                .and_then(|t| t.split('>').next())
                .unwrap_or_else(|| inside.split_whitespace().next().unwrap_or(""));
            if !target.is_empty() {
                targets.push((index + 1, target.to_string()));
            }
            rest = &after[end + 1..];
        }
    }
    targets
}

/// The part of a link target that names a file in the repository, or None
/// for links that name none (web addresses, mail, anchors in the same page).
fn local_path(target: &str) -> Option<&str> {
    let lower = target.to_ascii_lowercase();
    if lower.starts_with("http://") || lower.starts_with("https://") || lower.starts_with("mailto:") {
        return None;
    }
    if target.starts_with('#') {
        return None;
    }
    let path = target.split('#').next().unwrap_or(target);
    let path = path.split('?').next().unwrap_or(path);
    if path.is_empty() {
        None
    } else {
        Some(path)
    }
}

#[test]
fn readme_is_short() {
    let path = root().join("README.md");
    let lines = read(&path).lines().count();
    assert!(
        lines <= README_MAX_LINES,
        "README.md has {lines} lines, more than {README_MAX_LINES}: move the detail into docs/ and link to it"
    );
}

#[test]
fn readme_reads_in_five_minutes_and_opens_with_what_it_is() {
    let text = read(&root().join("README.md"));
    let words = text.split_whitespace().count();
    assert!(words <= README_MAX_WORDS, "README.md has {words} words, more than {README_MAX_WORDS} (five minutes' reading): move the detail into docs/");
    let opening = text.lines().skip_while(|l| l.starts_with('#') || l.trim().is_empty()).take_while(|l| !l.trim().is_empty()).collect::<Vec<_>>().join(" ");
    let sentences = opening.matches(". ").count() + usize::from(opening.trim_end().ends_with('.'));
    assert!(
        (1..=README_OPENING_SENTENCES).contains(&sentences),
        "README.md's opening paragraph has {sentences} sentences, not 1-{README_OPENING_SENTENCES}: {opening}"
    );
    assert!(text.contains("make install"), "README.md does not say how to put `mbrl` on the PATH (`make install`)");
}

#[test]
fn every_relative_link_resolves() {
    let root = root();
    let mut missing: Vec<String> = Vec::new();
    let mut checked = 0usize;
    for doc in documents() {
        let text = read(&doc);
        let folder = doc.parent().unwrap_or(root.as_path()).to_path_buf();
        for (line, target) in link_targets(&text) {
            let Some(path) = local_path(&target) else { continue };
            checked += 1;
            let relative = Path::new(path);
            let from_root = root.join(relative.strip_prefix("/").unwrap_or(relative));
            let from_folder = folder.join(relative);
            if !from_root.exists() && !from_folder.exists() {
                missing.push(format!(
                    "{}:{line}: link target `{target}` names `{path}`, which exists neither at {} nor at {}",
                    shown(&doc),
                    shown(&from_root),
                    shown(&from_folder),
                ));
            }
        }
    }
    assert!(checked > 0, "no relative Markdown link found in README.md, CHANGELOG.md or docs/*.md: is the link reader broken?");
    assert!(missing.is_empty(), "{} broken relative link(s):\n{}", missing.len(), missing.join("\n"));
}

#[test]
fn readme_shows_make_test_in_a_code_block() {
    let path = root().join("README.md");
    let text = read(&path);
    let mut in_fence = false;
    let mut found = false;
    for line in text.lines() {
        if is_fence(line) {
            in_fence = !in_fence;
            continue;
        }
        if in_fence && (line == "make test" || line.starts_with("make test ") || line.starts_with("make test\t")) {
            found = true;
            break;
        }
    }
    assert!(
        found,
        "README.md has no line starting with `make test` inside a fenced code block (CI reads the test command from there)"
    );
}

#[test]
fn link_reader_reads_links_and_skips_code() {
    let text = "See [a](docs/a.md#part) and ![b](<figures/b c.png>) and [c](https://x.org).\n\
                `[not](a link)` [d](#anchor) [e](docs/e.md \"title\")\n\
                ```\n[f](in/a/block.md)\n```\n";
    let targets: Vec<String> = link_targets(text).into_iter().map(|(_, t)| t).collect();
    assert_eq!(targets, vec!["docs/a.md#part", "figures/b c.png", "https://x.org", "#anchor", "docs/e.md"]);
    let local: Vec<&str> = targets.iter().filter_map(|t| local_path(t)).collect();
    assert_eq!(local, vec!["docs/a.md", "figures/b c.png", "docs/e.md"]);
}
