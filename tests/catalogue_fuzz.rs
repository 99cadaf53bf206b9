//! The catalogue loader, fuzzed: every committed entry with keys dropped,
//! values of the wrong type, unknown keys and extreme numbers; random bytes
//! and text; `--set` overrides with bad values. Each input is read the way
//! `mbrl` reads a file (`Entry::load_with`) and every budget of an entry
//! that loads is planned. An input either loads, and then plans into a
//! bounded number of sane jobs, or is refused with an error naming the file
//! and, where the input changed a known field, that field.
//!
//! The runs are deterministic (a fixed seed) and write no failure files;
//! `cargo test --release --test catalogue_fuzz -- --ignored survey` runs
//! every case without stopping at the first failure and prints one example
//! of each distinct failure.

mod fuzz;

use std::collections::BTreeMap;

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

use fuzz::{mutate, Catalogue, Mutation, Outcome, OVERRIDE_VALUES, UNKNOWN};

/// Cases per property; 11,000 in all.
const STRUCTURED: u32 = 6_000;
const BYTES: u32 = 1_500;
const TEXT: u32 = 1_500;
const OVERRIDES: u32 = 2_000;

fn runner(cases: u32) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        rng_algorithm: RngAlgorithm::ChaCha,
        max_shrink_iters: 2_000,
        ..Config::default()
    };
    TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let special = 0..fuzz::SPECIAL_NUMBERS;
    prop_oneof![
        2 => any::<Index>().prop_map(Mutation::Drop),
        2 => (any::<Index>(), 0..4u8).prop_map(|(at, to)| Mutation::Retype(at, to)),
        1 => (any::<Index>(), 0..4u8).prop_map(|(at, v)| Mutation::AddUnknown(at, v)),
        3 => (any::<Index>(), special).prop_map(|(at, n)| Mutation::Number(at, n)),
        1 => (any::<Index>(), 0..3u8).prop_map(|(at, n)| Mutation::Grow(at, n)),
    ]
}

/// Runs `property` over `strategy` and turns a failure into a test failure.
fn run<S: Strategy>(
    name: &str,
    cases: u32,
    strategy: S,
    property: impl Fn(&Catalogue, S::Value) -> Result<(), String>,
) where
    S::Value: std::fmt::Debug,
{
    let catalogue = Catalogue::copy(name);
    let start = std::time::Instant::now();
    let result = runner(cases).run(&strategy, |input| {
        property(&catalogue, input).map_err(TestCaseError::fail)
    });
    eprintln!(
        "{name}: {cases} cases in {:.1} s",
        start.elapsed().as_secs_f64()
    );
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
}

fn structured(cat: &Catalogue, (file, muts): (Index, Vec<Mutation>)) -> Result<(), String> {
    let (name, doc) = cat.pick(file);
    let mut doc = doc.clone();
    let names = mutate(&mut doc, &muts);
    let text = serde_yaml::to_string(&doc)
        .map_err(|e| format!("the mutated document does not serialise: {e}"))?;
    match cat
        .load(name, text.as_bytes(), &[], &[])
        .map_err(|e| format!("{e}\n(mutations of {name}: {muts:?})"))?
    {
        Outcome::Loaded => Ok(()),
        Outcome::Refused(msg)
            if names.is_empty() || names.iter().any(|n| msg.contains(n.as_str())) =>
        {
            Ok(())
        }
        Outcome::Refused(msg) => Err(format!(
            "the error names none of {names:?}: {msg}\n(mutations of {name}: {muts:?})"
        )),
    }
}

#[test]
fn mutated_entries_load_or_are_refused_naming_the_field() {
    let strategy = (any::<Index>(), prop::collection::vec(mutation(), 1..4));
    run("structured", STRUCTURED, strategy, structured);
}

#[test]
fn random_bytes_are_refused_naming_the_file() {
    let strategy = (any::<Index>(), prop::collection::vec(any::<u8>(), 0..600));
    run("bytes", BYTES, strategy, |cat, (file, bytes)| {
        let (name, _) = cat.pick(file);
        cat.load(name, &bytes, &[], &[]).map(|_| ())
    });
}

/// Random text, YAML-looking token soup, and a committed file with a stretch of it replaced.
fn text() -> impl Strategy<Value = (Index, Index, String)> {
    let soup =
        prop::collection::vec(prop::sample::select(fuzz::TOKENS), 0..80).prop_map(|t| t.concat());
    let text = prop_oneof![any::<String>(), soup.clone(), "\\PC{0,200}"];
    (any::<Index>(), any::<Index>(), text)
}

#[test]
fn random_text_is_read_or_refused_naming_the_file() {
    run("text", TEXT, text(), |cat, (file, at, text)| {
        let (name, _) = cat.pick(file);
        // Every other case splices the text into the committed file, so the
        // parser gets past the first line.
        let spliced = if at.index(2) == 0 {
            text
        } else {
            let original = cat.text(name);
            let cut = at.index(original.len().max(1));
            let cut = (0..=cut)
                .rev()
                .find(|&i| original.is_char_boundary(i))
                .unwrap_or(0);
            let end = (cut + text.len()).min(original.len());
            let end = (end..=original.len())
                .find(|&i| original.is_char_boundary(i))
                .unwrap_or(original.len());
            format!("{}{text}{}", &original[..cut], &original[end..])
        };
        cat.load(name, spliced.as_bytes(), &[], &[]).map(|_| ())
    });
}

fn overrides(
    cat: &Catalogue,
    (file, budget, sets): (Index, Index, Vec<(Index, Index, Index)>),
) -> Result<(), String> {
    let (name, doc) = cat.pick(file);
    let keys = fuzz::override_keys(cat, doc);
    let budgets = fuzz::budget_names(cat, doc);
    // One in eight cases names a budget the entry lacks.
    let budget = match budget.index(8) {
        0 => "zz_budget".to_string(),
        _ => budgets
            .get(budget.index(budgets.len().max(1)))
            .cloned()
            .unwrap_or_else(|| "small".into()),
    };
    let mut overrides = vec![];
    let mut names = vec![budget.clone()];
    for (k, v, unknown) in &sets {
        let mut key = keys[k.index(keys.len())].clone();
        if unknown.index(10) == 0 {
            key = format!("{key}.{UNKNOWN}");
        }
        let value = OVERRIDE_VALUES[v.index(OVERRIDE_VALUES.len())];
        names.extend(key.split('.').map(str::to_string));
        match format!("{key}={value}").parse::<mbrl_amortize::catalogue::Override>() {
            Ok(o) => overrides.push(o),
            // The command line refuses it before any file is read.
            Err(e) if e.contains("--set") => return Ok(()),
            Err(e) => return Err(format!("a refused --set does not name itself: {e}")),
        }
    }
    match cat.load(name, cat.text(name).as_bytes(), &[budget], &overrides)? {
        Outcome::Loaded => Ok(()),
        Outcome::Refused(msg) => {
            // Every error read with overrides ends by naming them: the field must be named before that.
            let shown: String = overrides
                .iter()
                .fold(msg.clone(), |m, o| m.replace(&format!("--set {o}"), ""));
            if names.iter().any(|n| shown.contains(n.as_str())) {
                Ok(())
            } else {
                Err(format!("the error names none of {names:?}: {msg}"))
            }
        }
    }
}

fn override_cases() -> impl Strategy<Value = (Index, Index, Vec<(Index, Index, Index)>)> {
    (
        any::<Index>(),
        any::<Index>(),
        prop::collection::vec((any::<Index>(), any::<Index>(), any::<Index>()), 1..3),
    )
}

#[test]
fn set_overrides_with_bad_values_are_refused_naming_the_key() {
    run("overrides", OVERRIDES, override_cases(), overrides);
}

/// Every case of `property`, each failure recorded by the shape of its
/// message (digits left out) with its count and first example.
fn survey_of<S: Strategy>(
    cases: u32,
    strategy: S,
    property: impl Fn(S::Value) -> Result<(), String>,
    seen: &mut BTreeMap<String, (usize, String)>,
) {
    let mut runner = runner(cases);
    for _ in 0..cases {
        let input = strategy
            .new_tree(&mut runner)
            .expect("a strategy without filters")
            .current();
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| property(input)))
            .unwrap_or_else(|p| Err(fuzz::panic_text(&p)));
        if let Err(e) = result {
            let shape: String = e
                .chars()
                .filter(|c| !c.is_ascii_digit())
                .take(100)
                .collect();
            seen.entry(shape).or_insert((0, e)).0 += 1;
        }
    }
}

/// The structured and override cases without stopping at the first failure.
#[test]
#[ignore = "a report, not a check: run it to list every failure at once"]
fn survey() {
    let cat = Catalogue::copy("survey");
    let mut seen = BTreeMap::new();
    let strategy = (any::<Index>(), prop::collection::vec(mutation(), 1..4));
    survey_of(
        STRUCTURED,
        strategy,
        |input| structured(&cat, input),
        &mut seen,
    );
    survey_of(
        OVERRIDES,
        override_cases(),
        |input| overrides(&cat, input),
        &mut seen,
    );
    for (shape, (n, example)) in &seen {
        println!("{n} x {shape}\n    e.g. {example}\n");
    }
}
