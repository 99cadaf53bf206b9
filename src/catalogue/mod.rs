//! The declarative experiment catalogue: one YAML file per table or figure
//! of the paper, read into typed entries with errors that name the file and
//! the field; an entry and a budget resolve into a [`Plan`] of jobs.
//!
//! - `schema`: the serde types, and an entry's content (table, figure, learning, panels);
//! - `sweep`: the hyper-parameter grid and its combinations;
//! - `claims`: the paper's claims as the catalogue states them;
//! - `learning`: series, learning budgets and the learner's and planner's settings;
//! - `validate`: the checks serde cannot make, and `limits` the largest counts it accepts;
//! - `needs`: what the entry uses, and which columns this build leaves out;
//! - `overrides`: the command line's `--set key=value`, applied to the YAML before it is read;
//! - `plan`: a budget resolved once, its jobs expanded;
//! - `selection`: the part of a plan `--rows`, `--columns`, `--series` and `--seeds` keep.

mod aggregation;
mod claims;
mod learning;
mod limits;
mod needs;
mod learning_limits;
mod status;
pub mod overrides;
mod plan;
mod schema;
mod selection;
mod sweep;
mod validate;
mod wording;

pub use aggregation::Aggregation;
pub use claims::{Claim, ClaimKind};
pub use learning::{
    learner_config, planning_config, BcWeights, LearningBudget, LearningSeries, LearningSpec, ModelColumnSettings, ModelPretraining, PlannerOverrides, ProposalTransfer,
    SeriesSettings,
};
pub use needs::Capability;
pub use status::{column_needs, Status};
pub use overrides::Override;
pub use plan::{Budget, Jobs, Named, Plan};
pub use selection::{parse_seeds, Selection};
pub use schema::{Column, ColumnBudget, Content, Entry, EntryFile, EntryKind, EvalBudget, FigureMetric, FigureSpec, Grid, PanelsOf, Param, Reported, ReportedMarker, Row};
pub use sweep::{cartesian, Sweep};

use std::path::{Path, PathBuf};

use crate::Error;

impl Entry {
    /// Reads and validates a catalogue file.
    pub fn load(path: &Path) -> Result<Self, Error> {
        Self::load_with(path, &[], &[])
    }

    /// Reads a catalogue file with `overrides` set at each of `budgets`
    /// (`--set`), then validates it as the file would be.
    pub fn load_with(path: &Path, budgets: &[String], overrides: &[Override]) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::Catalogue { file: path.display().to_string(), msg: e.to_string() })?;
        Self::parse_with(&text, path, budgets, overrides)
    }

    /// Reads an entry from `text`, as the file `path`; a `panels_of` entry
    /// also reads the entry it draws, from the same folder.
    pub fn parse(text: &str, path: &Path) -> Result<Self, Error> {
        Self::parse_with(text, path, &[], &[])
    }

    /// [`Entry::parse`] with `overrides` at `budgets`; a `panels_of` entry
    /// takes them on the entry it draws, whose budgets it runs.
    pub fn parse_with(text: &str, path: &Path, budgets: &[String], overrides: &[Override]) -> Result<Self, Error> {
        let err = |msg: String| Error::Catalogue { file: path.display().to_string(), msg };
        let file: EntryFile = serde_yaml::from_str(text).map_err(|e| err(wording::plain(&e.to_string())))?;
        let runs = match &file.panels_of {
            None => None,
            Some(panels) => {
                let other = path.with_file_name(format!("{}.yaml", panels.entry));
                let text = std::fs::read_to_string(&other)
                    .map_err(|e| err(format!("panels_of.entry: {}: {e} (fix: the id of a learning entry in the same folder)", other.display())))?;
                let other_err = |msg: String| Error::Catalogue { file: other.display().to_string(), msg };
                let other_file = read_file(&text, budgets, overrides).map_err(other_err)?;
                if other_file.panels_of.is_some() {
                    return Err(err(format!("panels_of.entry: `{}` draws another's runs itself (fix: name the learning entry that trains them)", panels.entry)));
                }
                Some(other_file.into_entry(&other, None).map_err(other_err)?)
            }
        };
        let file = if runs.is_none() && !overrides.is_empty() { read_file(text, budgets, overrides).map_err(err)? } else { file };
        let mut entry = file.into_entry(path, runs).map_err(|e| err(with_overrides(e, overrides)))?;
        entry.overrides = overrides.to_vec();
        Ok(entry)
    }

    /// Every `*.yaml` entry of a folder, in file-name order; entry ids must be unique.
    pub fn load_dir(dir: &Path) -> Result<Vec<Self>, Error> {
        let err = |msg: String| Error::Catalogue { file: dir.display().to_string(), msg };
        let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| err(missing_catalogue(e)))?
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
            if let Some(other) = entries[..i].iter().find(|o| o.id == e.id) {
                return Err(err(format!("entry id `{}` used by both {} and {}", e.id, other.source.display(), e.source.display())));
            }
        }
        Ok(entries)
    }

    /// An error about this entry's file.
    pub fn error(&self, msg: String) -> Error {
        Error::Catalogue { file: self.source.display().to_string(), msg: with_overrides(msg, &self.overrides) }
    }
}

/// An entry file with `overrides` set in its budgets, read as the file is.
fn read_file(text: &str, budgets: &[String], overrides: &[Override]) -> Result<EntryFile, String> {
    if overrides.is_empty() {
        return serde_yaml::from_str(text).map_err(|e| wording::plain(&e.to_string()));
    }
    let mut doc: serde_yaml::Value = serde_yaml::from_str(text).map_err(|e| wording::plain(&e.to_string()))?;
    overrides::apply(&mut doc, budgets, overrides)?;
    wording::from_value(doc).map_err(|msg| with_overrides(msg, overrides))
}

/// An error about an entry read with overrides names them: the file alone no longer says what was read.
fn with_overrides(msg: String, overrides: &[Override]) -> String {
    if overrides.is_empty() {
        msg
    } else {
        format!("{msg} (with {})", overrides::describe(overrides))
    }
}

/// Why a catalogue folder cannot be read; where it is missing, the fix: a
/// relative `experiments` is looked up where `mbrl` runs, the repository root.
fn missing_catalogue(e: std::io::Error) -> String {
    if e.kind() != std::io::ErrorKind::NotFound {
        return e.to_string();
    }
    let built_with = crate::experiments_dir();
    let this_one = if built_with.is_dir() { format!(", e.g. `--experiments {}`", built_with.display()) } else { String::new() };
    format!("no such folder (fix: run mbrl from the repository root, which holds `experiments/`, or name the catalogue folder with `--experiments DIR`{this_one})")
}

/// The file an entry named on the command line is read from: `name` itself
/// where it is a file, else the entry of `dir` whose file stem or id is `name`.
pub fn resolve(name: &str, dir: &Path) -> Result<PathBuf, Error> {
    let as_path = Path::new(name);
    if as_path.is_file() {
        return Ok(as_path.to_path_buf());
    }
    let by_stem = dir.join(format!("{name}.yaml"));
    if by_stem.is_file() {
        return Ok(by_stem);
    }
    let err = |msg: String| Error::Catalogue { file: name.to_string(), msg };
    if name.ends_with(".yaml") || name.contains('/') {
        return Err(err("no such file (fix: an entry's id, as `mbrl list` prints them, or the path of its YAML file)".into()));
    }
    let entries = Entry::load_dir(dir)?;
    match entries.iter().find(|e| e.id == name) {
        Some(e) => Ok(e.source.clone()),
        None => {
            let ids: Vec<&str> = entries.iter().map(|e| e.id.as_str()).collect();
            let known = crate::text::known_names(name, "entries", &ids);
            Err(err(format!("no entry of that id in {} {known} (fix: one of them, or the path of a YAML file)", dir.display())))
        }
    }
}
