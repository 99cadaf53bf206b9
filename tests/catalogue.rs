//! Malformed catalogues are refused with the file and the field named.

use std::path::Path;

use mbrl_amortize::catalogue::Entry;

const GOOD: &str = include_str!("../experiments/table1.yaml");

fn error_of(text: &str) -> String {
    match Entry::parse(text, Path::new("experiments/broken.yaml")) {
        Ok(_) => panic!("a malformed catalogue was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_shipped_catalogue_is_valid_and_expands() {
    let entry = Entry::parse(GOOD, Path::new("experiments/table1.yaml")).unwrap();
    assert_eq!(entry.columns.len(), 6);
    assert_eq!(entry.rows.len(), 10);
    let small = entry.expand("small").unwrap();
    // The three Gaussian-proposal rows on all six columns, one setting each.
    assert_eq!(small.len(), 18);
    let paper = entry.expand("paper").unwrap();
    // Per column: Gaussian alone 3 (σ), SMC 3σ x 3τ = 9, CEM 3σ x 2E x 3I x 4σ_init = 72.
    assert_eq!(paper.len(), 6 * (3 + 9 + 72));
    assert!(paper.iter().all(|j| j.params.horizon.is_none_or(|h| h == 30)));
}

#[test]
fn unknown_key_is_named() {
    let text = GOOD.replace("  horizon: [5, 10, 15, 20, 25, 30]", "  horizon: [5, 10]\n  horizn: [3]");
    let e = error_of(&text);
    assert!(e.contains("experiments/broken.yaml") && e.contains("horizn"), "{e}");
}

#[test]
fn wrong_type_is_named() {
    assert!(GOOD.contains("episode_length: 150"));
    let text = GOOD.replace("episode_length: 150", "episode_length: many");
    let e = error_of(&text);
    assert!(e.contains("experiments/broken.yaml") && e.contains("budgets.small.episode_length"), "{e}");
}

#[test]
fn negative_samples_are_refused() {
    assert!(GOOD.contains("      samples: [100]"));
    let text = GOOD.replace("      samples: [100]", "      samples: [-100]");
    let e = error_of(&text);
    assert!(e.contains("experiments/broken.yaml"), "{e}");
    assert!(e.contains("budgets.small.sweep.samples[0]") && e.contains("positive"), "{e}");
}

#[test]
fn unknown_planner_is_named() {
    let text = GOOD.replacen("planner: smc", "planner: mppi", 1);
    let e = error_of(&text);
    assert!(e.contains("rows[2].planner") && e.contains("mppi"), "{e}");
}

#[test]
fn a_claim_naming_a_missing_row_is_refused() {
    let text = GOOD.replace("baseline: gaussian", "baseline: gausian");
    let e = error_of(&text);
    assert!(e.contains("claims[0]") && e.contains("gausian"), "{e}");
}
