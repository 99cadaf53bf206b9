//! What an entry needs: the parts of the paper it uses (documentation, all
//! built), and the columns this build leaves out on purpose (a task a body
//! lacks), which is what decides whether an entry runs.

use serde::{Deserialize, Serialize};

use super::schema::{Column, Entry};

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

/// Whether an entry can run now.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Status {
    /// Runs; `partial` lists the columns it leaves out, and why.
    Runnable { partial: Vec<String> },
    /// None of its columns can run.
    Needs(Vec<String>),
}

impl Status {
    pub fn runnable(&self) -> bool {
        matches!(self, Status::Runnable { .. })
    }
}

/// Why a column cannot run in this build, if it cannot: its task is left
/// out on its body (with the reason the task gives).
pub fn column_needs(col: &Column) -> Option<String> {
    (!col.task.built_for(col.body)).then(|| {
        let why = col.task.left_out_because(col.body).map_or(String::new(), |w| format!(" ({w})"));
        format!("{} task on the {} body{why}", col.task.name().to_uppercase(), col.body.name().to_uppercase())
    })
}

impl Entry {
    /// Runnable when at least one column is; `partial` names the others.
    pub fn status(&self) -> Status {
        let mut parts: Vec<String> = self.columns.iter().filter_map(column_needs).collect();
        parts.sort();
        parts.dedup();
        if self.columns.iter().any(|c| column_needs(c).is_none()) {
            Status::Runnable { partial: parts }
        } else {
            Status::Needs(parts)
        }
    }
}
