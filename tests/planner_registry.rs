//! A planner registered once reaches every layer: MPPI runs as a table row
//! through the runner (the same numbers on one and two threads), its keys
//! land in the results file, the table names it, and the cost estimate
//! counts its iterations.

mod common;

use std::path::Path;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::job::Key;
use mbrl_amortize::report;
use mbrl_amortize::results::Store;
use mbrl_amortize::runner::{self, RunOptions};

const ENTRY: &str = r#"
entry: planners_tiny
title: every registered planner in one tiny table
seed: 5
columns:
  - {id: fwd, label: Ant fwd, body: ant, task: walk_forward}
rows:
  - {id: gaussian, model: none, planner: none, proposal: gaussian}
  - {id: smc, model: ground_truth, planner: smc, proposal: gaussian}
  - {id: cem, model: ground_truth, planner: cem, proposal: gaussian}
  - {id: mppi, model: ground_truth, planner: mppi, proposal: gaussian}
sweep:
  horizon: [3]
  samples: [6]
  proposal_std: [1.0]
  temperature: [0.1]
  elite_fraction: [0.5]
  iterations: [2]
  init_std: [0.5]
budgets:
  tiny: {description: tiny, episodes: 2, episode_length: 6}
"#;

fn run_into(root: &Path, entry: &Entry) {
    let summary = runner::run(&entry.plan("tiny").unwrap(), &RunOptions { results_root: root.to_path_buf(), progress: false, shard: None }).unwrap();
    assert!(summary.failures.is_empty(), "{:?}", summary.failures);
}

#[test]
fn mppi_runs_as_a_table_row_and_reaches_results_table_and_cost() {
    let entry = Entry::parse(ENTRY, Path::new("planners_tiny.yaml")).unwrap();
    let plan = entry.plan("tiny").unwrap();
    let jobs = plan.jobs.evaluation().unwrap();
    let mppi = jobs.iter().find(|j| j.row == "mppi").unwrap();
    assert_eq!(mppi.planner().name(), "mppi");
    assert_eq!(mppi.params.settings.count(Key::Iterations), Some(2));
    assert_eq!(mppi.params.get(Key::EliteFraction), None, "MPPI takes no elite fraction");

    let returns_with = |threads: usize| {
        let dir = common::tempdir().unwrap();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| run_into(dir.path(), &entry));
        let records = Store::new(dir.path(), &entry.id).load_episodes(jobs).unwrap();
        (dir, records)
    };
    let (dir, one) = returns_with(1);
    let (_, two) = returns_with(2);
    let bits = |rs: &[mbrl_amortize::results::EpisodeRecord]| rs.iter().map(|r| (r.job_id.clone(), r.episode, r.ret.to_bits())).collect::<Vec<_>>();
    assert_eq!(bits(&one), bits(&two), "MPPI's returns depend on the thread count");
    assert_eq!(one.iter().filter(|r| r.job.row == "mppi").count(), 2);

    // The job's CSV names the planner and holds its keys.
    let csv = std::fs::read_to_string(Store::new(dir.path(), &entry.id).job_path(&mppi.id()).with_extension("csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let at = |name: &str| row[header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}: {header:?}"))];
    assert_eq!((at("planner"), at("iterations"), at("temperature"), at("elite_fraction")), ("mppi", "2", "0.1", ""));

    let table = report::table::render(&plan, &one, &[]).unwrap();
    assert!(table.markdown.lines().any(|l| l.contains("| MPPI |")), "{}", table.markdown);

    let costs = report::cost::plan_cost(&plan, &report::cost::Rates::load(dir.path())).unwrap();
    let cost = costs.iter().find(|c| c.label.starts_with("mppi / fwd")).unwrap();
    assert!(cost.label.contains("MPPI S=6 H=3 I=2"), "{}", cost.label);
    assert_eq!(cost.physics_steps, 2 * 6 * 6 * 3 * 2, "episodes × length × S × H × I");
}
