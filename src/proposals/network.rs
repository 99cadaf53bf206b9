//! A learned Gaussian proposal: a network (the policy, or the task-agnostic
//! proposal over proprioception) sampled in one forward pass for all rows.

use std::path::Path;

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::Proposal;
use crate::nets::GaussianNet;
use crate::Error;

pub const PROPOSAL_FILE: &str = "proposal.safetensors";
pub const POLICY_FILE: &str = "policy.safetensors";
pub const MANIFEST_FILE: &str = "manifest.json";

/// What `assets/pretrained/<column>/manifest.json` records.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub entry: String,
    pub budget: String,
    pub column: String,
    pub series: String,
    pub bc_weight: f64,
    pub seed: u64,
    pub job_id: String,
    pub config_hash: String,
    pub git_rev: String,
    pub env_steps: u64,
    pub learner_steps: u64,
    /// Sizes the networks are rebuilt with.
    pub obs_len: usize,
    pub proprio_len: usize,
    pub action_len: usize,
    pub proposal_hidden: Vec<usize>,
    pub policy_hidden: Vec<usize>,
    /// Evaluation over `eval_episodes` episodes of `eval_episode_length` steps:
    /// the proposal sampled (as Table 1 uses it), and the policy's mean action.
    pub eval_episodes: usize,
    pub eval_episode_length: usize,
    pub proposal_return: [f64; 2],
    pub policy_mean_return: [f64; 2],
    /// The same episodes' return, length and targets reached (none in
    /// manifests written before they held them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proposal_eval: Option<EvalSummary>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_mean_eval: Option<EvalSummary>,
    /// SHA-256 of each weights file beside the manifest, by file name
    /// (none in manifests written before they held them).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub sha256: std::collections::BTreeMap<String, String>,
}

/// Evaluation episodes of one network, each number as [mean, s.e.]: the
/// return, the steps taken (fewer than the episode's length where it ended
/// early: a fall) and the targets reached.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalSummary {
    pub ret: [f64; 2],
    pub steps: [f64; 2],
    pub targets: [f64; 2],
}

/// Reads a column's manifest.
pub fn load_manifest(dir: &Path) -> Result<Manifest, Error> {
    crate::pretrained::read_manifest(&dir.join(MANIFEST_FILE))
}

pub struct NetworkProposal {
    net: GaussianNet,
    /// Observation row length the planner passes (the network reads its prefix).
    obs_len: usize,
}

impl NetworkProposal {
    pub fn new(net: GaussianNet, obs_len: usize) -> Self {
        Self { net, obs_len }
    }

    /// The pre-trained task-agnostic proposal in `dir` (`make pretrain`'s
    /// output for one column), for observations of `obs_len` numbers.
    pub fn pretrained(dir: &Path, obs_len: usize) -> Result<Self, Error> {
        let m = load_manifest(dir)?;
        if m.obs_len != obs_len {
            return Err(Error::Job(format!(
                "{}: made for observations of {} numbers, this column has {obs_len} (fix: rerun `make pretrain`)",
                dir.display(),
                m.obs_len
            )));
        }
        crate::pretrained::check_weights(&dir.join(PROPOSAL_FILE), &m.sha256)?;
        Self::load(&dir.join(PROPOSAL_FILE), "proposal", m.proprio_len, &m.proposal_hidden, m.action_len, obs_len)
    }

    /// Loads `weights` (safetensors, names `prefix.*`) into a network of `hidden` widths.
    pub fn load(weights: &Path, prefix: &str, inputs: usize, hidden: &[usize], actions: usize, obs_len: usize) -> Result<Self, Error> {
        let err = |e: candle_core::Error| Error::Job(format!("{}: {e} ({})", weights.display(), crate::pretrained::fix(weights)));
        let tensors = candle_core::safetensors::load(weights, &crate::nets::DEVICE).map_err(err)?;
        let net = GaussianNet::saved(inputs, hidden, actions, prefix, &tensors).map_err(err)?;
        Ok(Self { net, obs_len })
    }
}

impl NetworkProposal {
    /// The network itself (e.g. to mix it with another, `proposals::mixture`).
    pub fn into_net(self) -> GaussianNet {
        self.net
    }
}

impl Proposal for NetworkProposal {
    fn action_len(&self) -> usize {
        self.net.actions()
    }

    fn sample_batch(&self, obs: &[f64], rng: &mut ChaCha8Rng, actions: &mut [f64]) {
        self.net
            .act(obs, self.obs_len, rng, false, actions, None)
            .unwrap_or_else(|e| panic!("proposal network: {e}"));
    }
}
