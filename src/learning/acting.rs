//! Acting in Alg. 1: with probability `p_plan` the actor executes the
//! planner's action (SMC as in the paper, or another registered planner),
//! planned through the learned model with the policy as its proposal;
//! otherwise a sample of the policy. The planner's model,
//! proposal and value function are views of the learner's networks (cloned
//! networks share their weights), so every plan uses the latest parameters.

use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

use super::learner::Learner;
use super::model_learner::ModelLearner;
use crate::bodies::Body;
use crate::env::Env;
use crate::models::{LearnedModel, Model, RootView};
use crate::nets::{rows_to_tensor, DistributionalCritic, GaussianNet};
use crate::planners::{Planner, PlanningParts, Value};
use crate::proposals::mixture::Mixture;
use crate::tasks::Reward;
use crate::Error;
pub use crate::job::PlanningConfig;

/// `V(s)`: the critic's mean Q over `actions` samples of the policy (App. F.2).
pub struct PolicyValue {
    policy: GaussianNet,
    critic: DistributionalCritic,
    obs_len: usize,
    actions: usize,
    discount: f64,
}

impl PolicyValue {
    fn try_values(&self, obs: &[f64], rng: &mut ChaCha8Rng, out: &mut [f64]) -> candle_core::Result<()> {
        let (rows, k, al) = (out.len(), self.actions, self.policy.actions());
        // Each row k times, then one forward pass of the policy and of the critic.
        let mut repeated = Vec::with_capacity(rows * k * self.obs_len);
        for row in obs.chunks(self.obs_len) {
            for _ in 0..k {
                repeated.extend_from_slice(row);
            }
        }
        let mut actions = vec![0.0; rows * k * al];
        self.policy.act(&repeated, self.obs_len, rng, false, &mut actions, None)?;
        let q = self.critic.mean(&self.critic.logits(&rows_to_tensor(&repeated, self.obs_len)?, &rows_to_tensor(&actions, al)?)?)?;
        let q: Vec<f32> = q.to_vec1()?;
        for (o, qs) in out.iter_mut().zip(q.chunks(k)) {
            *o = qs.iter().map(|&x| x as f64).sum::<f64>() / k as f64;
        }
        Ok(())
    }
}

impl Value for PolicyValue {
    fn values(&self, obs: &[f64], rng: &mut ChaCha8Rng, out: &mut [f64]) {
        self.try_values(obs, rng, out).unwrap_or_else(|e| panic!("value function: {e}"));
    }

    fn discount(&self) -> f64 {
        self.discount
    }
}

/// The actor's planner over the learned model, the policy as proposal
/// (or, with proposal transfer, the policy mixed with a reloaded proposal).
pub struct PlanningActor {
    planner: Box<dyn Planner>,
    model: LearnedModel,
    proposal: Mixture,
    value: Option<PolicyValue>,
    reward: Arc<dyn Reward>,
    root: Vec<f64>,
}

impl PlanningActor {
    /// A planner over views of `learner`'s critic and `model`'s networks, for
    /// `env`'s task, proposing from `proposal` (a view of the learner's policy,
    /// perhaps mixed with a reloaded proposal).
    pub fn new(config: &PlanningConfig, learner: &Learner, model: &ModelLearner, env: &Env, proposal: &Mixture) -> Result<Self, Error> {
        let body: &dyn Body = env.body().as_ref();
        let obs_len = env.layout().len();
        let learned = LearnedModel::new(model.dynamics.clone(), model.kinematics().cloned(), body, env.layout())
            .map_err(|e| Error::Job(format!("planning actor: {e}")))?
            .with_ensemble(model.members().skip(1).cloned().collect());
        let value = config.value_bootstrap.then(|| PolicyValue {
            policy: learner.policy.clone(),
            critic: learner.critic.clone(),
            obs_len,
            actions: config.value_actions.max(1),
            discount: learner.config.discount,
        });
        let (kind, settings) = config.planner_settings().map_err(|e| Error::Job(format!("planning actor: {e}")))?;
        let info = kind.info().ok_or_else(|| Error::Job("planning actor: no planner".into()))?;
        let planner = (info.build)(&settings, &body.action_range()).map_err(|e| Error::Job(format!("planning actor: {e}")))?;
        Ok(Self {
            planner,
            model: learned,
            proposal: proposal.clone(),
            value,
            reward: env.task().planner_reward(),
            root: vec![],
        })
    }

    /// A new episode: a planner that carries its plan from step to step
    /// (MPPI, CEM's warm start) starts afresh.
    pub fn reset(&mut self) {
        self.planner.reset();
    }

    /// The reloaded proposal's share of the planner's proposals (proposal transfer).
    pub fn set_mixture_weight(&mut self, weight: f64) {
        self.proposal.set_weight(weight);
    }

    /// The planned action for `env`'s current state, into `action`; returns
    /// the model's numerical warnings (particles held still).
    pub fn plan(&mut self, env: &Env, rng: &mut ChaCha8Rng, action: &mut [f64]) -> u64 {
        if self.model.samples() {
            // A stochastic model's draws: from the actor's generator, so a resumed run draws the same.
            self.model.reseed(rand::Rng::random(rng));
        }
        self.model.root_state(&RootView { obs: env.obs(), physics: None, goal: env.goal() }, &mut self.root);
        let parts = PlanningParts {
            model: &mut self.model,
            proposal: &self.proposal,
            reward: self.reward.as_ref(),
            value: self.value.as_ref().map(|v| v as &dyn Value),
        };
        let plan = self.planner.plan(parts, &self.root, env.obs(), rng);
        action.copy_from_slice(&plan.action);
        plan.warnings
    }
}

/// The policy's log-probability is not the planner's: Retrace has no
/// behaviour density for a planned action, so its trace is cut there
/// (`c = 0`, a one-step target), which is safe for any behaviour.
pub const PLANNED_LOG_PROB: f64 = f64::INFINITY;
