//! The typed job: which body, task, model, planner and proposal, with which
//! settings, for how many episodes. One value shared by the catalogue (which
//! expands budgets into jobs), the runner, the agents and the results store.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::nets::ComputeDevice;

pub use crate::bodies::world::World;
pub use crate::bodies::BodyKind;
pub mod learner_config;
pub mod model_config;
pub mod planning_config;
pub mod transfer_spec;

pub use learner_config::{LearnerConfig, PolicyHeadInit};
pub use model_config::ModelConfig;
pub use planning_config::PlanningConfig;
pub use transfer_spec::{ModelTransfer, TransferSpec};
pub use crate::planners::{Key, PlannerKind, SettingValue, Settings};
pub use crate::tasks::TaskKind;

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    None,
    GroundTruth,
    Pretrained,
    /// The pre-trained model refit on its planner's own episodes (data
    /// aggregation, `mbrl aggregate`: a deviation from the paper).
    Aggregated,
}

impl ModelKind {
    /// Where a learned model of this kind for `column` is, if it is one.
    pub fn learned_dir(self, column: &str) -> Option<std::path::PathBuf> {
        match self {
            ModelKind::Pretrained => Some(crate::pretrained::pretrained_dir(column)),
            ModelKind::Aggregated => Some(crate::pretrained::aggregated_dir(column)),
            ModelKind::None | ModelKind::GroundTruth => None,
        }
    }
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ProposalKind {
    Gaussian,
    Pretrained,
}

/// The resolved hyper-parameters of one job: the proposal's std, the
/// planner and its settings (the keys it takes, `planners::KEYS`).
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    pub proposal_std: f64,
    pub planner: PlannerKind,
    pub settings: Settings,
}

impl Params {
    /// The proposal alone, no planner.
    pub fn proposal_only(proposal_std: f64) -> Self {
        Self { proposal_std, planner: PlannerKind::NONE, settings: Settings::default() }
    }

    /// The planner's setting `key`, if set.
    pub fn get(&self, key: Key) -> Option<SettingValue> {
        self.settings.get(key)
    }
}

/// The form results files and job hashes store: `proposal_std`, then every
/// key of `planners::KEYS` in its order (null where unset, or left out
/// where the key says so). The order and the names are part of every
/// job's configuration hash.
impl Serialize for Params {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(None)?;
        map.serialize_entry("proposal_std", &self.proposal_std)?;
        for (key, value) in self.settings.entries() {
            match value {
                Some(v) => map.serialize_entry(key.name, &v)?,
                None if key.null_in_hash => map.serialize_entry(key.name, &None::<SettingValue>)?,
                None => {}
            }
        }
        map.end()
    }
}

/// What an episode means: bumped whenever a change to bodies, tasks, agents
/// or planners changes the numbers a job gives, so that stored results of an
/// older meaning get new job ids and are never resumed as if they were current.
pub const RESULTS_VERSION: u32 = 2;

/// An evaluation job (beside [`TrainSpec`], a training job): a (row,
/// column, setting) cell of a table or figure, run for `episodes` episodes.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalSpec {
    /// [`RESULTS_VERSION`] of the build that expanded the job: part of its
    /// id, not of its configuration hash (which seeds its random streams).
    pub version: u32,
    pub entry: String,
    pub row: String,
    pub column: String,
    pub body: BodyKind,
    pub task: TaskKind,
    pub model: ModelKind,
    pub proposal: ProposalKind,
    pub params: Params,
    pub episodes: usize,
    pub episode_length: usize,
    /// Floor, walls, solver and substeps (`None`: the Suite's bodies' own files).
    pub world: Option<World>,
    pub seed: u64,
    /// The pre-trained assets' identity (`pretrained::identity`) for a job
    /// that plans or acts with them: part of its id, not of its
    /// configuration hash, so retrained assets give new jobs with the same seeds.
    pub assets: Option<String>,
}

/// An [`EvalSpec`] as its configuration hash reads it. The field order and
/// the serialised names seed every job's random streams: reordering or
/// renaming a field changes every number.
#[derive(Serialize)]
struct JobHashed<'a> {
    entry: &'a str,
    row: &'a str,
    column: &'a str,
    body: BodyKind,
    task: TaskKind,
    model: ModelKind,
    planner: PlannerKind,
    proposal: ProposalKind,
    params: &'a Params,
    episodes: usize,
    episode_length: usize,
    /// Absent for the open plane, so jobs whose world did not change keep their ids.
    #[serde(skip_serializing_if = "Option::is_none")]
    world: Option<World>,
    seed: u64,
    /// [`TaskKind::task_revision`]; absent at 0, so jobs whose reward never changed keep their ids.
    #[serde(skip_serializing_if = "is_zero")]
    task_revision: u32,
}

impl Serialize for EvalSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        JobHashed {
            entry: &self.entry,
            row: &self.row,
            column: &self.column,
            body: self.body,
            task: self.task,
            model: self.model,
            planner: self.planner(),
            proposal: self.proposal,
            params: &self.params,
            episodes: self.episodes,
            episode_length: self.episode_length,
            world: self.world.filter(|w| !w.is_open_plane()),
            seed: self.seed,
            task_revision: self.task.task_revision(self.body),
        }
        .serialize(s)
    }
}

impl EvalSpec {
    pub fn planner(&self) -> PlannerKind {
        self.params.planner
    }

    /// Hash of the resolved configuration: seeds the agent's random stream,
    /// so bumping [`RESULTS_VERSION`] alone changes no number.
    pub fn config_hash(&self) -> String {
        config_hash(self)
    }

    /// The job's id and file name: the configuration hash (and the
    /// pre-trained assets' identity, if any) under the results version.
    pub fn id(&self) -> String {
        match &self.assets {
            None => versioned_id(self.version, &self.config_hash()),
            Some(a) => versioned_id(self.version, &format!("{}+{a}", self.config_hash())),
        }
    }
}

/// The two kinds of job a plan holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobKind {
    /// Episodes of a fixed agent ([`EvalSpec`]).
    Evaluation,
    /// A training run that writes a learning curve ([`TrainSpec`]).
    Training,
}

/// What every job is, whatever it runs: an id (its file names and seeds), a
/// label for progress lines, the (row or series, column) cell it belongs to,
/// and what its failure note says of it. Storing a job is the results
/// store's part (`results::StoredJob`), running it the runner's
/// (`runner::RunJob`): each layer adds its own trait.
pub trait Job: Clone + Send + Sync {
    const KIND: JobKind;
    fn id(&self) -> String;
    /// The (row or series, column) cell of the entry's table or figure.
    fn cell(&self) -> (&str, &str);
    /// `row / column [id]`, and the series' settings for a training job.
    fn label(&self) -> String;
    /// The lines a failure note starts with: what the job was.
    fn note_header(&self) -> String;
    /// One line of `mbrl jobs`: the id, then what the job runs.
    fn describe(&self) -> String;
    /// The resolved job as its run record keeps it.
    fn config(&self) -> serde_yaml::Value;
}

impl Job for EvalSpec {
    const KIND: JobKind = JobKind::Evaluation;

    fn id(&self) -> String {
        EvalSpec::id(self)
    }

    fn cell(&self) -> (&str, &str) {
        (&self.row, &self.column)
    }

    fn label(&self) -> String {
        format!("{} / {} [{}]", self.row, self.column, self.id())
    }

    fn note_header(&self) -> String {
        let params = serde_json::to_string(&self.params).expect("parameters serialise");
        format!("row: {}\ncolumn: {}\nparams: {params}\n", self.row, self.column)
    }

    fn describe(&self) -> String {
        let params = serde_json::to_string(&self.params).expect("parameters serialise");
        format!("{} {} {} {params}", self.id(), self.row, self.column)
    }

    fn config(&self) -> serde_yaml::Value {
        let mut v = serde_yaml::to_value(self).expect("a job serialises");
        if let Some(m) = v.as_mapping_mut() {
            m.insert("version".into(), self.version.into());
            m.insert("assets".into(), self.assets.clone().map_or(serde_yaml::Value::Null, Into::into));
        }
        v
    }
}

impl Job for TrainSpec {
    const KIND: JobKind = JobKind::Training;

    fn id(&self) -> String {
        TrainSpec::id(self)
    }

    fn cell(&self) -> (&str, &str) {
        (&self.series, &self.column)
    }

    fn label(&self) -> String {
        format!("{} / {} / {} / seed {} [{}]", self.series, self.column, self.variant(), self.seed, self.id())
    }

    fn note_header(&self) -> String {
        format!("series: {}\ncolumn: {}\nseed: {}\n", self.series, self.column, self.seed)
    }

    fn describe(&self) -> String {
        format!("{} {} {} {} seed={} env_steps={}", self.id(), self.series, self.column, self.variant(), self.seed, self.length.env_steps)
    }

    fn config(&self) -> serde_yaml::Value {
        serde_yaml::to_value(self).expect("a job serialises")
    }
}

/// Whether a revision or version field leaves its hash alone (0: absent).
pub fn is_zero(k: &u32) -> bool {
    *k == 0
}

/// Whether a training job's world leaves its hash alone.
pub fn open_plane_or_none(world: &Option<World>) -> bool {
    world.is_none_or(|w| w.is_open_plane())
}

fn hex8(bytes: &[u8]) -> String {
    Sha256::digest(bytes)[..8].iter().map(|b| format!("{b:02x}")).collect()
}

/// The short hash of any serialisable configuration, as job ids use.
pub fn hash_of(config: &impl Serialize) -> String {
    config_hash(config)
}

fn config_hash(job: &impl Serialize) -> String {
    hex8(serde_json::to_string(job).expect("a job serialises").as_bytes())
}

fn versioned_id(version: u32, config_hash: &str) -> String {
    hex8(format!("v{version}:{config_hash}").as_bytes())
}

/// What a learning curve means: bumped whenever a change to the learner,
/// replay or acting changes the curve a training job gives (see [`RESULTS_VERSION`]).
pub const TRAINING_VERSION: u32 = 3;

/// How long a training run is, and how often it is measured and saved.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunLength {
    /// Environment steps of the whole run. Not part of the job's hash: the
    /// run's first n steps do not depend on where it will stop, so a longer
    /// budget continues a shorter run's checkpoint instead of starting over.
    #[serde(skip_serializing)]
    pub env_steps: u64,
    pub episode_length: usize,
    /// Environment steps between evaluation points of the curve.
    pub eval_every: u64,
    /// Episodes of the policy's mean action at each point.
    pub eval_episodes: usize,
    /// Environment steps between checkpoints (taken at the next episode end).
    pub checkpoint_every: u64,
    /// Keep replay's contents in checkpoints (exact resume; large at paper sizes).
    pub checkpoint_replay: bool,
    /// Actors stepping in lockstep, each with its own environment and random
    /// stream. Part of the hash only when it is not 1, so one-actor jobs keep
    /// their ids; a checkpoint of one N never resumes a run of another.
    #[serde(skip_serializing_if = "crate::job::model_config::is_one")]
    pub actors: usize,
}

/// A training run: one (series, column, β, seed) of a learning entry's budget.
/// Its configuration hash seeds the learner, the actor and replay.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct TrainSpec {
    /// [`TRAINING_VERSION`]: part of the id, not of the configuration hash.
    #[serde(skip)]
    pub version: u32,
    pub entry: String,
    pub series: String,
    pub column: String,
    pub body: BodyKind,
    pub task: TaskKind,
    /// The world it trains in; in the hash unless it is the open plane (or
    /// none, the Suite's), so a checkpoint of one world never resumes in another.
    #[serde(skip_serializing_if = "crate::job::open_plane_or_none")]
    pub world: Option<World>,
    /// Probability of acting with the planner (Alg. 1); 0 for model-free series.
    pub p_plan: f64,
    pub seed: u64,
    /// [`TaskKind::task_revision`] of its body and task: in the hash when
    /// not 0, so a checkpoint trained on an older reward never resumes.
    #[serde(skip_serializing_if = "is_zero")]
    pub task_revision: u32,
    pub learner: LearnerConfig,
    /// The actor's planner and the learned model it plans through, for
    /// series that plan (`p_plan > 0`); absent from model-free jobs' hashes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub planning: Option<PlanningConfig>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelConfig>,
    /// What the run reloads from a source task (Fig. 3); absent from other jobs' hashes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transfer: Option<TransferSpec>,
    pub length: RunLength,
    /// Where the learner runs: not part of the id, so a checkpoint written
    /// on one device resumes on the other.
    #[serde(skip)]
    pub device: ComputeDevice,
}

impl TrainSpec {
    /// The settings a series sweeps, as a claim or a figure names them: β,
    /// and M for a run that transfers its proposal.
    pub fn variant(&self) -> String {
        match self.transfer.as_ref().and_then(|t| t.anneal_steps) {
            Some(m) => format!("β={}, M={m}", self.learner.bc_weight),
            None => format!("β={}", self.learner.bc_weight),
        }
    }

    pub fn config_hash(&self) -> String {
        config_hash(self)
    }

    pub fn id(&self) -> String {
        versioned_id(self.version, &self.config_hash())
    }
}

#[cfg(test)]
mod tests {
    use super::{BodyKind, TaskKind};

    /// `name()` feeds the results files and the "needs" texts, serde the job
    /// hashes: they must agree.
    #[test]
    fn kind_names_are_the_serde_names() {
        let quoted = |name: &str| format!("\"{name}\"");
        for b in BodyKind::ALL {
            assert_eq!(serde_json::to_string(&b).unwrap(), quoted(b.name()));
            assert_eq!(b.name().parse::<BodyKind>(), Ok(b));
        }
        for t in TaskKind::ALL {
            assert_eq!(serde_json::to_string(&t).unwrap(), quoted(t.name()));
        }
    }
}
