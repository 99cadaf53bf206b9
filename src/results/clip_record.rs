//! A clip's record: beside each clip `mbrl render` writes (`x.gif`),
//! `x.json` says what it shows (entry, budget, overrides, agent, column,
//! episode) and what the agent earned over the clip's own steps, so the
//! report page captions it exactly, not from its file name.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::io_err;
use crate::Error;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClipRecord {
    pub entry: String,
    pub budget: String,
    /// The `--set key=value` the plan was read with.
    #[serde(default)]
    pub overrides: Vec<String>,
    /// The row, or `<series> seed <k>` for a learning entry's checkpoint.
    pub agent: String,
    /// The agent's label as the overlay writes it.
    pub agent_label: String,
    pub column: String,
    pub task_label: String,
    pub episode: usize,
    /// Control steps the clip shows, and the return over them.
    pub steps: usize,
    #[serde(rename = "return")]
    pub ret: f64,
    pub git_rev: String,
}

impl ClipRecord {
    /// The record's file beside `clip`.
    pub fn path_beside(clip: &Path) -> PathBuf {
        clip.with_extension("json")
    }

    pub fn save_beside(&self, clip: &Path) -> Result<PathBuf, Error> {
        let path = Self::path_beside(clip);
        let text = serde_json::to_string_pretty(self).map_err(|e| io_err(&path, e))?;
        super::integrity::write_atomically(&path, |file| std::io::Write::write_all(file, text.as_bytes()).map_err(|e| e.to_string()))?;
        Ok(path)
    }

    /// The record beside `clip`, if there is one; one that cannot be read is
    /// an error naming the file.
    pub fn load_beside(clip: &Path) -> Result<Option<Self>, Error> {
        let path = Self::path_beside(clip);
        match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text).map(Some).map_err(|e| io_err(&path, format!("{e} (fix: render the clip again, which writes it anew)"))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(io_err(&path, e)),
        }
    }
}
