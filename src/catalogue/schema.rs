//! The catalogue's types: what an entry's YAML holds (`EntryFile`, read by
//! serde, every struct refusing unknown keys) and the entry it becomes once
//! validated (`Entry`, whose content is one of four kinds).

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::claims::Claim;
use super::learning::{LearningBudget, LearningSpec};
use super::needs::Capability;
use super::sweep::Sweep;
use crate::bodies::world::{World, WorldPatch};
use crate::job::{BodyKind, ModelKind, PlannerKind, ProposalKind, TaskKind};

/// One table or figure of the paper, as its YAML file declares it (see `experiments/`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EntryFile {
    /// Short id, also the results folder name.
    pub entry: String,
    pub title: String,
    #[serde(default)]
    pub kind: EntryKind,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub needs: Vec<Capability>,
    pub figure: Option<FigureSpec>,
    pub learning: Option<LearningSpec>,
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub columns: Vec<Column>,
    #[serde(default)]
    pub rows: Vec<Row>,
    #[serde(default)]
    pub sweep: Sweep,
    #[serde(default)]
    pub budgets: BTreeMap<String, EvalBudget>,
    #[serde(default)]
    pub claims: Vec<Claim>,
    pub panels_of: Option<PanelsOf>,
}

/// A validated catalogue entry.
#[derive(Clone, Debug)]
pub struct Entry {
    /// Short id, also the results folder name (`entry:` in the YAML).
    pub id: String,
    pub title: String,
    /// What the paper's text says of the entry.
    pub description: String,
    /// Capabilities the entry needs (documentation: this build has them all).
    pub needs: Vec<Capability>,
    /// Base seed of every job.
    pub seed: u64,
    pub columns: Vec<Column>,
    pub claims: Vec<Claim>,
    pub content: Content,
    /// The YAML file it was read from.
    pub source: PathBuf,
    /// The command line's `--set` overrides it was read with.
    pub overrides: Vec<super::Override>,
}

/// What an entry runs and draws.
#[derive(Clone, Debug)]
pub enum Content {
    /// A table: rows × columns, each cell the best setting of a sweep.
    Table(Grid),
    /// A figure: the same grid, drawn against a swept hyper-parameter.
    Figure { grid: Grid, figure: FigureSpec },
    /// Learning curves of agents trained from scratch or with transfer.
    Learning(LearningSpec),
    /// Panels of another learning entry's runs: its series, budgets and
    /// jobs (and results), with columns and metrics chosen here.
    Panels { of: PanelsOf, learning: LearningSpec },
}

/// Rows, sweep and budgets of a table or figure entry.
#[derive(Clone, Debug, Default)]
pub struct Grid {
    pub rows: Vec<Row>,
    /// The paper's hyper-parameter grid (App. F.1).
    pub sweep: Sweep,
    pub budgets: BTreeMap<String, EvalBudget>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PanelsOf {
    pub entry: String,
    pub columns: Vec<String>,
    pub metrics: Vec<crate::learning::curve::Metric>,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum EntryKind {
    #[default]
    Table,
    Figure,
    /// Learning curves (also an entry drawing another's runs, `panels_of`).
    Learning,
}

/// A swept integer hyper-parameter a figure can use as its x axis or series.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Param {
    Samples,
    Horizon,
    /// Model steps per action, as the row's planner declares them (S × H,
    /// × I where it iterates): planners compared at equal compute.
    ModelSteps,
}

impl Param {
    pub fn value(self, p: &crate::job::Params) -> Option<i64> {
        let key = match self {
            Param::Samples => crate::job::Key::Samples,
            Param::Horizon => crate::job::Key::Horizon,
            Param::ModelSteps => return p.planner.model_steps(&p.settings).map(|n| n as i64),
        };
        p.settings.count(key).map(|v| v as i64)
    }

    pub fn label(self) -> &'static str {
        match self {
            Param::Samples => "number of samples S",
            Param::Horizon => "horizon H",
            Param::ModelSteps => "model steps per action (S × H × I)",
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
    pub metrics: Vec<FigureMetric>,
    /// Dashed reference line per column: the paper's best agent ...
    #[serde(default)]
    pub best_agent: BTreeMap<String, f64>,
    /// ... over episodes of this many steps; drawn scaled to the budget's length.
    #[serde(default = "thousand")]
    pub paper_episode_length: f64,
    /// The paper's episode length of a column where it differs (Ant GTTP's 500 steps).
    #[serde(default)]
    pub paper_episode_length_per_column: BTreeMap<String, f64>,
}

impl FigureSpec {
    /// The paper's episode length on column `col`, which its best agent's return is over.
    pub fn paper_episode_length_of(&self, col: &str) -> f64 {
        self.paper_episode_length_per_column.get(col).copied().unwrap_or(self.paper_episode_length)
    }
}

fn yes() -> bool {
    true
}

fn thousand() -> f64 {
    1000.0
}

/// What a figure entry's panels show per cell.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FigureMetric {
    Return,
    Targets,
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
    /// What the row is made of, for the reader (documentation only).
    #[serde(default)]
    pub needs: Vec<String>,
    /// The columns the row runs on, where its parts exist for only some
    /// (all when absent).
    #[serde(default)]
    pub columns: Option<Vec<String>>,
}

impl Row {
    /// Whether the row runs on column `id`.
    pub fn runs_on(&self, id: &str) -> bool {
        self.columns.as_ref().is_none_or(|ids| ids.iter().any(|c| c == id))
    }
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

/// What a budget changes for one column: its episode length and sweep keys.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColumnBudget {
    pub episode_length: Option<i64>,
    /// Keys given here replace the budget's (and the entry's) sweep lists for this column.
    #[serde(default)]
    pub sweep: Sweep,
    /// Keys of the world that replace the budget's for this column.
    #[serde(default)]
    pub world: WorldPatch,
}

/// A named budget of a table or figure: episode count and length, column
/// subset, sweep overrides.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalBudget {
    pub description: String,
    pub episodes: i64,
    pub episode_length: i64,
    /// Column ids to run; all runnable columns when absent.
    pub columns: Option<Vec<String>>,
    /// Keys given here replace the entry's sweep lists.
    #[serde(default)]
    pub sweep: Sweep,
    /// Keys of the world that replace the paper's (`bodies::world`), e.g.
    /// `walls: none` to measure what the corridor does.
    #[serde(default)]
    pub world: WorldPatch,
    /// Per column id: a different episode length, sweep or world (e.g. the GTTP temperature).
    #[serde(default)]
    pub per_column: BTreeMap<String, ColumnBudget>,
    /// Per row id: sweep keys that replace the column's for that row (e.g. one
    /// CEM setting where another row sweeps the grid).
    #[serde(default)]
    pub per_row: BTreeMap<String, Sweep>,
    /// Per row id: a different episode count (e.g. one CEM episode where SMC runs three).
    #[serde(default)]
    pub episodes_per_row: BTreeMap<String, i64>,
}

impl EvalBudget {
    /// The sweep of column `col`: the entry's, overridden by the budget's, then by the column's.
    pub fn sweep_for(&self, entry_sweep: &Sweep, col: &str) -> Sweep {
        let s = entry_sweep.overridden_by(&self.sweep);
        match self.per_column.get(col) {
            Some(c) => s.overridden_by(&c.sweep),
            None => s,
        }
    }

    /// The world of column `col`: the paper's for its body and task, with the
    /// budget's keys, then the column's; `None` for the Suite's bodies.
    pub fn world_for(&self, col: &Column) -> Result<Option<World>, String> {
        let patch = match self.per_column.get(&col.id) {
            Some(c) => self.world.then(&c.world),
            None => self.world,
        };
        match col.task.paper_world(col.body) {
            Some(w) => w.patched(&patch, col.body).map(Some),
            None if patch == WorldPatch::default() => Ok(None),
            None => Err(format!("world: the {} is the DM Control Suite's, whose file is its world (fix: leave `world` out for column `{}`)", col.body.name(), col.id)),
        }
    }

    /// The episode count of row `row`.
    pub fn episodes_for(&self, row: &str) -> usize {
        self.episodes_per_row.get(row).copied().unwrap_or(self.episodes) as usize
    }

    /// The episode length of column `col`.
    pub fn episode_length_for(&self, col: &str) -> usize {
        self.per_column.get(col).and_then(|c| c.episode_length).unwrap_or(self.episode_length) as usize
    }
}

impl Entry {
    pub fn kind(&self) -> EntryKind {
        match self.content {
            Content::Table(_) => EntryKind::Table,
            Content::Figure { .. } => EntryKind::Figure,
            Content::Learning(_) | Content::Panels { .. } => EntryKind::Learning,
        }
    }

    /// The results folder, and the entry its jobs belong to: its own, or the
    /// entry whose runs it shows.
    pub fn store_name(&self) -> &str {
        match &self.content {
            Content::Panels { of, .. } => &of.entry,
            _ => &self.id,
        }
    }

    /// The rows, sweep and budgets of a table or figure.
    pub fn grid(&self) -> Option<&Grid> {
        match &self.content {
            Content::Table(grid) | Content::Figure { grid, .. } => Some(grid),
            _ => None,
        }
    }

    pub fn figure(&self) -> Option<&FigureSpec> {
        match &self.content {
            Content::Figure { figure, .. } => Some(figure),
            _ => None,
        }
    }

    /// The series, metrics and budgets of a learning entry.
    pub fn learning(&self) -> Option<&LearningSpec> {
        match &self.content {
            Content::Learning(l) | Content::Panels { learning: l, .. } => Some(l),
            _ => None,
        }
    }

    /// The rows of a table or figure (none for a learning entry).
    pub fn rows(&self) -> &[Row] {
        self.grid().map_or(&[], |g| &g.rows)
    }

    pub fn column(&self, id: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.id == id)
    }

    pub fn row(&self, id: &str) -> Option<&Row> {
        self.rows().iter().find(|r| r.id == id)
    }

    /// The names of the entry's budgets.
    pub fn budget_names(&self) -> Vec<&str> {
        match (self.grid(), self.learning()) {
            (Some(g), _) => g.budgets.keys().map(String::as_str).collect(),
            (None, Some(l)) => l.budgets.keys().map(String::as_str).collect(),
            (None, None) => vec![],
        }
    }

    pub fn has_budget(&self, name: &str) -> bool {
        self.budget_names().contains(&name)
    }

    /// A learning budget by name.
    pub fn learning_budget(&self, name: &str) -> Option<&LearningBudget> {
        self.learning().and_then(|l| l.budgets.get(name))
    }

    /// Columns an evaluation budget runs (its subset, or all).
    pub fn budget_columns(&self, budget: &EvalBudget) -> Vec<&Column> {
        match &budget.columns {
            Some(ids) => ids.iter().filter_map(|id| self.column(id)).collect(),
            None => self.columns.iter().collect(),
        }
    }
}
