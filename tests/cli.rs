//! The command line: `list` shows every entry's status, an entry none of
//! whose columns runs says why and fails, `check` on the folder reports
//! every claim.

mod common;

use std::process::Command;

fn mbrl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mbrl")).current_dir(env!("CARGO_MANIFEST_DIR")).args(args).output().unwrap()
}

#[test]
fn list_shows_every_entry_with_its_status() {
    let out = mbrl(&["list", "experiments"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 19, "{text}");
    let line = |id: &str| text.lines().find(|l| l.starts_with(&format!("{id} "))).unwrap_or_else(|| panic!("{id} missing: {text}")).to_string();
    assert!(line("fig8").contains("runnable now"), "{}", line("fig8"));
    assert!(line("table1").ends_with("runnable now"), "every row of Table 1 runs: {}", line("table1"));
    assert!(line("fig2").ends_with("runnable now"), "all four series plan or not: {}", line("fig2"));
    assert!(line("fig10").ends_with("runnable now"), "{}", line("fig10"));
    assert!(line("fig3").ends_with("runnable now"), "{}", line("fig3"));
    assert!(line("fig14").ends_with("runnable now"), "Fig. 3's amortised-policy panels: {}", line("fig14"));
    assert!(line("fig17").ends_with("runnable now"), "{}", line("fig17"));
    assert!(line("fig20").ends_with("runnable now"), "the DM Control Suite: {}", line("fig20"));
    assert!(line("planners").ends_with("runnable now"), "SMC, CEM and MPPI: {}", line("planners"));
}

#[test]
fn an_entry_whose_every_column_is_left_out_says_why_and_fails() {
    let dir = common::tempdir().unwrap();
    let yaml = dir.path().join("fig99.yaml");
    std::fs::write(
        &yaml,
        "entry: fig99\ntitle: left out\ncolumns: [{id: stand, label: Humanoid stand, body: humanoid, task: stand}]\n\
         rows: [{id: gaussian, model: none, planner: none, proposal: gaussian}]\n\
         budgets: {small: {description: tiny, episodes: 1, episode_length: 5}}\n",
    )
    .unwrap();
    let out = mbrl(&["--results", dir.path().to_str().unwrap(), "run", yaml.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("fig99") && err.contains("STAND task on the HUMANOID body") && err.contains("egocentric"), "{err}");
    let out = mbrl(&["--results", dir.path().to_str().unwrap(), "table", yaml.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(std::fs::read_dir(dir.path()).unwrap().all(|e| !e.unwrap().path().extension().is_some_and(|x| x == "md")), "a placeholder table was written");
}

#[test]
fn a_kind_of_entry_that_does_not_exist_is_named_with_the_ones_that_do() {
    let dir = common::tempdir().unwrap();
    let yaml = dir.path().join("fig99.yaml");
    std::fs::write(&yaml, "entry: fig99\ntitle: named only\nkind: described\nneeds: [learning]\n").unwrap();
    let out = mbrl(&["--results", dir.path().to_str().unwrap(), "figure", yaml.to_str().unwrap(), "--out", dir.path().to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("fig99.yaml") && err.contains("described") && err.contains("learning"), "{err}");
    assert!(std::fs::read_dir(dir.path()).unwrap().all(|e| !e.unwrap().path().extension().is_some_and(|x| x == "png")), "a placeholder plot was written");
}

#[test]
fn check_on_the_folder_reports_every_claim() {
    let dir = common::tempdir().unwrap();
    let out = mbrl(&["--results", dir.path().to_str().unwrap(), "check", "experiments", "--budget", "small"]);
    // Nothing was run here: every claim is "not runnable yet", none failed.
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report = std::fs::read_to_string(dir.path().join("claims.md")).unwrap();
    for n in 1..=8 {
        assert!(report.contains(&format!("| C{n}")), "C{n} missing from the summary");
    }
    assert!(report.contains("| C6-early-ant | fig2 | small | not runnable yet: mpc_mpo on ant_gttp, seed 0: not run yet |"), "{report}");
    assert!(report.contains("| C8-model | fig3 | small | not runnable yet: finetune on ant_gttp_to_gttp, seed 0: not run yet |  |"), "{report}");
    assert!(report.contains("| C8-finetune | fig3 | small | not runnable yet: budget small runs none of its columns"), "{report}");
    assert!(!report.contains("FAIL"));
}

#[test]
fn slurm_writes_an_array_of_shards_and_a_dependent_check() {
    let dir = common::tempdir().unwrap();
    let out = mbrl(&["--results", dir.path().to_str().unwrap(), "slurm", "tests/fixtures/slurm.yaml", "--shards", "3", "--cpus-per-task", "2", "--time", "01:00:00", "--mem", "2G"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let folder = dir.path().join("slurm_test/slurm/small");
    let array = std::fs::read_to_string(folder.join("array.sbatch")).unwrap();
    for want in ["#SBATCH --array=0-2", "#SBATCH --requeue", "#SBATCH --cpus-per-task=2", "#SBATCH --time=01:00:00", "#SBATCH --mem=2G", "--shard \"${SLURM_ARRAY_TASK_ID}/3\"", "--threads \"${SLURM_CPUS_PER_TASK:-1}\"", "logs/%A_%a.out"] {
        assert!(array.contains(want), "no `{want}` in\n{array}");
    }
    let finish = std::fs::read_to_string(folder.join("finish.sbatch")).unwrap();
    assert!(finish.contains(" table ") && finish.contains(" check "), "{finish}");
    // Overrides reach every task and the finishing job.
    let set = mbrl(&["--results", dir.path().to_str().unwrap(), "slurm", "tests/fixtures/slurm.yaml", "--shards", "2", "--set", "episodes=1"]);
    assert!(set.status.success(), "{}", String::from_utf8_lossy(&set.stderr));
    let overridden = std::fs::read_dir(dir.path().join("slurm_test/slurm")).unwrap().map(|e| e.unwrap().path()).find(|p| p.file_name().unwrap() == "small@episodes=1").expect("a folder of its own");
    for script in ["array.sbatch", "finish.sbatch"] {
        let text = std::fs::read_to_string(overridden.join(script)).unwrap();
        assert!(text.contains("--set 'episodes=1'"), "{script}: {text}");
    }
    let bad = mbrl(&["--results", dir.path().to_str().unwrap(), "slurm", "tests/fixtures/slurm.yaml", "--shards", "3", "--budget", "nope"]);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("nope"));
    let bad = mbrl(&["run", "tests/fixtures/slurm.yaml", "--shard", "3/3"]);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("I/N"));
}
