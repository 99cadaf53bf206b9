//! Override sets: the `--set` lists an entry's jobs were run with, read back
//! from their run records. Runs under one set are a run of their own, as
//! hydra's multirun folders are: every command that reads results lists the
//! sets stored for a budget, shows one when the same `--set` flags name it,
//! and writes what it makes of one under a name that carries the set.

use std::collections::BTreeMap;

use super::{io_err, RunRecord, Store};
use crate::Error;

/// One set of overrides, in a canonical order (sorted: `--set a --set b`
/// and `--set b --set a` read the same jobs), with the jobs stored under it.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct OverrideSet {
    /// Each `key=value`, as the run record holds it.
    pub overrides: Vec<String>,
    /// Jobs whose record names this set.
    pub jobs: usize,
}

/// The longest file-name part a set's name gets before it is cut and hashed.
const SLUG_MAX: usize = 64;

impl OverrideSet {
    /// The set of `overrides` (in any order).
    pub fn of<S: ToString>(overrides: &[S]) -> Self {
        let mut overrides: Vec<String> = overrides.iter().map(ToString::to_string).collect();
        overrides.sort();
        OverrideSet { overrides, jobs: 0 }
    }

    pub fn is_empty(&self) -> bool {
        self.overrides.is_empty()
    }

    /// The command-line flags that name it: `--set a=1 --set b=2`.
    pub fn flags(&self) -> String {
        self.overrides.iter().map(|o| format!("--set {}", shell_word(o))).collect::<Vec<_>>().join(" ")
    }

    /// A file-name-safe name (`episode_length=50,episodes=1`): letters,
    /// digits and `._=,-` kept, anything else `_`; a long one is cut and
    /// ends in a hash of the whole set, so two sets never share a name.
    pub fn slug(&self) -> String {
        let joined = self.overrides.join(",");
        let safe: String = joined.chars().map(|c| if c.is_ascii_alphanumeric() || "._=,-".contains(c) { c } else { '_' }).collect();
        let clean = safe == joined;
        if clean && safe.len() <= SLUG_MAX {
            return safe;
        }
        let hash = crate::files::sha256_hex(self.overrides.join("\n").as_bytes());
        let cut: String = safe.chars().take(SLUG_MAX - 9).collect();
        format!("{cut}-{}", &hash[..8])
    }

    /// `name`, or `name@<slug>` under a set: the file stem of a table, a
    /// figure or a claims page made under it, beside the plain one.
    pub fn file_stem(&self, name: &str) -> String {
        match self.is_empty() {
            true => name.to_string(),
            false => format!("{name}@{}", self.slug()),
        }
    }

    /// How many jobs it holds, in words: `1 job`, `3 jobs`.
    pub fn jobs_text(&self) -> String {
        format!("{} job{}", self.jobs, if self.jobs == 1 { "" } else { "s" })
    }

    /// A Markdown line naming the set, for the header of what is made under
    /// it; empty for no overrides.
    pub fn header_line(&self) -> String {
        match self.is_empty() {
            true => String::new(),
            false => format!("Overrides: `{}` (a run of its own: the jobs these overrides change have ids and results of their own).\n\n", self.flags()),
        }
    }
}

/// A word as a shell reads it back: quoted when it holds anything but
/// letters, digits and `._=,-/:`.
fn shell_word(s: &str) -> String {
    if s.chars().all(|c| c.is_ascii_alphanumeric() || "._=,-/:".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

impl Store {
    /// The override sets of `entry`'s jobs stored at `budget` (the plain
    /// run's, with no overrides, left out), by their flags: a job is one of
    /// each set it ran under. The listing is advice beside what a command
    /// shows, so a record that cannot be read is skipped with a warning
    /// naming it, never an error.
    pub fn override_sets(&self, entry: &str, budget: &str) -> Result<Vec<OverrideSet>, Error> {
        let dir = self.runs_dir();
        let files = match std::fs::read_dir(&dir) {
            Ok(files) => files,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(vec![]),
            Err(e) => return Err(io_err(&dir, e)),
        };
        let mut sets: BTreeMap<Vec<String>, usize> = BTreeMap::new();
        for file in files {
            let path = file.map_err(|e| io_err(&dir, e))?.path();
            let Some(id) = path.file_stem().and_then(|s| s.to_str()).filter(|_| path.extension().is_some_and(|x| x == "yaml")) else { continue };
            let record = match self.run_record(id) {
                Ok(Some(record)) if record.entry == entry && record.budget == budget => record,
                Ok(_) => continue,
                Err(e) => {
                    eprintln!("warning: override sets: skipped {e}");
                    continue;
                }
            };
            for set in sets_of(&record) {
                *sets.entry(set).or_default() += 1;
            }
        }
        Ok(sets.into_iter().map(|(overrides, jobs)| OverrideSet { overrides, jobs }).collect())
    }
}

/// The non-empty override sets a job ran under, each once: its runs' own,
/// or, in a record written before runs kept theirs, the record's.
fn sets_of(record: &RunRecord) -> Vec<Vec<String>> {
    let mut sets: Vec<Vec<String>> = record.runs.iter().filter_map(|r| r.overrides.as_ref()).map(|o| OverrideSet::of(o).overrides).collect();
    if sets.is_empty() {
        sets.push(OverrideSet::of(&record.overrides).overrides);
    }
    sets.sort();
    sets.dedup();
    sets.retain(|s| !s.is_empty());
    sets
}

/// The sets as Markdown: a line each with its jobs and the flags that show
/// it (`command` is how to show one: `mbrl status table1 --budget small`);
/// empty when there are none.
pub fn markdown(sets: &[OverrideSet], budget: &str, command: &str) -> String {
    if sets.is_empty() {
        return String::new();
    }
    let mut out = format!("Override sets stored at `{budget}` (each a run of its own; show one with `{command} <its flags>`):\n\n");
    for set in sets {
        out += &format!("- `{}`: {}\n", set.flags(), set.jobs_text());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_set_reads_the_same_in_any_order_and_names_its_files() {
        let a = OverrideSet::of(&["episodes=1", "episode_length=50"]);
        let b = OverrideSet::of(&["episode_length=50", "episodes=1"]);
        assert_eq!(a, b);
        assert_eq!(a.slug(), "episode_length=50,episodes=1");
        assert_eq!(a.file_stem("table1"), "table1@episode_length=50,episodes=1");
        assert_eq!(OverrideSet::of::<&str>(&[]).file_stem("table1"), "table1");
        assert_eq!(a.flags(), "--set episode_length=50 --set episodes=1");
    }

    #[test]
    fn an_awkward_or_long_set_gets_a_safe_distinct_name() {
        let list = OverrideSet::of(&["sweep.temperature=[0.1, 1]"]);
        assert!(list.slug().chars().all(|c| c.is_ascii_alphanumeric() || "._=,-".contains(c)), "{}", list.slug());
        assert_eq!(list.flags(), "--set 'sweep.temperature=[0.1, 1]'");
        let other = OverrideSet::of(&["sweep.temperature=[0.1_ 1]"]);
        assert_ne!(list.slug(), other.slug(), "two sets that differ only in a replaced character share a name");
        let long: Vec<String> = (0..20).map(|i| format!("per_column.ant_gttp.episode_length={i}")).collect();
        let long = OverrideSet::of(&long);
        assert!(long.slug().len() <= SLUG_MAX, "{}", long.slug());
    }
}
