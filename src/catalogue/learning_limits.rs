//! A learning entry's counts within the catalogue's limits (`limits`),
//! checked beside the learning types they belong to.

use super::learning::{LearningBudget, LearningSpec};
use super::limits::{check_count, check_weights, MAX_ACTORS, MAX_ENV_STEPS, MAX_EPISODE_LENGTH, MAX_EVAL_EPISODES, MAX_JOBS, MAX_SEEDS};
use super::sweep::MAX_VALUES;

impl LearningBudget {
    /// Every count of the budget within its limit; `at` names the budget.
    pub(super) fn check_counts(&self, at: &str) -> Result<(), String> {
        let fields = [
            ("seeds", self.seeds, MAX_SEEDS),
            ("env_steps", self.env_steps, MAX_ENV_STEPS),
            ("eval_every", self.eval_every, MAX_ENV_STEPS),
            ("checkpoint_every", self.checkpoint_every, MAX_ENV_STEPS),
            (
                "episode_length",
                self.episode_length as u64,
                MAX_EPISODE_LENGTH,
            ),
        ];
        for (field, v, max) in fields {
            check_count(&format!("{at}.{field}"), v, max, "a positive number")?;
        }
        check_count(
            &format!("{at}.actors"),
            self.actors as u64,
            MAX_ACTORS,
            "1 for one actor interleaved with the learner, N for N lockstep actors",
        )?;
        if self.eval_episodes as u64 > MAX_EVAL_EPISODES {
            return Err(format!(
                "{at}.eval_episodes: at most {MAX_EVAL_EPISODES}, got {} (fix: a few episodes)",
                self.eval_episodes
            ));
        }
        for (c, v) in &self.env_steps_per_column {
            check_count(
                &format!("{at}.env_steps_per_column.{c}"),
                *v,
                MAX_ENV_STEPS,
                "a positive number",
            )?;
        }
        for (c, v) in &self.episode_length_per_column {
            check_count(
                &format!("{at}.episode_length_per_column.{c}"),
                *v as u64,
                MAX_EPISODE_LENGTH,
                "a positive number of steps",
            )?;
        }
        for (c, ms) in &self.anneal_steps {
            if ms.len() > MAX_VALUES {
                return Err(format!("{at}.anneal_steps.{c}: {} values, more than {MAX_VALUES} (fix: a shorter list)", ms.len()));
            }
            if let Some((i, m)) = ms.iter().enumerate().find(|(_, m)| **m > MAX_ENV_STEPS) {
                return Err(format!("{at}.anneal_steps.{c}[{i}]: at most {MAX_ENV_STEPS} learner steps, got {m} (fix: a smaller value)"));
            }
        }
        if let Some(b) = &self.bc_weight {
            check_weights(&format!("{at}.bc_weight"), b)?;
        }
        Ok(())
    }
}

impl LearningSpec {
    /// The training jobs budget `at` (named `name`) expands into, counted
    /// as the plan makes them and refused past [`MAX_JOBS`].
    pub(super) fn check_job_count(
        &self,
        at: &str,
        budget: &LearningBudget,
        column_ids: &[&str],
    ) -> Result<(), String> {
        let mut total = 0usize;
        let columns = column_ids.iter().filter(|c| {
            budget
                .columns
                .as_ref()
                .is_none_or(|ids| ids.iter().any(|id| id == *c))
        });
        for col in columns {
            for s in self
                .series
                .iter()
                .filter(|s| budget.series.as_ref().is_none_or(|ids| ids.contains(&s.id)))
            {
                let betas = match &budget.bc_weight {
                    Some(over) if s.settings.bc_weights().iter().any(|b| *b > 0.0) => over.len(),
                    _ => s.settings.bc_weights().len(),
                };
                let transfers = if s.settings.proposal_transfer() {
                    budget.anneal_steps.get(*col).map_or(1, Vec::len)
                } else {
                    1
                };
                let jobs = betas
                    .saturating_mul(transfers)
                    .saturating_mul(usize::try_from(budget.seeds).unwrap_or(usize::MAX));
                total = total.saturating_add(jobs);
            }
        }
        if total > MAX_JOBS {
            return Err(format!("{at}: {total} training jobs, more than {MAX_JOBS} (fix: fewer seeds, columns, series, or values of bc_weight and anneal_steps)"));
        }
        Ok(())
    }
}
