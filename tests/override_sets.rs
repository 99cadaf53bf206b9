//! Runs under `--set` are runs of their own: every command that reads
//! results lists the override sets stored for a budget, shows one when its
//! flags name it (in any order), and writes what it makes of one beside the
//! plain run's files under a name that carries the set.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn mbrl(cat: &str, res: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mbrl")).args(["--experiments", cat, "--results", res, "--threads", "1"]).args(args).output().unwrap()
}

fn ok(out: Output) -> (String, String) {
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{err}");
    (String::from_utf8(out.stdout).unwrap(), err)
}

const SET: [&str; 4] = ["--set", "episode_length=15", "--set", "episodes=2"];
/// The same set, its flags in the other order.
const SAME_SET: [&str; 4] = ["--set", "episodes=2", "--set", "episode_length=15"];
const FLAGS: &str = "--set episode_length=15 --set episodes=2";

fn with<'a>(args: &[&'a str], set: &[&'a str]) -> Vec<&'a str> {
    [args, set].concat()
}

#[test]
fn a_run_under_overrides_is_listed_shown_and_written_under_its_own_name() {
    let dir = common::tempdir().unwrap();
    let (cat, res) = common::tiny_catalogue(dir.path());
    let (cat, res) = (cat.as_str(), res.as_str());
    ok(mbrl(cat, res, &["run", "tiny", "--quiet"]));
    ok(mbrl(cat, res, &with(&["run", "tiny", "--quiet"], &SET)));

    // The plain status shows the plain run's job and lists the set.
    let (plain, _) = ok(mbrl(cat, res, &["status", "tiny"]));
    assert!(plain.contains("| **all** | | 1 | 0 | 0 | 0 |"), "{plain}");
    assert!(plain.contains(&format!("- `{FLAGS}`: 1 job")), "the plain status lists the stored set: {plain}");
    assert!(!plain.contains("Overrides: "), "{plain}");
    // Named by its flags, in either order, the set is shown, headed by them.
    let (shown, _) = ok(mbrl(cat, res, &with(&["status", "tiny"], &SAME_SET)));
    assert!(shown.contains("| **all** | | 1 | 0 | 0 | 0 |") && shown.contains(&format!("Overrides: `{FLAGS}`")), "{shown}");
    assert!(!shown.contains(&format!("- `{FLAGS}`")), "the set shown is not listed again as another: {shown}");
    let (json, _) = ok(mbrl(cat, res, &["status", "tiny", "--json"]));
    let json: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(json["override_sets"][0]["flags"], FLAGS, "{json}");
    assert_eq!(json["override_sets"][0]["jobs"], 1);
    assert_eq!(json["overrides"].as_array().map(Vec::len), Some(0));

    // Tables: the plain one and the set's side by side; the set's names its overrides.
    let tables = Path::new(res).join("tiny");
    let (_, err) = ok(mbrl(cat, res, &["table", "tiny"]));
    assert!(err.contains(FLAGS), "the plain table's command lists the set: {err}");
    ok(mbrl(cat, res, &with(&["table", "tiny"], &SAME_SET)));
    let plain = std::fs::read_to_string(tables.join("tiny.md")).unwrap();
    let set = std::fs::read_to_string(tables.join("tiny@episode_length=15,episodes=2.md")).unwrap();
    assert!(plain.contains("over 1 episodes of 20 steps") && !plain.contains("Overrides"), "the set's table left the plain one alone: {plain}");
    assert!(set.contains(&format!("Overrides: `{FLAGS}`")) && set.contains("over 2 episodes of 15 steps"), "{set}");
    let tex = std::fs::read_to_string(tables.join("tiny@episode_length=15,episodes=2.tex")).unwrap();
    assert!(tex.starts_with(&format!("% Overrides: {FLAGS}")), "{tex}");
    assert!(tables.join("tiny@episode_length=15,episodes=2.csv").exists());

    // Claims under the set are written beside the plain run's, headed by the set.
    ok(mbrl(cat, res, &with(&["check", "tiny"], &SET)));
    let claims = std::fs::read_to_string(tables.join("claims@episode_length=15,episodes=2.md")).unwrap();
    assert!(claims.contains(&format!("Overrides: `{FLAGS}`")), "{claims}");
    assert!(!tables.join("claims.md").exists(), "a check under overrides wrote the plain run's claims file");

    // The report page shows the set's table under the plain run's, headed by its flags.
    let figures = dir.path().join("no-figures");
    std::fs::create_dir_all(&figures).unwrap();
    ok(mbrl(cat, res, &["report", "--budget", "small", "--figures", figures.to_str().unwrap()]));
    let page = std::fs::read_to_string(Path::new(res).join("index.html")).unwrap();
    let (plain, under) = page.split_once(&format!("<h4>Under <code>{FLAGS}</code> (1 job)</h4>")).unwrap_or_else(|| panic!("no section for the set: {page}"));
    assert!(plain.contains("over 1 episodes of 20 steps"), "the plain run's table comes first");
    assert!(under.contains("over 2 episodes of 15 steps"), "the set's table is shown under its heading");
}

#[test]
fn a_set_that_changes_no_job_lists_the_jobs_it_ran_and_a_damaged_record_only_warns() {
    let dir = common::tempdir().unwrap();
    let (cat, res) = common::tiny_catalogue(dir.path());
    let (cat, res) = (cat.as_str(), res.as_str());
    // `small` already runs 1 episode: the set plans the plain run's job. It
    // ran under the set, so the set lists it; the plain run then finds it complete.
    ok(mbrl(cat, res, &["run", "tiny", "--quiet", "--set", "episodes=1"]));
    ok(mbrl(cat, res, &["run", "tiny", "--quiet"]));
    let (plain, _) = ok(mbrl(cat, res, &["status", "tiny"]));
    assert!(plain.contains("| **all** | | 1 | 0 | 0 | 0 |") && plain.contains("- `--set episodes=1`: 1 job"), "{plain}");
    std::fs::write(Path::new(res).join("tiny/runs/0000000000000000.yaml"), "{ not: [a record").unwrap();
    let (plain, err) = ok(mbrl(cat, res, &["status", "tiny"]));
    assert!(plain.contains("- `--set episodes=1`: 1 job"), "{plain}");
    assert!(err.contains("warning: override sets: skipped") && err.contains("0000000000000000.yaml"), "{err}");
}
