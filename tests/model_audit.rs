//! `mbrl model-audit` on the committed Ant forward model: the audited
//! episode is the job's own (its seeds and agent as the runner draws them),
//! and along the proposal's own states the model ranks the proposal's
//! sequences as the simulator does.

use mbrl_amortize::catalogue::{Entry, Jobs};
use mbrl_amortize::env::Env;
use mbrl_amortize::evaluation_agent::EvaluationAgent;
use mbrl_amortize::job::EvalSpec;
use mbrl_amortize::model_audit::{audit, Actor, AuditOptions, Generator};
use mbrl_amortize::runner::run_episode;

fn job(row: &str, column: &str) -> EvalSpec {
    let entry = Entry::load(std::path::Path::new("experiments/table1.yaml")).unwrap();
    let plan = entry.plan("small").unwrap();
    let Jobs::Evaluation(jobs) = plan.jobs else { panic!("table1 is an evaluation entry") };
    jobs.into_iter().find(|j| j.row == row && j.column == column).expect("table1's small budget has the row on the column")
}

#[test]
fn the_audited_episode_is_the_jobs_episode() {
    let job = job("pt_smc_pretrained", "ant_walk_forward");
    let episode = 1;
    let every = 15;
    let states = job.episode_length / every;
    let audited = audit(&job, AuditOptions { episode, states, every, actor: Actor::Planner, generator: Generator::Truth }).unwrap();
    let audited_return: f64 = audited.states.iter().map(|s| s.segment_return).sum();
    let body = job.body.load_in(job.world.as_ref()).expect("run `make assets` first");
    let task = job.task.make(body.as_ref()).unwrap();
    let mut env = Env::new(body, task);
    let mut agent = EvaluationAgent::for_job(&job, &env).unwrap();
    let record = run_episode(&job, &job.id(), &mut env, &mut agent, episode).unwrap();
    assert_eq!(audited.states.len(), states);
    assert!((audited_return - record.ret).abs() < 1e-9, "the audit's episode earned {audited_return}, the job's episode {episode} {}", record.ret);
}

#[test]
fn the_ant_forward_model_ranks_the_proposals_sequences() {
    let job = job("pt_smc_pretrained", "ant_walk_forward");
    let audited = audit(&job, AuditOptions { episode: 0, states: 4, every: 20, actor: Actor::Proposal, generator: Generator::Truth }).unwrap();
    let mean = audited.mean();
    for s in &audited.states {
        assert!((-1.0..=1.0).contains(&s.rank_correlation), "a rank correlation of {}", s.rank_correlation);
        assert!(s.reward_rms.iter().all(|e| e.is_finite() && *e >= 0.0));
    }
    assert!(mean.rank_correlation > 0.2, "on the proposal's own states the model ranks its sequences at a rank correlation of {:.2} with the simulator", mean.rank_correlation);
    assert!(mean.pick_true >= mean.true_mean, "the model's pick earns {:.3} in the simulator, below the sequences' mean {:.3}", mean.pick_true, mean.true_mean);
}

/// Where a planner that sees the true outcome goes, the audit measures the
/// model open loop along that episode's own states and actions: finite, and
/// one step ahead better than holding still.
#[test]
fn the_audit_follows_the_ground_truth_planner_and_measures_the_model_open_loop_there() {
    let job = job("pt_smc_pretrained", "ant_walk_forward");
    let audited = audit(&job, AuditOptions { episode: 0, states: 4, every: 15, actor: Actor::TruthPlanner, generator: Generator::Truth }).unwrap();
    assert_eq!(audited.states.len(), 4);
    let e = audited.open_loop.as_ref().expect("a 60-step episode holds windows of H = 10");
    assert!(e.windows >= 5 && e.learned.len() == 10 && e.learned.iter().all(|x| x.is_finite()), "{e:?}");
    assert!(e.learned[0] < e.hold_still[0], "one step ahead, {:.3} against holding still {:.3}", e.learned[0], e.hold_still[0]);
    assert!(audited.markdown().contains("Open loop along the episode itself"));
}
