//! Checks an entry's file beyond what serde checks, each message naming the
//! field and the fix (the caller adds the file), and turns it into an [`Entry`].

use std::path::Path;

use super::claims::ClaimKind;
use super::learning::LearningSpec;
use super::schema::{Content, Entry, EntryFile, EntryKind, EvalBudget, Grid, PanelsOf};
use super::sweep::{Sweep, MAX_SETTINGS};
use super::limits::{check_count, check_unique, MAX_EPISODES, MAX_EPISODE_LENGTH, MAX_JOBS};
use crate::job::ProposalKind;
use crate::text::known_names;

impl EntryFile {
    /// Every check, in the order a reader meets the fields.
    pub fn validate(&self) -> Result<(), String> {
        check_unique("columns", self.columns.iter().map(|c| c.id.as_str()))?;
        check_unique("rows", self.rows.iter().map(|r| r.id.as_str()))?;
        check_unique("claims", self.claims.iter().map(|c| c.id.as_str()))?;
        self.sweep.check("sweep")?;
        self.check_paper_values()?;
        self.check_budgets()?;
        self.check_sections()?;
        if let Some(l) = &self.learning {
            let column_ids: Vec<&str> = self.columns.iter().map(|c| c.id.as_str()).collect();
            l.validate(&column_ids)?;
        }
        self.check_claims()
    }

    fn column_ids(&self) -> Vec<&str> {
        self.columns.iter().map(|c| c.id.as_str()).collect()
    }

    fn check_paper_values(&self) -> Result<(), String> {
        let column_ids = self.column_ids();
        for (i, row) in self.rows.iter().enumerate() {
            if let Some(col) = row.paper.keys().find(|c| !column_ids.contains(&c.as_str())) {
                return Err(format!("rows[{i}].paper.{col}: no such column {}", known_names(col, "columns", &column_ids)));
            }
            if let Some(col) = row.columns.iter().flatten().find(|c| !column_ids.contains(&c.as_str())) {
                return Err(format!("rows[{i}].columns: no column `{col}` {}", known_names(col, "columns", &column_ids)));
            }
            if row.columns.as_ref().is_some_and(Vec::is_empty) {
                return Err(format!("rows[{i}].columns: an empty list runs the row nowhere (fix: name its columns, or drop the key)"));
            }
        }
        Ok(())
    }

    /// A table or figure's budgets: positive counts, known columns and rows,
    /// valid sweeps, and every key each row's planner needs.
    fn check_budgets(&self) -> Result<(), String> {
        let column_ids = self.column_ids();
        for (name, b) in &self.budgets {
            check_count(&format!("budgets.{name}.episodes"), b.episodes, MAX_EPISODES, "a positive count of episodes")?;
            check_count(&format!("budgets.{name}.episode_length"), b.episode_length, MAX_EPISODE_LENGTH, "a positive number of steps")?;
            check_unique(&format!("budgets.{name}.columns"), b.columns.iter().flatten().map(String::as_str))?;
            if let Some((j, c)) = b.columns.iter().flatten().enumerate().find(|(_, c)| !column_ids.contains(&c.as_str())) {
                return Err(format!("budgets.{name}.columns[{j}]: no column `{c}` {}", known_names(c, "columns", &column_ids)));
            }
            b.sweep.check(&format!("budgets.{name}.sweep"))?;
            for (r, over) in &b.per_row {
                if !self.rows.iter().any(|row| &row.id == r) {
                    let ids: Vec<&str> = self.rows.iter().map(|r| r.id.as_str()).collect();
                    return Err(format!("budgets.{name}.per_row.{r}: no such row {}", known_names(r, "rows", &ids)));
                }
                over.check(&format!("budgets.{name}.per_row.{r}"))?;
            }
            for (c, cb) in &b.per_column {
                if !column_ids.contains(&c.as_str()) {
                    return Err(format!("budgets.{name}.per_column.{c}: no such column {}", known_names(c, "columns", &column_ids)));
                }
                if let Some(len) = cb.episode_length {
                    check_count(&format!("budgets.{name}.per_column.{c}.episode_length"), len, MAX_EPISODE_LENGTH, "a positive number of steps")?;
                }
                cb.sweep.check(&format!("budgets.{name}.per_column.{c}.sweep"))?;
            }
            for (r, n) in &b.episodes_per_row {
                if !self.rows.iter().any(|row| &row.id == r) {
                    let ids: Vec<&str> = self.rows.iter().map(|r| r.id.as_str()).collect();
                    return Err(format!("budgets.{name}.episodes_per_row.{r}: no such row {}", known_names(r, "rows", &ids)));
                }
                check_count(&format!("budgets.{name}.episodes_per_row.{r}"), *n, MAX_EPISODES, "a positive count of episodes")?;
            }
            for col in &self.columns {
                b.world_for(col).map_err(|e| format!("budgets.{name} (column `{}`): {e}", col.id))?;
            }
            for col in &self.columns {
                let column = b.sweep_for(&self.sweep, &col.id);
                for row in &self.rows {
                    // As the plan makes it: the row's own keys over the column's.
                    let effective = b.per_row.get(&row.id).map_or_else(|| column.clone(), |over| column.overridden_by(over));
                    if let Some(key) = effective.missing_for(row.planner).first() {
                        return Err(format!(
                            "sweep.{key}: missing, and row `{}` (planner {}) needs it under budget `{name}` \
                             (fix: add `{key}: [...]` to `sweep`, to `budgets.{name}.sweep` or to `budgets.{name}.per_row.{}`)",
                            row.id, row.planner, row.id
                        ));
                    }
                }
            }
            self.check_job_count(name, b)?;
        }
        Ok(())
    }

    /// The settings of every cell a budget runs, counted before any is made:
    /// at most [`MAX_SETTINGS`] a cell and [`MAX_JOBS`] in all.
    fn check_job_count(&self, name: &str, b: &EvalBudget) -> Result<(), String> {
        let mut total = 0usize;
        let columns = self.columns.iter().filter(|c| b.columns.as_ref().is_none_or(|ids| ids.contains(&c.id)));
        for col in columns {
            let sweep = b.sweep_for(&self.sweep, &col.id);
            for row in self.rows.iter().filter(|r| r.runs_on(&col.id)) {
                let mut cell = b.per_row.get(&row.id).map_or_else(|| sweep.clone(), |over| sweep.overridden_by(over));
                // As the plan makes it: a network proposal has no σ to sweep.
                if row.proposal == ProposalKind::Pretrained {
                    cell = Sweep { proposal_std: Some(vec![1.0]), ..cell };
                }
                let (n, key) = cell.count(row.planner);
                if n > MAX_SETTINGS {
                    return Err(format!(
                        "budgets.{name}: row `{}` on column `{}` sweeps {n} settings, more than {MAX_SETTINGS} (fix: fewer values, e.g. in its `sweep.{key}`)",
                        row.id, col.id
                    ));
                }
                total = total.saturating_add(n);
            }
        }
        if total > MAX_JOBS {
            return Err(format!("budgets.{name}: {total} jobs, more than {MAX_JOBS} (fix: fewer values in its sweep lists, or fewer rows or columns)"));
        }
        Ok(())
    }

    /// Each kind has its own sections, and only those.
    fn check_sections(&self) -> Result<(), String> {
        let runs_jobs = matches!(self.kind, EntryKind::Table | EntryKind::Figure);
        if runs_jobs && (self.columns.is_empty() || self.rows.is_empty() || self.budgets.is_empty()) {
            return Err(format!("a `{:?}` entry needs `columns`, `rows` and `budgets` (fix: declare them, or use kind `learning`)", self.kind));
        }
        if runs_jobs && (self.learning.is_some() || self.panels_of.is_some()) {
            return Err(format!("a `{:?}` entry has no `learning` or `panels_of` (fix: remove them, or use kind `learning`)", self.kind));
        }
        if self.kind == EntryKind::Learning && (!self.rows.is_empty() || !self.budgets.is_empty() || self.figure.is_some()) {
            return Err("a `learning` entry's rows are its series and its budgets `learning.budgets` (fix: remove `rows`, `budgets` and `figure`)".into());
        }
        if self.kind == EntryKind::Learning && self.learning.is_none() && self.panels_of.is_none() {
            return Err("learning: missing (fix: a learning entry needs `learning: {x, metrics, seeds, series}`, or `panels_of` another's)".into());
        }
        if self.panels_of.is_some() && (self.learning.is_some() || !self.columns.is_empty() || !self.claims.is_empty()) {
            return Err("panels_of: an entry drawing another's runs takes its learning settings and columns from it, and has no claims (fix: remove `learning`, `columns` and `claims`)".into());
        }
        if !runs_jobs && self.needs.is_empty() && self.panels_of.is_none() {
            return Err(format!("needs: empty; a `{:?}` entry must say what it needs (fix: e.g. `needs: [learning]`)", self.kind));
        }
        if self.kind == EntryKind::Figure && self.figure.is_none() {
            return Err("figure: missing (fix: a figure entry needs `figure: {x: samples, metrics: [return]}`)".into());
        }
        if self.kind == EntryKind::Table && self.figure.is_some() {
            return Err("figure: a `table` entry has no axes (fix: remove `figure`, or use kind `figure`)".into());
        }
        if let Some(f) = &self.figure {
            if let Some((column, v)) = f.best_agent.iter().find(|(_, v)| !v.is_finite()) {
                return Err(format!("figure.best_agent.{column}: must be a finite return, got {v} (fix: the paper's number, or remove the line)"));
            }
            if !(f.paper_episode_length.is_finite() && f.paper_episode_length > 0.0) {
                return Err(format!("figure.paper_episode_length: must be a positive number of steps, got {} (fix: e.g. 1000)", f.paper_episode_length));
            }
            let columns = self.column_ids();
            for (column, &v) in &f.paper_episode_length_per_column {
                if !columns.contains(&column.as_str()) {
                    return Err(format!("figure.paper_episode_length_per_column.{column}: no such column {}", known_names(column, "columns", &columns)));
                }
                if !(v.is_finite() && v > 0.0) {
                    return Err(format!("figure.paper_episode_length_per_column.{column}: must be a positive number of steps, got {v} (fix: e.g. 500)"));
                }
            }
        }
        Ok(())
    }

    fn check_claims(&self) -> Result<(), String> {
        let column_ids = self.column_ids();
        // Claims name table rows, figure series, or a learning entry's series.
        let mut row_ids: Vec<&str> = self.rows.iter().map(|r| r.id.as_str()).collect();
        row_ids.extend(self.learning.iter().flat_map(|l| l.series.iter().map(|s| s.id.as_str())));
        let mut budgets: Vec<&String> = self.budgets.keys().collect();
        budgets.extend(self.learning.iter().flat_map(|l| l.budgets.keys()));
        for (i, claim) in self.claims.iter().enumerate() {
            // The kind's own fields were checked when the file was read (serde).
            if matches!(claim.kind, ClaimKind::Increases { .. }) && self.figure.is_none() {
                return Err(format!("claims[{i}]: an `increases` claim needs a figure entry (with an x axis)"));
            }
            let steps = claim.env_steps.iter().flatten().map(|&v| ("env_steps", v));
            if let Some((key, v)) = claim.kind.thresholds().into_iter().chain(steps).find(|(_, v)| !v.is_finite()) {
                return Err(format!("claims[{i}] ({}).{key}: must be a finite number, got {v} (fix: a number, e.g. 0)", claim.id));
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
                    return Err(format!("claims[{i}].control: no other claim `{c}` in this entry {}", known_names(c, "claims", &ids)));
                }
                _ => {}
            }
            if let Some(b) = claim.known_failure.iter().flat_map(|k| k.keys()).find(|b| !budgets.contains(b)) {
                return Err(format!("claims[{i}].known_failure.{b}: no budget `{b}` {}", known_names(b, "budgets", &budgets)));
            }
            if let Some((j, b)) = claim.budgets.iter().flatten().enumerate().find(|(_, b)| !budgets.contains(b)) {
                return Err(format!("claims[{i}].budgets[{j}]: no budget `{b}` {}", known_names(b, "budgets", &budgets)));
            }
            if let Some(r) = claim.rows_and_baseline().find(|r| !row_ids.contains(r)) {
                // A learning entry's claims name its series.
                let rows = if self.learning.is_some() { "series" } else { "rows" };
                return Err(format!("claims[{i}] ({}): no row `{r}` {}", claim.id, known_names(r, rows, &row_ids)));
            }
            if let Some(c) = claim.columns.iter().find(|c| !column_ids.contains(&c.as_str())) {
                return Err(format!("claims[{i}] ({}): no column `{c}` {}", claim.id, known_names(c, "columns", &column_ids)));
            }
        }
        Ok(())
    }

    /// The validated entry; a `panels_of` entry gets `runs`, the learning
    /// entry it draws (its settings, columns, seed and needs).
    pub fn into_entry(self, source: &Path, runs: Option<Entry>) -> Result<Entry, String> {
        self.validate()?;
        let grid = Grid { rows: self.rows, sweep: self.sweep, budgets: self.budgets };
        let (mut columns, mut seed, mut needs) = (self.columns, self.seed, self.needs);
        let content = match (self.kind, self.figure, self.learning, self.panels_of, runs) {
            (EntryKind::Table, ..) => Content::Table(grid),
            (EntryKind::Figure, Some(figure), ..) => Content::Figure { grid, figure },
            (EntryKind::Learning, None, None, Some(of), Some(other)) => {
                let learning = panels_learning(&of, &other)?;
                columns = of.columns.iter().filter_map(|id| other.column(id).cloned()).collect();
                (seed, needs) = (other.seed, other.needs);
                Content::Panels { of, learning }
            }
            (EntryKind::Learning, None, Some(learning), None, _) => Content::Learning(learning),
            (kind, ..) => return Err(format!("a `{kind:?}` entry whose sections do not fit its kind (fix: see experiments/README.md)")),
        };
        Ok(Entry { id: self.entry, title: self.title, description: self.description, needs, seed, columns, claims: self.claims, content, source: source.to_path_buf(), overrides: vec![] })
    }
}

/// The learning settings of panels of `other`'s runs: its series, budgets
/// (running only the panels' columns) and settings, the panels' metrics.
fn panels_learning(of: &PanelsOf, other: &Entry) -> Result<LearningSpec, String> {
    let mut learning = other.learning().cloned().ok_or_else(|| format!("panels_of.entry: `{}` is not a learning entry", other.id))?;
    check_unique("panels_of.columns", of.columns.iter().map(String::as_str))?;
    if let Some(id) = of.columns.iter().find(|id| other.column(id).is_none()) {
        let ids: Vec<&str> = other.columns.iter().map(|c| c.id.as_str()).collect();
        return Err(format!("panels_of.columns: `{}` has no column `{id}` {}", other.id, known_names(id, "columns", &ids)));
    }
    learning.metrics = of.metrics.clone();
    for budget in learning.budgets.values_mut() {
        if let Some(cols) = &mut budget.columns {
            cols.retain(|c| of.columns.contains(c));
        }
    }
    Ok(learning)
}
