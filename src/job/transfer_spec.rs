//! What a training run reloads from a source task (Sec. 5.3-5.4, App.
//! F.3); `learning::transfer` loads it.

use serde::{Deserialize, Serialize};

/// What a training run reloads from its source task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransferSpec {
    /// The source column of `make pretrain` (`<body>_<task>`).
    pub source: String,
    /// The reloaded assets' identity (their manifests' hashes and revisions):
    /// retrained assets make new jobs.
    pub identity: String,
    /// The reloaded dynamics model and what the target does with it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelTransfer>,
    /// Also the source's forward-kinematics model (GTTP → GTTP only).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub kinematics: bool,
    /// The reloaded proposal's mixture weight reaches 0 after this many learner steps (M).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub anneal_steps: Option<u64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelTransfer {
    /// Trained on, with the model's own learning rate (the paper's Adam 1e-4).
    FineTuned,
    /// Never updated on the target task.
    Frozen,
}

impl TransferSpec {
    /// The source's `make pretrain` output.
    pub(crate) fn dir(&self) -> std::path::PathBuf {
        crate::pretrained::pretrained_dir(&self.source)
    }

    /// The reloaded proposal's weight after `learner_steps` learner steps:
    /// 1 at the start, linearly down to 0 at M, 0 after (and 0 throughout
    /// when the run does not transfer its proposal).
    pub fn mixture_weight(&self, learner_steps: u64) -> f64 {
        match self.anneal_steps {
            None => 0.0,
            Some(0) => 0.0,
            Some(m) => (1.0 - learner_steps as f64 / m as f64).max(0.0),
        }
    }
}
