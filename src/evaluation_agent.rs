//! The evaluation agent of tables and figures: a fixed proposal acting
//! alone, or MPC = planner(model, proposal, reward). (The training actor,
//! which plans with a learned model as it learns, is `learning::acting`.)

use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

use crate::job::{EvalSpec, Key, ModelKind, ProposalKind};
use crate::env::Env;
use crate::models::{GroundTruth, LearnedModel, Model, RootView};
use crate::planners::{Planner, PlanningParts};
use crate::proposals::network::NetworkProposal;
use crate::proposals::{Gaussian, Proposal};
use crate::tasks::Reward;
use crate::Error;

pub enum EvaluationAgent {
    /// Acts with samples of the proposal, no planning.
    ProposalOnly { proposal: Box<dyn Proposal> },
    /// Model-predictive control: plans every step, executes the first action.
    Mpc {
        planner: Box<dyn Planner>,
        model: Box<dyn Model>,
        proposal: Box<dyn Proposal>,
        reward: Arc<dyn Reward>,
        /// The model's state to plan from, and the simulator state it is made from.
        root: Vec<f64>,
        physics: Vec<f64>,
    },
}

impl EvaluationAgent {
    /// Builds the agent a job describes, for `env`; planner particles are
    /// stepped in parallel on the current rayon pool.
    pub fn for_job(job: &EvalSpec, env: &Env) -> Result<Self, Error> {
        let body = env.body();
        let p = &job.params;
        let proposal = proposal_for(job, env)?;
        let Some(info) = p.planner.info() else { return Ok(EvaluationAgent::ProposalOnly { proposal }) };
        let planner = (info.build)(&p.settings, &body.action_range()).map_err(|e| Error::Job(format!("row {}: {e}", job.row)))?;
        let fall_termination = p.settings.flag(Key::FallTermination);
        let model: Box<dyn Model> = match job.model {
            ModelKind::GroundTruth => Box::new(
                GroundTruth::for_current_pool(body.clone(), env.task().clone()).with_fall_termination(fall_termination.unwrap_or(false)),
            ),
            ModelKind::Pretrained | ModelKind::Aggregated => {
                if fall_termination == Some(true) {
                    // The fall test reads the root's height, which no observation holds.
                    return Err(Error::Job(format!("row {}: fall_termination is not available with the learned model (fix: drop it from this row's sweep)", job.row)));
                }
                let dir = job.model.learned_dir(&job.column).expect("a learned model's kind");
                Box::new(LearnedModel::pretrained(&dir, body.as_ref(), env.layout())?)
            }
            ModelKind::None => return Err(Error::Job(format!("row {}: a planner needs a model", job.row))),
        };
        let reward = env.task().planner_reward();
        Ok(EvaluationAgent::Mpc { planner, model, proposal, reward, root: vec![], physics: vec![] })
    }

    /// Starts an episode: a planner forgets its previous plan.
    pub fn reset(&mut self) {
        if let EvaluationAgent::Mpc { planner, .. } = self {
            planner.reset();
        }
    }

    /// What the agent keeps between steps: its planner's [`Planner::carried`]
    /// (a proposal, the models and the rewards keep nothing).
    pub fn carried(&self) -> Vec<f64> {
        match self {
            EvaluationAgent::ProposalOnly { .. } => vec![],
            EvaluationAgent::Mpc { planner, .. } => planner.carried(),
        }
    }

    /// Takes back what [`EvaluationAgent::carried`] returned.
    pub fn restore(&mut self, carried: &[f64]) {
        if let EvaluationAgent::Mpc { planner, .. } = self {
            planner.restore(carried);
        }
    }

    /// Chooses the normalised action (in `[-1, 1]`) for the environment's current state; returns the
    /// numerical warnings raised while planning.
    pub fn act(&mut self, env: &Env, rng: &mut ChaCha8Rng, action: &mut [f64]) -> u64 {
        match self {
            EvaluationAgent::ProposalOnly { proposal } => {
                proposal.sample(env.obs(), rng, action);
                0
            }
            EvaluationAgent::Mpc { planner, model, proposal, reward, root, physics } => {
                model.root_state(&RootView::of_env(env, physics), root);
                let parts = PlanningParts { model: model.as_mut(), proposal: proposal.as_ref(), reward: reward.as_ref(), value: None };
                let plan = planner.plan(parts, root, env.obs(), rng);
                action.copy_from_slice(&plan.action);
                plan.warnings
            }
        }
    }
}

/// The proposal `job` samples from, for `env`.
pub fn proposal_for(job: &EvalSpec, env: &Env) -> Result<Box<dyn Proposal>, Error> {
    Ok(match job.proposal {
        ProposalKind::Gaussian => Box::new(Gaussian::new(job.params.proposal_std, &env.body().action_range())),
        ProposalKind::Pretrained => Box::new(NetworkProposal::pretrained(&pretrained_dir(&job.column), env.layout().len())?),
    })
}

pub use crate::pretrained::pretrained_dir;
