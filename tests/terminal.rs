//! On a terminal the runner draws progress bars, and each finished job's
//! line is printed above them (without a terminal, the lines alone).
//! Run under util-linux's `script`, which gives the command a terminal.

mod common;

use std::process::Command;

#[test]
fn on_a_terminal_each_finished_jobs_line_prints_above_the_bars() {
    if Command::new("script").arg("--version").output().is_err() {
        panic!("util-linux's `script` is missing (fix: apt-get install bsdutils)");
    }
    let dir = common::tempdir().unwrap();
    let (cat, res) = common::tiny_catalogue(dir.path());
    let command = format!("{} --experiments {cat} --results {res} --threads 1 run tiny", env!("CARGO_BIN_EXE_mbrl"));
    let out = Command::new("script").args(["-qec", &command, "/dev/null"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("jobs ["), "no progress bar: the command did not see a terminal: {text}");
    assert!(text.contains("tiny: gaussian / ant_walk_forward") && text.contains("over 1 episodes") && text.contains("0 jobs left"), "no line for the finished job: {text}");
}
