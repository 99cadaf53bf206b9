//! Command-line overrides (`--set key=value`): set keys of a budget, or of a
//! learning series, in the entry's YAML before it is read, so an override is
//! checked exactly as the file is (an unknown key is refused with the valid
//! ones) and lands in the resolved jobs, and so in their ids.
//!
//! A key is a dotted path under the budget being run: `seeds`,
//! `learner.batch`, `planner.samples`, `sweep.samples`, `episodes`,
//! `per_column.ant_gttp.episode_length`. `series.<id>.<key>` sets a key of a
//! learning series' settings (`series.mpc_mpo.p_plan=0.2`). The value is
//! YAML: `64`, `0.5`, `[100, 250]`, `true`, `cpu`.

use std::fmt;
use std::str::FromStr;

use serde_yaml::{Mapping, Value};

use crate::text::known_names;

/// One `--set key=value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The key's dotted path, split.
    pub path: Vec<String>,
    pub value: Value,
    /// The text as given, for errors and run records.
    text: String,
}

impl FromStr for Override {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = |why: &str| format!("--set {s}: {why} (fix: --set key=value, e.g. --set learner.batch=64)");
        let (key, value) = s.split_once('=').ok_or_else(|| bad("no `=`"))?;
        let path: Vec<String> = key.trim().split('.').map(str::to_string).collect();
        if path.iter().any(|p| p.is_empty() || !p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')) {
            return Err(bad("the key is dotted names of letters, digits and `_`"));
        }
        let value: Value = serde_yaml::from_str(value.trim()).map_err(|e| bad(&format!("the value is not YAML: {e}")))?;
        if value.is_null() {
            return Err(bad("no value"));
        }
        let text = format!("{}={}", key.trim(), value_text(&value));
        Ok(Override { path, value, text })
    }
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// A value as one line of YAML (`[100, 250]`, `0.5`).
fn value_text(v: &Value) -> String {
    match v {
        Value::Sequence(items) => format!("[{}]", items.iter().map(value_text).collect::<Vec<_>>().join(", ")),
        other => serde_yaml::to_string(other).map(|s| s.trim().to_string()).unwrap_or_default(),
    }
}

/// The overrides as one argument list (`--set a=1 --set b=2`), for errors.
pub fn describe(overrides: &[Override]) -> String {
    overrides.iter().map(|o| format!("--set {o}")).collect::<Vec<_>>().join(" ")
}

/// Applies `overrides` to the entry document `doc` at each of `budgets`.
/// A document that draws another entry's runs (`panels_of`) holds no
/// budgets: its caller applies them to that entry's document.
pub fn apply(doc: &mut Value, budgets: &[String], overrides: &[Override]) -> Result<(), String> {
    if overrides.is_empty() {
        return Ok(());
    }
    refuse_overlaps(overrides)?;
    // `check --budget small,paper` tries each budget the entry has; an
    // override needs at least one of them.
    let present: Vec<&String> = budgets.iter().filter(|b| budget_names(doc).contains(b)).collect();
    let targets: Vec<&String> = if present.is_empty() { budgets.iter().take(1).collect() } else { present };
    if targets.is_empty() {
        return Err(format!("{}: name a budget to override (--budget)", describe(overrides)));
    }
    for o in overrides {
        for budget in &targets {
            apply_one(doc, budget, o).map_err(|e| format!("--set {o}: {e}"))?;
        }
    }
    Ok(())
}

/// Two overrides of one key, or of a key and a section holding it, would
/// make the plan depend on their order, where an override set is read in
/// any order (`results::override_sets`): refused.
fn refuse_overlaps(overrides: &[Override]) -> Result<(), String> {
    for (i, a) in overrides.iter().enumerate() {
        for b in &overrides[i + 1..] {
            let n = a.path.len().min(b.path.len());
            if a.path[..n] == b.path[..n] {
                let key = a.path[..n].join(".");
                return Err(format!("`{key}` is set twice, by --set {a} and --set {b}: an override set is read in any order (fix: give `{key}` once, as the value you mean)"));
            }
        }
    }
    Ok(())
}

/// The budgets a document holds (a table's, or a learning entry's).
fn budget_names(doc: &Value) -> Vec<String> {
    let budgets = doc.get("learning").and_then(|l| l.get("budgets")).or_else(|| doc.get("budgets"));
    budgets.and_then(Value::as_mapping).map_or(vec![], |m| m.keys().filter_map(|k| k.as_str().map(str::to_string)).collect())
}

fn apply_one(doc: &mut Value, budget: &str, o: &Override) -> Result<(), String> {
    let learning = doc.get("learning").is_some();
    if o.path[0] == "series" {
        if !learning {
            return Err("`series.` keys set a learning entry's series, and this entry has none".into());
        }
        return set_series(doc, &o.path[1..], &o.value);
    }
    let budgets = if learning { doc.get_mut("learning").and_then(|l| l.get_mut("budgets")) } else { doc.get_mut("budgets") };
    let budgets = budgets.and_then(Value::as_mapping_mut).ok_or("the entry has no budgets")?;
    let mut names: Vec<String> = budgets.keys().filter_map(|k| k.as_str().map(str::to_string)).collect();
    names.sort();
    let root = budgets.get_mut(budget).ok_or_else(|| format!("no budget `{budget}` {}", known_names(budget, "budgets", &names)))?;
    set_path(root, &o.path, o.value.clone())
}

/// `series.<id>.<key…>`: a key of that series' `settings`.
fn set_series(doc: &mut Value, path: &[String], value: &Value) -> Result<(), String> {
    let [id, key @ ..] = path else { return Err("name the series and its key (series.<id>.<key>)".into()) };
    if key.is_empty() {
        return Err(format!("name a key of series `{id}`'s settings (series.{id}.<key>, e.g. series.{id}.p_plan)"));
    }
    let series = doc.get_mut("learning").and_then(|l| l.get_mut("series")).and_then(Value::as_sequence_mut).ok_or("the entry lists no series")?;
    let ids: Vec<String> = series.iter().filter_map(|s| s.get("id").and_then(Value::as_str).map(str::to_string)).collect();
    let item = series.iter_mut().find(|s| s.get("id").and_then(Value::as_str) == Some(id)).ok_or_else(|| format!("no series `{id}` {}", known_names(id, "series", &ids)))?;
    let item = item.as_mapping_mut().ok_or("a series is not a mapping")?;
    let settings = item.entry(Value::from("settings")).or_insert_with(|| Value::Mapping(Mapping::new()));
    set_path(settings, key, value.clone())
}

/// Sets `path` under `root`, making the sections on the way that are absent.
fn set_path(root: &mut Value, path: &[String], value: Value) -> Result<(), String> {
    let mut at = root;
    for (k, name) in path.iter().enumerate() {
        let here = path[..k].join(".");
        let map = match at {
            Value::Null => {
                *at = Value::Mapping(Mapping::new());
                at.as_mapping_mut().expect("just made")
            }
            Value::Mapping(m) => m,
            other => return Err(format!("`{here}` is {}, not a section with keys", kind(other))),
        };
        if k + 1 == path.len() {
            map.insert(Value::from(name.as_str()), value);
            return Ok(());
        }
        at = map.entry(Value::from(name.as_str())).or_insert(Value::Null);
    }
    unreachable!("a key has at least one name")
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Sequence(_) => "a list",
        _ => "a value",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc(text: &str) -> Value {
        serde_yaml::from_str(text).unwrap()
    }

    #[test]
    fn a_key_lands_under_the_budget_and_makes_missing_sections() {
        let mut d = doc("learning: {budgets: {small: {seeds: 2}}, series: [{id: mpo, settings: {p_plan: 0}}]}");
        let set = |s: &str| s.parse::<Override>().unwrap();
        apply(&mut d, &["small".into()], &[set("seeds=3"), set("learner.batch=64"), set("series.mpo.p_plan=0.5")]).unwrap();
        let b = &d["learning"]["budgets"]["small"];
        assert_eq!(b["seeds"], Value::from(3));
        assert_eq!(b["learner"]["batch"], Value::from(64));
        assert_eq!(d["learning"]["series"][0]["settings"]["p_plan"], Value::from(0.5));
    }

    #[test]
    fn unknown_budgets_series_and_malformed_keys_are_refused_with_the_valid_names() {
        let mut d = doc("budgets: {small: {episodes: 2, sweep: {samples: [100]}}, paper: {episodes: 100}}");
        let e = apply(&mut d, &["medium".into()], &["episodes=1".parse().unwrap()]).unwrap_err();
        assert!(e.contains("no budget `medium`") && e.contains("paper, small"), "{e}");
        let e = apply(&mut d, &["small".into()], &["sweep.samples.x=1".parse().unwrap()]).unwrap_err();
        assert!(e.contains("`sweep.samples` is a list"), "{e}");
        let e = apply(&mut d, &["small".into()], &["series.mpo.p_plan=1".parse().unwrap()]).unwrap_err();
        assert!(e.contains("has none"), "{e}");
        assert!("episodes".parse::<Override>().unwrap_err().contains("no `=`"));
        assert!("a..b=1".parse::<Override>().is_err());
        assert!("a=".parse::<Override>().unwrap_err().contains("no value"));
        assert_eq!("sweep.samples=[100,250]".parse::<Override>().unwrap().to_string(), "sweep.samples=[100, 250]");
    }

    #[test]
    fn a_key_set_twice_or_under_a_section_also_set_is_refused() {
        let mut d = doc("budgets: {small: {episodes: 2, sweep: {samples: [100]}}}");
        let twice = ["episodes=1".parse().unwrap(), "episodes=2".parse().unwrap()];
        assert!(apply(&mut d, &["small".into()], &twice).unwrap_err().contains("is set twice"));
        let nested = ["sweep={samples: [250]}".parse().unwrap(), "sweep.samples=[100]".parse().unwrap()];
        assert!(apply(&mut d, &["small".into()], &nested).unwrap_err().contains("is set twice"));
        let apart = ["sweep.samples=[250]".parse().unwrap(), "episodes=1".parse().unwrap()];
        assert!(apply(&mut d, &["small".into()], &apart).is_ok());
    }
}
