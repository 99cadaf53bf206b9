//! The command line where a newcomer trips: a reader that stops early, a
//! command run outside the repository, a side of `diff` with nothing run,
//! JSON that says "not measured" and "series", a `check` that writes only
//! what it was asked for, and misspelled names or wrongly typed values,
//! each answered with the valid names (and the nearest) or the value to write.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};

fn mbrl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mbrl")).current_dir(env!("CARGO_MANIFEST_DIR")).args(args).output().unwrap()
}

fn stdout(out: &Output) -> String {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// The error of a command that must fail with exit 2.
fn error(args: &[&str]) -> String {
    let out = mbrl(args);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    err
}

#[test]
fn a_reader_that_stops_early_ends_the_output_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let dir = common::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_mbrl"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["--results", dir.path().to_str().unwrap(), "check", "table1", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // `| head` that has read enough: the read end closes before the JSON is written.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "{err}");
    assert_ne!(out.status.code(), Some(101), "{err}");
    assert_eq!(out.status.signal(), Some(libc::SIGPIPE), "ended as a Unix filter is, by SIGPIPE: {:?} {err}", out.status);
}

#[test]
fn outside_the_repository_the_error_names_the_catalogue_flag() {
    let dir = common::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mbrl")).current_dir(dir.path()).arg("list").output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("experiments") && err.contains("--experiments") && err.contains("repository root"), "{err}");
    assert!(!err.contains("os error"), "{err}");
}

#[test]
fn diff_says_which_side_has_no_results_rather_than_listing_every_cell() {
    let dir = common::tempdir().unwrap();
    let (cat, res) = common::tiny_catalogue(dir.path());
    let (cat, res) = (cat.as_str(), res.as_str());
    stdout(&mbrl(&["--experiments", cat, "--results", res, "run", "tiny", "--budget", "small", "--quiet"]));
    let diff = stdout(&mbrl(&["--experiments", cat, "--results", res, "diff", "small", "twice"]));
    assert!(diff.contains("- tiny: no results on B") && diff.contains("its 1 values on A are not compared") && diff.contains(&format!("mbrl run {cat}/tiny.yaml --budget twice`")), "the fix names the entry by its file, found from any folder: {diff}");
    assert!(!diff.contains("| tiny | gaussian"), "no row of `-`: {diff}");
    let neither = stdout(&mbrl(&["--experiments", cat, "--results", res, "diff", "twice", "twice"]));
    assert!(neither.contains("no results on either side: tiny"), "{neither}");
}

#[test]
fn list_json_gives_null_for_a_cost_not_measured_and_a_number_for_one_measured() {
    let dir = common::tempdir().unwrap();
    let (cat, res) = common::tiny_catalogue(dir.path());
    let budgets = |res: &str| -> Vec<serde_json::Value> {
        let json: serde_json::Value = serde_json::from_str(&stdout(&mbrl(&["--experiments", &cat, "--results", res, "list", "tiny", "--json"]))).unwrap();
        json["budgets"].as_array().unwrap().clone()
    };
    for b in budgets(&res) {
        assert!(b["seconds_here"].is_null() && b["seconds_16_cores"].is_null() && b["fully_measured"] == false, "{b}");
    }
    std::fs::create_dir_all(&res).unwrap();
    std::fs::write(Path::new(&res).join("bench.csv"), "body,what,threads,physics_steps_per_s\nant,mj_step (free run),1,100000\n").unwrap();
    for b in budgets(&res) {
        assert!(b["seconds_here"].as_f64().is_some_and(|s| s > 0.0) && b["fully_measured"] == true, "{b}");
    }
}

#[test]
fn status_json_labels_a_learning_entrys_cells_by_series_and_a_tables_by_row() {
    let dir = common::tempdir().unwrap();
    let res = dir.path().to_str().unwrap();
    let cells = |entry: &str| -> Vec<serde_json::Value> {
        let json: serde_json::Value = serde_json::from_str(&stdout(&mbrl(&["--results", res, "status", entry, "--json"]))).unwrap();
        json["cells"].as_array().unwrap().clone()
    };
    let fig2 = cells("fig2");
    assert!(!fig2.is_empty() && fig2.iter().all(|c| c["series"].is_string() && c.get("row").is_none()), "{fig2:?}");
    assert!(fig2.iter().any(|c| c["series"] == "mpc_mpo"), "{fig2:?}");
    let table1 = cells("table1");
    assert!(!table1.is_empty() && table1.iter().all(|c| c["row"].is_string() && c.get("series").is_none()), "{table1:?}");
}

#[test]
fn check_of_a_folder_writes_no_folder_for_an_entry_with_nothing_run() {
    let dir = common::tempdir().unwrap();
    let empty = dir.path().join("empty");
    stdout(&mbrl(&["--results", empty.to_str().unwrap(), "check", "experiments"]));
    let made: Vec<String> = std::fs::read_dir(&empty).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect();
    assert_eq!(made, ["claims.md"], "only the summary a folder's check is for");

    let (cat, res) = common::tiny_catalogue(&dir.path().join("tiny"));
    stdout(&mbrl(&["--results", &res, "check", &cat]));
    assert!(!Path::new(&res).join("tiny").exists(), "nothing run, no folder");
    stdout(&mbrl(&["--experiments", &cat, "--results", &res, "run", "tiny", "--quiet"]));
    let out = mbrl(&["--results", &res, "check", &cat]);
    let claims = Path::new(&res).join("tiny/claims.md");
    assert!(claims.is_file() && String::from_utf8_lossy(&out.stderr).contains(&format!("wrote {}", claims.display())), "an entry with results gets its claims");
}

#[test]
fn a_misspelled_name_gets_the_valid_names_and_the_nearest() {
    let err = error(&["jobs", "table1", "--budget", "smal"]);
    assert!(err.contains("no such budget") && err.contains("did you mean `small`?") && err.contains("small_sweep") && err.contains("mbrl list table1"), "{err}");
    assert!(!err.contains("[\""), "no Rust list: {err}");
    assert!(error(&["jobs", "fig2", "--budget", "smal"]).contains("did you mean `small`?"));
    let err = error(&["jobs", "tabel1"]);
    assert!(err.contains("did you mean `table1`?") && err.contains("fig20"), "{err}");
    let err = error(&["jobs", "table1", "--rows", "gausian"]);
    assert!(err.contains("did you mean `gaussian`?") && err.contains("gt_smc_pretrained"), "{err}");
    assert!(error(&["jobs", "table1", "--columns", "ant_walk_forwad"]).contains("did you mean `ant_walk_forward`?"));
    assert!(error(&["jobs", "fig2", "--series", "mpc_mp"]).contains("did you mean `mpc_mpo`?"));
    let err = error(&["jobs", "table1", "--set", "episods=2"]);
    assert!(err.contains("unknown field `episods` (did you mean `episodes`?)") && err.contains("`episode_length`"), "{err}");
    assert!(error(&["jobs", "fig2", "--set", "series.mpc_mp.p_plan=0.5"]).contains("did you mean `mpc_mpo`?"));
    // Nothing near: the list alone, no guess.
    let err = error(&["jobs", "table1", "--budget", "xyz"]);
    assert!(err.contains("(budgets: ") && !err.contains("did you mean"), "{err}");
}

#[test]
fn a_value_of_the_wrong_type_is_named_in_plain_words_with_the_fix() {
    let err = error(&["jobs", "table1", "--set", "episodes=abc"]);
    assert!(err.contains("budgets.small.episodes: expected a whole number, got the text \"abc\"") && err.contains("fix:"), "{err}");
    let err = error(&["jobs", "fig2", "--set", "seeds=-1"]);
    assert!(err.contains("seeds: expected a whole number ≥ 0, got -1"), "{err}");
    let err = error(&["jobs", "fig2", "--set", "learner.batch=1.5"]);
    assert!(err.contains("learner: batch: expected a whole number ≥ 0, got 1.5"), "{err}");
    let err = error(&["jobs", "fig2", "--set", "model_in_tandem=3"]);
    assert!(err.contains("expected true or false, got 3"), "{err}");
    for e in [&err, &error(&["jobs", "table1", "--set", "episodes=abc"])] {
        assert!(!["u64", "usize", "i64", "a boolean"].iter().any(|t| e.contains(t)), "a Rust type: {e}");
    }
    // A file's own field, with its line.
    let dir = common::tempdir().unwrap();
    let (cat, _) = common::tiny_catalogue(dir.path());
    let file = Path::new(&cat).join("tiny.yaml");
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&file, text.replace("sweep: {proposal_std: [1.0]}", "sweep: {proposal_std: 1.0}")).unwrap();
    let err = error(&["jobs", file.to_str().unwrap()]);
    assert!(err.contains("tiny.yaml") && err.contains("sweep.proposal_std: expected a list, got 1.0") && err.contains("fix: write a list"), "{err}");
    std::fs::write(&file, text.replace("episodes: 1,", "episodes: one,")).unwrap();
    let err = error(&["jobs", file.to_str().unwrap()]);
    assert!(err.contains("tiny.yaml") && err.contains("budgets.small.episodes: expected a whole number") && err.contains("the text \"one\"") && err.contains("line "), "{err}");
}

#[test]
fn render_of_a_misspelled_row_names_the_rows_and_columns_not_every_pair() {
    let err = error(&["render", "table1", "--row", "gausian", "--column", "ant_walk_forward"]);
    assert!(err.contains("no row `gausian`") && err.contains("did you mean `gaussian`?") && err.contains("op3_walk_backward"), "{err}");
    assert!(!err.contains("gaussian/ant_gttp"), "no row/column pairs: {err}");
    let err = error(&["render", "table1", "--row", "gaussian", "--column", "ant_walk_forwad"]);
    assert!(err.contains("no column `ant_walk_forwad`") && err.contains("did you mean `ant_walk_forward`?"), "{err}");
    // A row that runs on some columns only names them.
    let err = error(&["render", "table1", "--row", "ag_smc_gaussian", "--column", "ant_gttp"]);
    assert!(err.contains("does not run on column `ant_gttp`") && err.contains("ant_walk_forward"), "{err}");
}

#[test]
fn plot_of_an_unknown_metric_lists_the_metrics_instead_of_suggesting_a_run() {
    let dir = common::tempdir().unwrap();
    let res = dir.path().to_str().unwrap();
    let err = error(&["--results", res, "plot", "fig2", "--metric", "actor_retrn", "--out", res]);
    assert!(err.contains("no metric `actor_retrn`") && err.contains("did you mean `actor_return`?") && err.contains("critic_loss"), "{err}");
    assert!(!err.contains("mbrl run"), "{err}");
    let err = error(&["--results", res, "plot", "fig2", "--metric", "xyz", "--out", res]);
    assert!(err.contains("(metrics: ") && err.contains("policy_loss") && !err.contains("mbrl run"), "{err}");
}
