//! The largest counts the catalogue accepts, far past the paper's and short
//! of what would not fit in memory or never finish: a typo such as
//! `episodes: 1e18` or `seeds: 4000000000` is refused when the file is read,
//! naming the field, instead of being expanded into jobs.

use super::sweep::MAX_VALUES;
use crate::job::PolicyHeadInit;

/// Episodes per job and steps per episode (the paper: 100 and 1,000).
pub const MAX_EPISODES: u64 = 100_000;
pub const MAX_EPISODE_LENGTH: u64 = 100_000;
/// Jobs one budget expands into (the paper's Table 1: 1,320).
pub const MAX_JOBS: usize = 100_000;
/// Seeds per curve (the paper: 4).
pub const MAX_SEEDS: u64 = 1_000;
/// Environment steps of a run, and learner steps of an annealing (the paper: 2e7).
pub const MAX_ENV_STEPS: u64 = 10_000_000_000;
/// Lockstep actors (the paper: 64) and evaluation episodes.
pub const MAX_ACTORS: u64 = 4_096;
pub const MAX_EVAL_EPISODES: u64 = 10_000;
/// A planner's particles and horizon (the paper's largest: S = 25,600, H = 30).
pub const MAX_SAMPLES: u64 = 1_000_000;
pub const MAX_HORIZON: u64 = 10_000;

/// Sizes of the learner: sequences and their length, replay, the critic's
/// bins, the E-step's samples, hidden widths (the paper's: 256, 10, 1e6,
/// 101, 20, 512).
const MAX_BATCH: u64 = 65_536;
const MAX_SEQUENCE: u64 = 1_000;
const MAX_REPLAY: u64 = 100_000_000;
const MAX_BINS: u64 = 100_001;
const MAX_ACTION_SAMPLES: u64 = 10_000;
const MAX_WIDTH: u64 = 65_536;
const MAX_LAYERS: usize = 32;

/// The learner's settings as the learner can run them: counts in range (a
/// 0 divides by zero, a huge one aborts the allocator, which no job can
/// catch), rates, bounds and weights finite and in range.
pub fn check_learner(c: &crate::learning::LearnerConfig) -> Result<(), String> {
    let counts = [
        ("batch", c.batch as u64, MAX_BATCH),
        ("sequence", c.sequence as u64, MAX_SEQUENCE),
        ("replay_capacity", c.replay_capacity as u64, MAX_REPLAY),
        ("action_samples", c.action_samples as u64, MAX_ACTION_SAMPLES),
        ("target_period", c.target_period, MAX_ENV_STEPS),
    ];
    for (key, v, max) in counts {
        check_count(key, v, max, "a count in range")?;
    }
    if !(2..=MAX_BINS).contains(&(c.bins as u64)) {
        return Err(format!("bins: must be at least 2 and at most {MAX_BINS}, got {} (fix: e.g. the paper's 101)", c.bins));
    }
    for (key, widths) in [("policy_hidden", &c.policy_hidden), ("critic_hidden", &c.critic_hidden), ("proposal_hidden", &c.proposal_hidden)] {
        if widths.len() > MAX_LAYERS {
            return Err(format!("{key}: at most {MAX_LAYERS} layers, got {} (fix: a shorter list)", widths.len()));
        }
        for (i, &w) in widths.iter().enumerate() {
            check_count(&format!("{key}[{i}]"), w as u64, MAX_WIDTH, "a layer width in range")?;
        }
    }
    let positive = [
        ("actor_steps_per_learner_step", c.actor_steps_per_learner_step),
        ("epsilon", c.epsilon),
        ("epsilon_mean", c.epsilon_mean),
        ("epsilon_cov", c.epsilon_cov),
        ("init_temperature", c.init_temperature),
        ("init_alpha_mean", c.init_alpha_mean),
        ("init_alpha_cov", c.init_alpha_cov),
        ("policy_lr", c.policy_lr),
        ("critic_lr", c.critic_lr),
        ("dual_lr", c.dual_lr),
        ("proposal_lr", c.proposal_lr),
        ("max_grad_norm", c.max_grad_norm),
    ];
    if let Some((key, v)) = positive.into_iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
        return Err(format!("{key}: must be a positive finite number, got {v} (fix: e.g. the paper's value, experiments/README.md)"));
    }
    let unit = [("discount", c.discount), ("retrace_lambda", c.retrace_lambda)];
    if let Some((key, v)) = unit.into_iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
        return Err(format!("{key}: must be in [0, 1], got {v} (fix: e.g. 0.99)"));
    }
    let weights = [("mpo_weight", c.mpo_weight), ("bc_weight", c.bc_weight), ("rate_error_buffer", c.rate_error_buffer)];
    if let Some((key, v)) = weights.into_iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
        return Err(format!("{key}: must be a finite number, not negative, got {v} (fix: e.g. 0 or 1)"));
    }
    if let PolicyHeadInit::Small { init_std } = c.policy_head {
        if !(init_std.is_finite() && init_std >= 1e-3 && init_std <= 1.0) {
            return Err(format!("policy_head.init_std: must be in [0.001, 1], got {init_std} (fix: e.g. acme's 0.3)"));
        }
    }
    let [lo, hi] = c.value_range;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(format!("value_range: must be two finite numbers, the first below the second, got [{lo}, {hi}] (fix: e.g. [0, 300])"));
    }
    Ok(())
}

/// `value` as a count in 1..=`max`, or an error naming `at` and the fix.
pub fn check_count(at: &str, value: impl Into<i128>, max: u64, what: &str) -> Result<(), String> {
    let value = value.into();
    if (1..=i128::from(max)).contains(&value) {
        Ok(())
    } else {
        Err(format!(
            "{at}: must be at least 1 and at most {max}, got {value} (fix: {what})"
        ))
    }
}

/// `values` as weights: finite, not negative, at most [`MAX_VALUES`] of them.
pub fn check_weights(at: &str, values: &[f64]) -> Result<(), String> {
    if values.len() > MAX_VALUES {
        return Err(format!(
            "{at}: {} values, more than {MAX_VALUES} (fix: a shorter list)",
            values.len()
        ));
    }
    match values
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
    {
        Some((i, v)) => Err(format!(
            "{at}[{i}]: must be a finite weight of at least 0, got {v} (fix: e.g. 0.1)"
        )),
        None => Ok(()),
    }
}

/// Each of `ids` once: a column, row, series or claim named twice would run
/// (or count) twice, and a reference to it is ambiguous.
pub(super) fn check_unique<'a>(at: &str, ids: impl IntoIterator<Item = &'a str>) -> Result<(), String> {
    let mut seen = std::collections::BTreeSet::new();
    match ids.into_iter().find(|id| !seen.insert(*id)) {
        Some(id) => Err(format!("{at}: `{id}` is named twice (fix: name each once)")),
        None => Ok(()),
    }
}
