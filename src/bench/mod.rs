//! Planner speed, measured in one run: raw `mj_step` throughput, the
//! ground-truth planners' physics throughput as a ratio of it, and actions
//! planned per second against the paper's 20 Hz actor budget.

pub mod learned_model;
pub mod learner;
pub mod model_export;
pub mod rollout;
pub mod torch_export;

use std::sync::Arc;
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::bodies::{Body, BodyKind};
use crate::env::Env;
use crate::models::ground_truth::Particles;
use crate::models::{GroundTruth, Model, RootView};
use crate::planners::{Cem, CemConfig, Mppi, MppiConfig, Planner, PlanningParts, Smc, SmcConfig};
use crate::proposals::{Gaussian, Proposal};
use crate::sim::{self, Data};
use crate::tasks::{Task, TaskKind};
use crate::Error;

/// The paper's actor budget: actions per second each actor must produce.
pub const ACTOR_HZ: f64 = 20.0;

#[derive(Clone, Debug)]
pub struct BenchRow {
    pub body: String,
    /// `mj_step (free run)`, `mj_step (planner states)`, `mj_step + observe
    /// per step`, `mujoco.rollout`, `smc` or `cem`.
    pub what: String,
    pub threads: usize,
    pub samples: usize,
    pub horizon: usize,
    /// Physics steps per second.
    pub physics_steps_per_s: f64,
    /// `physics_steps_per_s` over the raw `mj_step` rate at the same thread count.
    pub ratio_to_raw: f64,
    /// Planned actions per second (planners only).
    pub actions_per_s: f64,
    /// Planners: `physics_steps_per_s` over `mujoco.rollout`'s rate at the
    /// same S, H and thread count, when that was measured (else NaN).
    pub ratio_to_rollout: f64,
    /// Planners: `physics_steps_per_s` over raw stepping that also
    /// restores, observes and saves the state every control step
    /// (`Stepping::Observed`, SMC's bound), when measured (else NaN).
    pub ratio_to_observed: f64,
}

/// What a raw-stepping baseline does between planner-visited states.
#[derive(Clone, Copy)]
enum Stepping {
    /// The body runs freely (reset every 200 control steps).
    FreeRun,
    /// `horizon` control steps of Gaussian (σ = 1, clipped) controls from
    /// the reset state, then back to it.
    PlannerStates { horizon: usize },
    /// The same states, and every control step does what SMC does for each
    /// particle on each step besides the physics: the state restored, the
    /// new state observed (kinematics first) and saved, by the ground
    /// truth's own per-particle step. SMC's own bound: SMC is this plus,
    /// per step, its serial sampling and weights and three parallel passes
    /// (step, rewards, resampling gather), each ending in a join.
    Observed { horizon: usize },
}

/// Raw stepping of `body` on `threads` threads, each with its own
/// `MjData`; physics steps per second. `task` gives the observation
/// observed stepping computes.
fn raw_rate(body: &dyn Body, task: &dyn Task, threads: usize, stepping: Stepping, seconds: f64) -> f64 {
    let results: Vec<(u64, f64)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                scope.spawn(move || {
                    let mut data = Data::new(body.scene().clone());
                    let mut rng = ChaCha8Rng::seed_from_u64(t as u64);
                    body.reset(&mut data, &mut ChaCha8Rng::seed_from_u64(0));
                    let goal = task.new_goal(body, &data, 0, &mut ChaCha8Rng::seed_from_u64(0));
                    let particles = Particles::new(body, task, &goal, false);
                    let mut root = vec![0.0; sim::state_len(body.scene())];
                    sim::save_state(&data, &mut root);
                    // A particle's row, as the ground truth keeps it: its state, then its fallen flag.
                    let mut row = vec![0.0; root.len() + 1];
                    let proposal = Gaussian::new(1.0, &body.action_range());
                    let (mut action, mut ctrl) = (vec![0.0; body.action_len()], vec![0.0; body.action_len()]);
                    let mut obs = vec![0.0; body.proprio_layout().len() + task.layout().len()];
                    let (start, mut n) = (Instant::now(), 0u64);
                    let rollout = match stepping {
                        Stepping::FreeRun => 200,
                        Stepping::PlannerStates { horizon } | Stepping::Observed { horizon } => horizon,
                    };
                    while start.elapsed().as_secs_f64() < seconds {
                        match stepping {
                            Stepping::FreeRun => body.reset(&mut data, &mut rng),
                            Stepping::PlannerStates { .. } => sim::restore_state(&mut data, &root),
                            Stepping::Observed { .. } => row[..root.len()].copy_from_slice(&root),
                        }
                        for _ in 0..rollout {
                            proposal.sample(&[], &mut rng, &mut action);
                            body.action_to_ctrl(&action, &mut ctrl);
                            if let Stepping::Observed { .. } = stepping {
                                particles.step_row(&mut data, &mut row, &ctrl, &mut obs);
                            } else {
                                sim::control_step(&mut data, &ctrl, body.substeps());
                            }
                            n += body.substeps() as u64;
                        }
                    }
                    (n, start.elapsed().as_secs_f64())
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let wall = results.iter().map(|r| r.1).fold(0.0, f64::max);
    results.iter().map(|r| r.0).sum::<u64>() as f64 / wall
}

/// Rounds of every measurement. A round measures raw stepping, observed
/// stepping, `mujoco.rollout` and both planners back to back, so a slow spell of a
/// shared machine slows one round's numbers together; each ratio is taken
/// within a round, and the median round's is reported (rates too are the
/// median round's).
pub const ROUNDS: usize = 5;

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) }
}

/// A planner measured round after round: its own model and env (made
/// once, the model's `MjData` for the pool it runs in), warmed up by one
/// plan before the first round.
struct PlannerCase<'a> {
    what: &'static str,
    planner: &'a mut dyn Planner,
    /// Model steps per plan.
    steps: usize,
    env: Env,
    model: GroundTruth,
    warm: bool,
}

impl<'a> PlannerCase<'a> {
    /// The case on `task` from a reset state; call inside the pool it will run in.
    fn new(body: &Arc<dyn Body>, task: &Arc<dyn Task>, what: &'static str, planner: &'a mut dyn Planner, steps: usize) -> Self {
        let task = task.clone();
        let mut env = Env::new(body.clone(), task.clone());
        env.reset(0);
        let model = GroundTruth::for_current_pool(body.clone(), task);
        Self { what, planner, steps, env, model, warm: false }
    }

    /// Plans `plans` actions from the reset state; returns (physics steps/s, actions/s).
    fn rate(&mut self, plans: usize) -> (f64, f64) {
        let body = self.env.body().clone();
        let proposal = Gaussian::new(1.0, &body.action_range());
        let reward = self.env.task().planner_reward();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let (mut root, mut physics) = (vec![], vec![]);
        let obs = self.env.obs().to_vec();
        let (env, model, planner) = (&self.env, &mut self.model, &mut *self.planner);
        let mut plan = |rng: &mut ChaCha8Rng| {
            model.root_state(&RootView::of_env(env, &mut physics), &mut root);
            let parts = PlanningParts { model: &mut *model, proposal: &proposal, reward: reward.as_ref(), value: None };
            planner.plan(parts, &root, &obs, rng);
        };
        if !self.warm {
            plan(&mut rng);
            self.warm = true;
        }
        let start = Instant::now();
        for _ in 0..plans {
            plan(&mut rng);
        }
        let wall = start.elapsed().as_secs_f64();
        ((plans * self.steps * body.substeps()) as f64 / wall, plans as f64 / wall)
    }
}

/// The rates, round by round, a row's ratios are taken against.
struct Baselines<'a> {
    raw: &'a [f64],
    rollout: Option<&'a [f64]>,
    observed: Option<&'a [f64]>,
}

/// One row per measurement, from its rounds: the median rate, and the
/// median within-round ratios to each baseline measured (so a row's ratio
/// and its median rate over the baseline's median rate may differ: the
/// medians may come from different rounds).
fn row(body: &str, what: &str, threads: usize, samples: usize, horizon: usize, rates: &[f64], actions: &[f64], to: &Baselines<'_>) -> BenchRow {
    let ratios = |base: &[f64]| median(rates.iter().zip(base).map(|(r, b)| r / b).collect());
    BenchRow {
        body: body.into(),
        what: what.into(),
        threads,
        samples,
        horizon,
        physics_steps_per_s: median(rates.to_vec()),
        ratio_to_raw: ratios(to.raw),
        actions_per_s: if actions.is_empty() { 0.0 } else { median(actions.to_vec()) },
        ratio_to_rollout: to.rollout.map_or(f64::NAN, ratios),
        ratio_to_observed: to.observed.map_or(f64::NAN, ratios),
    }
}

/// Runs the whole benchmark; `quick` shortens every measurement (for a
/// smoke test); with `rollout`, `mujoco.rollout` is measured beside the planners.
pub fn run(quick: bool, rollout: Option<&rollout::RolloutBench>, only: Option<BodyKind>) -> Result<Vec<BenchRow>, Error> {
    let mut rows = vec![];
    let (raw_seconds, rounds) = if quick { (0.05, 1) } else { (0.6, ROUNDS) };
    let sizes: &[(usize, usize)] = if quick { &[(16, 4)] } else { &[(250, 10), (2000, 30)] };
    for kind in [BodyKind::Ant, BodyKind::Op3].into_iter().filter(|k| only.is_none_or(|o| o == *k)) {
        // The planners' task in its world (the corridor; on the Ant, the arena's
        // floor and solver), and what observed stepping observes.
        let (name, body) = (kind.name(), kind.load_in(TaskKind::WalkForward.paper_world(kind).as_ref())?);
        let task = TaskKind::WalkForward.make(body.as_ref())?;
        // The same body on the open plane in its file's own solver settings:
        // what the world's solver costs.
        let open = kind.load()?;
        for threads in [1, 2] {
            let free: Vec<f64> = (0..rounds).map(|_| raw_rate(body.as_ref(), task.as_ref(), threads, Stepping::FreeRun, raw_seconds)).collect();
            rows.push(row(name, "mj_step (free run)", threads, 0, 0, &free, &[], &Baselines { raw: &free, rollout: None, observed: None }));
            let plane: Vec<f64> = (0..rounds).map(|_| raw_rate(open.as_ref(), task.as_ref(), threads, Stepping::FreeRun, raw_seconds)).collect();
            rows.push(row(name, "mj_step (free run, open plane)", threads, 0, 0, &plane, &[], &Baselines { raw: &free, rollout: None, observed: None }));
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| Error::Job(e.to_string()))?;
            for &(samples, horizon) in sizes {
                let plans = if quick { 1 } else if samples * horizon > 10_000 { 1 } else { 3 };
                let iterations = 2;
                let mut smc = Smc::new(SmcConfig { horizon, samples, temperature: 0.1 });
                let mut cem = Cem::new(CemConfig {
                    horizon,
                    samples,
                    elite_fraction: 0.3,
                    iterations,
                    init_std: 0.5,
                    action_range: body.action_range(),
                    warm_start: false,
                });
                let mut mppi = Mppi::new(MppiConfig { horizon, samples, iterations, temperature: 0.1, init_std: 0.5, action_range: body.action_range() });
                let mut cases = pool.install(|| {
                    [
                        PlannerCase::new(&body, &task, "smc", &mut smc, samples * horizon),
                        PlannerCase::new(&body, &task, "cem", &mut cem, samples * horizon * iterations + horizon - 1),
                        // Timed plans after the first start from the shifted mean: no proposal rollout.
                        PlannerCase::new(&body, &task, "mppi", &mut mppi, samples * horizon * iterations),
                    ]
                });
                let (mut raw, mut observed, mut reference) = (vec![], vec![], vec![]);
                let mut measured: Vec<(Vec<f64>, Vec<f64>)> = vec![(vec![], vec![]); cases.len()];
                for _ in 0..rounds {
                    // The baseline: the same physics without the planner around it.
                    raw.push(raw_rate(body.as_ref(), task.as_ref(), threads, Stepping::PlannerStates { horizon }, raw_seconds));
                    observed.push(raw_rate(body.as_ref(), task.as_ref(), threads, Stepping::Observed { horizon }, raw_seconds));
                    if let Some(r) = rollout {
                        reference.push(r.rate(body.as_ref(), samples, horizon, threads, raw_seconds)?);
                    }
                    for (case, (physics, actions)) in cases.iter_mut().zip(measured.iter_mut()) {
                        let (p, a) = pool.install(|| case.rate(plans));
                        physics.push(p);
                        actions.push(a);
                    }
                }
                let reference = rollout.map(|_| reference.as_slice());
                let raw_only = Baselines { raw: &raw, rollout: None, observed: None };
                rows.push(row(name, "mj_step (planner states)", threads, 0, horizon, &raw, &[], &raw_only));
                rows.push(row(name, "mj_step + observe per step", threads, 0, horizon, &observed, &[], &raw_only));
                if let Some(reference) = reference {
                    rows.push(row(name, "mujoco.rollout", threads, samples, horizon, reference, &[], &Baselines { rollout: Some(reference), ..raw_only }));
                }
                let all = Baselines { raw: &raw, rollout: reference, observed: Some(&observed) };
                for (case, (physics, actions)) in cases.iter().zip(&measured) {
                    rows.push(row(name, case.what, threads, samples, horizon, physics, actions, &all));
                }
            }
        }
    }
    Ok(rows)
}

pub fn csv(rows: &[BenchRow]) -> String {
    let mut out = String::from("body,what,threads,samples,horizon,physics_steps_per_s,ratio_to_raw,actions_per_s,ratio_to_rollout,ratio_to_observed\n");
    for r in rows {
        out.push_str(&format!(
            "{},{},{},{},{},{:.0},{:.3},{:.3},{:.3},{:.3}\n",
            r.body, r.what, r.threads, r.samples, r.horizon, r.physics_steps_per_s, r.ratio_to_raw, r.actions_per_s, r.ratio_to_rollout, r.ratio_to_observed
        ));
    }
    out
}

pub fn markdown(rows: &[BenchRow]) -> String {
    let mut md = String::from(
        "| body | what | threads | S | H | physics steps/s | ratio to raw mj_step | to mujoco.rollout | to mj_step + observe | actions/s (vs 20 Hz) |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let ratio = |x: f64| if x.is_nan() { "–".to_string() } else { format!("{x:.2}") };
    for r in rows {
        let (to_rollout, to_observed) = (ratio(r.ratio_to_rollout), ratio(r.ratio_to_observed));
        let s = if r.samples > 0 { r.samples.to_string() } else { "–".into() };
        let h = if r.horizon > 0 { r.horizon.to_string() } else { "–".into() };
        let a = if r.actions_per_s > 0.0 { format!("{:.2} ({:.1} %)", r.actions_per_s, 100.0 * r.actions_per_s / ACTOR_HZ) } else { "–".into() };
        md.push_str(&format!(
            "| {} | {} | {} | {s} | {h} | {:.0} | {:.2} | {to_rollout} | {to_observed} | {a} |\n",
            r.body, r.what, r.threads, r.physics_steps_per_s, r.ratio_to_raw
        ));
    }
    // Where the limit is: raw stepping's own scaling from 1 to 2 threads.
    let raw = |body: &str, what: &str, threads: usize, horizon: usize| {
        rows.iter().find(|r| r.body == body && r.what == what && r.threads == threads && r.horizon == horizon).map(|r| r.physics_steps_per_s)
    };
    let mut scaling = vec![];
    for r in rows.iter().filter(|r| r.what.starts_with("mj_step") && r.threads == 1) {
        if let (Some(one), Some(two)) = (raw(&r.body, &r.what, 1, r.horizon), raw(&r.body, &r.what, 2, r.horizon)) {
            let h = if r.horizon > 0 { format!(", H = {}", r.horizon) } else { String::new() };
            scaling.push(format!("{} {}{h}: {:.2}", r.body, r.what, two / one));
        }
    }
    if !scaling.is_empty() {
        md.push_str(&format!("\nRaw stepping on 2 threads over 1 thread: {}.\n", scaling.join("; ")));
    }
    md
}

/// Sets the thread count candle's matrix products use (it reads `RAYON_NUM_THREADS` per call).
pub(crate) fn with_threads<T>(threads: usize, f: impl FnOnce() -> T) -> T {
    let before = std::env::var_os("RAYON_NUM_THREADS");
    // SAFETY: the benchmark runs on the main thread with no other thread reading the environment.
    unsafe { std::env::set_var("RAYON_NUM_THREADS", threads.to_string()) };
    let out = f();
    match before {
        Some(v) => unsafe { std::env::set_var("RAYON_NUM_THREADS", v) },
        None => unsafe { std::env::remove_var("RAYON_NUM_THREADS") },
    }
    out
}
