//! The layers of `src/` point one way: every `crate::` path of a file names a
//! module at or below its own in the order `src/lib.rs` states, and no two
//! files of a module import each other, directly or round a loop (a file
//! reaching its own parent module's re-exports is how Rust modules are
//! built, and is not counted).
//!
//! What it reads: `crate::…` and `super::…` paths outside `//` comments,
//! serde's path strings included, and the first segment of each item of a
//! `{…}` group. What it does not: paths without a prefix (a `mod.rs` naming
//! its own children), what a parent's re-export stands for, and `super::`
//! inside an inline `mod` block, which it reads as the file's.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The layer order of `src/lib.rs`'s `text` block: module → rank.
fn layer_order() -> BTreeMap<String, usize> {
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    let block: Vec<&str> = lib.lines().map(|l| l.trim_start_matches("//!").trim()).skip_while(|l| *l != "```text").skip(1).take_while(|l| *l != "```").collect();
    let names: Vec<&str> = block.iter().flat_map(|l| l.split_whitespace()).collect();
    assert!(!names.is_empty(), "src/lib.rs states no layer order (a ```text block of module names)");
    let mut rank = BTreeMap::new();
    for (i, n) in names.iter().enumerate() {
        assert!(rank.insert(n.to_string(), i).is_none(), "src/lib.rs names `{n}` twice in its layers");
    }
    rank
}

/// Every source file of the library as its module path (`runner::train`).
fn files() -> BTreeMap<String, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![src()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(src()).unwrap().to_string_lossy().to_string();
            if rel == "bin" || rel == "lib.rs" {
                continue;
            }
            if p.is_dir() {
                stack.push(p);
            } else if rel.ends_with(".rs") {
                let mut parts: Vec<&str> = rel.trim_end_matches(".rs").split('/').collect();
                if parts.last() == Some(&"mod") {
                    parts.pop();
                }
                out.insert(parts.join("::"), p);
            }
        }
    }
    out
}

/// The file's text without `//` comments (strings stay: serde's paths are real references).
fn code(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap().lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

/// The module paths `crate::a::b…` and `super::…` name in `text`, resolved
/// against `module` (whose parent `super` is), each as its path segments.
fn paths(module: &str, text: &str) -> Vec<Vec<String>> {
    let own: Vec<String> = module.split("::").map(String::from).collect();
    let mut out = vec![];
    for (i, _) in text.match_indices("crate::").chain(text.match_indices("super::")) {
        if i > 0 && text[..i].chars().next_back().is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        let rest = &text[i..];
        // Segments up to the first that does not continue the path (`x;`, `{a, b}`, `X(`).
        let mut tokens: Vec<&str> = vec![];
        for t in rest.split("::") {
            let ident = t.find(|c: char| !(c.is_alphanumeric() || c == '_')).map_or(t, |end| &t[..end]);
            if ident.is_empty() {
                break;
            }
            tokens.push(ident);
            if ident.len() < t.len() {
                break;
            }
        }
        let mut base: Vec<String> = if tokens[0] == "crate" { vec![] } else { own[..own.len() - 1].to_vec() };
        let mut k = 1;
        while k < tokens.len() && tokens[k] == "super" {
            base.pop();
            k += 1;
        }
        base.extend(tokens[k..].iter().map(|t| t.to_string()));
        // A group `prefix::{a::x, b}`: each item's first segment under the prefix.
        let after: usize = rest.split("::").take(tokens.len()).map(|t| t.len() + 2).sum();
        if let Some(group) = rest.get(after..).filter(|g| g.starts_with('{')) {
            let (mut depth, mut item, mut items) = (0, String::new(), vec![]);
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 1 => items.push(std::mem::take(&mut item)),
                    _ if depth >= 1 => item.push(c),
                    _ => {}
                }
                if depth == 0 {
                    break;
                }
            }
            items.push(item);
            for it in items {
                let first: String = it.trim().chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                if !first.is_empty() && first != "self" {
                    out.push([base.clone(), vec![first]].concat());
                }
            }
        }
        out.push(base);
    }
    out
}

#[test]
fn every_module_imports_only_the_layers_below_it() {
    let rank = layer_order();
    let files = files();
    let tops: BTreeSet<&str> = files.keys().map(|m| m.split("::").next().unwrap()).collect();
    let unranked: Vec<&&str> = tops.iter().filter(|t| !rank.contains_key(**t)).collect();
    assert!(unranked.is_empty(), "modules missing from src/lib.rs's layers: {unranked:?}");
    let unknown: Vec<&String> = rank.keys().filter(|n| !tops.contains(n.as_str())).collect();
    assert!(unknown.is_empty(), "src/lib.rs's layers name modules that do not exist: {unknown:?}");
    let mut upward = vec![];
    for (module, path) in &files {
        let top = module.split("::").next().unwrap();
        for p in paths(module, &code(path)) {
            let Some(target) = p.first().filter(|t| rank.contains_key(t.as_str())) else { continue };
            if rank[target] > rank[top] {
                upward.push(format!("{module} -> {}", p.join("::")));
            }
        }
    }
    upward.sort();
    upward.dedup();
    assert!(upward.is_empty(), "imports from a higher layer (src/lib.rs's order):\n{}", upward.join("\n"));
}

#[test]
fn no_files_of_a_module_import_each_other_round_a_loop() {
    let files = files();
    let mut edges: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for (module, path) in &files {
        for p in paths(module, &code(path)) {
            // The longest prefix that is a file of the library.
            let target = (1..=p.len()).rev().map(|n| p[..n].join("::")).find(|m| files.contains_key(m));
            let Some(target) = target else { continue };
            let (key, _) = files.get_key_value(&target).unwrap();
            if key != module && !module.starts_with(&format!("{key}::")) {
                edges.entry(module.as_str()).or_default().insert(key.as_str());
            }
        }
    }
    // A loop: a file that reaches itself again along the edges.
    let mut loops = vec![];
    for &start in edges.keys() {
        let (mut seen, mut stack) = (BTreeSet::new(), vec![(start, vec![start])]);
        while let Some((at, trail)) = stack.pop() {
            for &next in edges.get(at).into_iter().flatten() {
                if next == start {
                    loops.push(trail.join(" -> ") + " -> " + start);
                } else if seen.insert(next) {
                    stack.push((next, [trail.clone(), vec![next]].concat()));
                }
            }
        }
    }
    assert!(loops.is_empty(), "files that import each other round a loop:\n{}", loops.join("\n"));
}
