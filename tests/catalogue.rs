//! Malformed catalogues are refused with the file and the field named.

use std::path::Path;

use mbrl_amortize::catalogue::{Entry, Status};
use mbrl_amortize::job::Key;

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
    assert_eq!(entry.rows().len(), 12);
    let plan = entry.plan("small").unwrap();
    let small = plan.jobs.evaluation().unwrap();
    // Every row of the paper's (the Gaussian and the pre-trained proposal; no
    // model, the ground truth and the pre-trained model) on all six columns,
    // one setting each; the two rows over the aggregated model on Ant walking only.
    assert_eq!(small.len(), 10 * 6 + 2 * 2);
    let aggregated: Vec<&str> = small.iter().filter(|j| j.row.starts_with("ag_")).map(|j| j.column.as_str()).collect();
    assert_eq!(aggregated, ["ant_walk_forward", "ant_walk_forward", "ant_walk_backward", "ant_walk_backward"]);
    let ant_cem = small.iter().find(|j| j.column == "ant_walk_forward" && j.row == "gt_cem_gaussian").unwrap();
    let p = &ant_cem.params.settings;
    assert_eq!((p.number(Key::EliteFraction), p.count(Key::Iterations), p.number(Key::InitStd)), (Some(0.15), Some(4), Some(1.0)));
    // `small_sweep`: Gaussian CEM (ground truth and pre-trained model) on the
    // two Ant walking columns sweeps 2 E x 2 I x 2 σ_init (and the two
    // aggregated-model SMC rows run there once each).
    assert_eq!(entry.plan("small_sweep").unwrap().jobs.len(), 10 * 6 + 2 * 2 * 7 + 2 * 2);
    let pretrained_cem: Vec<_> = small.iter().filter(|j| j.row == "gt_cem_pretrained").collect();
    assert_eq!(pretrained_cem.len(), 6, "one setting per column for CEM with the pre-trained proposal");
    assert!(pretrained_cem.iter().all(|j| j.params.settings.count(Key::Iterations) == Some(2) && j.params.settings.number(Key::EliteFraction) == Some(0.15)));
    let gttp_smc = small.iter().find(|j| j.column == "ant_gttp" && j.row == "gt_smc_gaussian").unwrap();
    assert_eq!(gttp_smc.params.settings.number(Key::Temperature), Some(0.01), "GTTP uses the paper's τ = 0.01");
    let paper_plan = entry.plan("paper").unwrap();
    let paper = paper_plan.jobs.evaluation().unwrap();
    // Per column: Gaussian alone 3 (σ), SMC 3σ x 3τ = 9, CEM 3σ x 2E x 3I x 4σ_init = 72;
    // the pre-trained proposal has no σ to sweep: 1, 3τ, 2E x 3I x 4σ_init;
    // the planner rows twice (ground truth and pre-trained model); SMC over
    // the aggregated model, 9 with the Gaussian and 3 with the proposal, on Ant walking.
    assert_eq!(paper.len(), 6 * (3 + 2 * (9 + 72)) + 6 * (1 + 2 * (3 + 24)) + 2 * (9 + 3));
    assert!(paper.iter().all(|j| j.params.settings.count(Key::Horizon).is_none_or(|h| h == 30)));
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
    let text = GOOD.replacen("planner: smc", "planner: ilqr", 1);
    let e = error_of(&text);
    assert!(e.contains("rows[2].planner") && e.contains("ilqr") && e.contains("`mppi`"), "{e}");
}

#[test]
fn a_claim_naming_a_missing_row_is_refused() {
    let text = GOOD.replace("baseline: gaussian", "baseline: gausian");
    let e = error_of(&text);
    assert!(e.contains("claims[0]") && e.contains("gausian"), "{e}");
}

#[test]
fn the_catalogue_declares_every_table_and_figure_and_every_claim() {
    let entries = Entry::load_dir(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments"))).unwrap();
    let ids: Vec<&str> = entries.iter().map(|e| e.id.as_str()).collect();
    let mut want = vec!["table1".to_string(), "planners".into(), "pretrain".into(), "fig2".into(), "fig3".into()];
    want.extend((7..=20).map(|n| format!("fig{n}")));
    assert_eq!(ids, want.iter().map(String::as_str).collect::<Vec<_>>(), "entries, in order");
    for e in &entries {
        match e.status() {
            Status::Runnable { .. } => {}
            Status::Needs(needs) => assert!(!needs.is_empty() && e.plan("paper").is_err(), "{}", e.id),
        }
    }
    let fig20 = entries.iter().find(|e| e.id == "fig20").unwrap();
    assert!(matches!(fig20.status(), Status::Runnable { ref partial } if partial.is_empty()), "the DM Control Suite is built");
    let claims: Vec<&str> = entries.iter().flat_map(|e| e.claims.iter().map(|c| c.id.as_str())).collect();
    for n in 1..=8 {
        assert!(claims.iter().any(|c| c.starts_with(&format!("C{n}"))), "no claim C{n} in {claims:?}");
    }
}

#[test]
fn a_learning_entry_must_say_what_it_needs() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/fig2.yaml")).unwrap();
    assert!(text.contains("needs: [learning]"));
    let e = error_of(&text.replace("needs: [learning]", "needs: []"));
    assert!(e.contains("needs") && e.contains("learning"), "{e}");
    let e = error_of(&text.replace("needs: [learning]", "needs: [learnig]"));
    assert!(e.contains("needs") && e.contains("learnig"), "{e}");
}

#[test]
fn a_negative_claim_without_a_positive_control_is_refused() {
    let yaml = GOOD.replace("    control: C1-ant\n", "");
    let err = Entry::parse(&yaml, Path::new("experiments/table1.yaml")).unwrap_err().to_string();
    assert!(err.contains("C1-op3") && err.contains("control"), "{err}");
    let yaml = GOOD.replace("    control: C1-ant\n", "    control: C9\n");
    let err = Entry::parse(&yaml, Path::new("experiments/table1.yaml")).unwrap_err().to_string();
    assert!(err.contains("control") && err.contains("C9"), "{err}");
}

#[test]
fn a_claim_missing_or_mixing_its_kinds_fields_is_refused() {
    // C1-ant (claims[0]) is a `beats` claim; C1-op3 (claims[1]) a `below_near_optimal` one.
    let e = error_of(&GOOD.replacen("    min_z: 3.0\n", "", 1));
    assert!(e.contains("experiments/broken.yaml") && e.contains("claims[0]") && e.contains("min_z"), "{e}");
    let e = error_of(&GOOD.replacen("    max_fraction: 0.25\n", "    max_fraction: 0.25\n    min_z: 2.0\n", 1));
    assert!(e.contains("claims[1]") && e.contains("min_z") && e.contains("max_fraction"), "{e}");
}

#[test]
fn unknown_body_is_named_with_the_accepted_ones() {
    let e = error_of(&GOOD.replacen("body: ant", "body: cheetah", 1));
    assert!(e.contains("columns[0].body") && e.contains("cheetah") && e.contains("`op3`"), "{e}");
}

#[test]
fn a_series_setting_that_does_not_exist_is_named_with_the_valid_ones() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/fig2.yaml")).unwrap();
    assert!(text.contains("settings: {alpha: 1, beta: 0, p_plan: 0}"));
    let e = error_of(&text.replacen("settings: {alpha: 1, beta: 0, p_plan: 0}", "settings: {alpha: 1, beta: 0, p_plan: 0, samplez: 10}", 1));
    assert!(e.contains("experiments/broken.yaml") && e.contains("samplez") && e.contains("samples"), "{e}");
    let e = error_of(&text.replacen("settings: {alpha: 1, beta: 0, p_plan: 0}", "settings: {alpha: 1, beta: 0, p_plan: 2}", 1));
    assert!(e.contains("p_plan") && e.contains("probability"), "{e}");
}

#[test]
fn an_unknown_metric_is_refused_when_the_file_is_read() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/fig2.yaml")).unwrap();
    let (start, _) = text.match_indices("metrics: [").next().expect("fig2 names its metrics");
    let broken = format!("{}metrics: [actor_retrun, {}", &text[..start], &text[start + "metrics: [".len()..]);
    let e = error_of(&broken);
    assert!(e.contains("actor_retrun") && e.contains("actor_return"), "{e}");
}

#[test]
fn a_budget_the_entry_lacks_is_named_with_the_ones_it_has() {
    let entry = Entry::parse(GOOD, Path::new("experiments/table1.yaml")).unwrap();
    let e = entry.plan("smal").unwrap_err().to_string();
    assert!(e.contains("experiments/table1.yaml") && e.contains("budgets.smal") && e.contains("did you mean `small`?"), "{e}");
}

#[test]
fn the_strong_pretraining_budget_runs_the_papers_episode_lengths() {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/pretrain.yaml"));
    let text = std::fs::read_to_string(path).unwrap();
    let entry = Entry::parse(&text, path).unwrap();
    let plan = entry.plan("strong").unwrap();
    let jobs = plan.jobs.training().unwrap();
    assert_eq!(jobs.len(), 6);
    for j in jobs {
        let want = if j.column == "ant_gttp" { 500 } else { 1000 };
        assert_eq!(j.length.episode_length, want, "{}", j.column);
        assert_eq!(j.learner.batch, 128);
    }
    let e = error_of(&text.replace("episode_length_per_column: {ant_gttp: 500}", "episode_length_per_column: {ant_gtp: 500}"));
    assert!(e.contains("episode_length_per_column.ant_gtp") && e.contains("ant_gttp"), "{e}");
    let e = error_of(&text.replace("episode_length_per_column: {ant_gttp: 500}", "episode_length_per_column: {ant_gttp: 0}"));
    assert!(e.contains("episode_length_per_column.ant_gttp") && e.contains("at least 1"), "{e}");
    let e = error_of(&text.replace("reference: {ant_walk_forward: 1580,", "reference: {ant_walk_forwrd: 1580,"));
    assert!(e.contains("reference.ant_walk_forwrd"), "{e}");
}

#[test]
fn table1_medium_runs_every_row_at_the_papers_episode_lengths() {
    let entry = Entry::parse(GOOD, Path::new("experiments/table1.yaml")).unwrap();
    let plan = entry.plan("medium").unwrap();
    let jobs = plan.jobs.evaluation().unwrap();
    assert_eq!(jobs.len(), 10 * 6 + 2 * 2, "the aggregated-model rows on Ant walking only");
    for j in jobs {
        assert_eq!(j.episodes, 5);
        assert_eq!(j.episode_length, if j.column == "ant_gttp" { 500 } else { 1000 }, "{}", j.column);
        let p = &j.params.settings;
        assert!(p.count(Key::Horizon).is_none_or(|h| h == 10) && p.count(Key::Samples).is_none_or(|s| s == 250), "{p:?}");
        // CEM with a Gaussian on Ant walking at I = 4 (at I = 2 it stops walking
        // after 100 steps: docs/world.md), everywhere else at I = 2.
        let walking_gaussian_cem = j.column.starts_with("ant_walk") && j.row.ends_with("cem_gaussian");
        assert!(p.count(Key::Iterations).is_none_or(|i| i == if walking_gaussian_cem { 4 } else { 2 }), "{} {}: {p:?}", j.row, j.column);
    }
}

#[test]
fn learner_sizes_the_learner_cannot_run_are_refused_when_the_file_is_read() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/fig2.yaml")).unwrap();
    let good: serde_yaml::Value = serde_yaml::from_str(&text).unwrap();
    assert!(Entry::parse(&text, Path::new("experiments/fig2.yaml")).is_ok());
    // A zero divides by zero in the learner; a huge size aborts the allocator.
    for (field, bad) in [("batch", "0"), ("sequence", "0"), ("replay_capacity", "0"), ("bins", "1"), ("batch", "100000000000"), ("discount", ".nan"), ("policy_lr", "-1"), ("critic_hidden", "[128, 0]")] {
        let mut entry = good.clone();
        entry["learning"]["budgets"]["small"]["learner"][field] = serde_yaml::from_str(bad).unwrap();
        let e = error_of(&serde_yaml::to_string(&entry).unwrap());
        assert!(e.contains("experiments/broken.yaml") && e.contains(&format!("learner: {field}")), "{field}: {bad}: {e}");
    }
}

#[test]
fn thresholds_and_reference_lines_that_are_not_numbers_are_refused() {
    // A comparison with NaN is false: a NaN threshold would decide a claim unseen.
    let table = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/table1.yaml")).unwrap();
    assert!(table.contains("min_gap_per_step: 0.1\n"));
    for bad in [".nan", ".inf", "-.inf"] {
        let e = error_of(&table.replacen("min_gap_per_step: 0.1\n", &format!("min_gap_per_step: {bad}\n"), 1));
        assert!(e.contains("experiments/broken.yaml") && e.contains(".min_gap_per_step: must be a finite number"), "{bad}: {e}");
    }
    let fig = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/fig7.yaml")).unwrap();
    let e = error_of(&fig.replacen("best_agent: {ant_gttp: 650}", "best_agent: {ant_gttp: .nan}", 1));
    assert!(e.contains("figure.best_agent.ant_gttp: must be a finite return"), "{e}");
}

#[test]
fn a_row_kept_to_columns_the_entry_lacks_is_refused() {
    let row = "    model: aggregated\n    planner: smc\n    proposal: gaussian\n    needs: [learned_model, data_aggregation]\n    columns: [ant_walk_forward, ant_walk_backward]";
    assert!(GOOD.contains(row));
    let e = error_of(&GOOD.replace(row, &row.replace("ant_walk_backward]", "ant_walk_backwards]")));
    assert!(e.contains(".columns: no column `ant_walk_backwards`"), "{e}");
    let e = error_of(&GOOD.replace(row, &row.replace("[ant_walk_forward, ant_walk_backward]", "[]")));
    assert!(e.contains(".columns: an empty list runs the row nowhere"), "{e}");
}
