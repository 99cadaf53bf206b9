//! The learned model's learner settings: layer sizes, learning rate, batch
//! and sequence length, and the PETS-style options.

use serde::{Deserialize, Serialize};

/// What training the model needs to know; the catalogue sets it per budget.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelConfig {
    /// Hidden widths of each group's MLP (the first layer is shared by all groups' matmul).
    pub hidden: Vec<usize>,
    /// Hidden widths of the forward-kinematics MLPs (positions; orientations).
    pub kinematics_hidden: Vec<usize>,
    pub learning_rate: f64,
    /// Sequences per learner step, and steps per sequence (T).
    pub batch: usize,
    pub sequence: usize,
    /// PETS-style Gaussian heads trained by NLL, sampled when planning
    /// (absent from the hashes of deterministic models' jobs).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub stochastic: bool,
    /// Dynamics networks in the ensemble (PETS's K), each on its own
    /// bootstrapped batch; particle i plans through member i mod K.
    #[serde(skip_serializing_if = "is_one")]
    pub ensemble: usize,
}

pub(crate) fn is_one(k: &usize) -> bool {
    *k == 1
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self { hidden: vec![256, 256], kinematics_hidden: vec![256, 256], learning_rate: 1e-4, batch: 256, sequence: 10, stochastic: false, ensemble: 1 }
    }
}
