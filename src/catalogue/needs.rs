//! What an entry needs: the parts of the paper it uses (documentation, all
//! built). Whether it runs: `status`.

use serde::{Deserialize, Serialize};

/// Parts of the paper a catalogue entry uses.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Capability {
    /// The actor/learner loop: replay, rate limit, MPO + BC, distributional critic.
    Learning,
    /// The structured learned dynamics model (and its pre-training).
    LearnedModel,
    /// Planning with the learned model inside the actor loop (Alg. 1, p_plan > 0).
    PlanningActor,
    /// The pre-trained task-agnostic proposal (BC on expert data).
    PretrainedProposal,
    /// Model and proposal transfer between tasks.
    Transfer,
    /// Value bootstrapping in the planner.
    ValueBootstrap,
    /// PETS-style stochastic models and ensembles.
    StochasticModels,
    Ensembles,
    /// DM Control Suite walker and humanoid.
    DmControlSuite,
}
