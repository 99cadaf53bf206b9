//! The catalogue fuzz test's pieces: a copy of the committed catalogue to
//! load mutated files from, the mutations, and what a loaded entry's jobs
//! must satisfy.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use proptest::sample::Index;
use serde_yaml::Value;

use mbrl_amortize::catalogue::{Entry, Jobs, Override};
use mbrl_amortize::job::SettingValue;

mod mutate;

pub use mutate::{mutate, Mutation, SPECIAL_NUMBERS, TOKENS};

/// The name every added key has, so an error can be checked for it.
pub const UNKNOWN: &str = "zz_unknown";

/// At most this many jobs in one budget, each episode at most this many
/// steps and at most this many episodes: the limits the catalogue documents.
const MAX_JOBS: usize = 100_000;
const MAX_COUNT: usize = 100_000;
const MAX_ENV_STEPS: u64 = 10_000_000_000;
/// Reading and planning one entry takes milliseconds; this is a hang.
const SLOW: Duration = Duration::from_secs(5);

/// The committed `experiments/*.yaml`, copied into a folder of the test's
/// own so that a mutated file can be written where its siblings are (a
/// `panels_of` entry reads the entry it draws from the same folder).
pub struct Catalogue {
    dir: PathBuf,
    files: Vec<(String, String, Value)>,
}

/// What reading an input gave: an entry whose every budget planned, or an error.
pub enum Outcome {
    Loaded,
    Refused(String),
}

/// Puts a file's committed text back when a case ends, also by a panic.
struct Restore<'a>(&'a Path, &'a str);

impl Drop for Restore<'_> {
    fn drop(&mut self) {
        std::fs::write(self.0, self.1).expect("restoring a catalogue file");
    }
}

impl Catalogue {
    pub fn copy(name: &str) -> Self {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments");
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join("catalogue_fuzz")
            .join(name)
            .join("experiments");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut files = vec![];
        for e in std::fs::read_dir(&src).unwrap() {
            let path = e.unwrap().path();
            if path.extension().is_some_and(|x| x == "yaml") {
                let text = std::fs::read_to_string(&path).unwrap();
                let doc: Value = serde_yaml::from_str(&text).unwrap();
                let name = path.file_name().unwrap().to_string_lossy().to_string();
                std::fs::write(dir.join(&name), &text).unwrap();
                files.push((name, text, doc));
            }
        }
        files.sort_by(|a, b| a.0.cmp(&b.0));
        assert!(
            files.len() >= 10,
            "the committed catalogue: {} files",
            files.len()
        );
        Catalogue { dir, files }
    }

    pub fn pick(&self, i: Index) -> (&str, &Value) {
        let (name, _, doc) = &self.files[i.index(self.files.len())];
        (name, doc)
    }

    pub fn text(&self, name: &str) -> &str {
        &self
            .files
            .iter()
            .find(|f| f.0 == name)
            .expect("a committed file")
            .1
    }

    /// The document of entry `id` (for a `panels_of` entry's runs).
    pub fn doc(&self, id: &str) -> Option<&Value> {
        self.files
            .iter()
            .find(|f| f.0 == format!("{id}.yaml"))
            .map(|f| &f.2)
    }

    /// Writes `bytes` as the file `name`, reads it as `mbrl` does, and plans
    /// every budget of the entry it gives. An `Err` is a failed property.
    pub fn load(
        &self,
        name: &str,
        bytes: &[u8],
        budgets: &[String],
        overrides: &[Override],
    ) -> Result<Outcome, String> {
        let path = self.dir.join(name);
        let _restore = Restore(&path, self.text(name));
        std::fs::write(&path, bytes).unwrap();
        // A `panels_of` entry's overrides are read into the entry it draws,
        // whose file an error about them names.
        let drawn = self
            .doc(name.trim_end_matches(".yaml"))
            .and_then(|d| d.get("panels_of")?.get("entry")?.as_str());
        let files: Vec<String> = [
            Some(path.clone()),
            drawn.map(|id| self.dir.join(format!("{id}.yaml"))),
        ]
        .into_iter()
        .flatten()
        .map(|p| p.display().to_string())
        .collect();
        let start = Instant::now();
        let outcome = match Entry::load_with(&path, budgets, overrides) {
            Err(e) => Outcome::Refused(e.to_string()),
            Ok(entry) => plan_all(&entry)?,
        };
        if start.elapsed() > SLOW {
            return Err(format!(
                "reading and planning took {:.1} s",
                start.elapsed().as_secs_f64()
            ));
        }
        match outcome {
            Outcome::Refused(msg) if !files.iter().any(|f| msg.contains(f.as_str())) => Err(
                format!("the error does not name the file {}: {msg}", files[0]),
            ),
            o => Ok(o),
        }
    }
}

/// Plans every budget; the first refusal is the outcome.
fn plan_all(entry: &Entry) -> Result<Outcome, String> {
    for budget in entry.budget_names() {
        match entry.plan(budget) {
            Ok(plan) => check_jobs(&plan.jobs)
                .map_err(|e| format!("budget `{budget}` was accepted with {e}"))?,
            Err(e) => return Ok(Outcome::Refused(e.to_string())),
        }
    }
    Ok(Outcome::Loaded)
}

/// What every job of an accepted budget must be: few enough to hold, of
/// bounded length, with finite positive settings.
fn check_jobs(jobs: &Jobs) -> Result<(), String> {
    if jobs.len() > MAX_JOBS {
        return Err(format!("{} jobs", jobs.len()));
    }
    let positive = |what: &str, v: f64| {
        if v > 0.0 && v.is_finite() {
            Ok(())
        } else {
            Err(format!("{what} {v}"))
        }
    };
    let count = |what: &str, v: usize| {
        if (1..=MAX_COUNT).contains(&v) {
            Ok(())
        } else {
            Err(format!("{what} {v}"))
        }
    };
    for j in jobs.evaluation().into_iter().flatten() {
        count("episodes", j.episodes)?;
        count("episode_length", j.episode_length)?;
        positive("proposal_std", j.params.proposal_std)?;
        for (key, value) in j.params.settings.entries() {
            match value {
                Some(SettingValue::Number(v)) => positive(key.name, v)?,
                Some(SettingValue::Count(n)) => count(key.name, n)?,
                Some(SettingValue::Flag(_)) | None => {}
            }
        }
    }
    for j in jobs.training().into_iter().flatten() {
        if !(1..=MAX_ENV_STEPS).contains(&j.length.env_steps) {
            return Err(format!("env_steps {}", j.length.env_steps));
        }
        count("episode_length", j.length.episode_length)?;
        count("actors", j.length.actors)?;
        if !(j.learner.bc_weight.is_finite()
            && j.learner.mpo_weight.is_finite()
            && (0.0..=1.0).contains(&j.p_plan))
        {
            return Err(format!(
                "weights α {}, β {}, p_plan {}",
                j.learner.mpo_weight, j.learner.bc_weight, j.p_plan
            ));
        }
        if let Some(p) = &j.planning {
            count("planner.samples", p.samples)?;
            count("planner.horizon", p.horizon)?;
            positive("planner.temperature", p.temperature)?;
        }
    }
    Ok(())
}

/// Bad values of a `--set`: NaN, infinities, negatives, zero, huge, wrong types.
pub const OVERRIDE_VALUES: &[&str] = &[
    ".nan",
    ".inf",
    "-.inf",
    "-1",
    "0",
    "1e300",
    "1e18",
    "1000000000000000000",
    "18446744073709551615",
    "-9223372036854775808",
    "many",
    "true",
    "[1, 2]",
    "{a: 1}",
    "[.nan]",
    "[0]",
    "[]",
    "[-5]",
    "[1e300]",
    "[18446744073709551615]",
    "cuda",
    "0.5",
    "[100000000, 100000000]",
    "[1000000000000]",
];

/// The document whose budgets a `--set` on `doc` changes: its own, or the
/// entry a `panels_of` entry draws.
fn budget_doc<'a>(cat: &'a Catalogue, doc: &'a Value) -> &'a Value {
    match doc
        .get("panels_of")
        .and_then(|p| p.get("entry"))
        .and_then(Value::as_str)
    {
        Some(id) => cat.doc(id).unwrap_or(doc),
        None => doc,
    }
}

fn ids(v: Option<&Value>) -> Vec<String> {
    v.and_then(Value::as_sequence)
        .into_iter()
        .flatten()
        .filter_map(|x| x.get("id").and_then(Value::as_str).map(str::to_string))
        .collect()
}

pub fn budget_names(cat: &Catalogue, doc: &Value) -> Vec<String> {
    let doc = budget_doc(cat, doc);
    let budgets = doc
        .get("learning")
        .and_then(|l| l.get("budgets"))
        .or_else(|| doc.get("budgets"));
    budgets
        .and_then(Value::as_mapping)
        .into_iter()
        .flatten()
        .filter_map(|(k, _)| k.as_str().map(str::to_string))
        .collect()
}

/// The keys a `--set` can name in `doc`'s budgets and series, and one unknown.
pub fn override_keys(cat: &Catalogue, doc: &Value) -> Vec<String> {
    let doc = budget_doc(cat, doc);
    let columns = ids(doc.get("columns"));
    let mut keys: Vec<String> = vec![
        UNKNOWN.into(),
        "description".into(),
        "episode_length".into(),
        "columns".into(),
    ];
    let per = |prefix: &str, under: &[String], key: &str| {
        under
            .iter()
            .map(|c| format!("{prefix}.{c}{key}"))
            .collect::<Vec<_>>()
    };
    if let Some(learning) = doc.get("learning") {
        let fields = [
            "seeds",
            "env_steps",
            "eval_every",
            "eval_episodes",
            "checkpoint_every",
            "checkpoint_replay",
            "actors",
            "device",
            "series",
            "bc_weight",
        ];
        keys.extend(fields.map(String::from));
        let nested = [
            "learner.batch",
            "learner.sequence",
            "learner.replay_capacity",
            "learner.policy_lr",
            "learner.policy_hidden",
            "learner.actor_steps_per_learner_step",
        ];
        keys.extend(nested.map(String::from));
        keys.extend(
            [
                "planner.samples",
                "planner.horizon",
                "planner.temperature",
                "learned_model.batch",
                "learned_model.hidden",
                "learned_model.ensemble",
            ]
            .map(String::from),
        );
        keys.extend(
            [
                "model.episodes",
                "model.held_out",
                "model.steps",
                "model.action_noise",
            ]
            .map(String::from),
        );
        keys.extend(per("env_steps_per_column", &columns, ""));
        keys.extend(per("episode_length_per_column", &columns, ""));
        keys.extend(per("anneal_steps", &columns, ""));
        for key in [
            ".p_plan",
            ".alpha",
            ".beta",
            ".ensemble",
            ".samples",
            ".temperature",
        ] {
            keys.extend(per("series", &ids(learning.get("series")), key));
        }
    } else {
        keys.extend(evaluation_keys(doc, &columns, per));
    }
    keys
}

/// A table's or figure's budget keys: its sweep, per row and per column.
fn evaluation_keys(
    doc: &Value,
    columns: &[String],
    per: impl Fn(&str, &[String], &str) -> Vec<String>,
) -> Vec<String> {
    let mut keys = vec![];
    keys.push("episodes".into());
    for key in [
        "horizon",
        "samples",
        "proposal_std",
        "temperature",
        "elite_fraction",
        "iterations",
        "init_std",
        "warm_start",
        "fall_termination",
    ] {
        keys.push(format!("sweep.{key}"));
        keys.extend(per("per_row", &ids(doc.get("rows")), &format!(".{key}")));
    }
    keys.extend(per("per_column", columns, ".episode_length"));
    keys.extend(per("per_column", columns, ".sweep.samples"));
    keys
}

/// What a panic said, for the survey.
pub fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    let text = p
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
    format!("panicked: {}", text.unwrap_or_default())
}
