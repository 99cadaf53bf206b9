//! An episode killed part-way resumes where its progress file left it and
//! ends bit-identical to one uninterrupted run: every planner (SMC, CEM with
//! a warm start, MPPI) and the proposal alone, in the paper's world, saving
//! after every step. A progress file that does not replay, was planned on
//! the other matrix-product path, or does not parse, is removed and its
//! episode starts over, with the same result.

mod common;

use std::path::{Path, PathBuf};

use mbrl_amortize::fault::KILL_AT_VAR;
use mbrl_amortize::runner::EPISODE_CHECKPOINT_VAR;

const ENTRY: &str = r#"
entry: resume_episode
title: episodes cut short and finished
seed: 4
columns:
  - {id: fwd, label: Ant fwd, body: ant, task: walk_forward}
rows:
  - {id: gaussian, model: none, planner: none, proposal: gaussian}
  - {id: smc, model: ground_truth, planner: smc, proposal: gaussian}
  - {id: cem, model: ground_truth, planner: cem, proposal: gaussian}
  - {id: mppi, model: ground_truth, planner: mppi, proposal: gaussian}
sweep: {horizon: [3], samples: [6], proposal_std: [1.0], temperature: [0.1], elite_fraction: [0.5], iterations: [2], init_std: [0.5]}
budgets:
  tiny:
    description: tiny
    episodes: 2
    episode_length: 25
    per_row: {cem: {warm_start: [true]}}
"#;

/// Runs the entry (these rows only, if any), with a kill at `kill_at` if
/// given; saves after every step. Returns whether it was killed, and its stderr.
fn run(file: &Path, results: &Path, rows: Option<&str>, kill_at: Option<u64>) -> (bool, String) {
    let mut args = vec!["run", file.to_str().unwrap(), "--budget", "tiny", "--quiet"];
    if let Some(rows) = rows {
        args.extend(["--rows", rows]);
    }
    let mut cmd = common::mbrl(results, &args);
    cmd.env("RAYON_NUM_THREADS", "2").env(EPISODE_CHECKPOINT_VAR, "0");
    if let Some(n) = kill_at {
        cmd.env(KILL_AT_VAR, format!("act:{n}"));
    }
    let out = cmd.output().unwrap();
    let killed = std::os::unix::process::ExitStatusExt::signal(&out.status) == Some(9);
    assert!(killed || out.status.success(), "the run failed: {}", String::from_utf8_lossy(&out.stderr));
    (killed, String::from_utf8_lossy(&out.stderr).to_string())
}

/// Every job file's rows without wall-clock times, and every trace file whole.
fn files(results: &Path) -> Vec<(String, Vec<String>)> {
    let dir = results.join("resume_episode");
    let mut out = vec![];
    let mut jobs: Vec<PathBuf> = std::fs::read_dir(dir.join("jobs")).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == "csv")).collect();
    jobs.sort();
    for p in jobs {
        out.push((p.file_name().unwrap().to_string_lossy().to_string(), common::csv_rows_without_wall(&p)));
    }
    let mut traces: Vec<PathBuf> = std::fs::read_dir(dir.join("traces")).unwrap().flat_map(|d| std::fs::read_dir(d.unwrap().path()).unwrap()).map(|e| e.unwrap().path()).collect();
    traces.sort();
    for p in traces {
        let name = p.strip_prefix(&dir).unwrap().display().to_string();
        out.push((name, std::fs::read_to_string(&p).unwrap().lines().map(String::from).collect()));
    }
    out
}

fn progress_files(results: &Path) -> Vec<PathBuf> {
    let jobs = results.join("resume_episode/jobs");
    let Ok(entries) = std::fs::read_dir(jobs) else { return vec![] };
    entries.map(|e| e.unwrap().path()).filter(|p| p.to_string_lossy().ends_with(".progress.json")).collect()
}

#[test]
fn an_episode_killed_part_way_resumes_and_ends_bit_identical() {
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("resume.yaml");
    std::fs::write(&file, ENTRY).unwrap();
    let (once, killed) = (dir.path().join("once"), dir.path().join("killed"));
    assert!(!run(&file, &once, None, None).0);
    let uninterrupted = files(&once);
    assert_eq!(uninterrupted.len(), 4 + 8, "four job files and eight traces");
    // One row at a time, so that every planner is cut short mid-episode:
    // each row's two episodes are 50 steps.
    let (mut kills, mut resumes) = (0, 0);
    for row in ["gaussian", "smc", "cem", "mppi"] {
        for at in [9, 30, 6] {
            let (was_killed, stderr) = run(&file, &killed, Some(row), Some(at));
            assert!(was_killed, "row {row}: the kill at act:{at} did not land");
            kills += 1;
            assert!(!progress_files(&killed).is_empty(), "row {row}: a kill at act:{at}, mid-episode, left no progress file");
            resumes += stderr.matches("resumes at step").count();
            if at == 9 {
                let status = common::mbrl(&killed, &["status", file.to_str().unwrap(), "--budget", "tiny"]).output().unwrap();
                let line = format!("| {row} | fwd | 0 | 1 | 0 | 0 |");
                assert!(String::from_utf8_lossy(&status.stdout).contains(&line), "an episode in progress is a start: {}", String::from_utf8_lossy(&status.stdout));
            }
        }
        let (_, stderr) = run(&file, &killed, Some(row), None);
        resumes += stderr.matches("resumes at step").count();
    }
    assert_eq!((kills, resumes), (12, 12), "every kill is followed by a resume");
    assert!(progress_files(&killed).is_empty(), "a finished job keeps no progress file");
    assert_eq!(files(&killed), uninterrupted, "the episodes differ from the uninterrupted run's");
}

/// Cuts the SMC job's first episode short at its 10th step.
fn cut_short(file: &Path, results: &Path) -> PathBuf {
    assert!(run(file, results, Some("smc"), Some(10)).0, "the kill did not land");
    let saved = progress_files(results);
    assert_eq!(saved.len(), 1);
    saved[0].clone()
}

#[test]
fn a_progress_file_that_does_not_replay_or_parse_is_set_aside() {
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("resume.yaml");
    std::fs::write(&file, ENTRY).unwrap();
    let once = dir.path().join("once");
    run(&file, &once, Some("smc"), None);
    let uninterrupted = files(&once);

    let tampered = dir.path().join("tampered");
    let path = cut_short(&file, &tampered);
    let mut p: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let steps = p["rewards"].as_array().unwrap().len();
    assert!(steps >= 8, "{steps} steps saved before the kill at the 10th");
    p["rewards"][3] = serde_json::json!(p["rewards"][3].as_f64().unwrap() + 1e-9);
    std::fs::write(&path, p.to_string()).unwrap();
    let (_, stderr) = run(&file, &tampered, Some("smc"), None);
    assert!(stderr.contains("removed, its step 3 replays to reward") && stderr.contains("starts over"), "{stderr}");
    assert_eq!(files(&tampered), uninterrupted);

    let other_path = dir.path().join("other-path");
    let path = cut_short(&file, &other_path);
    let mut p: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    p["git_rev"] = serde_json::json!(format!("{}+gemm-native", p["git_rev"].as_str().unwrap()));
    std::fs::write(&path, p.to_string()).unwrap();
    let (_, stderr) = run(&file, &other_path, Some("smc"), None);
    assert!(stderr.contains("on the other matrix-product path") && stderr.contains("starts over"), "{stderr}");
    assert_eq!(files(&other_path), uninterrupted);

    let garbled = dir.path().join("garbled");
    let path = cut_short(&file, &garbled);
    std::fs::write(&path, "{\"job_id\": ").unwrap();
    let (_, stderr) = run(&file, &garbled, Some("smc"), None);
    assert!(stderr.contains("removed, it does not parse"), "{stderr}");
    assert_eq!(files(&garbled), uninterrupted);
}
