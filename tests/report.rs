//! The report: best-of-sweep cells, claim checks pass and fail on the numbers,
//! and figures render from stored records.

use std::path::Path;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::report::{self, Verdict};
use mbrl_amortize::runner::EpisodeRecord;

const FIG: &str = r#"
entry: figtest
title: a test figure
kind: figure
figure: {x: samples, metrics: [return, targets], best_agent: {fwd: 50}}
columns:
  - {id: fwd, label: Ant fwd, body: ant, task: walk_forward, near_optimal: 2000}
rows:
  - {id: smc, label: SMC, model: ground_truth, planner: smc, proposal: gaussian}
  - {id: smc_pt, model: ground_truth, planner: smc, proposal: pretrained}
  - {id: gaussian, model: none, planner: none, proposal: gaussian}
sweep: {horizon: [10], samples: [10, 100, 1000], proposal_std: [1.0], temperature: [0.1]}
budgets:
  small: {description: test, episodes: 4, episode_length: 100}
claims:
  - {id: more, text: more samples help, kind: increases, rows: [smc], columns: [fwd], min_gap_per_step: 0.1, min_z: 3}
  - {id: low, text: far below near-optimal, kind: below_near_optimal, rows: [smc], columns: [fwd], max_fraction: 0.25, paper_episode_length: 1000}
  - {id: beat, text: beats the proposal, kind: beats, rows: [smc], baseline: gaussian, columns: [fwd], min_gap_per_step: 0.1, min_z: 3}
"#;

/// Records for every job of the entry, returns from `f(samples)` plus a small spread.
fn records(entry: &Entry, f: impl Fn(Option<usize>) -> f64) -> Vec<EpisodeRecord> {
    let mut out = vec![];
    for job in entry.expand("small").unwrap() {
        for k in 0..job.episodes {
            out.push(EpisodeRecord {
                job_id: job.id(),
                job: job.clone(),
                episode: k,
                seed: k as u64,
                ret: f(job.params.samples) + k as f64,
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
    report::check_claims(entry, "small", recs).into_iter().map(|r| r.verdict).collect()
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
    let dir = tempfile::tempdir().unwrap();
    let md = report::render_figure(&entry, "small", &recs, dir.path()).unwrap();
    for ext in ["png", "svg"] {
        let len = std::fs::metadata(dir.path().join(format!("figtest.{ext}"))).unwrap().len();
        assert!(len > 5_000, "{ext} is only {len} bytes");
    }
    let svg = std::fs::read_to_string(dir.path().join("figtest.svg")).unwrap();
    assert!(svg.contains("best agent") && svg.contains("no planning"), "legend entries missing");
    assert!(md.contains("not yet available") && md.contains("pre-trained proposal"), "{md}");
    // One line per (row, x) of the planner row, plus the baseline.
    assert_eq!(md.lines().filter(|l| l.starts_with("| fwd | smc |")).count(), 3, "{md}");
}
