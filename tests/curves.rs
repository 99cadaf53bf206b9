//! Learning-curve figures: mean ± s.e. over seeds from stored curves,
//! partial curves reported and not drawn, and a learning entry's claims
//! checked over the curves (a partial curve deciding none). Fake curves
//! only: no simulation, no training.

mod common;

use std::path::Path;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::job::TrainSpec;
use mbrl_amortize::report::{self, Reports, Verdict};
use mbrl_amortize::results::{CurvePoint, Store};

const ENTRY: &str = r#"
entry: curvetest
title: a test learning figure
kind: learning
needs: [learning]
columns:
  - {id: ant_gttp, label: Ant GTTP, body: ant, task: gttp}
  - {id: ant_walk_forward, label: Ant fwd, body: ant, task: walk_forward}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return, targets_reached]
  seeds: 4
  reference: {ant_gttp: 60}
  series:
    - {id: mpo, label: MPO, settings: {beta: 0, p_plan: 0}}
    - {id: mpc_mpo, label: MPC+MPO, settings: {beta: 0, p_plan: 0.5}}
    - {id: mpo_bc, label: MPO+BC, settings: {beta: [0.01, 0.1], p_plan: 0}}
  budgets:
    small:
      description: two seeds, 2000 steps, a point every 1000.
      seeds: 2
      env_steps: 2000
      episode_length: 100
      eval_every: 1000
      checkpoint_every: 1000
    gttp_only:
      description: the same runs, the GTTP column alone.
      seeds: 2
      env_steps: 2000
      episode_length: 100
      eval_every: 1000
      checkpoint_every: 1000
      columns: [ant_gttp]
claims:
  - {id: mpc, text: MPC+MPO beats MPO, kind: beats, rows: [mpc_mpo], baseline: mpo, columns: [ant_gttp], metric: actor_return, min_gap_per_step: 0.0, min_z: 2.0}
  - {id: bc, text: MPO+BC beats MPO, kind: beats, rows: [mpo_bc], baseline: mpo, columns: [ant_gttp], metric: proposal_return, min_gap_per_step: 0.0, min_z: 2.0}
  - {id: mpo_wins, text: MPO beats MPC+MPO, kind: beats, rows: [mpo], baseline: mpc_mpo, columns: [ant_gttp], metric: actor_return, min_gap_per_step: 0.0, min_z: 2.0}
  - {id: late, text: MPC+MPO beats MPO at the end, kind: beats, rows: [mpc_mpo], baseline: mpo, columns: [ant_gttp], metric: actor_return, env_steps: [1500, 2000], min_gap_per_step: 0.15, min_z: 2.0}
  - {id: walking, text: BC changes walking little, kind: ratio, rows: [mpo_bc], baseline: mpo, columns: [ant_walk_forward], metric: actor_return, min_ratio: 0.8, max_ratio: 1.25, control: mpc}
  - {id: both_columns, text: MPC+MPO beats MPO on both tasks, kind: beats, rows: [mpc_mpo], baseline: mpo, columns: [ant_gttp, ant_walk_forward], metric: actor_return, min_gap_per_step: 0.0, min_z: 2.0}
  - {id: elsewhere_only, text: MPO beats MPC+MPO on the GTTP-only budget, kind: beats, rows: [mpo], baseline: mpc_mpo, columns: [ant_gttp], metric: actor_return, min_gap_per_step: 0.0, min_z: 2.0, budgets: [gttp_only]}
"#;

fn entry() -> Entry {
    Entry::parse(ENTRY, Path::new("curvetest.yaml")).unwrap()
}

/// A curve whose numbers say which job and seed it is: at step s of seed k,
/// actor return base + s/100 + 4k and proposal return base/2 + s/200 + k,
/// base 10 for MPO and 20 + 100β otherwise (MPC+MPO: 20).
fn fake_curve(job: &TrainSpec, seed_index: u64, up_to: u64) -> Vec<CurvePoint> {
    let base = if job.series == "mpo" { 10.0 } else { 20.0 + 100.0 * job.learner.bc_weight };
    let k = seed_index as f64;
    (0..=up_to)
        .step_by(job.length.eval_every as usize)
        .map(|s| CurvePoint {
            env_steps: s,
            actor_return: (s > 0).then(|| base + s as f64 / 100.0 + 4.0 * k),
            actor_targets: (s > 0).then(|| if job.task.name() == "gttp" { 1.0 + k } else { 0.0 }),
            proposal_return: base / 2.0 + s as f64 / 200.0 + k,
            proposal_targets: 0.0,
            ..CurvePoint::default()
        })
        .collect()
}

/// Stores every job's curve; the second seed of MPO+BC (β = 0.1) on GTTP
/// stops halfway; on walking the second seed's points lie 3 steps past
/// their multiples of `eval_every`.
fn store_curves(entry: &Entry, results: &Path) -> Store {
    let store = Store::new(results, &entry.id);
    for job in entry.plan("small").unwrap().jobs.training().unwrap().iter().cloned() {
        let seed_index = job.seed - entry.seed;
        let halfway = job.series == "mpo_bc" && job.learner.bc_weight == 0.1 && job.column == "ant_gttp" && seed_index == 1;
        let up_to = if halfway { job.length.env_steps / 2 } else { job.length.env_steps };
        let mut curve = fake_curve(&job, seed_index, up_to);
        if job.column == "ant_walk_forward" && seed_index == 1 {
            // As when episodes end early: each point a few steps past its multiple.
            curve.iter_mut().filter(|p| p.env_steps > 0).for_each(|p| p.env_steps += 3);
        }
        store.save_curve(&job, &curve, "test").unwrap();
    }
    store
}

/// Renders the stored fake curves; returns the Markdown and the folder (`figures/` in it).
fn rendered() -> (String, common::TempDir) {
    let (entry, dir) = (entry(), common::tempdir().unwrap());
    let store = store_curves(&entry, &dir.path().join("results"));
    let figure = report::figure(&entry.plan("small").unwrap(), &store).unwrap();
    Reports::figures(&dir.path().join("figures")).figure(&entry.id, &figure).unwrap();
    (figure.markdown, dir)
}

#[test]
fn the_markdown_has_the_mean_and_standard_error_over_two_seeds() {
    let (md, dir) = rendered();
    let figures = dir.path().join("figures");
    // MPO at 2000 steps: actor 30 and 34 (s.e. 2), proposal 15 and 16 (s.e. 0.5);
    // walking has no targets.
    assert!(md.contains("| MPO | ant_walk_forward | β=0 | 2000 | 32.0 ± 2.0 | 15.5 ± 0.5 | – | 2 |"), "{md}");
    // On GTTP targets 1 and 2 per episode; no actor episode before the first step.
    assert!(md.contains("| MPO | ant_gttp | β=0 | 2000 | 32.0 ± 2.0 | 15.5 ± 0.5 | 1.50 ± 0.50 | 2 |"), "{md}");
    assert!(md.contains("| MPO | ant_gttp | β=0 | 0 | – | 5.5 ± 0.5 | – | 2 |"), "{md}");
    // Each β of a swept series is a line of its own.
    assert!(md.contains("| MPO+BC (β = 0.01) | ant_gttp | β=0.01 | 2000 | 43.0 ± 2.0 |"), "{md}");
    // MPC+MPO at 2000 steps: seeds 40 and 44.
    assert!(md.contains("| MPC+MPO | ant_gttp | β=0 | 2000 | 42.0 ± 2.0 |"), "{md}");
    assert!(md.contains("ant_gttp: the paper's reference: 60."), "{md}");
    assert_eq!(std::fs::read_to_string(figures.join("curvetest.md")).unwrap(), md);
    // The same numbers as CSV, one line per point and metric.
    let csv = std::fs::read_to_string(figures.join("curvetest.csv")).unwrap();
    assert!(csv.lines().any(|l| l == "mpo,β=0,ant_walk_forward,2000,actor_return,32,2,2"), "{csv}");
    for ext in ["png", "svg"] {
        let len = std::fs::metadata(figures.join(format!("curvetest.{ext}"))).map(|m| m.len()).unwrap_or(0);
        assert!(len > 1000, "curvetest.{ext}: {len} bytes");
    }
    let svg = std::fs::read_to_string(figures.join("curvetest.svg")).unwrap();
    assert!(svg.contains("policy&apos;s mean action alone") || svg.contains("policy's mean action alone"), "no legend in the SVG");
}

/// The (x, y) of an SVG text element whose content is `text`.
fn svg_text_at(svg: &str, text: &str) -> (f64, f64) {
    // plotters writes a text element's content on a line of its own.
    let end = svg.find(&format!(">\n{text}\n</text>")).unwrap_or_else(|| panic!("no text `{text}` in the SVG"));
    let tag = &svg[svg[..end].rfind("<text").unwrap()..end];
    let attr = |name: &str| {
        let from = tag.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
        tag[from..from + tag[from..].find('"').unwrap()].parse::<f64>().unwrap()
    };
    (attr("x"), attr("y"))
}

#[test]
fn six_panels_are_a_grid_of_three_rows_of_two_at_the_read_width_in_column_order() {
    let labels = ["Ant GTTP", "Ant fwd", "Ant bwd", "OP3 GTTP", "OP3 fwd", "OP3 bwd"];
    let yaml = ENTRY.replace("[actor_return, proposal_return, targets_reached]", "[actor_return, proposal_return]").replace(
        "  - {id: ant_walk_forward, label: Ant fwd, body: ant, task: walk_forward}\n",
        "  - {id: ant_walk_forward, label: Ant fwd, body: ant, task: walk_forward}\n  - {id: ant_walk_backward, label: Ant bwd, body: ant, task: walk_backward}\n  - {id: op3_gttp, label: OP3 GTTP, body: op3, task: gttp}\n  - {id: op3_walk_forward, label: OP3 fwd, body: op3, task: walk_forward}\n  - {id: op3_walk_backward, label: OP3 bwd, body: op3, task: walk_backward}\n",
    );
    let (entry, dir) = (Entry::parse(&yaml, Path::new("curvetest.yaml")).unwrap(), common::tempdir().unwrap());
    assert_eq!(entry.columns.len(), 6);
    let store = store_curves(&entry, &dir.path().join("results"));
    let figure = report::figure(&entry.plan("small").unwrap(), &store).unwrap();
    Reports::figures(&dir.path().join("figures")).figure(&entry.id, &figure).unwrap();
    let png = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(dir.path().join("figures/curvetest.png")).unwrap())).read_info().unwrap();
    let (width, height) = (png.info().width, png.info().height);
    // Read at 1000 px, the figure is not scaled down: its smallest text keeps its size.
    assert!(width <= report::layout::READ_WIDTH, "{width} px wide");
    assert!(height > 3 * report::layout::PANEL_HEIGHT && height < 4 * report::layout::PANEL_HEIGHT, "three rows of panels: {height} px");
    // Each column's panel in the catalogue's order: left, right, then the next row.
    let svg = std::fs::read_to_string(dir.path().join("figures/curvetest.svg")).unwrap();
    let at: Vec<(f64, f64)> = labels.iter().map(|l| svg_text_at(&svg, &format!("{l}: episode return"))).collect();
    for (k, (x, y)) in at.iter().enumerate() {
        let (row, col) = (k / 2, k % 2);
        assert!((*x < 500.0) == (col == 0), "{} in column {col}: x = {x}", labels[k]);
        if k >= 2 {
            assert!(*y > at[k - 2].1 + 300.0, "{} a row below {}: y {y} vs {}", labels[k], labels[k - 2], at[k - 2].1);
        }
        if col == 1 {
            assert_eq!(*y, at[k - 1].1, "{} beside {} in row {row}", labels[k], labels[k - 1]);
        }
    }
}

#[test]
fn a_partial_curve_is_reported_and_not_counted() {
    let (md, _dir) = rendered();
    assert!(md.contains("MPO+BC (β = 0.1) on ant_gttp, seed 1") && md.contains("partial: 1000 of 2000 env steps"), "{md}");
    // The complete seed alone: base 30, seed 0, so 50 at 2000 steps, with no s.e.
    assert!(md.contains("| MPO+BC (β = 0.1) | ant_gttp | β=0.1 | 2000 | 50.0 ± n/a | 25.0 ± n/a | 1.00 ± n/a | 1 |"), "{md}");
    // Both seeds on walking, each point matched by its nominal step.
    assert!(md.contains("| MPO+BC (β = 0.1) | ant_walk_forward | β=0.1 | 1000 | 42.0 ± 2.0 |"), "{md}");
    assert!(md.contains("| MPO+BC (β = 0.1) | ant_walk_forward | β=0.1 | 2000 | 52.0 ± 2.0 |"), "{md}");
}

#[test]
fn without_a_complete_curve_it_says_to_run_first() {
    let (entry, dir) = (entry(), common::tempdir().unwrap());
    let store = Store::new(&dir.path().join("results"), &entry.id);
    let plan = entry.plan("small").unwrap();
    let job = &plan.jobs.training().unwrap()[0];
    store.save_curve(job, &fake_curve(job, 0, 1000), "test").unwrap();
    let err = report::figure(&plan, &store).err().expect("no complete curve").to_string();
    assert!(err.contains("no complete learning curve") && err.contains("mbrl run curvetest.yaml --budget small"), "{err}");
    assert!(!dir.path().join("figures/curvetest.png").exists());
}

#[test]
fn learning_claims_are_checked_over_the_curves() {
    let (entry, dir) = (entry(), common::tempdir().unwrap());
    let store = store_curves(&entry, &dir.path().join("results"));
    let plan = entry.plan("small").unwrap();
    let runs: Vec<_> = plan.jobs.training().unwrap().iter().map(|j| (j.clone(), store.load_curve(j).unwrap())).collect();
    let results = report::check_curves(&plan, &runs).unwrap();
    assert_eq!(report::check(&plan, &store).unwrap().iter().map(|r| &r.verdict).collect::<Vec<_>>(), results.iter().map(|r| &r.verdict).collect::<Vec<_>>());
    let verdict = |id: &str| results.iter().find(|r| r.id == id).unwrap();
    // Per seed the mean over the points with an actor return (1000, 2000):
    // MPC+MPO 35 and 39, MPO 25 and 29: a gap of 10 on each seed.
    let mpc = verdict("mpc");
    assert_eq!(mpc.verdict, Verdict::Pass, "{mpc:?}");
    assert!(mpc.evidence[0].contains("mpc_mpo 37.0 ± 2.0 vs mpo 27.0 ± 2.0") && mpc.evidence[0].contains("per-seed gaps 10.0, 10.0"), "{mpc:?}");
    assert_eq!(verdict("mpo_wins").verdict, Verdict::Fail);
    // Window [1500, 2000]: the point at 2000 alone, 42 vs 32, a gap of 0.1 per
    // step, short of the 0.15 asked.
    let late = verdict("late");
    assert_eq!(late.verdict, Verdict::Fail, "{late:?}");
    assert!(late.evidence[0].contains("mpc_mpo 42.0 ± 2.0 vs mpo 32.0 ± 2.0") && late.evidence[0].contains("0.100/step"), "{late:?}");
    // One β of MPO+BC has a partial seed: the claim is undecided, even though the other β is complete.
    assert!(matches!(&verdict("bc").verdict, Verdict::NotRunnable(why) if why.contains("mpo_bc on ant_gttp, seed 1: 1000 of 2000")), "{:?}", verdict("bc"));
    // Walking: MPO+BC at its best β (0.1: 50, 54 per seed at the two points' mean) over MPO's 27: outside [0.8, 1.25].
    assert_eq!(verdict("walking").verdict, Verdict::Fail, "{:?}", verdict("walking"));
    // Without runs every claim is undecided, none fails.
    let none = report::check_curves(&plan, &[]).unwrap();
    assert!(none.iter().all(|r| matches!(r.verdict, Verdict::NotRunnable(_))), "{none:?}");
    // Nor at a budget the entry lacks.
    assert!(report::check_without_results(&entry, "paper").iter().all(|r| matches!(r.verdict, Verdict::NotRunnable(_))));
}

#[test]
fn a_budget_decides_a_claim_on_its_columns_and_a_claim_meaningful_elsewhere_only_indicates() {
    let (entry, dir) = (entry(), common::tempdir().unwrap());
    let store = store_curves(&entry, &dir.path().join("results"));
    let check = |budget: &str| report::check(&entry.plan(budget).unwrap(), &store).unwrap();
    let find = |results: &[report::ClaimResult], id: &str| results.iter().find(|r| r.id == id).unwrap().clone();
    // The GTTP-only budget decides the two-column claim on GTTP, and says so.
    let gttp = check("gttp_only");
    let both = find(&gttp, "both_columns");
    assert_eq!(both.verdict, Verdict::Pass, "{both:?}");
    assert!(both.evidence.iter().any(|e| e.contains("decided on ant_gttp only: budget gttp_only does not run ant_walk_forward")), "{both:?}");
    // A walking-only claim is not runnable there.
    assert!(matches!(&find(&gttp, "walking").verdict, Verdict::NotRunnable(why) if why.contains("runs none of its columns")));
    // A claim meaningful at `gttp_only` only: decided at `small`, its FAIL only indicative.
    let small = check("small");
    let elsewhere_only = find(&small, "elsewhere_only");
    assert!(elsewhere_only.indicative.as_deref().is_some_and(|w| w.contains("meaningful at budget gttp_only")), "{elsewhere_only:?}");
    assert!(matches!(elsewhere_only.verdict, Verdict::KnownFail(_)), "a FAIL that does not fail `check`: {elsewhere_only:?}");
    // The summary's key numbers keep the numbers and drop thresholds and per-seed lists.
    let key = find(&small, "mpc").key_numbers();
    assert!(key.contains("mean 10.0") && !key.contains("need") && !key.contains("per-seed"), "{key}");
}
