//! The report: best-of-sweep cells, claim checks pass and fail on the numbers,
//! and figures render from stored records.

mod common;

use std::path::Path;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::job::Key;
use mbrl_amortize::report::{self, Verdict};
use mbrl_amortize::results::EpisodeRecord;

const FIG: &str = r#"
entry: figtest
title: a test figure
kind: figure
figure: {x: samples, metrics: [return, targets], best_agent: {fwd: 50}}
columns:
  - {id: fwd, label: Ant fwd, body: ant, task: walk_forward, near_optimal: 2000}
rows:
  - {id: smc, label: SMC, model: ground_truth, planner: smc, proposal: gaussian}
  - {id: smc_pt, model: pretrained, planner: smc, proposal: pretrained}
  - {id: gaussian, model: none, planner: none, proposal: gaussian}
sweep: {horizon: [10], samples: [10, 100, 1000], proposal_std: [1.0], temperature: [0.1]}
budgets:
  small: {description: test, episodes: 4, episode_length: 100}
claims:
  - {id: more, text: more samples help, kind: increases, rows: [smc], columns: [fwd], min_gap_per_step: 0.1, min_z: 3}
  - {id: low, text: far below near-optimal, kind: below_near_optimal, rows: [smc], columns: [fwd], max_fraction: 0.25, paper_episode_length: 1000, control: more}
  - {id: beat, text: beats the proposal, kind: beats, rows: [smc], baseline: gaussian, columns: [fwd], min_gap_per_step: 0.1, min_z: 3}
"#;

/// Records for every job of the entry, returns from `f(samples)` plus a small spread.
fn records(entry: &Entry, f: impl Fn(Option<usize>) -> f64) -> Vec<EpisodeRecord> {
    let mut out = vec![];
    for job in entry.plan("small").unwrap().jobs.evaluation().unwrap().iter().cloned() {
        for k in 0..job.episodes {
            out.push(EpisodeRecord {
                job_id: job.id(),
                job: job.clone(),
                episode: k,
                seed: k as u64,
                ret: f(job.params.settings.count(Key::Samples)) + k as f64,
                length: job.episode_length,
                targets: k % 2,
                warnings: 0,
                wall_s: 0.0,
                git_rev: "test".into(),
            });
        }
    }
    out
}

fn verdicts(entry: &Entry, recs: &[EpisodeRecord]) -> Vec<Verdict> {
    report::check_episodes(&entry.plan("small").unwrap(), recs).unwrap().into_iter().map(|r| r.verdict).collect()
}

#[test]
fn claims_pass_and_fail_on_the_numbers() {
    let entry = Entry::parse(FIG, Path::new("fig.yaml")).unwrap();
    // Rising with samples, well above the baseline, far below 0.25 · 2 per step.
    let rising = records(&entry, |s| s.map_or(0.0, |s| (s as f64).log10() * 10.0));
    assert_eq!(verdicts(&entry, &rising), vec![Verdict::Pass, Verdict::Pass, Verdict::Pass]);
    // Flat and high: no increase, above a quarter of near-optimal, and still beats the baseline.
    let flat = records(&entry, |s| s.map_or(0.0, |_| 80.0));
    assert_eq!(verdicts(&entry, &flat), vec![Verdict::Fail, Verdict::Fail, Verdict::Pass]);
    // No baseline results: not runnable, not failed.
    let no_base: Vec<_> = rising.iter().filter(|r| r.job.row != "gaussian").cloned().collect();
    assert!(matches!(verdicts(&entry, &no_base)[2], Verdict::NotRunnable(_)));
}

#[test]
fn a_known_failure_is_reported_as_fail_but_only_at_its_budget() {
    let text = FIG.replace(
        "{id: more, text: more samples help, kind: increases,",
        "{id: more, text: more samples help, known_failure: {small: a short set-up}, kind: increases,",
    );
    assert_ne!(text, FIG);
    let entry = Entry::parse(&text, Path::new("fig.yaml")).unwrap();
    let flat = records(&entry, |s| s.map_or(0.0, |_| 80.0));
    let v = verdicts(&entry, &flat);
    assert_eq!(v[0], Verdict::KnownFail("a short set-up".into()));
    assert!(v[0].label().starts_with("FAIL"), "{}", v[0].label());
    assert_eq!(v[1], Verdict::Fail, "other claims are unaffected");
    // A pass stays a pass.
    let rising = records(&entry, |s| s.map_or(0.0, |s| (s as f64).log10() * 10.0));
    assert_eq!(verdicts(&entry, &rising)[0], Verdict::Pass);
}

#[test]
fn best_setting_is_the_highest_mean() {
    let entry = Entry::parse(FIG, Path::new("fig.yaml")).unwrap();
    let recs = records(&entry, |s| s.map_or(0.0, |s| s as f64));
    let best = report::best_cells(&recs);
    let cell = &best[&("smc".to_string(), "fwd".to_string())];
    assert!((cell.mean - 1001.5).abs() < 1e-9, "{cell:?}");
    assert!(cell.setting.contains("S=1000"));
    assert_eq!(cell.episodes, 4);
    assert!((cell.reached_fraction - 0.5).abs() < 1e-12);
}

#[test]
fn figure_renders_png_svg_and_numbers() {
    let entry = Entry::parse(FIG, Path::new("fig.yaml")).unwrap();
    let recs = records(&entry, |s| s.map_or(0.0, |s| (s as f64).ln()));
    let dir = common::tempdir().unwrap();
    let figure = report::figure::render(&entry.plan("small").unwrap(), &recs).unwrap();
    let written = report::Reports::figures(dir.path()).figure(&entry.id, &figure).unwrap();
    assert_eq!(written.len(), 4, "png, svg, md and csv: {written:?}");
    let csv = std::fs::read_to_string(dir.path().join("figtest.csv")).unwrap();
    assert!(csv.starts_with("column,row,number of samples S,series,mean,se,"), "{csv}");
    assert_eq!(csv.lines().filter(|l| l.starts_with("fwd,smc,")).count(), 3, "{csv}");
    let md = std::fs::read_to_string(dir.path().join("figtest.md")).unwrap();
    assert_eq!(md, figure.markdown);
    for ext in ["png", "svg"] {
        let len = std::fs::metadata(dir.path().join(format!("figtest.{ext}"))).unwrap().len();
        assert!(len > 5_000, "{ext} is only {len} bytes");
    }
    let svg = std::fs::read_to_string(dir.path().join("figtest.svg")).unwrap();
    assert!(svg.contains("best agent") && svg.contains("no planning"), "legend entries missing");
    // The pre-trained row is drawn like the others.
    assert_eq!(md.lines().filter(|l| l.starts_with("| fwd | smc_pt |")).count(), 3, "{md}");
    // One line per (row, x) of the planner row, plus the baseline.
    assert_eq!(md.lines().filter(|l| l.starts_with("| fwd | smc |")).count(), 3, "{md}");
}

/// `records` with job `row` at `samples` cut to its first `keep` episodes.
fn cut(recs: &[EpisodeRecord], row: &str, samples: Option<usize>, keep: usize) -> Vec<EpisodeRecord> {
    recs.iter().filter(|r| r.job.row != row || r.job.params.settings.count(Key::Samples) != samples || r.episode < keep).cloned().collect()
}

#[test]
fn a_partial_job_never_wins_a_cell_or_decides_a_claim() {
    let entry = Entry::parse(FIG, Path::new("fig.yaml")).unwrap();
    let recs = records(&entry, |s| s.map_or(0.0, |s| s as f64));
    // The best setting (S = 1000) has run 2 of its 4 episodes.
    let partial = cut(&recs, "smc", Some(1000), 2);
    let best = report::best_cells(&partial);
    let cell = &best[&("smc".to_string(), "fwd".to_string())];
    assert!(cell.setting.contains("S=100 ") || cell.setting.ends_with("S=100"), "a partial job won: {cell:?}");
    assert!(cell.complete() && cell.partial_settings == 1, "{cell:?}");
    // The best of an unfinished sweep decides no claim.
    let v = verdicts(&entry, &partial);
    assert!(matches!(&v[2], Verdict::NotRunnable(why) if why.contains("partial")), "{v:?}");
    // A cell whose only job is partial shows as partial in the table, with its count.
    let gaussian_partial = cut(&recs, "gaussian", None, 3);
    let table = report::table::render(&entry.plan("small").unwrap(), &gaussian_partial, &[]).unwrap();
    assert!(table.markdown.contains("partial: 3 of 4 episodes"), "{}", table.markdown);
    // Its CSV line has no number, and says why.
    let line = table.csv.lines().find(|l| l.starts_with("gaussian,fwd,")).unwrap();
    assert_eq!(line, "gaussian,fwd,,,,,,,,partial: 3 of 4 episodes,,", "{}", table.csv);
    assert!(matches!(&verdicts(&entry, &gaussian_partial)[2], Verdict::NotRunnable(why) if why.contains("3 of 4")));
}

#[test]
fn a_setting_not_run_yet_leaves_the_claim_undecided() {
    let entry = Entry::parse(FIG, Path::new("fig.yaml")).unwrap();
    let recs = records(&entry, |s| s.map_or(0.0, |s| s as f64));
    // S = 1000 has not started: no record says it exists, the budget does.
    let missing: Vec<_> = recs.iter().filter(|r| !(r.job.row == "smc" && r.job.params.settings.count(Key::Samples) == Some(1000))).cloned().collect();
    let v = verdicts(&entry, &missing);
    assert!(matches!(&v[2], Verdict::NotRunnable(why) if why.contains("2 of 3 settings")), "{v:?}");
}

#[test]
fn a_single_episode_has_no_standard_error() {
    assert_eq!(report::mean_se(&[3.0]), (3.0, None));
    let entry = Entry::parse(&FIG.replace("episodes: 4", "episodes: 1"), Path::new("fig.yaml")).unwrap();
    let recs = records(&entry, |s| s.map_or(0.0, |s| s as f64));
    let best = report::best_cells(&recs);
    assert_eq!(best[&("smc".to_string(), "fwd".to_string())].se, None);
    // Before, s.e. 0 made z infinite and the claim passed on one episode.
    let v = verdicts(&entry, &recs);
    assert!(v.iter().all(|v| matches!(v, Verdict::NotRunnable(why) if why.contains("one episode"))), "{v:?}");
}

#[test]
fn a_negative_claim_is_unsupported_while_its_control_fails() {
    let entry = Entry::parse(FIG, Path::new("fig.yaml")).unwrap();
    // A broken planner: flat and low. "Far below near-optimal" holds, but
    // "more samples help", its control, fails: the claim is not supported.
    let broken = records(&entry, |_| 1.0);
    let v = verdicts(&entry, &broken);
    assert_eq!(v[0], Verdict::Fail);
    assert!(matches!(&v[1], Verdict::Unsupported(why) if why.contains("more")), "{v:?}");
    // A working planner that stays low: the control passes and so does the claim.
    let working = records(&entry, |s| s.map_or(0.0, |s| (s as f64).log10() * 10.0));
    assert_eq!(verdicts(&entry, &working)[1], Verdict::Pass);
}

/// Shards of one sweep write the same combined episode file at the same
/// moment (a cluster's array tasks finishing together): every write must
/// succeed and leave a whole file, never one writer renaming away
/// another's half-written temporary file.
#[test]
fn concurrent_writers_of_the_combined_file_all_succeed() {
    let entry = Entry::parse(FIG, Path::new("fig.yaml")).unwrap();
    let recs = records(&entry, |_| 1.0);
    let dir = common::tempdir().unwrap();
    let store = mbrl_amortize::results::Store::new(dir.path(), "figtest");
    std::thread::scope(|scope| {
        for _ in 0..4 {
            scope.spawn(|| {
                for _ in 0..25 {
                    store.save_combined("episodes-small", &recs).expect("a concurrent write of the combined file");
                }
            });
        }
    });
    let rows = std::fs::read_to_string(dir.path().join("figtest/episodes-small.csv")).unwrap().lines().count();
    assert_eq!(rows, recs.len() + 1, "a whole file: the header and every record");
}

/// `--dry-run`'s counts follow the plan, its estimate the stored rates, and
/// a part with no rate is named, never guessed.
#[test]
fn a_plans_cost_counts_its_rollouts_and_names_what_has_no_rate() {
    use mbrl_amortize::report::cost::{markdown, plan_cost, wall_on, Rates};
    let entry = Entry::parse(FIG, Path::new("figtest.yaml")).unwrap();
    let plan = entry.plan("small").unwrap();
    let dir = common::tempdir().unwrap();
    let unmeasured = plan_cost(&plan, &Rates::load(dir.path())).unwrap();
    let smc_1000 = unmeasured.iter().find(|c| c.label.starts_with("smc / fwd SMC S=1000 H=10")).unwrap_or_else(|| panic!("{unmeasured:?}"));
    assert_eq!(smc_1000.env_steps, 4 * 100);
    assert_eq!(smc_1000.physics_steps, 4 * 100 * 1000 * 10, "S × H control steps per action");
    assert_eq!(smc_1000.seconds, 0.0);
    let text = markdown(&unmeasured, 2);
    assert!(text.contains("No rate measured for") && text.contains("smc on the ant") && text.contains("not measured"), "{text}");
    // The Ant takes 5 physics steps per control step (`substeps`); SMC runs 1e6 a second here.
    std::fs::write(
        dir.path().join("bench.csv"),
        "body,what,threads,samples,horizon,physics_steps_per_s,ratio_to_raw,actions_per_s,ratio_to_rollout,ratio_to_observed\n\
         ant,mj_step (free run),1,0,0,2000000,1,NaN,NaN,NaN\nant,smc,1,100,10,1000000,0.5,1,NaN,NaN\nant,smc,2,100,10,1900000,0.5,1,NaN,NaN\n",
    )
    .unwrap();
    let measured = plan_cost(&plan, &Rates::load(dir.path())).unwrap();
    let smc = measured.iter().find(|c| c.label == smc_1000.label).unwrap();
    let substeps = mbrl_amortize::bodies::BodyKind::Ant.load().unwrap().substeps() as f64;
    let want = 400.0 * substeps / 2e6 + 4e6 * substeps / 1e6;
    assert!((smc.seconds - want).abs() < 1e-9, "{} s, want {want} s", smc.seconds);
    assert!(smc.unmeasured.is_empty(), "{:?}", smc.unmeasured);
    assert!(measured.iter().any(|c| !c.unmeasured.is_empty()), "the learned-model row has no rate");
    assert!(wall_on(&measured, 16) >= smc.seconds, "never below the longest job");
}

#[test]
fn check_strict_fails_on_the_results_of_several_builds_or_a_dirty_one() {
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("figtest.yaml");
    std::fs::write(&file, FIG).unwrap();
    let entry = Entry::parse(FIG, &file).unwrap();
    let store = mbrl_amortize::results::Store::new(&dir.path().join("results"), &entry.id);
    // Numbers every claim passes on, stored under the given revision per job.
    let store_with = |rev_of: &dyn Fn(usize) -> &'static str| {
        let rising = records(&entry, |s| s.map_or(0.0, |s| (s as f64).log10() * 10.0));
        for (i, job) in entry.plan("small").unwrap().jobs.evaluation().unwrap().iter().enumerate() {
            let recs: Vec<EpisodeRecord> = rising.iter().filter(|r| r.job_id == job.id()).map(|r| EpisodeRecord { git_rev: rev_of(i).into(), ..r.clone() }).collect();
            store.save_job(job, &recs).unwrap();
        }
    };
    let check = |strict: bool| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_mbrl"));
        cmd.arg("--results").arg(dir.path().join("results")).args(["check", file.to_str().unwrap(), "--budget", "small"]);
        if strict {
            cmd.arg("--strict");
        }
        let out = cmd.output().unwrap();
        (out.status.success(), String::from_utf8_lossy(&out.stderr).to_string())
    };
    store_with(&|_| "aaaa");
    let (ok, err) = check(true);
    assert!(ok, "one clean build passes: {err}");
    store_with(&|i| if i == 0 { "bbbb" } else { "aaaa" });
    assert!(check(false).0, "without --strict two builds only warn");
    let (ok, err) = check(true);
    assert!(!ok && err.contains("2 builds (`aaaa`, `bbbb`)"), "{err}");
    store_with(&|_| "aaaa-dirty");
    let (ok, err) = check(true);
    assert!(!ok && err.contains("`aaaa-dirty`, a build with uncommitted changes"), "{err}");
}

/// The best agent's line is scaled per column: to that column's episode
/// length in the budget, from that column's length in the paper.
#[test]
fn the_best_agent_is_scaled_column_by_column() {
    let yaml = FIG
        .replace("best_agent: {fwd: 50}}", "best_agent: {fwd: 1000, gttp: 650}, paper_episode_length_per_column: {gttp: 250}}")
        .replace(
            "  - {id: fwd, label: Ant fwd, body: ant, task: walk_forward, near_optimal: 2000}",
            "  - {id: fwd, label: Ant fwd, body: ant, task: walk_forward, near_optimal: 2000}\n  - {id: gttp, label: Ant GTTP, body: ant, task: gttp, near_optimal: 650}",
        )
        .replace("episode_length: 100}", "episode_length: 100, per_column: {gttp: {episode_length: 50}}}");
    let entry = Entry::parse(&yaml, Path::new("fig.yaml")).unwrap();
    let recs = records(&entry, |s| s.map_or(0.0, |s| (s as f64).ln()));
    let figure = report::figure::render(&entry.plan("small").unwrap(), &recs).unwrap();
    assert!(figure.markdown.contains("Ant fwd: the paper's best agent, scaled to 100 steps: 100."), "{}", figure.markdown);
    assert!(figure.markdown.contains("Ant GTTP: the paper's best agent, scaled to 50 steps: 130."), "{}", figure.markdown);
    let unknown = yaml.replace("paper_episode_length_per_column: {gttp: 250}", "paper_episode_length_per_column: {gtp: 250}");
    let err = Entry::parse(&unknown, Path::new("fig.yaml")).unwrap_err().to_string();
    assert!(err.contains("figure.paper_episode_length_per_column.gtp: no such column"), "{err}");
}
