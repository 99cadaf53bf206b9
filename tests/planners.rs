//! SMC, CEM and MPPI on a small analytic model whose best action is known.

use mbrl_amortize::models::{Model, RootView};
use mbrl_amortize::planners::smc::{draw_indices, resampling_weights};
use mbrl_amortize::planners::{Cem, CemConfig, Key, Mppi, MppiConfig, PlannerKind, Planner, PlanningParts, SettingValue, Settings, Smc, SmcConfig};
use mbrl_amortize::proposals::{Gaussian, Proposal};
use mbrl_amortize::tasks::Reward;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A point on a line: `x' = x + a`, observation = state = `x`.
struct PointMass;

impl Model for PointMass {
    fn root_state(&mut self, root: &RootView<'_>, out: &mut Vec<f64>) {
        out.clear();
        out.extend_from_slice(&root.obs[..1]);
    }
    fn state_len(&self) -> usize {
        1
    }
    fn obs_len(&self) -> usize {
        1
    }
    fn action_len(&self) -> usize {
        1
    }
    fn observe(&mut self, states: &[f64], obs: &mut [f64]) {
        obs.copy_from_slice(states);
    }
    fn step(&mut self, states: &mut [f64], actions: &[f64], next_obs: &mut [f64]) -> u64 {
        for ((s, a), o) in states.iter_mut().zip(actions).zip(next_obs.iter_mut()) {
            *s += a;
            *o = *s;
        }
        0
    }
}

/// `-(x' - target)^2`: from x = 0 and horizon 1, the best action is `target`.
struct Quadratic {
    target: f64,
}

impl Reward for Quadratic {
    fn reward(&self, _obs: &[f64], _action: &[f64], next_obs: &[f64]) -> f64 {
        -(next_obs[0] - self.target).powi(2)
    }
}

const RANGE: [[f64; 2]; 1] = [[-1.0, 1.0]];

/// The mean first action of `n` SMC plans from x = 0 towards 0.5, with a
/// Gaussian proposal of std 0.3 (mean 0).
fn mean_smc_action(model: &mut dyn Model, config: SmcConfig, seed: u64, n: usize) -> f64 {
    let reward = Quadratic { target: 0.5 };
    let proposal = Gaussian::new(0.3, &RANGE);
    let mut smc = Smc::new(config);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut sum = 0.0;
    for _ in 0..n {
        let parts = PlanningParts { model: &mut *model, proposal: &proposal, reward: &reward, value: None };
        sum += smc.plan(parts, &[0.0], &[0.0], &mut rng).action[0];
    }
    sum / n as f64
}

#[test]
fn smc_finds_the_best_action() {
    let reward = Quadratic { target: 0.5 };
    let proposal = Gaussian::new(1.0, &RANGE);
    let mut smc = Smc::new(SmcConfig { horizon: 1, samples: 2000, temperature: 0.001 });
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut model = PointMass;
    let mut actions = vec![];
    for _ in 0..20 {
        let parts = PlanningParts { model: &mut model, proposal: &proposal, reward: &reward, value: None };
        actions.push(smc.plan(parts, &[0.0], &[0.0], &mut rng).action[0]);
    }
    let mean = actions.iter().sum::<f64>() / actions.len() as f64;
    assert!((mean - 0.5).abs() < 0.05, "SMC mean action {mean}, want 0.5");
    assert!(actions.iter().all(|a| (a - 0.5).abs() < 0.15), "{actions:?}");
}

#[test]
fn smc_with_high_temperature_follows_the_proposal() {
    // At a huge temperature every particle weighs the same, so the returned
    // first action is distributed as the proposal: mean 0, not the optimum.
    let mean = mean_smc_action(&mut PointMass, SmcConfig { horizon: 1, samples: 50, temperature: 1e9 }, 1, 400);
    assert!(mean.abs() < 0.06, "mean {mean}");
}

#[test]
fn resampling_weights_are_normalised_exponentiated_advantages() {
    let mut w = vec![];
    resampling_weights(&[0.0, 1.0, f64::NAN], 0.5, &mut w);
    let z = 1.0 + 2f64.exp();
    assert!((w[0] - 1.0 / z).abs() < 1e-12 && (w[1] - 2f64.exp() / z).abs() < 1e-12 && w[2] == 0.0, "{w:?}");
    resampling_weights(&[f64::NAN, f64::NAN], 0.5, &mut w);
    assert_eq!(w, vec![0.5, 0.5]);
}

#[test]
fn resampling_follows_the_weights() {
    let weights = [0.1, 0.6, 0.0, 0.3];
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut counts = [0usize; 4];
    let (mut idx, mut scratch) = (vec![], vec![]);
    let rounds = 2000;
    for _ in 0..rounds {
        draw_indices(&weights, &mut rng, &mut idx, &mut scratch);
        assert_eq!(idx.len(), weights.len());
        for &i in &idx {
            counts[i] += 1;
        }
    }
    let total = (rounds * weights.len()) as f64;
    for (c, w) in counts.iter().zip(weights) {
        let p = *c as f64 / total;
        // Binomial s.e. at n = 8000 is below 0.006: allow 4 of them.
        assert!((p - w).abs() < 0.025, "frequency {p} vs weight {w} ({counts:?})");
    }
    assert_eq!(counts[2], 0, "a zero-weight particle survived");
}

fn cem(iterations: usize, horizon: usize) -> Cem {
    Cem::new(CemConfig {
        horizon,
        samples: 200,
        elite_fraction: 0.1,
        iterations,
        init_std: 0.5,
        action_range: RANGE.to_vec(),
        warm_start: false,
    })
}

#[test]
fn cem_mean_converges_on_a_quadratic() {
    let reward = Quadratic { target: 0.3 };
    let proposal = Gaussian::new(1.0, &RANGE);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut model = PointMass;
    let mut errors = vec![];
    for iterations in [1, 3, 10] {
        let mut planner = cem(iterations, 1);
        let parts = PlanningParts { model: &mut model, proposal: &proposal, reward: &reward, value: None };
        let a = planner.plan(parts, &[0.0], &[0.0], &mut rng).action[0];
        errors.push((a - 0.3).abs());
    }
    assert!(errors[2] < 0.01, "after 10 iterations the mean is {} from the optimum", errors[2]);
    assert!(errors[2] <= errors[0], "more iterations did not help: {errors:?}");
}

#[test]
fn cem_plans_a_sequence_whose_first_action_is_optimal() {
    // Reward at every step: reaching 0.3 at once and staying is best.
    let reward = Quadratic { target: 0.3 };
    let proposal = Gaussian::new(1.0, &RANGE);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut planner = cem(15, 3);
    let mut model = PointMass;
    let parts = PlanningParts { model: &mut model, proposal: &proposal, reward: &reward, value: None };
    let a = planner.plan(parts, &[0.0], &[0.0], &mut rng).action[0];
    assert!((a - 0.3).abs() < 0.03, "first action {a}");
    assert!(planner.mean()[1].abs() < 0.05 && planner.mean()[2].abs() < 0.05, "{:?}", planner.mean());
}

#[test]
fn gaussian_proposal_is_clipped_and_has_its_std() {
    let g = Gaussian::new(0.2, &[[-1.0, 1.0], [-0.1, 0.1]]);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut a = [0.0; 2];
    let (mut sum_sq, n) = (0.0, 5000);
    for _ in 0..n {
        g.sample(&[], &mut rng, &mut a);
        assert!(a[1].abs() <= 0.1);
        sum_sq += a[0] * a[0];
    }
    let std = (sum_sq / n as f64).sqrt();
    assert!((std - 0.2).abs() < 0.01, "std {std}");
}

#[test]
fn a_batch_draws_what_one_row_at_a_time_draws() {
    // The planners draw a whole step's particles in one call; the numbers
    // must be those of one call per particle, in particle order.
    let g = Gaussian::new(0.7, &[[-1.0, 1.0], [-0.5, 0.5], [-1.0, 1.0]]);
    let mut batch = [0.0; 12];
    g.sample_batch(&[], &mut ChaCha8Rng::seed_from_u64(5), &mut batch);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut rows = [0.0; 12];
    for row in rows.chunks_mut(3) {
        g.sample(&[], &mut rng, row);
    }
    assert_eq!(batch, rows);
}

/// The point mass, with every state terminal: the body "fell" before planning.
struct AlwaysTerminal;

impl Model for AlwaysTerminal {
    fn root_state(&mut self, root: &RootView<'_>, out: &mut Vec<f64>) {
        PointMass.root_state(root, out)
    }
    fn state_len(&self) -> usize {
        1
    }
    fn obs_len(&self) -> usize {
        1
    }
    fn action_len(&self) -> usize {
        1
    }
    fn observe(&mut self, states: &[f64], obs: &mut [f64]) {
        PointMass.observe(states, obs)
    }
    fn step(&mut self, states: &mut [f64], actions: &[f64], next_obs: &mut [f64]) -> u64 {
        PointMass.step(states, actions, next_obs)
    }
    fn terminal(&self, _state: &[f64]) -> bool {
        true
    }
}

#[test]
fn terminal_particles_earn_no_reward() {
    // The same set-up as `smc_finds_the_best_action`, but every particle is
    // terminal: no reward tells them apart, so SMC follows the proposal.
    let mean = mean_smc_action(&mut AlwaysTerminal, SmcConfig { horizon: 1, samples: 200, temperature: 0.001 }, 7, 300);
    assert!(mean.abs() < 0.06, "terminal particles were still ranked by reward: mean action {mean}");
}

/// A planner that carries its plan shifts it one step on between plans, the
/// new last step at the middle of the range, and starts from the proposal
/// again after a reset. `quiet` makes its next plan one round with a
/// negligible spread, which leaves the shifted mean in place.
fn check_shift<P: Planner>(planner: &mut P, mean: fn(&P) -> Vec<f64>, quiet: fn(&mut P)) {
    let reward = Quadratic { target: 0.3 };
    let proposal = Gaussian::new(1.0, &RANGE);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut model = PointMass;
    let parts = PlanningParts { model: &mut model, proposal: &proposal, reward: &reward, value: None };
    planner.plan(parts, &[0.0], &[0.0], &mut rng);
    let before = mean(planner);
    quiet(planner);
    let parts = PlanningParts { model: &mut model, proposal: &proposal, reward: &reward, value: None };
    planner.plan(parts, &[0.3], &[0.3], &mut rng);
    let after = mean(planner);
    assert!((after[0] - before[1]).abs() < 1e-9 && (after[1] - before[2]).abs() < 1e-9, "{before:?} -> {after:?}");
    assert!(after[2].abs() < 1e-9, "the new last step starts at the middle of the action range: {after:?}");
    planner.reset();
    let parts = PlanningParts { model: &mut model, proposal: &proposal, reward: &reward, value: None };
    planner.plan(parts, &[0.0], &[0.0], &mut rng);
    assert_ne!(mean(planner)[2], 0.0, "after reset the plan came from the proposal");
}

#[test]
fn cem_warm_start_shifts_the_previous_plan() {
    let mut planner = cem(15, 3);
    planner.config.warm_start = true;
    check_shift(&mut planner, |p| p.mean().to_vec(), |p| (p.config.iterations, p.config.init_std) = (1, 1e-12));
}

/// No reward anywhere: only a value function can tell particles apart.
struct Nothing;

impl Reward for Nothing {
    fn reward(&self, _obs: &[f64], _action: &[f64], _next_obs: &[f64]) -> f64 {
        0.0
    }
}

/// `V(x) = -(x + 0.5)^2 / 0.01`: states near −0.5 are worth most.
struct ValueAt;

impl mbrl_amortize::planners::Value for ValueAt {
    fn values(&self, obs: &[f64], _rng: &mut ChaCha8Rng, out: &mut [f64]) {
        for (o, x) in out.iter_mut().zip(obs) {
            *o = -(x + 0.5).powi(2) / 0.01;
        }
    }
    fn discount(&self) -> f64 {
        0.9
    }
}

#[test]
fn value_bootstrapping_steers_smc_where_rewards_are_silent() {
    let proposal = Gaussian::new(0.3, &RANGE);
    let mean_action = |value: Option<&dyn mbrl_amortize::planners::Value>| {
        let mut smc = Smc::new(SmcConfig { horizon: 1, samples: 200, temperature: 1.0 });
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut model = PointMass;
        let n = 200;
        (0..n)
            .map(|_| {
                let parts = PlanningParts { model: &mut model, proposal: &proposal, reward: &Nothing, value };
                smc.plan(parts, &[0.0], &[0.0], &mut rng).action[0]
            })
            .sum::<f64>()
            / n as f64
    };
    let without = mean_action(None);
    let with = mean_action(Some(&ValueAt));
    assert!(without.abs() < 0.05, "without a value, SMC follows its zero-mean proposal: {without}");
    assert!(with < -0.2, "with the value, particles towards −0.5 survive: {with}");
}

fn mppi(iterations: usize, horizon: usize, temperature: f64) -> Mppi {
    Mppi::new(MppiConfig { horizon, samples: 200, iterations, temperature, init_std: 0.5, action_range: RANGE.to_vec() })
}

#[test]
fn mppi_mean_converges_on_a_quadratic_and_more_iterations_help() {
    let reward = Quadratic { target: 0.3 };
    let proposal = Gaussian::new(1.0, &RANGE);
    let mut model = PointMass;
    let mut errors = vec![];
    for iterations in [1, 10] {
        // Mean error over seeds: one plan's noise would hide the trend.
        let mut sum = 0.0;
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut planner = mppi(iterations, 1, 0.001);
            let parts = PlanningParts { model: &mut model, proposal: &proposal, reward: &reward, value: None };
            sum += (planner.plan(parts, &[0.0], &[0.0], &mut rng).action[0] - 0.3).abs();
        }
        errors.push(sum / 20.0);
    }
    assert!(errors[1] < 0.02, "after 10 iterations the mean is {} from the optimum", errors[1]);
    assert!(errors[1] < errors[0], "more iterations did not help: {errors:?}");
}

#[test]
fn mppi_temperature_sets_how_greedy_the_update_is() {
    // λ far above the returns' spread weighs every sample alike: the mean
    // stays near where it started (the proposal's draw), not at the optimum.
    let reward = Quadratic { target: 0.8 };
    let proposal = Gaussian::new(1e-9, &RANGE);
    let mut model = PointMass;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut greedy = mppi(1, 1, 1e-3);
    let mut flat = mppi(1, 1, 1e6);
    let parts = PlanningParts { model: &mut model, proposal: &proposal, reward: &reward, value: None };
    let a_greedy = greedy.plan(parts, &[0.0], &[0.0], &mut rng).action[0];
    let parts = PlanningParts { model: &mut model, proposal: &proposal, reward: &reward, value: None };
    let a_flat = flat.plan(parts, &[0.0], &[0.0], &mut rng).action[0];
    assert!((a_greedy - 0.8).abs() < 0.1, "low λ: {a_greedy}");
    assert!(a_flat.abs() < 0.1, "high λ averages the samples around 0: {a_flat}");
    assert!((flat.std()[0] - 0.5).abs() < 0.1, "high λ keeps the spread: {:?}", flat.std());
    assert!(greedy.std()[0] >= mbrl_amortize::planners::mppi::MIN_STD);
}

#[test]
fn mppi_shifts_its_sequence_forward_between_steps() {
    check_shift(&mut mppi(8, 3, 0.01), |p| p.mean().to_vec(), |p| (p.config.iterations, p.config.init_std) = (1, 1e-12));
}

#[test]
fn a_registered_planner_is_built_from_a_jobs_settings() {
    let kind = PlannerKind::named("mppi").unwrap();
    let info = kind.info().unwrap();
    let settings = Settings::default()
        .with(Key::Horizon, SettingValue::Count(3))
        .with(Key::Samples, SettingValue::Count(50))
        .with(Key::Iterations, SettingValue::Count(4))
        .with(Key::Temperature, SettingValue::Number(0.1))
        .with(Key::InitStd, SettingValue::Number(0.5));
    assert_eq!((info.model_steps)(&settings), Ok(3 * 50 * 4));
    let mut planner = (info.build)(&settings, &RANGE).unwrap();
    let (reward, proposal, mut model) = (Quadratic { target: 0.3 }, Gaussian::new(1.0, &RANGE), PointMass);
    let parts = PlanningParts { model: &mut model, proposal: &proposal, reward: &reward, value: None };
    let plan = planner.plan(parts, &[0.0], &[0.0], &mut ChaCha8Rng::seed_from_u64(1));
    assert!(plan.action[0].abs() <= 1.0);
    let e = (info.build)(&Settings::default(), &RANGE).err().unwrap();
    assert!(e.contains("`horizon`"), "{e}");
    assert_eq!(kind.grid_keys(), [Key::Horizon, Key::Samples, Key::Iterations, Key::Temperature, Key::InitStd, Key::FallTermination]);
}
