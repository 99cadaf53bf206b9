//! A pre-trained learned model on disk: `model.safetensors` (the dynamics
//! network with its scales, and the forward-kinematics network for
//! go-to-target-pose) and `model.json`, what made it and how well it predicts.

use std::collections::HashMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{DynamicsLayout, DynamicsNet, KinematicsNet, LearnedModel};
use crate::bodies::Body;
use crate::obs::ObsLayout;
use crate::Error;

pub const MODEL_FILE: &str = "model.safetensors";
pub const MODEL_MANIFEST_FILE: &str = "model.json";

/// Open-loop prediction error against horizon, in units of each number's
/// standard deviation over the held-out data (mean squared, averaged over
/// numbers), for the learned model and for a model that predicts no change.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OpenLoopError {
    pub horizons: Vec<usize>,
    /// Over the whole observation.
    pub learned: Vec<f64>,
    pub hold_still: Vec<f64>,
    /// Per observation group, the same.
    pub groups: Vec<GroupError>,
    /// Windows (start states) the error is averaged over.
    pub windows: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupError {
    pub name: String,
    pub learned: Vec<f64>,
    pub hold_still: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelManifest {
    pub entry: String,
    pub budget: String,
    pub column: String,
    pub config_hash: String,
    pub git_rev: String,
    /// The trained agent whose policy generated the data (its manifest's job id).
    pub data_policy_job: String,
    pub data_episodes: usize,
    pub data_steps: usize,
    pub learner_steps: u64,
    pub final_loss: f64,
    pub obs_len: usize,
    pub proprio_len: usize,
    pub action_len: usize,
    pub hidden: Vec<usize>,
    /// Present for go-to-target-pose.
    pub kinematics_hidden: Option<Vec<usize>>,
    pub eval: OpenLoopError,
    /// SHA-256 of `model.safetensors` under its name (none in manifests
    /// written before they held it).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub sha256: std::collections::BTreeMap<String, String>,
    /// The data's record (absent in manifests written before it was kept:
    /// those models learned from `data_episodes` of the exported policy).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub data: Option<ModelDataRecord>,
    /// A model refit on its planner's own episodes (`mbrl aggregate`): the
    /// rounds, over the model `data` describes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aggregation: Option<AggregationRecord>,
}

/// Data aggregation's record: the model it started from and each round.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AggregationRecord {
    /// The pre-trained model's configuration hash, and its learner steps.
    pub base_model: String,
    pub base_learner_steps: u64,
    /// Fresh episodes of the exported policy in the data (training and held out).
    pub policy_episodes: usize,
    /// The `aggregate:` block it ran with, as the catalogue gives it.
    pub config: serde_json::Value,
    pub rounds: Vec<AggregationRound>,
}

/// One round: the planner's episodes over the model as it was, the loss on
/// them before the refit (the model's error where its planner goes), and the
/// refit's curve.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AggregationRound {
    pub round: usize,
    pub episodes: Vec<PlannerEpisode>,
    /// None where the round's episodes hold no window of T steps.
    pub loss_on_new: Option<f64>,
    pub curve: Vec<HeldOutPoint>,
    /// The refit's learner steps so far, and the training data's steps after this round.
    pub learner_steps: u64,
    pub train_steps: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannerEpisode {
    /// The proposal SMC planned with (its catalogue name).
    pub proposal: String,
    #[serde(rename = "return")]
    pub ret: f64,
    pub steps: usize,
}

impl AggregationRound {
    /// Mean return per proposal, in the order first met.
    pub fn returns(&self) -> Vec<(String, f64)> {
        let mut out: Vec<(String, f64, usize)> = vec![];
        for e in &self.episodes {
            match out.iter_mut().find(|(p, _, _)| *p == e.proposal) {
                Some((_, sum, n)) => {
                    *sum += e.ret;
                    *n += 1;
                }
                None => out.push((e.proposal.clone(), e.ret, 1)),
            }
        }
        out.into_iter().map(|(p, sum, n)| (p, sum / n as f64)).collect()
    }
}

/// The multi-step loss as the refit goes: the mean training loss since the
/// last point, and on held-out windows of the policy's and the planner's
/// episodes (none where no episode of theirs is held out yet).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeldOutPoint {
    pub step: u64,
    pub train: f64,
    pub policy: Option<f64>,
    pub planner: Option<f64>,
}

/// What a pre-trained model learns from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelData {
    /// Episodes of the exported policy, with extra action noise, after its
    /// run; the model trains for `steps` on them.
    #[default]
    PolicyEpisodes,
    /// The agent's own replay over its whole run: the model its learner
    /// trained in tandem (the budget's `model_in_tandem`), taken from the
    /// run's checkpoint as it stands.
    AgentReplay,
}

impl ModelData {
    pub fn is_policy_episodes(&self) -> bool {
        *self == ModelData::PolicyEpisodes
    }
}

/// Where a pre-trained model's data came from, as its manifest records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelDataRecord {
    pub source: ModelData,
    /// The agent's training job whose replay (or whose exported policy) gave the data.
    pub run_job: String,
    /// The env steps of that run whose transitions the model's batches were
    /// drawn from: replay's, from the first to the checkpoint's last.
    pub env_steps: [u64; 2],
    /// The env step at which the model was made, its input scales fitted on
    /// replay as it was then, and trained from (one step per learner step).
    pub model_from: u64,
    /// The env steps at which the run resumed from a checkpoint; where its
    /// checkpoints leave replay out (`replay_kept: false`), replay held
    /// only the steps since the last of them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub resumed_at: Vec<u64>,
    pub replay_kept: bool,
    /// Sequences per model step, and steps per sequence (replay's T).
    pub batch: usize,
    pub sequence: usize,
}

pub fn load_model_manifest(dir: &Path) -> Result<ModelManifest, Error> {
    crate::pretrained::read_manifest(&dir.join(MODEL_MANIFEST_FILE))
}

/// Writes the networks of a model.
pub fn save_model(dir: &Path, dynamics: &DynamicsNet, kinematics: Option<&KinematicsNet>) -> Result<(), Error> {
    let nn = |e: candle_core::Error| Error::Job(format!("{}: {e}", dir.display()));
    let mut map = HashMap::new();
    dynamics.save_into("dynamics", &mut map).map_err(nn)?;
    if let Some(k) = kinematics {
        k.params.save_into("kinematics", &mut map).map_err(nn)?;
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::Results(format!("{}: {e}", dir.display())))?;
    candle_core::safetensors::save(&map, dir.join(MODEL_FILE)).map_err(nn)
}

/// The networks of the model in `dir` whose manifest is `m`, for `body`:
/// the dynamics network with its scales, and the FK network where the
/// manifest has one.
pub fn read_nets(dir: &Path, m: &ModelManifest, body: &dyn Body) -> Result<(DynamicsNet, Option<KinematicsNet>), Error> {
    let path = dir.join(MODEL_FILE);
    crate::pretrained::check_weights(&path, &m.sha256)?;
    let nn = |e: candle_core::Error| Error::Job(format!("{}: {e} ({})", path.display(), crate::pretrained::fix(&path)));
    let map = candle_core::safetensors::load(&path, &crate::nets::DEVICE).map_err(nn)?;
    let dynamics = DynamicsNet::load(DynamicsLayout::of(body), &m.hidden, "dynamics", &map).map_err(nn)?;
    let kinematics = match &m.kinematics_hidden {
        Some(hidden) => {
            let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
            let net = KinematicsNet::new(body.joint_qpos().len(), body.observed_bodies().len(), hidden, &mut rng).map_err(nn)?;
            net.params.load_from("kinematics", &map).map_err(nn)?;
            Some(net)
        }
        None => None,
    };
    Ok((dynamics, kinematics))
}

impl LearnedModel {
    /// The pre-trained model in `dir` (`make pretrain`'s output for one
    /// column), for `body` and the observation `full`.
    pub fn pretrained(dir: &Path, body: &dyn Body, full: &ObsLayout) -> Result<Self, Error> {
        let m = load_model_manifest(dir)?;
        let column = dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        if m.column != column {
            return Err(Error::Job(format!("{}: the model was trained for column `{}`, not `{column}` (fix: rerun `make pretrain`)", dir.display(), m.column)));
        }
        if m.obs_len != full.len() || m.proprio_len != body.proprio_layout().len() || m.action_len != body.action_len() {
            return Err(Error::Job(format!(
                "{}: made for observations of {} numbers ({} proprioceptive) and {} actions, this column has {}, {} and {} (fix: rerun `make pretrain`)",
                dir.display(),
                m.obs_len,
                m.proprio_len,
                m.action_len,
                full.len(),
                body.proprio_layout().len(),
                body.action_len()
            )));
        }
        let (dynamics, kinematics) = read_nets(dir, &m, body)?;
        LearnedModel::new(dynamics, kinematics, body, full).map_err(|e| Error::Job(format!("{}: {e}", dir.display())))
    }
}
