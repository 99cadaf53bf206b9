//! serde's errors in a catalogue reader's words. serde names the Rust type
//! it wanted (`expected u64`, `expected usize`, `expected a sequence`) and
//! lists every valid key without a guess; a reader of the YAML file wants
//! what to write there (`a whole number ≥ 0`, `a list`) and the key or
//! value it probably meant.

use crate::text::closest;

/// A YAML value read as `T`, an error in plain words and with the path of
/// the field it is about: a `Value` keeps no path of its own, as a file's
/// text does, and without one a bad value would be named by its type alone.
pub fn from_value<T: serde::de::DeserializeOwned>(value: serde_yaml::Value) -> Result<T, String> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let at = e.path().to_string();
        let msg = if at == "." { e.into_inner().to_string() } else { format!("{at}: {}", e.into_inner()) };
        plain(&msg)
    })
}

/// `msg` (a serde error, possibly behind a field path and before a
/// position) with its types in plain words and a fix, and with a "did you
/// mean" beside an unknown field or value.
pub fn plain(msg: &str) -> String {
    suggest_unknown(&plain_types(msg))
}

/// What a Rust type serde expected means in a YAML file, and a value to write.
fn wanted(rust: &str) -> Option<(&'static str, &'static str)> {
    let unsigned = ["u8", "u16", "u32", "u64", "u128", "usize"];
    let signed = ["i8", "i16", "i32", "i64", "i128", "isize"];
    Some(match rust {
        r if unsigned.contains(&r) => ("a whole number ≥ 0", "e.g. `3`"),
        r if r.starts_with("a nonzero ") || r.starts_with("a non-zero ") => ("a whole number ≥ 1", "e.g. `3`"),
        r if signed.contains(&r) => ("a whole number", "e.g. `3`"),
        "f32" | "f64" => ("a number", "e.g. `0.5`"),
        "a boolean" => ("true or false", "`true` or `false`"),
        "a sequence" => ("a list", "e.g. `[a, b]`, or a `- item` per line"),
        "a string" | "a borrowed string" => ("a name (text)", "e.g. `small`"),
        "a character" => ("one character", "e.g. `x`"),
        r if r == "a map" || r.starts_with("struct ") => ("a section of `key: value` lines", "e.g. `{episodes: 2}`"),
        _ => return None,
    })
}

/// What serde found (`string "abc"`, `integer `-1``), as a reader would say it.
fn found(unexpected: &str) -> String {
    let quoted = |prefix: &str| unexpected.strip_prefix(prefix).map(|v| v.trim_matches('`').to_string());
    if let Some(s) = unexpected.strip_prefix("string ") {
        return format!("the text {s}");
    }
    if let Some(v) = quoted("integer ").or_else(|| quoted("floating point ")).or_else(|| quoted("boolean ")) {
        return v;
    }
    match unexpected {
        "sequence" => "a list".into(),
        "map" => "a section of keys".into(),
        "unit value" | "unit" => "nothing".into(),
        other => other.to_string(),
    }
}

/// `…: invalid type: string "abc", expected u64 at line 3 column 5` ->
/// `…: expected a whole number ≥ 0, got the text "abc" (fix: … e.g. `3`) at line 3 column 5`.
fn plain_types(msg: &str) -> String {
    let Some(start) = ["invalid type: ", "invalid value: "].iter().find_map(|p| msg.find(p).map(|i| (i, i + p.len()))) else {
        return msg.to_string();
    };
    let (head, rest) = (&msg[..start.0], &msg[start.1..]);
    let Some((got, after)) = rest.split_once(", expected ") else { return msg.to_string() };
    // The expected type runs to a position, an added note, or the end.
    let end = [" at line ", " (", "\n"].iter().filter_map(|m| after.find(m)).min().unwrap_or(after.len());
    let (rust, tail) = after.split_at(end);
    match wanted(rust.trim()) {
        Some((words, example)) => format!("{head}expected {words}, got {} (fix: write {words}, {example}){tail}", found(got)),
        None => msg.to_string(),
    }
}

/// `unknown field `episods`, expected one of `episodes`, …` gets
/// `(did you mean `episodes`?)` after the unknown name.
fn suggest_unknown(msg: &str) -> String {
    for kind in ["unknown field `", "unknown variant `"] {
        let Some(at) = msg.find(kind) else { continue };
        let name_start = at + kind.len();
        let Some(len) = msg[name_start..].find('`') else { continue };
        let name = &msg[name_start..name_start + len];
        let after = &msg[name_start + len + 1..];
        let Some(list) = after.strip_prefix(", expected ") else { continue };
        let known = backticked(list.strip_prefix("one of ").unwrap_or(list));
        if let Some(near) = closest(name, &known) {
            let split = name_start + len + 1;
            return format!("{} (did you mean `{near}`?){}", &msg[..split], &msg[split..]);
        }
    }
    msg.to_string()
}

/// The names of a list serde writes: `` `a`, `b` or `c` ``, up to what follows it.
fn backticked(list: &str) -> Vec<&str> {
    let mut names = vec![];
    let mut rest = list;
    while let Some(inner) = rest.strip_prefix('`') {
        let Some(end) = inner.find('`') else { break };
        names.push(&inner[..end]);
        rest = &inner[end + 1..];
        rest = match [", ", " or "].iter().find_map(|sep| rest.strip_prefix(sep)) {
            Some(r) => r,
            None => break,
        };
    }
    names
}

#[cfg(test)]
mod tests {
    use super::plain;

    #[test]
    fn types_read_as_what_to_write_and_unknown_names_get_a_guess() {
        assert_eq!(
            plain("budgets.small.episodes: invalid type: string \"abc\", expected u64 at line 3 column 5"),
            "budgets.small.episodes: expected a whole number ≥ 0, got the text \"abc\" (fix: write a whole number ≥ 0, e.g. `3`) at line 3 column 5"
        );
        assert_eq!(plain("seeds: invalid value: integer `-1`, expected u64"), "seeds: expected a whole number ≥ 0, got -1 (fix: write a whole number ≥ 0, e.g. `3`)");
        assert!(plain("learner.batch: invalid type: floating point `1.5`, expected usize").contains("expected a whole number ≥ 0, got 1.5"));
        assert!(plain("x: invalid type: string \"yes\", expected a boolean").contains("expected true or false"));
        assert!(plain("x: invalid type: integer `3`, expected a sequence").contains("expected a list, got 3"));
        assert!(plain("x: invalid type: string \"a\", expected f64").contains("expected a number"));
        assert_eq!(
            plain("budgets.small.episods: unknown field `episods`, expected one of `description`, `episodes`, `columns`"),
            "budgets.small.episods: unknown field `episods` (did you mean `episodes`?), expected one of `description`, `episodes`, `columns`"
        );
        assert_eq!(plain("unknown variant `xyz`, expected `cpu` or `cuda`"), "unknown variant `xyz`, expected `cpu` or `cuda`");
        assert!(plain("unknown variant `cdua`, expected `cpu` or `cuda`").contains("did you mean `cuda`?"));
        // A message of another kind is left as it is.
        assert_eq!(plain("rows[0]: missing field `id`"), "rows[0]: missing field `id`");
    }
}
