//! What one learner step measured, summed and averaged between curve points.

use serde::{Deserialize, Serialize};

/// What one learner step measured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LearnerMetrics {
    pub critic_loss: f64,
    pub policy_loss: f64,
    pub bc_loss: f64,
    pub proposal_bc_loss: f64,
    pub kl_mean: f64,
    pub kl_cov: f64,
    pub temperature: f64,
    pub alpha_mean: f64,
    pub alpha_cov: f64,
    /// Mean target-critic value of the sampled states.
    pub q_mean: f64,
    /// The E-step's realised KL over ε (acme's `kl_q_rel`); 0 in
    /// checkpoints written before it was measured.
    #[serde(default)]
    pub kl_q_rel: f64,
}

impl std::ops::AddAssign for LearnerMetrics {
    fn add_assign(&mut self, o: Self) {
        self.critic_loss += o.critic_loss;
        self.policy_loss += o.policy_loss;
        self.bc_loss += o.bc_loss;
        self.proposal_bc_loss += o.proposal_bc_loss;
        self.kl_mean += o.kl_mean;
        self.kl_cov += o.kl_cov;
        self.temperature += o.temperature;
        self.alpha_mean += o.alpha_mean;
        self.alpha_cov += o.alpha_cov;
        self.q_mean += o.q_mean;
        self.kl_q_rel += o.kl_q_rel;
    }
}

impl LearnerMetrics {
    /// Every metric divided by `n`: the mean of `n` summed steps.
    pub fn divided_by(self, n: f64) -> Self {
        Self {
            critic_loss: self.critic_loss / n,
            policy_loss: self.policy_loss / n,
            bc_loss: self.bc_loss / n,
            proposal_bc_loss: self.proposal_bc_loss / n,
            kl_mean: self.kl_mean / n,
            kl_cov: self.kl_cov / n,
            temperature: self.temperature / n,
            alpha_mean: self.alpha_mean / n,
            alpha_cov: self.alpha_cov / n,
            q_mean: self.q_mean / n,
            kl_q_rel: self.kl_q_rel / n,
        }
    }
}
