//! Every setting of the learner, replay and rate limit, with the paper's
//! values (the paper's Sec. 4 and App. E) as defaults. The catalogue overrides them by
//! name (`learning.settings`, series settings, budgets); layer sizes are not
//! in the paper and default to acme's MPO networks.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearnerConfig {
    /// Hidden widths of the policy (all observations → Gaussian).
    pub policy_hidden: Vec<usize>,
    /// Hidden widths of the critic (observations and action → bins).
    pub critic_hidden: Vec<usize>,
    /// Hidden widths of the task-agnostic proposal (proprioception → Gaussian).
    pub proposal_hidden: Vec<usize>,
    /// Sequences per learner step (B) and steps per sequence (T).
    pub batch: usize,
    pub sequence: usize,
    /// Sequences replay holds before evicting the oldest.
    pub replay_capacity: usize,
    /// Rate limit: actor steps per learner step (8 walking, 16 GTTP).
    pub actor_steps_per_learner_step: f64,
    /// Actor steps before the first learner step.
    pub min_replay_steps: u64,
    /// How far, in learner steps, the ratio may drift before one side waits.
    pub rate_error_buffer: f64,
    pub discount: f64,
    pub retrace_lambda: f64,
    /// Critic support: `bins` values equally spaced on `value_range`.
    pub bins: usize,
    pub value_range: [f64; 2],
    /// Actions sampled per state for the E-step (N).
    pub action_samples: usize,
    /// E-step KL bound ε, and the M-step's mean and covariance bounds.
    pub epsilon: f64,
    pub epsilon_mean: f64,
    pub epsilon_cov: f64,
    pub init_temperature: f64,
    pub init_alpha_mean: f64,
    pub init_alpha_cov: f64,
    /// Weights of eq. 4: α on the MPO term, β on behavioural cloning.
    pub mpo_weight: f64,
    pub bc_weight: f64,
    pub policy_lr: f64,
    pub critic_lr: f64,
    pub dual_lr: f64,
    pub proposal_lr: f64,
    /// Learner steps between copies into the target networks.
    pub target_period: u64,
    pub max_grad_norm: f64,
    /// How the policy's Gaussian head starts. Left out of the serialised
    /// config at its default, so the jobs that never set it keep their ids.
    #[serde(skip_serializing_if = "PolicyHeadInit::is_uniform")]
    pub policy_head: PolicyHeadInit,
}

/// The policy head's starting weights (the proposal's always start uniform).
/// The paper does not say; acme, whose MPO it builds on, starts its Gaussian
/// heads small.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "init", rename_all = "snake_case", deny_unknown_fields)]
pub enum PolicyHeadInit {
    /// A dense layer's usual start, uniform in ±1/√fan-in: the mean starts
    /// random (tanh of about ±1) and each σ near softplus(0) ≈ 0.69.
    Uniform {},
    /// acme's `MultivariateNormalDiagHead`: weights of variance 1e-4/fan-in,
    /// so every state's mean starts at 0 (the action range's middle) and its
    /// σ at `init_std` (in the normalised action units).
    Small { init_std: f64 },
}

impl Default for PolicyHeadInit {
    fn default() -> Self {
        Self::Uniform {}
    }
}

impl PolicyHeadInit {
    pub fn is_uniform(&self) -> bool {
        *self == Self::Uniform {}
    }
}

impl Default for LearnerConfig {
    fn default() -> Self {
        Self {
            policy_hidden: vec![256, 256, 256],
            critic_hidden: vec![512, 512, 256],
            proposal_hidden: vec![256, 256, 256],
            batch: 256,
            sequence: 10,
            replay_capacity: 1_000_000,
            actor_steps_per_learner_step: 8.0,
            min_replay_steps: 1000,
            rate_error_buffer: 2.0,
            discount: 0.99,
            retrace_lambda: 0.95,
            bins: 101,
            value_range: [0.0, 300.0],
            action_samples: 20,
            epsilon: 0.1,
            epsilon_mean: 5e-3,
            epsilon_cov: 1e-5,
            init_temperature: 1.0,
            init_alpha_mean: 1.0,
            init_alpha_cov: 10.0,
            mpo_weight: 1.0,
            bc_weight: 0.0,
            policy_lr: 3e-4,
            critic_lr: 3e-4,
            dual_lr: 1e-4,
            proposal_lr: 1e-4,
            target_period: 200,
            max_grad_norm: 40.0,
            policy_head: PolicyHeadInit::Uniform {},
        }
    }
}

impl LearnerConfig {
    /// The small budgets' networks (128-128 everywhere, N = 10), the rest at
    /// the paper's values: what `make bench` calls `small`.
    pub fn small_networks() -> Self {
        Self {
            policy_hidden: vec![128, 128],
            critic_hidden: vec![128, 128],
            proposal_hidden: vec![128, 128],
            action_samples: 10,
            ..Self::default()
        }
    }
}
