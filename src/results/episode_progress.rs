//! An evaluation episode in progress: what a killed run needs to finish the
//! episode it was in without planning its first steps again, in
//! `<entry>/jobs/<job-id>.progress.json`. At the paper's settings one
//! episode is an hour or more of a core, longer than a cluster's time limit
//! or a preemption allows; the job's finished episodes are in its episode
//! file, and this file holds the one after them, cut short.
//!
//! It holds the actions taken (the simulator replays them, deterministic
//! from the episode's seed), the rewards they earned (the replay's check),
//! the agent's random stream's position and whatever the planner keeps
//! between plans. Nothing decides a cell or a claim from it: an episode
//! counts only once it is finished and in the episode file.

use serde::{Deserialize, Serialize};

use super::integrity::write_atomically;
use super::Store;
use crate::Error;

/// An episode cut short, at the end of its step `steps - 1`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeProgress {
    pub job_id: String,
    /// The episode's index in its job.
    pub episode: usize,
    /// The git revision of the build that took the steps (informative only:
    /// the replay decides whether a build may continue them).
    pub git_rev: String,
    /// The normalised actions taken, step after step (`steps × action_len`).
    pub actions: Vec<f64>,
    /// The reward of each step, which the replay must reproduce bit for bit.
    pub rewards: Vec<f64>,
    /// The agent's random stream's position (`ChaCha8Rng::get_word_pos`),
    /// as decimal text: JSON numbers do not hold 128 bits.
    pub rng_word_pos: String,
    /// What the planner keeps for its next plan (`Planner::carried`).
    pub planner: Vec<f64>,
    /// The numerical warnings raised so far.
    pub warnings: u64,
    /// Wall-clock seconds spent on the episode so far, over every sitting.
    pub wall_s: f64,
}

impl EpisodeProgress {
    pub fn steps(&self) -> usize {
        self.rewards.len()
    }
}

impl Store {
    /// The progress file of job `id`.
    pub fn progress_path(&self, id: &str) -> std::path::PathBuf {
        self.job_path(id).with_extension("progress.json")
    }

    /// Writes `progress` atomically over the job's previous one.
    pub fn save_progress(&self, progress: &EpisodeProgress) -> Result<(), Error> {
        let path = self.progress_path(&progress.job_id);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| Error::Results(format!("{}: {e}", dir.display())))?;
        }
        let text = serde_json::to_string(progress).map_err(|e| Error::Results(format!("{}: {e}", path.display())))?;
        write_atomically(&path, |f| std::io::Write::write_all(f, text.as_bytes()).map_err(|e| e.to_string()))
    }

    /// The job's episode in progress, if its file holds one for `episode`.
    /// A file that does not parse, or that belongs to another job or to an
    /// episode already stored, is removed: the episode then starts over. The
    /// note says which and why.
    pub fn take_progress(&self, id: &str, episode: usize) -> (Option<EpisodeProgress>, Option<String>) {
        let path = self.progress_path(id);
        let Ok(text) = std::fs::read_to_string(&path) else { return (None, None) };
        let why = match serde_json::from_str::<EpisodeProgress>(&text) {
            Ok(p) if p.job_id == id && p.episode == episode => return (Some(p), None),
            Ok(p) if p.job_id != id => format!("it belongs to job {}", p.job_id),
            Ok(p) => format!("it is episode {}'s, and the next episode to run is {episode}", p.episode),
            Err(e) => format!("it does not parse ({e})"),
        };
        self.remove_progress(id);
        (None, Some(format!("{}: removed, {why}", path.display())))
    }

    /// Removes the job's progress file, once its episode is stored.
    pub fn remove_progress(&self, id: &str) {
        let _ = std::fs::remove_file(self.progress_path(id));
    }
}
