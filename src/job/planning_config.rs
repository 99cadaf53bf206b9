//! The settings of the planner in the actor loop (Alg. 1, App. F.2).

use serde::{Deserialize, Serialize};

use crate::bodies::BodyKind;
use crate::tasks::TaskKind;

/// The planner inside the actor loop (SMC, App. F.2's settings as defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanningConfig {
    /// Particles S and horizon H.
    pub samples: usize,
    pub horizon: usize,
    /// SMC's temperature τ.
    pub temperature: f64,
    /// Add the critic's `V(s)` to SMC's advantages.
    pub value_bootstrap: bool,
    /// Policy actions per state whose mean Q is `V(s)`.
    pub value_actions: usize,
}

impl PlanningConfig {
    /// The paper's settings for a column (App. F.2): S = 250, H = 10; τ = 0.1
    /// on Ant walking and 0.01 elsewhere; value bootstrapping on walking, not
    /// on go-to-target-pose; V from 10 policy actions.
    pub fn paper(body: BodyKind, task: TaskKind) -> Self {
        let walking = task != TaskKind::Gttp;
        Self {
            samples: 250,
            horizon: 10,
            temperature: if walking && body == BodyKind::Ant { 0.1 } else { 0.01 },
            value_bootstrap: walking,
            value_actions: 10,
        }
    }
}
