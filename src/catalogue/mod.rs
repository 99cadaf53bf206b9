//! The declarative experiment catalogue: one YAML file per table or figure
//! of the paper, read into typed entries with errors that name the file and
//! the field; an entry and a budget resolve into a [`Plan`] of jobs.
//!
//! - `schema`: the serde types, and an entry's content (table, figure, learning, panels);
//! - `sweep`: the hyper-parameter grid and its combinations;
//! - `claims`: the paper's claims as the catalogue states them;
//! - `learning`: series, learning budgets and the learner's and planner's settings;
//! - `validate`: the checks serde cannot make;
//! - `needs`: what the entry uses, and which columns this build leaves out;
//! - `plan`: a budget resolved once, its jobs expanded.

mod claims;
mod learning;
mod needs;
mod plan;
mod schema;
mod sweep;
mod validate;

pub use claims::{Claim, ClaimKind};
pub use learning::{
    learner_config, planning_config, BcWeights, LearningBudget, LearningSeries, LearningSpec, ModelColumnSettings, ModelPretraining, PlannerOverrides, ProposalTransfer,
    SeriesSettings,
};
pub use needs::{column_needs, Capability, Status};
pub use plan::{Budget, Jobs, Plan};
pub use schema::{Column, ColumnBudget, Content, Entry, EntryFile, EntryKind, EvalBudget, FigureMetric, FigureSpec, Grid, PanelsOf, Param, Reported, ReportedMarker, Row};
pub use sweep::{cartesian, Sweep};

use std::path::{Path, PathBuf};

use crate::Error;

impl Entry {
    /// Reads and validates a catalogue file.
    pub fn load(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::Catalogue { file: path.display().to_string(), msg: e.to_string() })?;
        Self::parse(&text, path)
    }

    /// Reads an entry from `text`, as the file `path`; a `panels_of` entry
    /// also reads the entry it draws, from the same folder.
    pub fn parse(text: &str, path: &Path) -> Result<Self, Error> {
        let err = |msg: String| Error::Catalogue { file: path.display().to_string(), msg };
        let file: EntryFile = serde_yaml::from_str(text).map_err(|e| err(e.to_string()))?;
        let runs = match &file.panels_of {
            None => None,
            Some(panels) => {
                let other = path.with_file_name(format!("{}.yaml", panels.entry));
                let text = std::fs::read_to_string(&other)
                    .map_err(|e| err(format!("panels_of.entry: {}: {e} (fix: the id of a learning entry in the same folder)", other.display())))?;
                let other_file: EntryFile = serde_yaml::from_str(&text).map_err(|e| Error::Catalogue { file: other.display().to_string(), msg: e.to_string() })?;
                if other_file.panels_of.is_some() {
                    return Err(err(format!("panels_of.entry: `{}` draws another's runs itself (fix: name the learning entry that trains them)", panels.entry)));
                }
                Some(other_file.into_entry(&other, None).map_err(|msg| Error::Catalogue { file: other.display().to_string(), msg })?)
            }
        };
        file.into_entry(path, runs).map_err(err)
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
            if let Some(other) = entries[..i].iter().find(|o| o.id == e.id) {
                return Err(err(format!("entry id `{}` used by both {} and {}", e.id, other.source.display(), e.source.display())));
            }
        }
        Ok(entries)
    }

    /// An error about this entry's file.
    pub fn error(&self, msg: String) -> Error {
        Error::Catalogue { file: self.source.display().to_string(), msg }
    }
}
