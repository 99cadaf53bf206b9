//! A plan: an entry's budget resolved once into a typed [`Budget`], the
//! pre-trained assets identified once, and every job it asks for. Every
//! command that reads a budget (`run`, `status`, `table`, `figure`,
//! `check`, `slurm`) works from one.

use super::learning::{learner_config, planning_config, LearningBudget, LearningSeries, LearningSpec};
use super::status::{column_needs, Status};
use super::schema::{Column, Entry, EvalBudget, Grid, Row};
use super::sweep::Sweep;
use crate::job::{Job, LearnerConfig, ModelConfig, ModelKind, ProposalKind, RunLength, TaskKind, TrainSpec, TransferSpec, EvalSpec, RESULTS_VERSION, TRAINING_VERSION};
use crate::nets::ComputeDevice;
use crate::Error;

/// A budget by name, with its settings.
#[derive(Clone, Copy, Debug)]
pub enum Budget<'a> {
    /// Episodes of fixed agents (tables and figures).
    Evaluation(Named<'a, EvalBudget>),
    /// Training runs (learning entries).
    Learning(Named<'a, LearningBudget>),
}

/// A budget with its name, as the catalogue declares it under `budgets`;
/// it displays as its name.
#[derive(Debug)]
pub struct Named<'a, S> {
    pub name: &'a str,
    pub spec: &'a S,
}

impl<S> Clone for Named<'_, S> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<S> Copy for Named<'_, S> {}

impl<S> std::fmt::Display for Named<'_, S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

impl<'a> Budget<'a> {
    pub fn name(&self) -> &'a str {
        match self {
            Budget::Evaluation(b) => b.name,
            Budget::Learning(b) => b.name,
        }
    }

    pub fn description(&self) -> &'a str {
        match self {
            Budget::Evaluation(b) => &b.spec.description,
            Budget::Learning(b) => &b.spec.description,
        }
    }
}

/// A plan's jobs: all of one kind.
#[derive(Clone, Debug)]
pub enum Jobs {
    Evaluation(Vec<EvalSpec>),
    Training(Vec<TrainSpec>),
}

impl Jobs {
    pub fn len(&self) -> usize {
        match self {
            Jobs::Evaluation(j) => j.len(),
            Jobs::Training(j) => j.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// One line per job, as `mbrl jobs` prints them.
    pub fn describe(&self) -> Vec<String> {
        match self {
            Jobs::Evaluation(j) => j.iter().map(Job::describe).collect(),
            Jobs::Training(j) => j.iter().map(Job::describe).collect(),
        }
    }

    /// The evaluation jobs, if the plan's jobs are evaluations.
    pub fn evaluation(&self) -> Option<&[EvalSpec]> {
        match self {
            Jobs::Evaluation(j) => Some(j),
            Jobs::Training(_) => None,
        }
    }

    /// The training jobs, if the plan's jobs are training runs.
    pub fn training(&self) -> Option<&[TrainSpec]> {
        match self {
            Jobs::Training(j) => Some(j),
            Jobs::Evaluation(_) => None,
        }
    }
}

/// An entry at one budget: what runs, in the catalogue's order (shards
/// and SLURM array tasks count positions in it).
#[derive(Clone, Debug)]
pub struct Plan<'a> {
    pub entry: &'a Entry,
    pub budget: Budget<'a>,
    pub jobs: Jobs,
    /// Whether `--rows`, `--columns`, `--series` or `--seeds` kept only part of the budget's jobs.
    pub selected: bool,
}

impl Plan<'_> {
    /// Whether the plan is the budget as its file gives it: all its jobs, no
    /// `--set` overrides. Only such a run writes the budget's combined files.
    pub fn is_whole_budget(&self) -> bool {
        !self.selected && self.entry.overrides.is_empty()
    }
}

impl Plan<'_> {
    /// Puts every training job's learner on `device` (`mbrl run --device`;
    /// the budget's `device:` otherwise), and opens each device the jobs
    /// name once, so a missing driver or library stops the run before any work.
    pub fn on_device(mut self, device: Option<ComputeDevice>) -> Result<Self, Error> {
        let Jobs::Training(jobs) = &mut self.jobs else {
            return match device {
                Some(ComputeDevice::Cuda) => Err(Error::Device(format!("--device cuda: {} runs no learner (its jobs evaluate planners on the CPU)", self.entry.id))),
                _ => Ok(self),
            };
        };
        if let Some(d) = device {
            jobs.iter_mut().for_each(|j| j.device = d);
        }
        if jobs.iter().any(|j| j.device == ComputeDevice::Cuda) {
            ComputeDevice::Cuda.open().map_err(Error::Device)?;
        }
        Ok(self)
    }
}

impl Entry {
    /// Resolves `budget_name` and expands its jobs over the runnable columns.
    pub fn plan<'a>(&'a self, budget_name: &str) -> Result<Plan<'a>, Error> {
        if let Status::Needs(needs) = self.status() {
            return Err(Error::NotBuilt(format!("{} does not run in this build: it leaves out every column ({})", self.id, needs.join(", "))));
        }
        let no_budget = |at: &str| {
            let known = crate::text::known_names(budget_name, "budgets", &self.budget_names());
            self.error(format!("{at}.{budget_name}: no such budget {known} (fix: `--budget` one of them; `mbrl list {}` describes each)", self.id))
        };
        let (budget, jobs) = match (self.grid(), self.learning()) {
            (Some(grid), _) => {
                let (name, spec) = grid.budgets.get_key_value(budget_name).ok_or_else(|| no_budget("budgets"))?;
                (Budget::Evaluation(Named { name: name.as_str(), spec }), Jobs::Evaluation(self.evaluation_jobs(grid, spec)?))
            }
            (None, Some(learning)) => {
                let (name, spec) = learning.budgets.get_key_value(budget_name).ok_or_else(|| no_budget("learning.budgets"))?;
                (Budget::Learning(Named { name: name.as_str(), spec }), Jobs::Training(self.training_jobs(learning, Named { name: name.as_str(), spec })?))
            }
            (None, None) => return Err(self.error("an entry with neither rows nor series has no jobs".into())),
        };
        Ok(Plan { entry: self, budget, jobs, selected: false })
    }

    /// Every (row, column, setting) job of an evaluation budget.
    fn evaluation_jobs(&self, grid: &Grid, budget: &EvalBudget) -> Result<Vec<EvalSpec>, Error> {
        let mut jobs = vec![];
        for col in self.budget_columns(budget).into_iter().filter(|c| column_needs(c).is_none()) {
            let sweep = budget.sweep_for(&grid.sweep, &col.id);
            for row in grid.rows.iter().filter(|r| r.runs_on(&col.id)) {
                let row_sweep = match budget.per_row.get(&row.id) {
                    Some(over) => sweep.overridden_by(over),
                    None => sweep.clone(),
                };
                jobs.extend(self.cell_jobs(row, col, row_sweep, budget)?);
            }
        }
        Ok(jobs)
    }

    /// The jobs of one (row, column) cell: one per setting of its sweep.
    fn cell_jobs(&self, row: &Row, col: &Column, sweep: Sweep, budget: &EvalBudget) -> Result<Vec<EvalSpec>, Error> {
        // A network proposal has no std to sweep.
        let sweep = match row.proposal {
            ProposalKind::Pretrained => Sweep { proposal_std: Some(vec![1.0]), ..sweep },
            ProposalKind::Gaussian => sweep,
        };
        let manifests: Vec<&str> = [
            (row.proposal == ProposalKind::Pretrained, crate::pretrained::PROPOSAL_MANIFEST),
            (row.model == ModelKind::Pretrained, crate::pretrained::MODEL_MANIFEST),
        ]
        .into_iter()
        .filter_map(|(uses, m)| uses.then_some(m))
        .collect();
        let dir = crate::pretrained::pretrained_dir(&col.id);
        let mut parts: Vec<(String, std::path::PathBuf)> = manifests.iter().map(|m| (m.to_string(), dir.join(m))).collect();
        if row.model == ModelKind::Aggregated {
            let path = crate::pretrained::aggregated_dir(&col.id).join(crate::pretrained::MODEL_MANIFEST);
            parts.push((format!("aggregated/{}", crate::pretrained::MODEL_MANIFEST), path));
        }
        // Read once per cell, not once per setting.
        let assets = crate::pretrained::identity_of(&parts);
        let settings = sweep.settings(row.planner).map_err(|e| self.error(format!("{e} (row `{}`, column `{}`)", row.id, col.id)))?;
        let world = budget.world_for(col).map_err(|e| self.error(format!("{e} (column `{}`)", col.id)))?;
        Ok(settings
            .into_iter()
            .map(|params| EvalSpec {
                version: RESULTS_VERSION,
                entry: self.id.clone(),
                row: row.id.clone(),
                column: col.id.clone(),
                body: col.body,
                task: col.task,
                model: row.model,
                proposal: row.proposal,
                params,
                episodes: budget.episodes_for(&row.id),
                episode_length: budget.episode_length_for(&col.id),
                world,
                seed: self.seed,
                assets: assets.clone(),
            })
            .collect())
    }

    /// Every training job of a learning budget, over its columns and series.
    fn training_jobs(&self, spec: &LearningSpec, budget: Named<'_, LearningBudget>) -> Result<Vec<TrainSpec>, Error> {
        let Named { name, spec: budget } = budget;
        let mut jobs = vec![];
        let columns = self.columns.iter().filter(|c| budget.columns.as_ref().is_none_or(|ids| ids.contains(&c.id)));
        for col in columns.filter(|c| column_needs(c).is_none()) {
            let mut settings = budget.learner.clone();
            let over = budget.learner_per_column.get(&col.id);
            settings.extend(over.into_iter().flatten().map(|(k, v)| (k.clone(), v.clone())));
            let at = if over.is_some() { format!("learner (with learner_per_column.{})", col.id) } else { "learner".into() };
            let learner = learner_config(&settings, col.task).map_err(|e| self.error(format!("learning.budgets.{name}.{at}: {e}")))?;
            for series in spec.series.iter().filter(|s| budget.series.as_ref().is_none_or(|ids| ids.contains(&s.id))) {
                jobs.extend(self.series_jobs(series, col, name, budget, &learner)?);
            }
        }
        Ok(jobs)
    }

    /// One series' jobs on one column: per β, per M of a proposal transfer, per seed.
    fn series_jobs(&self, series: &LearningSeries, col: &Column, name: &str, budget: &LearningBudget, learner: &LearnerConfig) -> Result<Vec<TrainSpec>, Error> {
        let s = &series.settings;
        let planning = if s.p_plan > 0.0 {
            let at = format!("learning.budgets.{name}.planner (series `{}`)", series.id);
            Some(planning_config(&budget.planner, &s.planner(), col.body, col.task).map_err(|e| self.error(format!("{at}: {e}")))?)
        } else {
            None
        };
        let model = (planning.is_some() || budget.model_in_tandem).then(|| {
            let mut m: ModelConfig = budget.learned_model.clone().unwrap_or_default();
            m.stochastic = s.stochastic_model.unwrap_or(m.stochastic);
            m.ensemble = s.ensemble.unwrap_or(m.ensemble);
            m
        });
        let transfers = self.transfers(series, col, name, budget)?;
        let betas = match &budget.bc_weight {
            Some(over) if s.bc_weights().iter().any(|b| *b > 0.0) => over.clone(),
            _ => s.bc_weights(),
        };
        let episode_length = budget.episode_length_per_column.get(&col.id).copied().unwrap_or(budget.episode_length);
        let length = RunLength {
            env_steps: budget.env_steps_per_column.get(&col.id).copied().unwrap_or(budget.env_steps),
            episode_length,
            eval_every: budget.eval_every,
            eval_episodes: budget.eval_episodes,
            checkpoint_every: budget.checkpoint_every,
            checkpoint_replay: budget.checkpoint_replay,
            actors: budget.actors,
        };
        // Lockstep actors run their episodes side by side: one round of them
        // must fit in replay, or it evicts its own sequences unsampled.
        let per_round = budget.actors * episode_length.div_ceil(learner.sequence.max(1));
        if budget.actors > 1 && per_round > learner.replay_capacity {
            return Err(self.error(format!(
                "learning.budgets.{name}.actors: {} actors write {per_round} sequences of T = {} per round of episodes, \
                 more than replay holds (replay_capacity {}) (fix: fewer actors, or a larger learner.replay_capacity)",
                budget.actors, learner.sequence, learner.replay_capacity
            )));
        }
        let mut jobs = vec![];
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
                        world: col.task.paper_world(col.body),
                        p_plan: s.p_plan,
                        seed: self.seed.wrapping_add(seed),
                        task_revision: col.task.task_revision(col.body),
                        learner: LearnerConfig { mpo_weight: s.alpha, bc_weight, ..learner.clone() },
                        planning: planning.clone(),
                        model: model.clone(),
                        transfer: transfer.clone(),
                        length: length.clone(),
                        device: budget.device,
                    });
                }
            }
        }
        Ok(jobs)
    }

    /// What a series reloads from the column's source task: nothing (one
    /// `None`), the model, or the proposal once per value of M.
    fn transfers(&self, series: &LearningSeries, col: &Column, name: &str, budget: &LearningBudget) -> Result<Vec<Option<TransferSpec>>, Error> {
        let s = &series.settings;
        if s.model.is_none() && !s.proposal_transfer() {
            return Ok(vec![None]);
        }
        let source_task = col.source.ok_or_else(|| {
            self.error(format!("columns.{}.source: series `{}` transfers, so the column needs its source task (fix: e.g. `source: gttp`)", col.id, series.id))
        })?;
        let source = format!("{}_{}", col.body.name(), source_task.name());
        let mut manifests = vec![];
        if s.model.is_some() {
            manifests.push(crate::pretrained::MODEL_MANIFEST);
        }
        if s.proposal_transfer() {
            manifests.push(crate::pretrained::PROPOSAL_MANIFEST);
        }
        let identity = crate::pretrained::identity(&source, &manifests).unwrap_or_default();
        let kinematics = s.model.is_some() && source_task == TaskKind::Gttp && col.task == TaskKind::Gttp;
        let base = TransferSpec { source, identity, model: s.model, kinematics, anneal_steps: None };
        if !s.proposal_transfer() {
            return Ok(vec![Some(base)]);
        }
        let ms = budget.anneal_steps.get(&col.id).ok_or_else(|| {
            self.error(format!(
                "learning.budgets.{name}.anneal_steps.{}: series `{}` transfers its proposal, so the column needs its values of M (fix: e.g. `anneal_steps: {{{}: [100, 200]}}`)",
                col.id, series.id, col.id
            ))
        })?;
        Ok(ms.iter().map(|&m| Some(TransferSpec { anneal_steps: Some(m), ..base.clone() })).collect())
    }
}
