//! The mutations of an entry's document: each picks a node by an
//! [`Index`] and changes it, and says which fields it changed.

use proptest::sample::Index;
use serde_yaml::{Mapping, Value};

use super::UNKNOWN;

/// One change to an entry's document, at a node an [`Index`] picks.
#[derive(Clone, Debug)]
pub enum Mutation {
    /// Removes a key of a mapping, or an item of a list.
    Drop(Index),
    /// Replaces a value by one of another type (string, number, list, mapping).
    Retype(Index, u8),
    /// Adds the key [`UNKNOWN`] to a mapping, with a value of one of four types.
    AddUnknown(Index, u8),
    /// Puts one of [`special`]'s numbers in a number's place.
    Number(Index, usize),
    /// Makes a list of scalars 100, 1,000 or 20,000 items long.
    Grow(Index, u8),
}

pub const SPECIAL_NUMBERS: usize = 13;

/// NaN, infinities, negatives, zeros and numbers past every sensible count.
fn special(i: usize) -> Value {
    match i {
        0 => Value::from(f64::NAN),
        1 => Value::from(f64::INFINITY),
        2 => Value::from(f64::NEG_INFINITY),
        3 => Value::from(-1),
        4 => Value::from(-1e9),
        5 => Value::from(0),
        6 => Value::from(0.0),
        7 => Value::from(1e300),
        8 => Value::from(u64::MAX),
        9 => Value::from(i64::MIN),
        10 => Value::from(1e18),
        11 => Value::from(1_000_000_000_000_000_000_i64),
        _ => Value::from(0.5),
    }
}

#[derive(Clone, Debug)]
enum Seg {
    Key(Value),
    Item(usize),
}

/// Every node under `v` (not `v` itself), parents before children.
fn nodes(v: &Value, at: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    let children: Vec<(Seg, &Value)> = match v {
        Value::Mapping(m) => m.iter().map(|(k, v)| (Seg::Key(k.clone()), v)).collect(),
        Value::Sequence(s) => s
            .iter()
            .enumerate()
            .map(|(i, v)| (Seg::Item(i), v))
            .collect(),
        Value::Tagged(t) => return nodes(&t.value, at, out),
        _ => vec![],
    };
    for (seg, child) in children {
        at.push(seg);
        out.push(at.clone());
        nodes(child, at, out);
        at.pop();
    }
}

fn get_mut<'a>(v: &'a mut Value, path: &[Seg]) -> &'a mut Value {
    path.iter().fold(v, |v, seg| match seg {
        Seg::Key(k) => v
            .as_mapping_mut()
            .and_then(|m| m.get_mut(k))
            .expect("a path from `nodes`"),
        Seg::Item(i) => &mut v.as_sequence_mut().expect("a path from `nodes`")[*i],
    })
}

/// The names an error about `path` may give: its last key and the key above it.
fn names(path: &[Seg]) -> Vec<String> {
    path.iter()
        .rev()
        .filter_map(|s| {
            if let Seg::Key(Value::String(k)) = s {
                Some(k.clone())
            } else {
                None
            }
        })
        .take(2)
        .collect()
}

/// Applies `muts` in turn; returns the names of the fields they changed.
pub fn mutate(doc: &mut Value, muts: &[Mutation]) -> Vec<String> {
    let mut changed = vec![];
    for m in muts {
        let mut all = vec![];
        nodes(doc, &mut vec![], &mut all);
        let pick = |i: &Index, keep: &dyn Fn(&Value) -> bool| -> Option<Vec<Seg>> {
            let fit: Vec<&Vec<Seg>> = all.iter().filter(|p| keep(get(doc, p))).collect();
            (!fit.is_empty()).then(|| fit[i.index(fit.len())].clone())
        };
        let Some(path) = (match m {
            Mutation::Drop(i) | Mutation::Retype(i, _) => pick(i, &|_| true),
            Mutation::AddUnknown(i, _) => pick(i, &|v| v.is_mapping()),
            Mutation::Number(i, _) => pick(i, &|v| v.is_number()).or_else(|| pick(i, &|_| true)),
            // Lists of scalars only: grown lists of grown lists make gigabytes of YAML.
            Mutation::Grow(i, _) => pick(i, &|v| {
                v.as_sequence()
                    .is_some_and(|s| s.iter().all(|x| !x.is_sequence() && !x.is_mapping()))
            }),
        }) else {
            continue;
        };
        changed.extend(names(&path));
        let (last, parent) = path.split_last().expect("not the root");
        match m {
            Mutation::Drop(_) => match (get_mut(doc, parent), last) {
                (Value::Mapping(map), Seg::Key(k)) => drop(map.remove(k)),
                (Value::Sequence(s), Seg::Item(i)) => drop(s.remove(*i)),
                _ => {}
            },
            Mutation::Retype(_, to) => {
                let node = get_mut(doc, &path);
                *node = retyped(node, *to);
            }
            Mutation::AddUnknown(_, v) => {
                let value = retyped(&Value::Null, *v);
                get_mut(doc, &path)
                    .as_mapping_mut()
                    .expect("picked a mapping")
                    .insert(UNKNOWN.into(), value);
                changed.push(UNKNOWN.into());
            }
            Mutation::Number(_, n) => *get_mut(doc, &path) = special(*n),
            Mutation::Grow(_, n) => {
                let node = get_mut(doc, &path);
                let first = node
                    .as_sequence()
                    .and_then(|s| s.first().cloned())
                    .unwrap_or(Value::from(1));
                let len = [100, 1_000, 20_000][*n as usize % 3];
                // Distinct numbers where the list holds numbers, so a sweep really grows.
                let items = (0..len).map(|k| {
                    if first.is_number() {
                        Value::from(k as u64 + 1)
                    } else {
                        first.clone()
                    }
                });
                *node = Value::Sequence(items.collect());
            }
        }
    }
    changed
}

fn get<'a>(v: &'a Value, path: &[Seg]) -> &'a Value {
    path.iter().fold(v, |v, seg| match seg {
        Seg::Key(k) => &v.as_mapping().expect("a path from `nodes`")[k],
        Seg::Item(i) => &v.as_sequence().expect("a path from `nodes`")[*i],
    })
}

/// `v` as a value of another type: a string, a number, a list or a mapping
/// (the next one along where `to` is `v`'s own type).
fn retyped(v: &Value, to: u8) -> Value {
    let own = match v {
        Value::String(_) => 0,
        Value::Number(_) => 1,
        Value::Sequence(_) => 2,
        Value::Mapping(_) => 3,
        _ => 4,
    };
    let to = if to % 4 == own { (to + 1) % 4 } else { to % 4 };
    match to {
        0 => Value::from("zz_text"),
        1 => Value::from(7),
        2 => Value::Sequence(vec![v.clone()]),
        _ => Value::Mapping(Mapping::from_iter([(Value::from(UNKNOWN), v.clone())])),
    }
}

/// Pieces of YAML, for text that gets further into the parser than noise.
pub const TOKENS: &[&str] = &[
    "entry: ",
    "title: ",
    "kind: ",
    "budgets:",
    "learning:",
    "columns:",
    "rows:",
    "sweep:",
    "panels_of: ",
    "\n",
    "  ",
    "- ",
    ": ",
    "{",
    "}",
    "[",
    "]",
    ", ",
    "&a ",
    "*a",
    "!!str ",
    "!!binary ",
    "<<: ",
    "? ",
    "|\n",
    ">\n",
    "'",
    "\"",
    "# ",
    "---\n",
    "...\n",
    "1e300",
    ".nan",
    "-1",
    "0",
    "18446744073709551615",
    "~",
    "null",
    "true",
    "x",
    "small",
    "episodes: ",
    "episode_length: ",
    "samples: ",
    "\t",
    "%YAML 1.2\n",
    "!custom ",
    "\u{feff}",
    "é",
    "\\u0000",
];
