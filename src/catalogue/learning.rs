//! Learning entries: series, the paper's settings, and budgets that expand
//! into training jobs (one per series, column, BC weight and seed).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{Capability, Entry};
use crate::bodies::BodyKind;
use crate::job::{LearnerConfig, ModelConfig, ModelTransfer, PlanningConfig, RunLength, TaskKind, TrainSpec, TransferSpec, TRAINING_VERSION};
use crate::Error;

/// Series, axes and settings of a learning-curve entry, as the paper gives them.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningSpec {
    /// The x axis (environment steps) and the metrics plotted against it.
    pub x: String,
    pub metrics: Vec<String>,
    /// Seeds per curve in the paper.
    pub seeds: u32,
    pub series: Vec<LearningSeries>,
    /// The paper's settings of every run (planner, learner, replay), by name:
    /// documentation; what runs is the budget's resolved `learner`.
    #[serde(default)]
    pub settings: BTreeMap<String, serde_yaml::Value>,
    /// Budgets a training run can be made at.
    #[serde(default)]
    pub budgets: BTreeMap<String, LearningBudget>,
    /// The paper's reference lines per column (e.g. the near-optimal return), drawn dashed.
    #[serde(default)]
    pub reference: BTreeMap<String, f64>,
}

/// One agent variant of a learning-curve figure.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningSeries {
    pub id: String,
    pub label: String,
    /// `alpha` (MPO weight), `beta` (BC weight: a number or a list to sweep),
    /// `p_plan`, the planner's keys; transfer: `model` (`fine_tuned` or
    /// `frozen`) and `proposal` (`transferred`), from the column's `source`.
    #[serde(default)]
    pub settings: BTreeMap<String, serde_yaml::Value>,
}

/// A budget of a learning entry: run length, seeds, and the learner's settings.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningBudget {
    pub description: String,
    pub seeds: u64,
    pub env_steps: u64,
    pub episode_length: usize,
    pub eval_every: u64,
    #[serde(default = "two")]
    pub eval_episodes: usize,
    pub checkpoint_every: u64,
    #[serde(default = "yes")]
    pub checkpoint_replay: bool,
    /// Column ids to run (all when absent).
    pub columns: Option<Vec<String>>,
    /// Series ids to run (all when absent).
    pub series: Option<Vec<String>>,
    /// Replaces every BC series' list of β.
    pub bc_weight: Option<Vec<f64>>,
    /// Per column id: a different number of environment steps (e.g. more
    /// for the columns that need it most).
    #[serde(default)]
    pub env_steps_per_column: BTreeMap<String, u64>,
    /// Proposal transfer: per column id, the values of M (learner steps over
    /// which the reloaded proposal's weight anneals 1 → 0) to sweep.
    #[serde(default)]
    pub anneal_steps: BTreeMap<String, Vec<u64>>,
    /// Learner settings by name (see `learning::LearnerConfig`); the rest keep
    /// the paper's defaults, and the rate limit defaults to 8 actor steps per
    /// learner step on walking, 16 on go-to-target-pose.
    #[serde(default)]
    pub learner: serde_yaml::Mapping,
    /// Planner settings of the series that plan (see `learning::PlanningConfig`):
    /// the paper's per-column defaults, then these, then the series' own.
    #[serde(default)]
    pub planner: serde_yaml::Mapping,
    /// The learned model trained alongside in the series that plan (layer
    /// sizes, learning rate, and its batch, drawn from replay apart from the
    /// learner's; its sequence length is replay's T).
    #[serde(default)]
    pub learned_model: Option<ModelConfig>,
    /// The pre-trained learned model (`make pretrain` on `pretrain.yaml`):
    /// trained on data of each column's trained agent.
    #[serde(default)]
    pub model: Option<ModelPretraining>,
}

/// How `make pretrain` trains each column's learned model: data from the
/// column's trained policy, then the multi-step loss, then an open-loop
/// evaluation on held-out episodes.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelPretraining {
    /// Episodes of data per column, of which `held_out` are kept for evaluation.
    pub episodes: usize,
    pub held_out: usize,
    pub episode_length: usize,
    /// Gaussian noise added to the policy's sampled actions, one std per
    /// episode in turn (0 = the policy's own samples).
    pub action_noise: Vec<f64>,
    /// Learner steps.
    pub steps: u64,
    /// Open-loop evaluation: prediction error at 1..=`eval_horizon` steps.
    pub eval_horizon: usize,
    #[serde(default)]
    pub learner: crate::learning::ModelConfig,
    /// More episodes, until the training episodes hold this many steps
    /// (for a body whose episodes end early when it falls).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_steps: Option<usize>,
    /// Per column id: other values of `held_out`, `eval_horizon`, `min_steps`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub per_column: BTreeMap<String, ModelColumnSettings>,
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelColumnSettings {
    pub held_out: Option<usize>,
    pub eval_horizon: Option<usize>,
    pub min_steps: Option<usize>,
}

impl ModelPretraining {
    /// The settings of column `id`, its overrides applied (and no others
    /// left, so a column's settings, and their hash, name only what it runs).
    pub fn for_column(&self, id: &str) -> Self {
        let mut c = self.clone();
        c.per_column.clear();
        if let Some(o) = self.per_column.get(id) {
            c.held_out = o.held_out.unwrap_or(c.held_out);
            c.eval_horizon = o.eval_horizon.unwrap_or(c.eval_horizon);
            c.min_steps = o.min_steps.or(c.min_steps);
        }
        c
    }
}

fn two() -> usize {
    2
}

fn yes() -> bool {
    true
}

/// What a series asks of the agent.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesSettings {
    pub mpo_weight: f64,
    pub bc_weights: Vec<f64>,
    pub p_plan: f64,
    /// The series' planner settings by name (`samples`, `horizon`, ...).
    pub planner: serde_yaml::Mapping,
    /// Transfer from the column's source task: the model, and whether the proposal.
    pub model_transfer: Option<ModelTransfer>,
    pub proposal_transfer: bool,
    /// The learned model's kind, over the budget's `learned_model`: PETS-style
    /// stochastic heads, and the ensemble's size.
    pub stochastic_model: Option<bool>,
    pub ensemble: Option<usize>,
}

impl LearningSeries {
    pub fn resolved(&self) -> Result<SeriesSettings, String> {
        let num = |key: &str, default: f64| -> Result<f64, String> {
            match self.settings.get(key) {
                None => Ok(default),
                Some(v) => v.as_f64().ok_or_else(|| format!("series `{}`: settings.{key}: expected a number, got {v:?}", self.id)),
            }
        };
        let bc_weights = match self.settings.get("beta") {
            None => vec![0.0],
            Some(serde_yaml::Value::Sequence(vs)) => vs
                .iter()
                .map(|v| v.as_f64().ok_or_else(|| format!("series `{}`: settings.beta: expected numbers, got {v:?}", self.id)))
                .collect::<Result<_, _>>()?,
            Some(v) => vec![v.as_f64().ok_or_else(|| format!("series `{}`: settings.beta: expected a number or a list, got {v:?}", self.id))?],
        };
        const OTHER_KEYS: [&str; 7] = ["alpha", "beta", "p_plan", "model", "proposal", "stochastic_model", "ensemble"];
        if let Some(k) = self.settings.keys().find(|k| !OTHER_KEYS.contains(&k.as_str()) && !PlanningConfig::KEYS.contains(&k.as_str())) {
            return Err(format!(
                "series `{}`: settings.{k}: no such setting (fix: one of {:?} or the planner's {:?})",
                self.id,
                OTHER_KEYS,
                PlanningConfig::KEYS
            ));
        }
        let p_plan = num("p_plan", 0.0)?;
        if !(0.0..=1.0).contains(&p_plan) {
            return Err(format!("series `{}`: settings.p_plan: {p_plan} is not a probability (fix: a number in [0, 1])", self.id));
        }
        let mut planner = serde_yaml::Mapping::new();
        for key in PlanningConfig::KEYS {
            if let Some(v) = self.settings.get(key) {
                planner.insert(key.into(), v.clone());
            }
        }
        let text = |key: &str| -> Result<Option<&str>, String> {
            match self.settings.get(key) {
                None => Ok(None),
                Some(v) => v.as_str().map(Some).ok_or_else(|| format!("series `{}`: settings.{key}: expected a name, got {v:?}", self.id)),
            }
        };
        let model_transfer = match text("model")? {
            None => None,
            Some(name) => Some(ModelTransfer::parse(name).ok_or_else(|| {
                format!("series `{}`: settings.model: no transfer `{name}` (fix: one of {:?})", self.id, ModelTransfer::NAMES)
            })?),
        };
        if model_transfer.is_some() && p_plan == 0.0 {
            return Err(format!("series `{}`: settings.model: a transferred model needs a planner (fix: set p_plan above 0)", self.id));
        }
        let proposal_transfer = match text("proposal")? {
            None => false,
            Some("transferred") => true,
            Some(other) => return Err(format!("series `{}`: settings.proposal: `{other}` (fix: `transferred`, or leave it out)", self.id)),
        };
        let stochastic_model = match self.settings.get("stochastic_model") {
            None => None,
            Some(v) => Some(v.as_bool().ok_or_else(|| format!("series `{}`: settings.stochastic_model: expected true or false, got {v:?}", self.id))?),
        };
        let ensemble = match self.settings.get("ensemble") {
            None => None,
            Some(v) => match v.as_u64() {
                Some(k) if k >= 1 => Some(k as usize),
                _ => return Err(format!("series `{}`: settings.ensemble: expected a model count of at least 1, got {v:?}", self.id)),
            },
        };
        if (stochastic_model.is_some() || ensemble.is_some()) && p_plan == 0.0 {
            return Err(format!("series `{}`: settings.stochastic_model / ensemble: only a series that plans has a model (fix: set p_plan above 0)", self.id));
        }
        Ok(SeriesSettings { mpo_weight: num("alpha", 1.0)?, bc_weights, p_plan, planner, model_transfer, proposal_transfer, stochastic_model, ensemble })
    }

    /// What this build lacks for the series: p_plan > 0 plans in the actor loop.
    pub fn needs(&self) -> Option<&'static str> {
        let planning = self.resolved().map(|s| s.p_plan > 0.0).unwrap_or(false);
        (planning && !Capability::PlanningActor.built()).then_some(Capability::PlanningActor.describe())
    }
}

impl LearningSpec {
    /// Checks budgets and series; messages name the field.
    pub fn validate(&self, column_ids: &[&str]) -> Result<(), String> {
        let series_ids: Vec<&str> = self.series.iter().map(|s| s.id.as_str()).collect();
        for s in &self.series {
            s.resolved().map_err(|e| format!("learning.{e}"))?;
        }
        for (name, b) in &self.budgets {
            let at = format!("learning.budgets.{name}");
            for (field, v) in [("seeds", b.seeds), ("env_steps", b.env_steps), ("eval_every", b.eval_every), ("checkpoint_every", b.checkpoint_every)] {
                if v == 0 {
                    return Err(format!("{at}.{field}: must be at least 1 (fix: a positive number)"));
                }
            }
            if b.episode_length == 0 {
                return Err(format!("{at}.episode_length: must be at least 1 (fix: a positive number of steps)"));
            }
            for c in b.columns.iter().flatten() {
                if !column_ids.contains(&c.as_str()) {
                    return Err(format!("{at}.columns: no column `{c}` (columns: {column_ids:?})"));
                }
            }
            for (c, steps) in &b.env_steps_per_column {
                if !column_ids.contains(&c.as_str()) {
                    return Err(format!("{at}.env_steps_per_column.{c}: no such column (columns: {column_ids:?})"));
                }
                if *steps == 0 {
                    return Err(format!("{at}.env_steps_per_column.{c}: must be at least 1"));
                }
            }
            for (c, ms) in &b.anneal_steps {
                if !column_ids.contains(&c.as_str()) {
                    return Err(format!("{at}.anneal_steps.{c}: no such column (columns: {column_ids:?})"));
                }
                if ms.is_empty() || ms.contains(&0) {
                    return Err(format!("{at}.anneal_steps.{c}: expected a non-empty list of positive learner-step counts, got {ms:?}"));
                }
            }
            for s in b.series.iter().flatten() {
                if !series_ids.contains(&s.as_str()) {
                    return Err(format!("{at}.series: no series `{s}` (series: {series_ids:?})"));
                }
            }
            learner_config(&b.learner, TaskKind::WalkForward).map_err(|e| format!("{at}.learner: {e}"))?;
            if let Some(m) = &b.learned_model {
                if m.batch == 0 || m.ensemble == 0 || m.hidden.is_empty() || m.kinematics_hidden.is_empty() || m.hidden.contains(&0) || !(m.learning_rate > 0.0) {
                    return Err(format!(
                        "{at}.learned_model: batch and ensemble must be at least 1, hidden and kinematics_hidden non-empty lists of positive widths, learning_rate positive (got {m:?})"
                    ));
                }
            }
            for series in &self.series {
                let planner = series.resolved().map(|s| s.planner).unwrap_or_default();
                planning_config(&b.planner, &planner, BodyKind::Ant, TaskKind::WalkForward)
                    .map_err(|e| format!("{at}.planner (with series `{}`): {e}", series.id))?;
            }
        }
        Ok(())
    }
}

/// The learner's settings: the paper's defaults, the task's rate limit, then `overrides`.
pub fn learner_config(overrides: &serde_yaml::Mapping, task: TaskKind) -> Result<LearnerConfig, String> {
    let mut config: LearnerConfig = serde_yaml::from_value(serde_yaml::Value::Mapping(overrides.clone()))
        .map_err(|e| format!("{e} (fix: a field of the learner's settings, see experiments/README.md)"))?;
    if !overrides.contains_key("actor_steps_per_learner_step") {
        config.actor_steps_per_learner_step = if task == TaskKind::Gttp { 16.0 } else { 8.0 };
    }
    Ok(config)
}

/// A planning series' planner: the paper's settings for the column, then
/// the budget's, then the series' own.
pub fn planning_config(budget: &serde_yaml::Mapping, series: &serde_yaml::Mapping, body: BodyKind, task: TaskKind) -> Result<PlanningConfig, String> {
    let mut merged = match serde_yaml::to_value(PlanningConfig::paper(body, task)) {
        Ok(serde_yaml::Value::Mapping(m)) => m,
        _ => unreachable!("a planning config serialises to a mapping"),
    };
    for (k, v) in budget.iter().chain(series) {
        merged.insert(k.clone(), v.clone());
    }
    let config: PlanningConfig = serde_yaml::from_value(serde_yaml::Value::Mapping(merged))
        .map_err(|e| format!("{e} (fix: one of {:?})", PlanningConfig::KEYS))?;
    if config.samples == 0 || config.horizon == 0 || !(config.temperature > 0.0) {
        return Err(format!("samples and horizon must be at least 1 and temperature positive, got {config:?}"));
    }
    Ok(config)
}

impl Entry {
    pub fn learning_budget(&self, name: &str) -> Result<&LearningBudget, Error> {
        let budgets = self.learning.as_ref().map(|l| &l.budgets);
        budgets.and_then(|b| b.get(name)).ok_or_else(|| Error::Catalogue {
            file: self.source.display().to_string(),
            msg: format!(
                "learning.budgets.{name}: no such budget (budgets: {:?})",
                budgets.map(|b| b.keys().collect::<Vec<_>>()).unwrap_or_default()
            ),
        })
    }

    /// Every training job of the budget, over runnable series and columns.
    pub fn expand_training(&self, budget_name: &str) -> Result<Vec<TrainSpec>, Error> {
        let spec = self.learning.as_ref().ok_or_else(|| Error::Job(format!("{} is not a learning entry", self.entry)))?;
        let missing = self.entry_needs();
        if !missing.is_empty() {
            let needs: Vec<&str> = missing.iter().map(|c| c.describe()).collect();
            return Err(Error::NotBuilt(format!("{} is not runnable yet: it needs {}", self.entry, needs.join(", "))));
        }
        let budget = self.learning_budget(budget_name)?;
        let err = |msg: String| Error::Catalogue { file: self.source.display().to_string(), msg };
        let mut jobs = vec![];
        for col in self.columns.iter().filter(|c| budget.columns.as_ref().is_none_or(|ids| ids.contains(&c.id))) {
            if !Self::column_needs(col).is_empty() {
                continue;
            }
            let base = learner_config(&budget.learner, col.task).map_err(|e| err(format!("learning.budgets.{budget_name}.learner: {e}")))?;
            for series in spec.series.iter().filter(|s| budget.series.as_ref().is_none_or(|ids| ids.contains(&s.id))) {
                if series.needs().is_some() {
                    continue;
                }
                let s = series.resolved().map_err(err)?;
                let planning = if s.p_plan > 0.0 {
                    Some(planning_config(&budget.planner, &s.planner, col.body, col.task).map_err(|e| err(format!("learning.budgets.{budget_name}.planner (series `{}`): {e}", series.id)))?)
                } else {
                    None
                };
                let model = planning.as_ref().map(|_| {
                    let mut m = budget.learned_model.clone().unwrap_or_default();
                    m.stochastic = s.stochastic_model.unwrap_or(m.stochastic);
                    m.ensemble = s.ensemble.unwrap_or(m.ensemble);
                    m
                });
                // Transfer: one job per M of the column's sweep (one, None, without proposal transfer).
                let transfers: Vec<Option<TransferSpec>> = if s.model_transfer.is_none() && !s.proposal_transfer {
                    vec![None]
                } else {
                    let at = format!("columns.{}.source", col.id);
                    let source_task = col.source.ok_or_else(|| err(format!("{at}: series `{}` transfers, so the column needs its source task (fix: e.g. `source: gttp`)", series.id)))?;
                    let source = format!("{}_{}", col.body.name(), source_task.name());
                    let mut manifests = vec![];
                    if s.model_transfer.is_some() {
                        manifests.push(crate::pretrained::MODEL_MANIFEST);
                    }
                    if s.proposal_transfer {
                        manifests.push(crate::pretrained::PROPOSAL_MANIFEST);
                    }
                    let identity = crate::pretrained::identity(&source, &manifests).unwrap_or_default();
                    let base = TransferSpec {
                        source,
                        identity,
                        model: s.model_transfer,
                        kinematics: s.model_transfer.is_some() && source_task == TaskKind::Gttp && col.task == TaskKind::Gttp,
                        anneal_steps: None,
                    };
                    if s.proposal_transfer {
                        let ms = budget.anneal_steps.get(&col.id).ok_or_else(|| {
                            err(format!("learning.budgets.{budget_name}.anneal_steps.{}: series `{}` transfers its proposal, so the column needs its values of M (fix: e.g. `anneal_steps: {{{}: [100, 200]}}`)", col.id, series.id, col.id))
                        })?;
                        ms.iter().map(|&m| Some(TransferSpec { anneal_steps: Some(m), ..base.clone() })).collect()
                    } else {
                        vec![Some(base)]
                    }
                };
                let betas = match &budget.bc_weight {
                    Some(over) if s.bc_weights.iter().any(|b| *b > 0.0) => over.clone(),
                    _ => s.bc_weights.clone(),
                };
                for &bc_weight in &betas {
                  for transfer in &transfers {
                    for seed in 0..budget.seeds {
                        jobs.push(TrainSpec {
                            version: TRAINING_VERSION,
                            entry: self.store_name().to_string(),
                            series: series.id.clone(),
                            column: col.id.clone(),
                            body: col.body,
                            task: col.task,
                            p_plan: s.p_plan,
                            seed: self.seed.wrapping_add(seed),
                            learner: LearnerConfig { mpo_weight: s.mpo_weight, bc_weight, ..base.clone() },
                            planning: planning.clone(),
                            model: model.clone(),
                            transfer: transfer.clone(),
                            length: RunLength {
                                env_steps: budget.env_steps_per_column.get(&col.id).copied().unwrap_or(budget.env_steps),
                                episode_length: budget.episode_length,
                                eval_every: budget.eval_every,
                                eval_episodes: budget.eval_episodes,
                                checkpoint_every: budget.checkpoint_every,
                                checkpoint_replay: budget.checkpoint_replay,
                            },
                        });
                    }
                  }
                }
            }
        }
        Ok(jobs)
    }
}
