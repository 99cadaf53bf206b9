//! Data aggregation for the pre-trained model (`mbrl aggregate`, a
//! deviation from the paper, whose model learns from its agent's replay
//! alone): plan over the model, add the planner's episodes to the data,
//! refit, as iterative model-based RL does. A learning budget's
//! `aggregate:` block; validated here, beside its type.

use serde::{Deserialize, Serialize};

use crate::job::ProposalKind;

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Aggregation {
    /// The columns whose committed model is refit (each needs `make
    /// pretrain`'s model and proposal).
    pub columns: Vec<String>,
    pub rounds: usize,
    /// Per round and proposal: episodes of SMC over the current model, in
    /// the simulator, added to the data.
    pub episodes: usize,
    pub episode_length: usize,
    /// The proposals SMC plans with (Table 1's two learned-model SMC rows).
    pub proposals: Vec<ProposalKind>,
    /// SMC's settings while collecting (Table 1 `medium`'s).
    pub horizon: usize,
    pub samples: usize,
    pub temperature: f64,
    /// The Gaussian proposal's std.
    pub proposal_std: f64,
    /// Fresh episodes of the exported policy, kept in the data beside the
    /// planner's: the agent's replay, which the model learned from, is not
    /// kept by its run, and without data near the gait the refit forgets it.
    pub policy_episodes: usize,
    pub policy_episode_length: usize,
    /// The policy episodes' extra action noise, one std per episode in turn.
    pub action_noise: Vec<f64>,
    /// Learner steps after each round's episodes, batch × T (the paper's
    /// 256 × 10), Adam at `learning_rate`.
    pub steps: u64,
    pub batch: usize,
    pub sequence: usize,
    pub learning_rate: f64,
    /// Every `held_out_every`-th episode (the policy's and each round's)
    /// is held out of training.
    pub held_out_every: usize,
    /// The held-out loss is measured every `eval_every` learner steps, on
    /// `eval_windows` fixed windows of the held-out episodes.
    pub eval_every: u64,
    pub eval_windows: usize,
    /// The final model's open-loop error, 1..=`eval_horizon` steps ahead.
    pub eval_horizon: usize,
}

impl Aggregation {
    /// The first setting that cannot run, with the fix; `column_ids`: the entry's.
    pub fn validate(&self, column_ids: &[&str]) -> Result<(), String> {
        if let Some(c) = self.columns.iter().find(|c| !column_ids.contains(&c.as_str())) {
            return Err(format!("aggregate.columns: no column `{c}` (columns: {})", column_ids.join(", ")));
        }
        let checks = [
            (!self.columns.is_empty(), "aggregate.columns: name at least one column"),
            (self.rounds >= 1, "aggregate.rounds: at least 1"),
            (self.episodes >= 1 && !self.proposals.is_empty(), "aggregate.episodes and proposals: at least one episode of one proposal per round"),
            (self.episode_length >= self.sequence, "aggregate.episode_length: at least `sequence` steps"),
            (self.policy_episode_length >= self.sequence, "aggregate.policy_episode_length: at least `sequence` steps"),
            (self.horizon >= 1 && self.samples >= 1, "aggregate.horizon and samples: at least 1"),
            (self.temperature > 0.0 && self.proposal_std > 0.0, "aggregate.temperature and proposal_std: above 0"),
            (self.sequence >= 2 && self.batch >= 1, "aggregate.sequence: at least 2 (the paper: 10); batch: at least 1"),
            (self.learning_rate > 0.0, "aggregate.learning_rate: above 0 (the paper: 1e-4)"),
            (self.held_out_every >= 2, "aggregate.held_out_every: at least 2 (1 would hold out every episode)"),
            (self.policy_episodes >= self.held_out_every, "aggregate.policy_episodes: at least `held_out_every`, so that one is held out to measure the model on"),
            (self.eval_every >= 1 && self.eval_windows >= 1 && self.eval_horizon >= 1, "aggregate.eval_every, eval_windows, eval_horizon: at least 1"),
        ];
        match checks.iter().find(|(ok, _)| !ok) {
            Some((_, msg)) => Err(msg.to_string()),
            None => Ok(()),
        }
    }
}
