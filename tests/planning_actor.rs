//! Alg. 1's actor with planning: planned actions reach replay marked as the
//! planner's, and the learner's BC term clones exactly those actions; value
//! bootstrapping changes which particles SMC keeps; a planning run resumes
//! onto the same curve and does not depend on the number of threads; a
//! series may plan with another registered planner (MPPI).

mod common;

use candle_core::Tensor;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use mbrl_amortize::bodies::BodyKind;
use mbrl_amortize::env::Env;
use mbrl_amortize::job::TrainSpec;
use mbrl_amortize::learning::{Dims, Learner, LearnerConfig, ModelConfig, PlanningActor, PlanningConfig, Replay, SequenceShape, SequenceWriter, Transition, PLANNED_LOG_PROB};
use mbrl_amortize::nets::{diag_gaussian_log_prob, DEVICE};
use mbrl_amortize::proposals::mixture::Mixture;
use mbrl_amortize::results::{curves, Store};
use mbrl_amortize::runner::train::{act, new_model, train};
use mbrl_amortize::tasks::TaskKind;

fn tiny_learner() -> LearnerConfig {
    LearnerConfig { policy_hidden: vec![16], critic_hidden: vec![16], proposal_hidden: vec![16], batch: 4, sequence: 3, action_samples: 4, ..LearnerConfig::default() }
}

#[test]
fn planned_actions_reach_replay_and_the_bc_term_clones_them() {
    let body = BodyKind::Ant.load().unwrap();
    let task = TaskKind::WalkForward.make(body.as_ref()).unwrap();
    let mut env = Env::new(body.clone(), task);
    let dims = Dims { obs: env.layout().len(), proprio: body.proprio_layout().len(), actions: body.action_len() };
    let config = tiny_learner();
    let learner = Learner::new(config.clone(), dims, 1).unwrap();
    let shape = SequenceShape { steps: config.sequence, obs: dims.obs, actions: dims.actions };
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let behaviour = Mixture::policy(learner.policy.clone(), dims.obs);

    // Some policy data, for the model's scales.
    let mut replay = Replay::new(shape, 100);
    let mut writer = SequenceWriter::new(shape);
    let (mut action, mut log_prob) = (vec![0.0; dims.actions], 0.0);
    env.reset(3);
    for _ in 0..12 {
        let obs = env.obs().to_vec();
        assert!(!act(None, 1.0, &behaviour, &env, &mut rng, &mut action, &mut log_prob).unwrap(), "no planner yet: a policy sample");
        assert!(log_prob.is_finite());
        let step = env.step(&action);
        let tr = Transition { obs: &obs, action: &action, behaviour_log_prob: log_prob, reward: step.reward, terminal: false, next_obs: env.obs() };
        replay.extend_from(writer.push(&tr));
    }
    let model_config = ModelConfig { hidden: vec![16], kinematics_hidden: vec![16], ..ModelConfig::default() };
    let model = new_model(&body, false, &model_config, &replay, dims, 4).unwrap();
    let planning = PlanningConfig { samples: 8, horizon: 3, temperature: 0.1, value_bootstrap: true, value_actions: 2, planner: None, settings: Default::default() };
    let mut planner = PlanningActor::new(&planning, &learner, &model, &env, &behaviour).unwrap();

    // p_plan = 1: every step is the planner's, and replay says so.
    let mut planned = Replay::new(shape, 10);
    let mut writer = SequenceWriter::new(shape);
    let mut executed = vec![];
    for _ in 0..config.sequence {
        let obs = env.obs().to_vec();
        assert!(act(Some(&mut planner), 1.0, &behaviour, &env, &mut rng, &mut action, &mut log_prob).unwrap());
        assert_eq!(log_prob, PLANNED_LOG_PROB);
        assert!(action.iter().all(|a| (-1.0..=1.0).contains(a)));
        executed.extend(action.iter().map(|&a| a as f32));
        let step = env.step(&action);
        let tr = Transition { obs: &obs, action: &action, behaviour_log_prob: log_prob, reward: step.reward, terminal: false, next_obs: env.obs() };
        planned.extend_from(writer.push(&tr));
    }
    let batch = planned.sample(1, &mut rng).expect("a planned step in replay");
    assert_eq!(batch.actions, executed, "replay holds the executed planner actions");
    assert!(batch.behaviour_log_prob.iter().all(|&l| l == f32::INFINITY), "marked as the planner's (Retrace cuts their traces)");

    // The BC term is −log π(a|s) of exactly those actions.
    let t = config.sequence;
    let obs = Tensor::from_slice(&batch.obs, (t + 1, dims.obs), &DEVICE).unwrap().narrow(0, 0, t).unwrap();
    let (mean, std) = learner.policy.forward(&obs).unwrap();
    let actions = Tensor::from_slice(&batch.actions, (t, dims.actions), &DEVICE).unwrap();
    let want = diag_gaussian_log_prob(&actions, &mean, &std).unwrap().mean_all().unwrap().neg().unwrap().to_scalar::<f32>().unwrap() as f64;
    let mut learner = learner;
    let got = learner.step(&batch).unwrap()[mbrl_amortize::learning::LearnerMetric::BcLoss];
    assert!((got - want).abs() < 1e-4 * want.abs().max(1.0), "BC loss {got} vs −log π of the planned actions {want}");
    assert!(got.is_finite());
}

use common::TINY_PLANNING as ENTRY;

fn job() -> TrainSpec {
    common::tiny_training_job(ENTRY, "tiny_planning.yaml")
}

use common::without_wall;

#[test]
fn a_planning_job_takes_the_series_budget_and_paper_settings() {
    let p = job().planning.expect("p_plan > 0 plans");
    assert_eq!((p.samples, p.horizon), (8, 3), "series over budget over the paper's");
    assert_eq!(p.temperature, 0.01, "the paper's τ for GTTP");
    assert!(!p.value_bootstrap, "no bootstrapping on GTTP (App. F.2)");
}

#[test]
fn a_killed_planning_run_resumes_onto_the_same_curve() {
    let job = job();
    let dir = common::tempdir().unwrap();
    let whole_store = Store::new(&dir.path().join("whole"), &job.entry);
    let whole = train(&job, &whole_store, None).unwrap();
    assert!(whole.complete);
    let last = whole.curve.last().unwrap();
    let planned = last.planned_fraction.unwrap();
    assert!((0.3..=0.7).contains(&planned), "about half the steps planned after the model exists: {planned}");
    assert!(last.model_loss.is_some_and(f64::is_finite), "the model trains in the learner step");
    // Killed after 3 episodes: the checkpoint at 200 steps (model and FK model included) survives.
    let cut_store = Store::new(&dir.path().join("cut"), &job.entry);
    assert!(!train(&job, &cut_store, Some(3)).unwrap().complete);
    assert!(!curves::complete(&job, &cut_store.load_curve(&job).unwrap()));
    let resumed = train(&job, &cut_store, None).unwrap();
    assert_eq!(without_wall(&resumed.curve), without_wall(&whole.curve));
}

#[test]
fn a_planning_run_gives_the_same_curve_on_one_and_two_threads() {
    let job = job();
    let dir = common::tempdir().unwrap();
    let run = |threads: usize| {
        let store = Store::new(&dir.path().join(format!("t{threads}")), &job.entry);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| train(&job, &store, None).unwrap().curve)
    };
    assert_eq!(without_wall(&run(1)), without_wall(&run(2)));
}

/// The tiny planning series with MPPI as its planner.
fn mppi_job(extra: &str) -> TrainSpec {
    let yaml = ENTRY.replace("p_plan: 0.5, samples: 8}", &format!("p_plan: 0.5, samples: 8, planner: mppi, planner_settings: {{iterations: 2{extra}}}}}"));
    common::tiny_training_job(&yaml, "tiny_planning.yaml")
}

#[test]
fn a_series_plans_with_mppi_through_the_registry_and_resumes_onto_the_same_curve() {
    let job = mppi_job(", init_std: 0.5");
    let p = job.planning.clone().expect("p_plan > 0 plans");
    let (kind, settings) = p.planner_settings().unwrap();
    assert_eq!(kind.name(), "mppi");
    assert_eq!(settings.count(mbrl_amortize::job::Key::Iterations), Some(2));
    assert_eq!(settings.number(mbrl_amortize::job::Key::InitStd), Some(0.5), "a whole number where a number is taken is converted");
    assert_ne!(job.id(), self::job().id(), "the planner is part of the job's id");
    let dir = common::tempdir().unwrap();
    let whole_store = Store::new(&dir.path().join("whole"), &job.entry);
    let whole = train(&job, &whole_store, None).unwrap();
    let planned = whole.curve.last().unwrap().planned_fraction.unwrap();
    assert!((0.3..=0.7).contains(&planned), "about half the steps planned: {planned}");
    let cut_store = Store::new(&dir.path().join("cut"), &job.entry);
    assert!(!train(&job, &cut_store, Some(3)).unwrap().complete);
    assert_eq!(without_wall(&train(&job, &cut_store, None).unwrap().curve), without_wall(&whole.curve));
}

#[test]
fn a_planner_setting_it_does_not_take_is_refused_with_the_keys_it_takes() {
    let error_of = |settings: &str| {
        let yaml = ENTRY.replace("p_plan: 0.5, samples: 8}", &format!("p_plan: 0.5, samples: 8, planner: mppi{settings}}}"));
        match mbrl_amortize::catalogue::Entry::parse(&yaml, std::path::Path::new("tiny_planning.yaml")) {
            Ok(_) => panic!("accepted: {settings}"),
            Err(e) => e.to_string(),
        }
    };
    let e = error_of(", planner_settings: {iterations: 2, init_std: 0.5, elite_fraction: 0.1}");
    assert!(e.contains("tiny_planning.yaml") && e.contains("`elite_fraction`") && e.contains("iterations, temperature, init_std"), "{e}");
    let e = error_of(", planner_settings: {iterations: 2, init_std: 0.5, fall_termination: true}");
    assert!(e.contains("`fall_termination`"), "the ground truth's option has no meaning over the learned model: {e}");
    let e = error_of("");
    assert!(e.contains("iterations") && e.contains("mppi"), "{e}");
    let e = error_of(", value_bootstrap: true, planner_settings: {iterations: 2, init_std: 0.5}");
    assert!(e.contains("value_bootstrap") && e.contains("only SMC"), "{e}");
    let e = error_of(", planner_settings: {iterations: 18446744073709551615, init_std: 0.5}");
    assert!(e.contains("`iterations`") && e.contains("from 1 to 1000"), "a count past its limit, however large: {e}");
    let e = error_of(", planner_settings: {iterations: 2, init_std: 0.5, samples: 4}");
    assert!(e.contains("settings.samples") && e.contains("beside the planner"), "S, H and τ are the series' own keys: {e}");
    let yaml = ENTRY.replace("p_plan: 0.5, samples: 8}", "p_plan: 0, samples: 8, planner: mppi, planner_settings: {iterations: 2, init_std: 0.5}}");
    let e = mbrl_amortize::catalogue::Entry::parse(&yaml, std::path::Path::new("tiny_planning.yaml")).err().expect("a planner on a series that never plans").to_string();
    assert!(e.contains("p_plan"), "{e}");
}

#[test]
fn a_planner_written_two_ways_is_one_job() {
    // `init_std: 1` and `init_std: 1.0` are one setting; SMC named or left out is one planner.
    assert_eq!(mppi_job(", init_std: 1").id(), mppi_job(", init_std: 1.0").id());
    let named_smc = ENTRY.replace("p_plan: 0.5, samples: 8}", "p_plan: 0.5, samples: 8, planner: smc}");
    assert_eq!(common::tiny_training_job(&named_smc, "tiny_planning.yaml").id(), job().id());
}

#[test]
fn a_series_cost_counts_its_planners_iterations() {
    let entry = |extra: &str| {
        let yaml = ENTRY.replace("p_plan: 0.5, samples: 8}", &format!("p_plan: 0.5, samples: 8{extra}}}"));
        mbrl_amortize::catalogue::Entry::parse(&yaml, std::path::Path::new("tiny_planning.yaml")).unwrap()
    };
    let model_steps = |e: &mbrl_amortize::catalogue::Entry| {
        let rates = mbrl_amortize::report::cost::Rates::load(std::path::Path::new("/nonexistent"));
        mbrl_amortize::report::cost::plan_cost(&e.plan("tiny").unwrap(), &rates).unwrap()[0].model_steps
    };
    let smc = model_steps(&entry(""));
    let mppi = model_steps(&entry(", planner: mppi, planner_settings: {iterations: 3, init_std: 0.5}"));
    assert!(smc > 0 && mppi == 3 * smc, "S × H × I against S × H: {mppi} vs {smc}");
}
