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
    /// The clip's file name and the SHA-256 of its bytes, set when the
    /// record is saved: a record beside another clip (a GIF's beside an
    /// MP4 of the same name, or a clip rendered again without its record)
    /// does not read as this clip's.
    #[serde(default)]
    pub clip: String,
    #[serde(default)]
    pub sha256: String,
}

impl ClipRecord {
    /// The record's file beside `clip`.
    pub fn path_beside(clip: &Path) -> PathBuf {
        clip.with_extension("json")
    }

    /// Saves the record beside `clip` (already written), naming it and its hash.
    pub fn save_beside(&mut self, clip: &Path) -> Result<PathBuf, Error> {
        (self.clip, self.sha256) = identity(clip)?;
        let path = Self::path_beside(clip);
        let text = serde_json::to_string_pretty(self).map_err(|e| io_err(&path, e))?;
        super::integrity::write_atomically(&path, |file| std::io::Write::write_all(file, text.as_bytes()).map_err(|e| e.to_string()))?;
        Ok(path)
    }

    /// Removes the record beside `clip`, before the clip is written again:
    /// a render that stops between the two writes leaves no stale record.
    pub fn remove_beside(clip: &Path) -> Result<(), Error> {
        let path = Self::path_beside(clip);
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io_err(&path, e)),
            _ => Ok(()),
        }
    }

    /// The record beside `clip`, if there is one; one that cannot be read,
    /// or that names another file or other bytes, is an error naming it.
    pub fn load_beside(clip: &Path) -> Result<Option<Self>, Error> {
        let path = Self::path_beside(clip);
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io_err(&path, e)),
        };
        let fix = "fix: render the clip again, which writes its record anew";
        let record: Self = serde_json::from_str(&text).map_err(|e| io_err(&path, format!("{e} ({fix})")))?;
        if (record.clip.clone(), record.sha256.clone()) != identity(clip)? {
            return Err(io_err(&path, format!("describes {} with other bytes, not this clip ({fix})", if record.clip.is_empty() { "an unnamed clip" } else { &record.clip })));
        }
        Ok(Some(record))
    }
}

/// A clip's file name and the SHA-256 of its bytes.
fn identity(clip: &Path) -> Result<(String, String), Error> {
    let sha256 = crate::files::file_sha256(clip).map_err(|e| io_err(clip, e))?;
    let name = clip.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    Ok((name, sha256))
}
