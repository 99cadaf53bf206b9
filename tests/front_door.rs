//! The command line a newcomer meets: `--set` overrides, plan filters, one
//! way to name an entry, `--json`, run records, the revisions a table
//! names, and `mbrl diff`.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn mbrl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mbrl")).current_dir(env!("CARGO_MANIFEST_DIR")).args(args).output().unwrap()
}

fn stdout(out: &Output) -> String {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).to_string()
}

#[test]
fn set_changes_the_jobs_and_their_ids_and_an_unknown_key_lists_the_valid_ones() {
    let plain = stdout(&mbrl(&["jobs", "fig2", "--budget", "small"]));
    let batch = stdout(&mbrl(&["jobs", "fig2", "--budget", "small", "--set", "learner.batch=64"]));
    assert_eq!(plain.lines().count(), 6, "{plain}");
    assert_eq!(batch.lines().count(), 6);
    let ids = |t: &str| t.lines().map(|l| l.split(' ').next().unwrap().to_string()).collect::<Vec<_>>();
    assert!(ids(&plain).iter().all(|id| !ids(&batch).contains(id)), "an override must give the jobs new ids:\n{plain}\n{batch}");
    // The same value as the file's: the same jobs.
    assert_eq!(ids(&plain), ids(&stdout(&mbrl(&["jobs", "fig2", "--budget", "small", "--set", "learner.batch=32"]))));
    assert_eq!(stdout(&mbrl(&["jobs", "fig2", "--budget", "small", "--set", "seeds=2"])).lines().count(), 4);
    let p_plan = stdout(&mbrl(&["jobs", "fig2", "--budget", "small", "--set", "series.mpc_mpo.p_plan=0.25"]));
    assert_eq!(ids(&p_plan)[..3], ids(&plain)[..3], "the MPO series is untouched");
    assert_ne!(ids(&p_plan)[3..], ids(&plain)[3..]);

    let out = mbrl(&["jobs", "fig2", "--budget", "small", "--set", "learner.batchh=64"]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("fig2.yaml") && err.contains("unknown field `batchh`") && err.contains("`batch`") && err.contains("--set learner.batchh=64"), "{err}");
    let err = stderr(&mbrl(&["jobs", "table1", "--set", "seeds=3"]));
    assert!(err.contains("unknown field `seeds`") && err.contains("`episodes`"), "{err}");
    let err = stderr(&mbrl(&["jobs", "fig2", "--set", "series.nope.p_plan=1"]));
    assert!(err.contains("no series `nope`") && err.contains("mpc_mpo_bc"), "{err}");
}

#[test]
fn filters_keep_part_of_a_plan_and_refuse_names_it_does_not_have() {
    let cell = stdout(&mbrl(&["jobs", "table1", "--rows", "gaussian,pretrained", "--columns", "ant_gttp"]));
    assert_eq!(cell.lines().count(), 2, "{cell}");
    assert!(cell.lines().all(|l| l.contains(" ant_gttp ")), "{cell}");
    let seed = stdout(&mbrl(&["jobs", "fig2", "--series", "mpo", "--seeds", "1-2"]));
    assert_eq!(seed.lines().count(), 2, "{seed}");
    assert!(seed.contains("seed=1") && seed.contains("seed=2") && !seed.contains("seed=0"), "{seed}");
    let err = stderr(&mbrl(&["jobs", "table1", "--rows", "nope"]));
    assert!(err.contains("`nope` is not in the plan") && err.contains("gt_smc_pretrained"), "{err}");
    let err = stderr(&mbrl(&["jobs", "fig2", "--seeds", "7"]));
    assert!(err.contains("past the budget's 3 seeds"), "{err}");
    assert!(stderr(&mbrl(&["jobs", "table1", "--series", "mpo"])).contains("fix: --rows"));
    // An entry by id and by file is the same plan.
    assert_eq!(stdout(&mbrl(&["jobs", "table1"])), stdout(&mbrl(&["jobs", "experiments/table1.yaml"])));
    let err = stderr(&mbrl(&["jobs", "table9"]));
    assert!(err.contains("no entry of that id") && err.contains("fig20"), "{err}");
}

#[test]
fn json_lists_entries_budgets_status_and_claims() {
    let all: serde_json::Value = serde_json::from_str(&stdout(&mbrl(&["list", "--json"]))).unwrap();
    assert_eq!(all.as_array().unwrap().len(), 19);
    assert!(all.as_array().unwrap().iter().any(|e| e["id"] == "table1" && e["status"] == "runnable now"));
    let fig2: serde_json::Value = serde_json::from_str(&stdout(&mbrl(&["list", "fig2", "--json"]))).unwrap();
    let small = fig2["budgets"].as_array().unwrap().iter().find(|b| b["name"] == "small").unwrap();
    assert_eq!(small["jobs"], 6);
    assert!(small["description"].as_str().unwrap().starts_with("CI-sized"));
    let text = stdout(&mbrl(&["list", "fig2"]));
    assert!(text.contains("| small | 6 |") && text.contains("| paper | 160 |"), "{text}");

    let dir = common::tempdir().unwrap();
    let res = dir.path().to_str().unwrap();
    let status: serde_json::Value = serde_json::from_str(&stdout(&mbrl(&["--results", res, "status", "table1", "--json", "--columns", "ant_gttp"]))).unwrap();
    assert_eq!(status["all"]["jobs"], 10);
    assert_eq!(status["all"]["left"], 10);
    assert_eq!(status["cells"].as_array().unwrap().len(), 10);
    let claims: serde_json::Value = serde_json::from_str(&stdout(&mbrl(&["--results", res, "check", "table1", "--json"]))).unwrap();
    let c1 = claims["claims"].as_array().unwrap().iter().find(|c| c["claim"] == "C1-ant").unwrap();
    assert_eq!(c1["verdict"], "not_runnable");
    assert_eq!(claims["failed"], false);
}

#[test]
fn every_job_records_its_configuration_and_where_it_ran_and_tables_name_the_revision() {
    let dir = common::tempdir().unwrap();
    let (cat, res) = common::tiny_catalogue(dir.path());
    let (cat, res) = (cat.as_str(), res.as_str());
    let run = |extra: &[&str]| stdout(&mbrl(&[&["--experiments", cat, "--results", res, "--threads", "1", "run", "tiny", "--quiet"], extra].concat()));
    // A failed run, its retry, and a rerun that finds the job complete (and adds nothing).
    let failed = Command::new(env!("CARGO_BIN_EXE_mbrl"))
        .env("MBRL_INJECT_PANIC", "gaussian")
        .args(["--experiments", cat, "--results", res, "run", "tiny", "--quiet", "--set", "episode_length=15"])
        .output()
        .unwrap();
    assert_eq!(failed.status.code(), Some(1));
    run(&["--set", "episode_length=15"]);
    run(&["--set", "episode_length=15"]);
    let runs = Path::new(res).join("tiny/runs");
    let files: Vec<_> = std::fs::read_dir(&runs).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(files.len(), 1);
    let record: serde_yaml::Value = serde_yaml::from_str(&std::fs::read_to_string(&files[0]).unwrap()).unwrap();
    assert_eq!(record["config"]["episode_length"], 15, "the override is in the resolved configuration");
    assert_eq!(record["overrides"][0], "episode_length=15");
    assert_eq!(record["budget"], "small");
    let runs = record["runs"].as_sequence().unwrap();
    assert_eq!(runs.len(), 2, "the failed run and the one that made the results, not the rerun that found them");
    assert!(runs[0]["outcome"].as_str().unwrap().starts_with("failed: ") && runs[0]["outcome"].as_str().unwrap().contains("injected fault"), "{:?}", runs[0]);
    let runs = &runs[1..];
    assert_eq!(runs[0]["outcome"], "complete");
    assert_eq!(runs[0]["threads"], 1);
    assert_eq!(runs[0]["mujoco"], "3.17.0");
    assert!(runs[0]["candle"].as_str().unwrap().starts_with("0."), "{:?}", runs[0]);
    assert!(runs[0]["rustc"].as_str().unwrap().starts_with("rustc "));
    assert!(runs[0]["command"].as_sequence().unwrap().iter().any(|a| a == "episode_length=15"));
    assert!(!runs[0]["git_rev"].as_str().unwrap().is_empty() && !runs[0]["host"].as_str().unwrap().is_empty());
    let table = stdout(&mbrl(&["--experiments", cat, "--results", res, "table", "tiny", "--set", "episode_length=15"]));
    assert!(table.contains(&format!("Results from revision `{}`", runs[0]["git_rev"].as_str().unwrap())), "{table}");
}

#[test]
fn diff_shows_the_cells_that_differ_between_two_budgets_or_folders() {
    let dir = common::tempdir().unwrap();
    let (cat, res) = common::tiny_catalogue(dir.path());
    let (cat, res) = (cat.as_str(), res.as_str());
    for budget in ["small", "twice"] {
        stdout(&mbrl(&["--experiments", cat, "--results", res, "run", "tiny", "--budget", budget, "--quiet"]));
    }
    let diff = stdout(&mbrl(&["--experiments", cat, "--results", res, "diff", "small", "twice"]));
    assert!(diff.contains("0 of 1 agree"), "one episode's mean is not two episodes' mean: {diff}");
    assert!(diff.contains("| tiny | gaussian / ant_walk_forward |"), "{diff}");
    let same = stdout(&mbrl(&["--experiments", cat, "diff", res, res, "--budget", "twice"]));
    assert!(same.contains("1 of 1 agree") && !same.contains("| tiny |"), "{same}");
    let err = stderr(&mbrl(&["--experiments", cat, "--results", res, "diff", "small", "nope"]));
    assert!(err.contains("no entry has a budget `nope`"), "{err}");
}
