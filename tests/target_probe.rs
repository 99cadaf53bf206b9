//! `mbrl target-probe`: the first targets of a GTTP column, and whether an
//! agent reaches them. At the task's own first phase it replays the job's
//! episodes exactly; the first target sits under the agent at phase 0 (the
//! text's formula) and in the curriculum's phase-1 ring at phase 1.

use std::path::Path;
use std::sync::Arc;

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::env::Env;
use mbrl_amortize::evaluation_agent::EvaluationAgent;
use mbrl_amortize::target_probe::{probe, ProbeActor};
use mbrl_amortize::tasks::gttp::FIRST_PHASE;

const ENTRY: &str = r#"
entry: probe
title: the target probe
seed: 3
columns: [{id: ant_gttp, label: Ant GTTP, body: ant, task: gttp}, {id: fwd, label: Ant fwd, body: ant, task: walk_forward}]
rows: [{id: gaussian, model: none, planner: none, proposal: gaussian}]
sweep: {horizon: [5], samples: [20], proposal_std: [1.0], temperature: [0.1], elite_fraction: [0.25], iterations: [2], init_std: [1.0]}
budgets:
  tiny: {description: tiny, episodes: 6, episode_length: 60}
"#;

#[test]
fn the_probe_replays_the_jobs_episodes_and_places_the_first_target_by_phase() {
    let entry = Entry::parse(ENTRY, Path::new("probe.yaml")).unwrap();
    let plan = entry.plan("tiny").unwrap();
    let job = plan.cell_job("gaussian", "ant_gttp").unwrap();
    let own = probe(job, FIRST_PHASE, 6, ProbeActor::Row).unwrap();
    // The job's own episodes, as the runner runs them.
    let body = job.body.load_in(job.world.as_ref()).unwrap();
    let task = job.task.make(body.as_ref()).unwrap();
    let mut env = Env::new(body.clone(), Arc::clone(&task));
    let mut agent = EvaluationAgent::for_job(job, &env).unwrap();
    for (k, row) in own.iter().enumerate() {
        let record = mbrl_amortize::runner::run_episode(job, "probe", &mut env, &mut agent, k).unwrap();
        assert_eq!(row.ret, record.ret, "episode {k}: the probe's return differs from the job's");
        assert_eq!(row.targets, record.targets, "episode {k}");
    }
    let under = probe(job, 0, 6, ProbeActor::Still).unwrap();
    assert!(under.iter().all(|r| r.distance < 1e-9), "phase 0 puts the first target under the agent: {under:?}");
    let ring = probe(job, 1, 6, ProbeActor::Still).unwrap();
    // Ant: a = 0.5, b = 5 m, M = 4: phase 1 draws from [0.125, 1.25] m.
    assert!(ring.iter().all(|r| r.distance >= 0.125 - 1e-9 && r.distance <= 1.25 + 1e-9), "{ring:?}");
    for r in under.iter().chain(&ring) {
        assert!(r.turn_deg.abs() <= 120.0 + 12.0, "turn {} beyond ±120° (and a pose's own tilt)", r.turn_deg);
        assert!(r.best_dense > 0.0 && r.best_dense <= 1.0, "r_dense {}", r.best_dense);
        if let Some(t) = r.reached_at {
            assert!(t >= 10 && r.steps_over >= 10, "the Ant reaches a target only after 10 steps over the threshold: {r:?}");
        }
    }
    // Nearer targets match better from the start.
    let mean = |rows: &[mbrl_amortize::target_probe::FirstTarget]| rows.iter().map(|r| r.best_dense).sum::<f64>() / rows.len() as f64;
    assert!(mean(&under) > mean(&ring) + 0.1, "best r_dense under the agent {} vs 0.125-1.25 m away {}", mean(&under), mean(&ring));
    let walking = plan.cell_job("gaussian", "fwd").unwrap();
    let err = probe(walking, 0, 1, ProbeActor::Row).unwrap_err().to_string();
    assert!(err.contains("go-to-target-pose") && err.contains("fix:"), "{err}");
}
