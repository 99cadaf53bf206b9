//! The declarative experiment catalogue: YAML schema, validation with errors
//! that name the file and the field, and expansion of a budget into jobs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::job::{BodyKind, JobSpec, ModelKind, Params, PlannerKind, ProposalKind, TaskKind, RESULTS_VERSION};
use crate::Error;

mod learning;

pub use learning::{LearningBudget, LearningSeries, LearningSpec, ModelPretraining};

/// One table or figure of the paper, declared in YAML (see `experiments/`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    /// Short id, also the results folder name.
    pub entry: String,
    pub title: String,
    /// A table (rows x columns), a figure (series over an x hyper-parameter),
    /// a learning-curve figure, or a figure the paper's text only names.
    #[serde(default)]
    pub kind: EntryKind,
    /// What the paper's text says of the entry.
    #[serde(default)]
    pub description: String,
    /// Capabilities the whole entry needs (learning entries); rows and
    /// columns add their own.
    #[serde(default)]
    pub needs: Vec<Capability>,
    /// Axes of a figure entry.
    pub figure: Option<FigureSpec>,
    /// Axes, series and settings of a learning-curve entry.
    pub learning: Option<LearningSpec>,
    /// Base seed of every job.
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub columns: Vec<Column>,
    #[serde(default)]
    pub rows: Vec<Row>,
    /// The paper's hyper-parameter grid (App. F.1).
    #[serde(default)]
    pub sweep: Sweep,
    #[serde(default)]
    pub budgets: BTreeMap<String, Budget>,
    #[serde(default)]
    pub claims: Vec<Claim>,
    /// A figure of another learning entry's runs: its columns and metrics
    /// chosen here, its series, budgets and jobs (and results) its own.
    pub panels_of: Option<PanelsOf>,
    #[serde(skip)]
    pub source: PathBuf,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PanelsOf {
    pub entry: String,
    pub columns: Vec<String>,
    pub metrics: Vec<String>,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum EntryKind {
    #[default]
    Table,
    Figure,
    /// Learning curves of agents trained from scratch or with transfer.
    Learning,
    /// Named in the paper (Figs. 14-20) but not described in its text.
    Described,
}

/// Parts of the paper a catalogue entry may need.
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
    /// The paper's text: for entries it only names.
    PaperText,
}

impl Capability {
    /// Capabilities this build has.
    pub const BUILT: [Capability; 9] =
        [
            Capability::Learning,
            Capability::LearnedModel,
            Capability::PretrainedProposal,
            Capability::PlanningActor,
            Capability::ValueBootstrap,
            Capability::Transfer,
            Capability::StochasticModels,
            Capability::Ensembles,
            Capability::DmControlSuite,
        ];

    pub fn built(self) -> bool {
        Self::BUILT.contains(&self)
    }

    pub fn describe(self) -> &'static str {
        match self {
            Capability::Learning => "the actor/learner loop (MPO + BC)",
            Capability::LearnedModel => "a pre-trained learned model",
            Capability::PlanningActor => "planning with the learned model in the actor loop (Alg. 1)",
            Capability::PretrainedProposal => "a pre-trained proposal",
            Capability::Transfer => "model and proposal transfer",
            Capability::ValueBootstrap => "value bootstrapping in the planner",
            Capability::StochasticModels => "stochastic (PETS-style) models",
            Capability::Ensembles => "model ensembles",
            Capability::DmControlSuite => "the DM Control Suite walker and humanoid",
            Capability::PaperText => "a description (the paper's text ends before it)",
        }
    }
}

/// A swept integer hyper-parameter a figure can use as its x axis or series.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Param {
    Samples,
    Horizon,
}

impl Param {
    pub fn value(self, p: &Params) -> Option<i64> {
        match self {
            Param::Samples => p.samples.map(|v| v as i64),
            Param::Horizon => p.horizon.map(|v| v as i64),
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Param::Samples => "number of samples S",
            Param::Horizon => "horizon H",
        }
    }
}

/// What a figure plots per panel (one panel per column and metric).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureSpec {
    pub x: Param,
    #[serde(default = "yes")]
    pub log_x: bool,
    /// One line per value of this hyper-parameter (else one per row).
    pub series_by: Option<Param>,
    /// `return` and/or `targets` (targets reached per episode).
    pub metrics: Vec<Metric>,
    /// Dashed reference line per column: the paper's best agent ...
    #[serde(default)]
    pub best_agent: BTreeMap<String, f64>,
    /// ... over episodes of this many steps; drawn scaled to the budget's length.
    #[serde(default = "thousand")]
    pub paper_episode_length: f64,
}

fn yes() -> bool {
    true
}

fn thousand() -> f64 {
    1000.0
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    Return,
    Targets,
}

/// Whether an entry can run now.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Status {
    /// Runs; `partial` lists what some of its rows or columns still need.
    Runnable { partial: Vec<String> },
    /// Cannot run until these are built.
    Needs(Vec<String>),
}

impl Status {
    pub fn runnable(&self) -> bool {
        matches!(self, Status::Runnable { .. })
    }
}

/// A task column: a body and a task.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Column {
    pub id: String,
    /// Header shown in tables.
    pub label: String,
    pub body: BodyKind,
    pub task: TaskKind,
    /// The paper's "near-optimal agent" return for this column.
    pub near_optimal: Option<f64>,
    /// Transfer entries: the source task whose model and proposal (`make
    /// pretrain`'s, same body) the column's transfer series reload.
    pub source: Option<TaskKind>,
}

/// A row: which model, planner and proposal make the agent.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Row {
    pub id: String,
    /// Optional display override of the row's model / planner / proposal names.
    pub label: Option<String>,
    pub model: ModelKind,
    pub planner: PlannerKind,
    pub proposal: ProposalKind,
    /// The paper's reported values per column id.
    #[serde(default)]
    pub paper: BTreeMap<String, Reported>,
    /// What this row needs that may not be built yet (documentation; the
    /// code's own capability list decides, see [`Entry::row_needs`]).
    #[serde(default)]
    pub needs: Vec<String>,
}

/// A value the paper reports: `[mean, standard error]`, or a marker.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Reported {
    MeanSe([f64; 2]),
    Marker(ReportedMarker),
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ReportedMarker {
    /// The paper's `*`: numerical issues, no number reported.
    NumericalIssues,
}

/// Lists of hyper-parameter values; every combination relevant to a row's planner is run.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    pub horizon: Option<Vec<i64>>,
    pub samples: Option<Vec<i64>>,
    pub proposal_std: Option<Vec<f64>>,
    pub temperature: Option<Vec<f64>>,
    pub elite_fraction: Option<Vec<f64>>,
    pub iterations: Option<Vec<i64>>,
    pub init_std: Option<Vec<f64>>,
    /// CEM: warm-start each plan from the previous one, shifted by a step (not in Alg. 3).
    pub warm_start: Option<Vec<bool>>,
    /// Planners: a particle whose body fell earns no further reward (the paper is silent).
    pub fall_termination: Option<Vec<bool>>,
}

/// What a budget changes for one column: its episode length and sweep keys.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColumnBudget {
    pub episode_length: Option<i64>,
    /// Keys given here replace the budget's (and the entry's) sweep lists for this column.
    #[serde(default)]
    pub sweep: Sweep,
}

/// A named budget: episode count and length, column subset, sweep overrides.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Budget {
    pub description: String,
    pub episodes: i64,
    pub episode_length: i64,
    /// Column ids to run; all runnable columns when absent.
    pub columns: Option<Vec<String>>,
    /// Keys given here replace the entry's sweep lists.
    #[serde(default)]
    pub sweep: Sweep,
    /// Per column id: a different episode length or sweep (e.g. the GTTP temperature).
    #[serde(default)]
    pub per_column: BTreeMap<String, ColumnBudget>,
    /// Per row id: sweep keys that replace the column's for that row (e.g. one
    /// CEM setting where another row sweeps the grid).
    #[serde(default)]
    pub per_row: BTreeMap<String, Sweep>,
}

impl Budget {
    /// The sweep of column `col`: the entry's, overridden by the budget's, then by the column's.
    pub fn sweep_for(&self, entry_sweep: &Sweep, col: &str) -> Sweep {
        let s = entry_sweep.overridden_by(&self.sweep);
        match self.per_column.get(col) {
            Some(c) => s.overridden_by(&c.sweep),
            None => s,
        }
    }

    /// The episode length of column `col`.
    pub fn episode_length_for(&self, col: &str) -> usize {
        self.per_column.get(col).and_then(|c| c.episode_length).unwrap_or(self.episode_length) as usize
    }
}

/// A claim of the paper, checked over the best setting of each cell: the
/// fields every claim has, and its kind with the kind's own fields.
///
/// No `deny_unknown_fields` here: serde does not combine it with `flatten`.
/// Unknown keys are still refused, by [`ClaimKind`], which receives every
/// key this struct does not take.
#[derive(Clone, Debug, Deserialize)]
pub struct Claim {
    pub id: String,
    pub text: String,
    /// Rows the claim is about, in every one of `columns`.
    pub rows: Vec<String>,
    pub columns: Vec<String>,
    /// Budgets at which the claim is meaningful (all when absent); at others
    /// `check` still decides it over the numbers but marks the verdict
    /// indicative, and a FAIL there does not make `check` fail.
    pub budgets: Option<Vec<String>>,
    /// Learning entries: the metric and the range of environment steps the
    /// claim is about (checked once learning results exist).
    pub metric: Option<String>,
    pub env_steps: Option<[f64; 2]>,
    /// The positive control of a negative claim ("X does not help"): the id
    /// of a claim of the same entry, at the same budget, that shows the same
    /// machinery working. While it does not pass, the negative claim is
    /// `unsupported`: a broken planner would pass it too.
    pub control: Option<String>,
    /// Budgets at which the claim is known to fail, each with the reason (a
    /// part of the set-up that is not the paper's, e.g. the pre-trained
    /// proposals' strength). A failure there is still reported as FAIL, with
    /// the reason, but does not make `check` exit non-zero; a pass is a pass.
    pub known_failure: Option<BTreeMap<String, String>>,
    /// `kind:` and the fields that kind needs; a field of another kind is refused.
    #[serde(flatten)]
    pub kind: ClaimKind,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClaimKind {
    /// Every row beats `baseline` by at least `min_gap_per_step` (return per
    /// nominal episode step) and `min_z` (combined standard errors).
    Beats { baseline: String, min_gap_per_step: f64, min_z: f64 },
    /// Every row's return per step stays below `max_fraction` of the column's
    /// near-optimal return per step, that return being over `paper_episode_length` steps.
    BelowNearOptimal { max_fraction: f64, paper_episode_length: f64 },
    /// In a figure, every row's return at the largest x beats its return at
    /// the smallest x by at least `min_gap_per_step` and `min_z`.
    Increases { min_gap_per_step: f64, min_z: f64 },
    /// mean(row) / mean(baseline) lies in [`min_ratio`, `max_ratio`] for every row.
    Ratio { baseline: String, min_ratio: f64, max_ratio: f64 },
    /// Every row reaches a target in at most `max_fraction` of its episodes.
    ReachedAtMost { max_fraction: f64 },
}

impl ClaimKind {
    /// Claims that something does not help or stays low: a broken agent
    /// passes them too, so they need a positive `control`.
    pub fn is_negative(&self) -> bool {
        matches!(self, ClaimKind::BelowNearOptimal { .. } | ClaimKind::ReachedAtMost { .. })
    }

    /// The kind's name in the catalogue (`beats`, `below_near_optimal`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            ClaimKind::Beats { .. } => "beats",
            ClaimKind::BelowNearOptimal { .. } => "below_near_optimal",
            ClaimKind::Increases { .. } => "increases",
            ClaimKind::Ratio { .. } => "ratio",
            ClaimKind::ReachedAtMost { .. } => "reached_at_most",
        }
    }

    /// The row every claimed row is compared with, for kinds that have one.
    pub fn baseline(&self) -> Option<&str> {
        match self {
            ClaimKind::Beats { baseline, .. } | ClaimKind::Ratio { baseline, .. } => Some(baseline),
            _ => None,
        }
    }
}

impl Claim {
    /// The claimed rows and the baseline, if any: every row whose cells decide the claim.
    pub fn rows_and_baseline(&self) -> impl Iterator<Item = &str> {
        self.rows.iter().map(String::as_str).chain(self.kind.baseline())
    }
}

impl Entry {
    /// Reads and validates a catalogue file.
    pub fn load(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Catalogue { file: path.display().to_string(), msg: e.to_string() })?;
        let mut entry = Self::parse(&text, path)?;
        if let Some(panels) = entry.panels_of.clone() {
            entry.take_runs_of(&panels, &path.with_file_name(format!("{}.yaml", panels.entry)))?;
        }
        Ok(entry)
    }

    /// The results folder, and the entry its jobs belong to: its own, or the
    /// entry whose runs it shows.
    pub fn store_name(&self) -> &str {
        self.panels_of.as_ref().map_or(&self.entry, |p| &p.entry)
    }

    /// Takes the learning runs of the entry in `path`: its series, budgets,
    /// settings and seed, `panels.columns` of its columns, `panels.metrics`.
    fn take_runs_of(&mut self, panels: &PanelsOf, path: &Path) -> Result<(), Error> {
        let err = |msg: String| Error::Catalogue { file: self.source.display().to_string(), msg };
        let text = std::fs::read_to_string(path).map_err(|e| err(format!("panels_of.entry: {}: {e} (fix: the id of a learning entry in the same folder)", path.display())))?;
        let other = Self::parse(&text, path)?;
        let mut learning = other.learning.clone().ok_or_else(|| err(format!("panels_of.entry: `{}` is not a learning entry", other.entry)))?;
        learning.metrics = panels.metrics.clone();
        let mut columns = vec![];
        for id in &panels.columns {
            columns.push(other.columns.iter().find(|c| &c.id == id).cloned().ok_or_else(|| {
                err(format!("panels_of.columns: `{}` has no column `{id}` (columns: {:?})", other.entry, other.columns.iter().map(|c| &c.id).collect::<Vec<_>>()))
            })?);
        }
        for budget in learning.budgets.values_mut() {
            if let Some(cols) = &mut budget.columns {
                cols.retain(|c| panels.columns.contains(c));
            }
        }
        self.learning = Some(learning);
        self.columns = columns;
        self.seed = other.seed;
        self.needs = other.needs;
        self.kind = EntryKind::Learning;
        Ok(())
    }

    /// Every `*.yaml` entry of a folder, in file-name order; entry ids must be unique.
    pub fn load_dir(dir: &Path) -> Result<Vec<Self>, Error> {
        let err = |msg: String| Error::Catalogue { file: dir.display().to_string(), msg };
        let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| err(e.to_string()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
            .collect();
        paths.sort_by_key(|p| {
            // fig2 before fig10: order by the number in the name, then the name.
            let name = p.file_stem().unwrap_or_default().to_string_lossy().to_string();
            let digits: String = name.chars().filter(|c| c.is_ascii_digit()).collect();
            (!name.starts_with("table"), digits.parse::<u32>().unwrap_or(0), name)
        });
        let entries: Vec<Self> = paths.iter().map(|p| Self::load(p)).collect::<Result<_, _>>()?;
        for (i, e) in entries.iter().enumerate() {
            if let Some(other) = entries[..i].iter().find(|o| o.entry == e.entry) {
                return Err(err(format!(
                    "entry id `{}` used by both {} and {}",
                    e.entry,
                    other.source.display(),
                    e.source.display()
                )));
            }
        }
        Ok(entries)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self, Error> {
        let file = path.display().to_string();
        let mut entry: Entry = serde_yaml::from_str(text)
            .map_err(|e| Error::Catalogue { file: file.clone(), msg: e.to_string() })?;
        entry.source = path.to_path_buf();
        entry.validate().map_err(|msg| Error::Catalogue { file, msg })?;
        Ok(entry)
    }

    fn validate(&self) -> Result<(), String> {
        check_sweep(&self.sweep, "sweep")?;
        let column_ids: Vec<&str> = self.columns.iter().map(|c| c.id.as_str()).collect();
        // Claims name table rows, figure series, or a learning entry's series.
        let mut row_ids: Vec<&str> = self.rows.iter().map(|r| r.id.as_str()).collect();
        row_ids.extend(self.learning.iter().flat_map(|l| l.series.iter().map(|s| s.id.as_str())));
        for (i, row) in self.rows.iter().enumerate() {
            for col in row.paper.keys() {
                if !column_ids.contains(&col.as_str()) {
                    return Err(format!("rows[{i}].paper.{col}: no such column (columns: {column_ids:?})"));
                }
            }
        }
        for (name, b) in &self.budgets {
            if b.episodes < 1 {
                return Err(format!("budgets.{name}.episodes: must be at least 1, got {} (fix: a positive count)", b.episodes));
            }
            if b.episode_length < 1 {
                return Err(format!(
                    "budgets.{name}.episode_length: must be at least 1, got {} (fix: a positive number of steps)",
                    b.episode_length
                ));
            }
            for (j, c) in b.columns.iter().flatten().enumerate() {
                if !column_ids.contains(&c.as_str()) {
                    return Err(format!("budgets.{name}.columns[{j}]: no column `{c}` (columns: {column_ids:?})"));
                }
            }
            check_sweep(&b.sweep, &format!("budgets.{name}.sweep"))?;
            for (r, over) in &b.per_row {
                if !self.rows.iter().any(|row| &row.id == r) {
                    let ids: Vec<&str> = self.rows.iter().map(|r| r.id.as_str()).collect();
                    return Err(format!("budgets.{name}.per_row.{r}: no such row (rows: {ids:?})"));
                }
                check_sweep(over, &format!("budgets.{name}.per_row.{r}"))?;
            }
            for (c, cb) in &b.per_column {
                if !column_ids.contains(&c.as_str()) {
                    return Err(format!("budgets.{name}.per_column.{c}: no such column (columns: {column_ids:?})"));
                }
                if let Some(len) = cb.episode_length.filter(|l| *l < 1) {
                    return Err(format!(
                        "budgets.{name}.per_column.{c}.episode_length: must be at least 1, got {len} (fix: a positive number of steps)"
                    ));
                }
                check_sweep(&cb.sweep, &format!("budgets.{name}.per_column.{c}.sweep"))?;
            }
            for col in &self.columns {
                let effective = b.sweep_for(&self.sweep, &col.id);
                for row in &self.rows {
                    for key in effective.missing_for(row.planner) {
                        return Err(format!(
                            "sweep.{key}: missing, and row `{}` (planner {:?}) needs it under budget `{name}` \
                             (fix: add `{key}: [...]` to `sweep` or to `budgets.{name}.sweep`)",
                            row.id, row.planner
                        ));
                    }
                }
            }
        }
        let runs_jobs = matches!(self.kind, EntryKind::Table | EntryKind::Figure);
        if runs_jobs && (self.columns.is_empty() || self.rows.is_empty() || self.budgets.is_empty()) {
            return Err(format!(
                "a `{:?}` entry needs `columns`, `rows` and `budgets` (fix: declare them, or use kind `learning`)",
                self.kind
            ));
        }
        if self.kind == EntryKind::Learning && self.learning.is_none() && self.panels_of.is_none() {
            return Err("learning: missing (fix: a learning entry needs `learning: {x, metrics, seeds, series}`, or `panels_of` another's)".into());
        }
        if self.panels_of.is_some() && (self.learning.is_some() || !self.columns.is_empty() || !self.claims.is_empty()) {
            return Err("panels_of: an entry drawing another's runs takes its learning settings and columns from it, and has no claims (fix: remove `learning`, `columns` and `claims`)".into());
        }
        if let Some(l) = &self.learning {
            l.validate(&column_ids)?;
        }
        if !runs_jobs && self.needs.is_empty() && self.panels_of.is_none() {
            return Err(format!("needs: empty; a `{:?}` entry must say what it needs (fix: e.g. `needs: [learning]`)", self.kind));
        }
        if self.kind == EntryKind::Figure && self.figure.is_none() {
            return Err("figure: missing (fix: a figure entry needs `figure: {x: samples, metrics: [return]}`)".into());
        }
        for (i, claim) in self.claims.iter().enumerate() {
            // The kind's own fields were checked when the file was read (serde).
            if matches!(claim.kind, ClaimKind::Increases { .. }) && self.figure.is_none() {
                return Err(format!("claims[{i}]: an `increases` claim needs a figure entry (with an x axis)"));
            }
            match &claim.control {
                None if claim.kind.is_negative() => {
                    return Err(format!(
                        "claims[{i}] ({}): a `{}` claim passes for a broken agent too; it needs `control:` \
                         (fix: the id of a claim of this entry that shows the same machinery working)",
                        claim.id,
                        claim.kind.name()
                    ))
                }
                Some(c) if !self.claims.iter().any(|o| &o.id == c && o.id != claim.id) => {
                    let ids: Vec<&str> = self.claims.iter().map(|c| c.id.as_str()).collect();
                    return Err(format!("claims[{i}].control: no other claim `{c}` in this entry (claims: {ids:?})"));
                }
                _ => {}
            }
            let learning_budgets: Vec<&String> = self.learning.iter().flat_map(|l| l.budgets.keys()).collect();
            for b in claim.known_failure.iter().flat_map(|k| k.keys()) {
                if !self.budgets.contains_key(b) && !learning_budgets.contains(&b) {
                    return Err(format!("claims[{i}].known_failure.{b}: no budget `{b}`"));
                }
            }
            for (j, b) in claim.budgets.iter().flatten().enumerate() {
                if !self.budgets.contains_key(b) && !learning_budgets.contains(&b) {
                    let all: Vec<&String> = self.budgets.keys().chain(learning_budgets.iter().copied()).collect();
                    return Err(format!("claims[{i}].budgets[{j}]: no budget `{b}` (budgets: {all:?})"));
                }
            }
            for r in claim.rows_and_baseline() {
                if !row_ids.contains(&r) {
                    return Err(format!("claims[{i}] ({}): no row `{r}` (rows: {row_ids:?})", claim.id));
                }
            }
            for c in &claim.columns {
                if !column_ids.contains(&c.as_str()) {
                    return Err(format!("claims[{i}] ({}): no column `{c}` (columns: {column_ids:?})", claim.id));
                }
            }
        }
        Ok(())
    }

    pub fn budget(&self, name: &str) -> Result<&Budget, Error> {
        self.budgets.get(name).ok_or_else(|| Error::Catalogue {
            file: self.source.display().to_string(),
            msg: format!("budgets.{name}: no such budget (budgets: {:?})", self.budgets.keys().collect::<Vec<_>>()),
        })
    }

    pub fn column(&self, id: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.id == id)
    }

    pub fn row(&self, id: &str) -> Option<&Row> {
        self.rows.iter().find(|r| r.id == id)
    }

    /// What the row needs that this build lacks.
    pub fn row_needs(row: &Row) -> Vec<String> {
        let mut needs = vec![];
        if row.model == ModelKind::Pretrained && !Capability::LearnedModel.built() {
            needs.push("pre-trained model".to_string());
        }
        if row.proposal == ProposalKind::Pretrained && !Capability::PretrainedProposal.built() {
            needs.push("pre-trained proposal".to_string());
        }
        needs
    }

    /// What the entry as a whole needs that this build lacks.
    pub fn entry_needs(&self) -> Vec<Capability> {
        self.needs.iter().copied().filter(|c| !c.built()).collect()
    }

    /// Whether `run` has anything to do: no entry-level need missing, and at
    /// least one runnable (row, column) cell.
    pub fn status(&self) -> Status {
        let missing = self.entry_needs();
        if !missing.is_empty() {
            return Status::Needs(missing.iter().map(|c| c.describe().to_string()).collect());
        }
        let mut parts: Vec<String> = self.rows.iter().flat_map(Self::row_needs).collect();
        parts.extend(self.columns.iter().flat_map(Self::column_needs));
        let series = self.learning.iter().flat_map(|l| &l.series);
        parts.extend(series.clone().filter_map(|s| s.needs().map(|n| format!("{}: {n}", s.id))));
        parts.sort();
        parts.dedup();
        let runnable_rows = self.rows.iter().any(|r| Self::row_needs(r).is_empty()) || series.clone().any(|s| s.needs().is_none());
        let runnable_cols = self.columns.iter().any(|c| Self::column_needs(c).is_empty());
        if runnable_rows && runnable_cols {
            Status::Runnable { partial: parts }
        } else {
            Status::Needs(parts)
        }
    }

    /// What the column needs that this build lacks.
    pub fn column_needs(col: &Column) -> Vec<String> {
        let body = (!col.body.built()).then(|| format!("{} body", col.body.name().to_uppercase()));
        let task = (!col.task.built_for(col.body)).then(|| {
            let why = col.task.left_out_because(col.body).map_or(String::new(), |w| format!(" ({w})"));
            format!("{} task on the {} body{why}", col.task.name().to_uppercase(), col.body.name().to_uppercase())
        });
        body.into_iter().chain(task).collect()
    }

    /// Columns the budget runs (its subset, or all).
    pub fn budget_columns(&self, budget: &Budget) -> Vec<&Column> {
        match &budget.columns {
            Some(ids) => ids.iter().filter_map(|id| self.column(id)).collect(),
            None => self.columns.iter().collect(),
        }
    }

    /// Every job the budget asks for, over runnable rows and columns.
    pub fn expand(&self, budget_name: &str) -> Result<Vec<JobSpec>, Error> {
        if let Status::Needs(needs) = self.status() {
            return Err(Error::NotBuilt(format!("{} is not runnable yet: it needs {}", self.entry, needs.join(", "))));
        }
        let budget = self.budget(budget_name)?;
        let mut jobs = vec![];
        for col in self.budget_columns(budget) {
            if !Self::column_needs(col).is_empty() {
                continue;
            }
            let sweep = budget.sweep_for(&self.sweep, &col.id);
            for row in &self.rows {
                if !Self::row_needs(row).is_empty() {
                    continue;
                }
                let sweep = match budget.per_row.get(&row.id) {
                    Some(over) => sweep.overridden_by(over),
                    None => sweep.clone(),
                };
                // A network proposal has no std to sweep.
                let row_sweep = match row.proposal {
                    ProposalKind::Pretrained => Sweep { proposal_std: Some(vec![1.0]), ..sweep },
                    ProposalKind::Gaussian => sweep,
                };
                let assets: Vec<&str> = [
                    (row.proposal == ProposalKind::Pretrained, crate::pretrained::PROPOSAL_MANIFEST),
                    (row.model == ModelKind::Pretrained, crate::pretrained::MODEL_MANIFEST),
                ]
                .into_iter()
                .filter_map(|(uses, m)| uses.then_some(m))
                .collect();
                // Read once per row and column, not once per setting.
                let assets = crate::pretrained::identity(&col.id, &assets);
                for params in row_sweep.settings(row.planner) {
                    jobs.push(JobSpec {
                        version: RESULTS_VERSION,
                        entry: self.entry.clone(),
                        row: row.id.clone(),
                        column: col.id.clone(),
                        body: col.body,
                        task: col.task,
                        model: row.model,
                        planner: row.planner,
                        proposal: row.proposal,
                        params,
                        episodes: budget.episodes as usize,
                        episode_length: budget.episode_length_for(&col.id),
                        seed: self.seed,
                        assets: assets.clone(),
                    });
                }
            }
        }
        Ok(jobs)
    }
}

fn check_sweep(s: &Sweep, at: &str) -> Result<(), String> {
    let ints = [("horizon", &s.horizon), ("samples", &s.samples), ("iterations", &s.iterations)];
    for (name, vals) in ints {
        for (i, v) in vals.iter().flatten().enumerate() {
            if *v < 1 {
                return Err(format!("{at}.{name}[{i}]: must be a positive integer, got {v} (fix: use 1 or more)"));
            }
        }
    }
    let positive = [("proposal_std", &s.proposal_std), ("temperature", &s.temperature), ("init_std", &s.init_std)];
    for (name, vals) in positive {
        for (i, v) in vals.iter().flatten().enumerate() {
            if !(*v > 0.0 && v.is_finite()) {
                return Err(format!("{at}.{name}[{i}]: must be a positive number, got {v} (fix: use a value > 0)"));
            }
        }
    }
    for (i, v) in s.elite_fraction.iter().flatten().enumerate() {
        if !(*v > 0.0 && *v <= 1.0) {
            return Err(format!("{at}.elite_fraction[{i}]: must lie in (0, 1], got {v}"));
        }
    }
    let all = [
        ("horizon", s.horizon.as_ref().map(Vec::len)),
        ("samples", s.samples.as_ref().map(Vec::len)),
        ("proposal_std", s.proposal_std.as_ref().map(Vec::len)),
        ("temperature", s.temperature.as_ref().map(Vec::len)),
        ("elite_fraction", s.elite_fraction.as_ref().map(Vec::len)),
        ("iterations", s.iterations.as_ref().map(Vec::len)),
        ("init_std", s.init_std.as_ref().map(Vec::len)),
        ("warm_start", s.warm_start.as_ref().map(Vec::len)),
        ("fall_termination", s.fall_termination.as_ref().map(Vec::len)),
    ];
    for (name, len) in all {
        if len == Some(0) {
            return Err(format!("{at}.{name}: empty list (fix: give at least one value, or leave the key out)"));
        }
    }
    Ok(())
}

impl Sweep {
    /// Keys a planner needs that this sweep does not set.
    pub fn missing_for(&self, planner: PlannerKind) -> Vec<&'static str> {
        let mut missing = vec![];
        if planner != PlannerKind::None {
            self.horizon.is_none().then(|| missing.push("horizon"));
            self.samples.is_none().then(|| missing.push("samples"));
        }
        if planner == PlannerKind::Smc {
            self.temperature.is_none().then(|| missing.push("temperature"));
        }
        if planner == PlannerKind::Cem {
            self.elite_fraction.is_none().then(|| missing.push("elite_fraction"));
            self.iterations.is_none().then(|| missing.push("iterations"));
            self.init_std.is_none().then(|| missing.push("init_std"));
        }
        missing
    }

    /// This sweep with every key that `over` sets replaced.
    pub fn overridden_by(&self, over: &Sweep) -> Sweep {
        Sweep {
            horizon: over.horizon.clone().or_else(|| self.horizon.clone()),
            samples: over.samples.clone().or_else(|| self.samples.clone()),
            proposal_std: over.proposal_std.clone().or_else(|| self.proposal_std.clone()),
            temperature: over.temperature.clone().or_else(|| self.temperature.clone()),
            elite_fraction: over.elite_fraction.clone().or_else(|| self.elite_fraction.clone()),
            iterations: over.iterations.clone().or_else(|| self.iterations.clone()),
            init_std: over.init_std.clone().or_else(|| self.init_std.clone()),
            warm_start: over.warm_start.clone().or_else(|| self.warm_start.clone()),
            fall_termination: over.fall_termination.clone().or_else(|| self.fall_termination.clone()),
        }
    }

    /// Every combination of the keys relevant to `planner`.
    pub fn settings(&self, planner: PlannerKind) -> Vec<Params> {
        let ints = |v: &Option<Vec<i64>>| -> Vec<Option<usize>> {
            v.as_ref().map_or(vec![None], |v| v.iter().map(|x| Some(*x as usize)).collect())
        };
        let floats = |v: &Option<Vec<f64>>| -> Vec<Option<f64>> {
            v.as_ref().map_or(vec![None], |v| v.iter().map(|x| Some(*x)).collect())
        };
        let none_i = vec![None];
        let none_f = vec![None];
        let stds = self.proposal_std.clone().unwrap_or_else(|| vec![1.0]);
        let (h, s) = match planner {
            PlannerKind::None => (none_i.clone(), none_i.clone()),
            _ => (ints(&self.horizon), ints(&self.samples)),
        };
        let temps = if planner == PlannerKind::Smc { floats(&self.temperature) } else { none_f.clone() };
        let (elite, iters, init) = if planner == PlannerKind::Cem {
            (floats(&self.elite_fraction), ints(&self.iterations), floats(&self.init_std))
        } else {
            (none_f.clone(), none_i, none_f)
        };
        // Boolean options: a value only where the sweep sets one and the planner uses it.
        let bools = |v: &Option<Vec<bool>>, used: bool| -> Vec<Option<bool>> {
            match v {
                Some(v) if used => v.iter().map(|b| Some(*b)).collect(),
                _ => vec![None],
            }
        };
        let warm = bools(&self.warm_start, planner == PlannerKind::Cem);
        let falls = bools(&self.fall_termination, planner != PlannerKind::None);
        let mut out = vec![];
        for &proposal_std in &stds {
            for &horizon in &h {
                for &samples in &s {
                    for &temperature in &temps {
                        for &elite_fraction in &elite {
                            for &iterations in &iters {
                                for &init_std in &init {
                                    for &warm_start in &warm {
                                        for &fall_termination in &falls {
                                            out.push(Params {
                                                proposal_std,
                                                horizon,
                                                samples,
                                                temperature,
                                                elite_fraction,
                                                iterations,
                                                init_std,
                                                warm_start,
                                                fall_termination,
                                            });
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        out
    }
}
