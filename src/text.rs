//! Small text helpers, below every layer that prints one.

/// Seconds as the largest sensible unit.
pub fn duration(seconds: f64) -> String {
    match seconds {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} min", s / 60.0),
        s if s < 172_800.0 => format!("{:.1} h", s / 3600.0),
        s => format!("{:.1} days", s / 86_400.0),
    }
}

/// The one of `known` nearest `name`, where one is near enough to be a slip
/// of the keyboard (`smal` for `small`, `gausian` for `gaussian`); the first
/// of equals.
pub fn closest<'a, S: AsRef<str>>(name: &str, known: &'a [S]) -> Option<&'a str> {
    let name = name.to_lowercase();
    let mut best: Option<(f64, &str)> = None;
    for k in known.iter().map(AsRef::as_ref) {
        let score = strsim::jaro_winkler(&name, &k.to_lowercase());
        if score >= 0.8 && best.is_none_or(|(b, _)| score > b) {
            best = Some((score, k));
        }
    }
    best.map(|(_, k)| k)
}

/// The valid names of what `name` was meant to be, for an error about it:
/// `(budgets: medium, small; did you mean `small`?)`, or without the
/// question where none is near.
pub fn known_names<S: AsRef<str>>(name: &str, what: &str, known: &[S]) -> String {
    let list = known.iter().map(AsRef::as_ref).collect::<Vec<_>>().join(", ");
    match closest(name, known) {
        Some(near) => format!("({what}: {list}; did you mean `{near}`?)"),
        None => format!("({what}: {list})"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slip_of_the_keyboard_finds_its_name_and_nonsense_finds_none() {
        let budgets = ["medium", "small", "small_sweep", "paper"];
        assert_eq!(closest("smal", &budgets), Some("small"));
        assert_eq!(closest("Medum", &budgets), Some("medium"));
        assert_eq!(closest("xyz", &budgets), None);
        assert_eq!(known_names("smal", "budgets", &budgets), "(budgets: medium, small, small_sweep, paper; did you mean `small`?)");
        assert_eq!(known_names("xyz", "budgets", &budgets), "(budgets: medium, small, small_sweep, paper)");
    }
}

/// `s` safe inside HTML text and attribute values.
pub fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}
