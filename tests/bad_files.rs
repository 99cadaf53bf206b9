//! Bad files and a full disk: every file the store reads, truncated, with
//! flipped bytes or emptied, is either set aside (moved, never deleted) and
//! its job rerun, or refused with an error naming the file and the fix; a
//! write that fails leaves the previous file whole and no temporary file,
//! and its job is recorded as failed until a run with space completes it.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use mbrl_amortize::catalogue::Entry;
use mbrl_amortize::job::EvalSpec;
use mbrl_amortize::results::{run_record, RunEntry, RunRecord, Store};
use mbrl_amortize::runner::{self, train::checkpoint_dir, train::train, RunOptions};
use polars::prelude::*;

const ENTRY: &str = r#"
entry: bad
title: bad files
seed: 5
columns:
  - {id: fwd, label: Ant fwd, body: ant, task: walk_forward}
rows:
  - {id: gaussian, model: none, planner: none, proposal: gaussian}
sweep:
  horizon: [5]
  samples: [48]
  proposal_std: [0.3, 0.5, 1.0]
  temperature: [0.1]
budgets:
  tiny: {description: tiny, episodes: 2, episode_length: 10}
  one: {description: one episode, episodes: 1, episode_length: 10}
"#;

fn write_catalogue(dir: &Path) -> PathBuf {
    let path = dir.join("bad.yaml");
    std::fs::write(&path, ENTRY).unwrap();
    path
}

fn jobs(catalogue: &Path, budget: &str) -> Vec<EvalSpec> {
    let entry = Entry::parse(ENTRY, catalogue).unwrap();
    let plan = entry.plan(budget).unwrap();
    plan.jobs.evaluation().unwrap().to_vec()
}

/// `mbrl --results <results> run <catalogue> --budget <budget> --quiet`,
/// under a file-size limit of `blocks` 512-byte blocks where given: SIGXFSZ
/// ignored (it stays ignored across exec), so writes past the limit fail
/// with EFBIG as on a full disk instead of killing the process.
fn run_mbrl(results: &Path, catalogue: &Path, budget: &str, blocks: Option<u64>) -> Output {
    let bin = env!("CARGO_BIN_EXE_mbrl");
    let args = ["--results", results.to_str().unwrap(), "run", catalogue.to_str().unwrap(), "--budget", budget, "--quiet"];
    let mut cmd = match blocks {
        None => Command::new(bin),
        Some(n) => {
            let mut c = Command::new("sh");
            c.arg("-c").arg(format!("ulimit -f {n}; trap '' XFSZ; exec \"$0\" \"$@\"")).arg(bin);
            c
        }
    };
    cmd.args(args).output().unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The files beside `path` that hold it set aside (`<name>.corrupt-<time>`).
fn set_aside(path: &Path) -> Vec<PathBuf> {
    let name = path.file_name().unwrap().to_string_lossy().to_string();
    let Ok(dir) = std::fs::read_dir(path.parent().unwrap()) else {
        return vec![];
    };
    dir.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(&format!("{name}.corrupt-"))).collect()
}

/// Every `*.tmp` file or folder under `dir`.
fn temporaries(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.to_string_lossy().ends_with(".tmp") {
            out.push(p.clone());
        }
        if p.is_dir() {
            out.extend(temporaries(&p));
        }
    }
    out
}

/// Stored episodes without their wall-clock times, for comparing runs.
fn episodes(store: &Store, jobs: &[EvalSpec]) -> Vec<(String, usize, u64, u64)> {
    store.load_episodes(jobs).unwrap().into_iter().map(|r| (r.job_id, r.episode, r.seed, r.ret.to_bits())).collect()
}

fn csv_of(mut df: DataFrame) -> Vec<u8> {
    let mut out = vec![];
    CsvWriter::new(&mut out).finish(&mut df).unwrap();
    out
}

/// A copy of a Parquet file's bytes with one byte changed such that polars
/// still decodes it, to different numbers: what a checksum has to catch.
fn silent_flip(bytes: &[u8]) -> Vec<u8> {
    let read = |b: Vec<u8>| std::panic::catch_unwind(|| ParquetReader::new(std::io::Cursor::new(b)).finish().ok()).ok().flatten();
    let original = csv_of(read(bytes.to_vec()).unwrap());
    for pos in 4..bytes.len() - 8 {
        let mut b = bytes.to_vec();
        b[pos] ^= 0x01;
        if let Some(df) = read(b.clone()) {
            if csv_of(df) != original {
                return b;
            }
        }
    }
    panic!("no byte of the file flips silently");
}

fn flip_at(path: &Path, pos: usize) {
    let mut b = std::fs::read(path).unwrap();
    b[pos] ^= 0x01;
    std::fs::write(path, b).unwrap();
}

fn truncate_half(path: &Path) {
    let b = std::fs::read(path).unwrap();
    std::fs::write(path, &b[..b.len() / 2]).unwrap();
}

#[test]
fn damaged_job_files_are_set_aside_and_their_jobs_rerun() {
    let dir = common::tempdir().unwrap();
    let (catalogue, results) = (write_catalogue(dir.path()), dir.path().join("results"));
    assert!(run_mbrl(&results, &catalogue, "tiny", None).status.success());
    let (store, jobs) = (Store::new(&results, "bad"), jobs(&catalogue, "tiny"));
    assert_eq!(jobs.len(), 3);
    let before = episodes(&store, &jobs);
    let paths: Vec<PathBuf> = jobs.iter().map(|j| store.job_path(&j.id())).collect();
    // One fault per job: flipped bytes that still decode, cut in half, emptied.
    let bad = [silent_flip(&std::fs::read(&paths[0]).unwrap()), std::fs::read(&paths[1]).unwrap()[..1000].to_vec(), vec![]];
    for (path, bytes) in paths.iter().zip(&bad) {
        std::fs::write(path, bytes).unwrap();
    }
    // Reading them for a table is refused, naming the file and the fix.
    let err = store.load_episodes(&jobs).unwrap_err().to_string();
    assert!(err.contains(&paths[0].display().to_string()) && err.contains("fix:"), "{err}");

    let out = run_mbrl(&results, &catalogue, "tiny", None);
    assert!(out.status.success(), "{}", stderr(&out));
    for (path, bytes) in paths.iter().zip(&bad) {
        assert!(stderr(&out).contains(&format!("set aside {}", path.display())), "{}", stderr(&out));
        let aside = set_aside(path);
        assert_eq!(aside.len(), 1, "{} was not set aside", path.display());
        assert_eq!(&std::fs::read(&aside[0]).unwrap(), bytes, "the set-aside file is the bad one, unchanged");
    }
    assert_eq!(episodes(&store, &jobs), before, "the rerun jobs give the same episodes");
}

#[test]
fn a_job_file_written_before_checksums_still_counts() {
    let dir = common::tempdir().unwrap();
    let (catalogue, results) = (write_catalogue(dir.path()), dir.path().join("results"));
    assert!(run_mbrl(&results, &catalogue, "one", None).status.success());
    let (store, jobs) = (Store::new(&results, "bad"), jobs(&catalogue, "one"));
    let before = episodes(&store, &jobs);
    // The same table, as the writer before checksums wrote it: no key-value metadata.
    let path = store.job_path(&jobs[0].id());
    let mut df = ParquetReader::new(std::fs::File::open(&path).unwrap()).finish().unwrap();
    ParquetWriter::new(std::fs::File::create(&path).unwrap()).finish(&mut df).unwrap();
    assert_eq!(episodes(&store, &jobs), before);
    let out = run_mbrl(&results, &catalogue, "one", None);
    assert!(out.status.success() && !stderr(&out).contains("set aside"), "{}", stderr(&out));
    assert!(set_aside(&path).is_empty());
}

#[test]
fn a_damaged_combined_file_is_set_aside_and_written_anew() {
    let dir = common::tempdir().unwrap();
    let (catalogue, results) = (write_catalogue(dir.path()), dir.path().join("results"));
    assert!(run_mbrl(&results, &catalogue, "tiny", None).status.success());
    let combined = results.join("bad/episodes-tiny.parquet");
    let bad = silent_flip(&std::fs::read(&combined).unwrap());
    std::fs::write(&combined, &bad).unwrap();
    let out = run_mbrl(&results, &catalogue, "tiny", None);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains(&format!("set aside {}", combined.display())), "{}", stderr(&out));
    let aside = set_aside(&combined);
    assert_eq!(aside.len(), 1);
    assert_eq!(std::fs::read(&aside[0]).unwrap(), bad);
    let df = ParquetReader::new(std::fs::File::open(&combined).unwrap()).finish().unwrap();
    assert_eq!(df.height(), 3 * 2);
}

#[test]
fn a_damaged_curve_is_set_aside_and_written_anew() {
    let entry = Entry::parse(common::TINY_LEARNING, Path::new("tiny.yaml")).unwrap();
    let plan = entry.plan("tiny").unwrap();
    let job = plan.jobs.training().unwrap()[0].clone();
    let dir = common::tempdir().unwrap();
    let opts = RunOptions { results_root: dir.path().to_path_buf(), progress: false, shard: None };
    assert!(runner::run(&plan, &opts).unwrap().failures.is_empty());
    let store = Store::new(dir.path(), &job.entry);
    let curve = store.load_curve(&job).unwrap();
    let path = store.curve_path(&job.id());
    let bad = silent_flip(&std::fs::read(&path).unwrap());
    std::fs::write(&path, &bad).unwrap();
    let err = store.load_curve(&job).unwrap_err().to_string();
    assert!(err.contains(&path.display().to_string()) && err.contains("fix:"), "{err}");
    // The rerun finds the curve damaged, resumes from the whole checkpoint and writes the curve again.
    let summary = runner::run(&plan, &opts).unwrap();
    assert!(summary.failures.is_empty(), "{:?}", summary.failures);
    assert_eq!(set_aside(&path).len(), 1, "the damaged curve was not set aside");
    assert_eq!(common::without_wall(&store.load_curve(&job).unwrap()), common::without_wall(&curve));
}

#[test]
fn a_damaged_checkpoint_is_set_aside_and_the_run_starts_over() {
    let job = common::tiny_training_job(common::TINY_LEARNING, "tiny.yaml");
    let dir = common::tempdir().unwrap();
    let whole = train(&job, &Store::new(&dir.path().join("whole"), &job.entry), None).unwrap();
    for (case, damage) in [("tensors.safetensors", "flip"), ("state.json", "truncate")] {
        let store = Store::new(&dir.path().join(case), &job.entry);
        assert!(!train(&job, &store, Some(3)).unwrap().complete);
        let ckpt = checkpoint_dir(&store, &job);
        let file = ckpt.join(case);
        if damage == "flip" {
            // A byte of the tensors' data, past the header: it decodes, to other numbers.
            let b = std::fs::read(&file).unwrap();
            let header = 8 + u64::from_le_bytes(b[..8].try_into().unwrap()) as usize;
            flip_at(&file, header + (b.len() - header) / 2);
        } else {
            truncate_half(&file);
        }
        let resumed = train(&job, &store, None).unwrap();
        assert!(resumed.complete);
        let aside = set_aside(&ckpt);
        assert_eq!(aside.len(), 1, "{case}: the checkpoint was not set aside");
        assert!(aside[0].join(case).exists(), "the set-aside folder keeps the bad file");
        assert_eq!(common::without_wall(&resumed.curve), common::without_wall(&whole.curve), "{case}: the run did not start over");
    }
}

#[test]
fn damaged_pretrained_assets_stop_with_the_file_and_the_fix() {
    use mbrl_amortize::bodies::{ant::Ant, Body};
    use mbrl_amortize::models::learned::LearnedModel;
    use mbrl_amortize::proposals::network::NetworkProposal;
    use mbrl_amortize::tasks::TaskKind;
    let dir = common::tempdir().unwrap();
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/pretrained/ant_walk_forward");
    let copy = dir.path().join("ant_walk_forward");
    std::fs::create_dir_all(&copy).unwrap();
    for f in ["manifest.json", "model.json", "proposal.safetensors", "policy.safetensors", "model.safetensors"] {
        std::fs::copy(source.join(f), copy.join(f)).unwrap();
    }
    let body: std::sync::Arc<dyn Body> = std::sync::Arc::new(Ant::load().unwrap());
    let task = TaskKind::WalkForward.make(body.as_ref()).unwrap();
    let layout = mbrl_amortize::env::Env::new(body.clone(), task).layout().clone();
    let body = body.as_ref();
    assert!(NetworkProposal::pretrained(&copy, layout.len()).is_ok());
    assert!(LearnedModel::pretrained(&copy, body, &layout).is_ok());
    let check = |err: String, file: &str| {
        assert!(err.contains(&copy.join(file).display().to_string()), "{err}");
        assert!(err.contains("fix:") && err.contains("git checkout"), "{err}");
    };
    let restore = |f: &str| std::fs::copy(source.join(f), copy.join(f)).unwrap();
    // Weights: a flipped byte of a tensor, a cut-off file, an empty one.
    for (file, damage) in [("proposal.safetensors", 0), ("proposal.safetensors", 1), ("model.safetensors", 0), ("model.safetensors", 2)] {
        let path = copy.join(file);
        match damage {
            0 => flip_at(&path, std::fs::metadata(&path).unwrap().len() as usize / 2),
            1 => truncate_half(&path),
            _ => std::fs::write(&path, b"").unwrap(),
        }
        let err = if file == "model.safetensors" {
            LearnedModel::pretrained(&copy, body, &layout).err().map(|e| e.to_string())
        } else {
            NetworkProposal::pretrained(&copy, layout.len()).err().map(|e| e.to_string())
        };
        check(err.unwrap_or_else(|| panic!("{file} (damage {damage}) loaded")), file);
        restore(file);
    }
    // Manifests: cut off, emptied.
    truncate_half(&copy.join("manifest.json"));
    check(NetworkProposal::pretrained(&copy, layout.len()).err().unwrap().to_string(), "manifest.json");
    std::fs::write(copy.join("model.json"), b"").unwrap();
    check(LearnedModel::pretrained(&copy, body, &layout).err().unwrap().to_string(), "model.json");
}

#[test]
fn a_damaged_failure_note_still_counts_as_failed() {
    let dir = common::tempdir().unwrap();
    let catalogue = write_catalogue(dir.path());
    let (store, jobs) = (Store::new(dir.path(), "bad"), jobs(&catalogue, "tiny"));
    store.save_failure(&jobs[0], "the simulation diverged").unwrap();
    assert_eq!(store.failure(&jobs[0]).as_deref(), Some("the simulation diverged"));
    let note = dir.path().join("bad/failures").join(format!("{}.txt", jobs[0].id()));
    for bad in [&b""[..], &b"\xff\xfe job"[..], &std::fs::read(&note).unwrap()[..10]] {
        std::fs::write(&note, bad).unwrap();
        let failure = store.failure(&jobs[0]).expect("a damaged note is still a failure");
        assert!(failure.contains(&note.display().to_string()) && failure.contains("fix:"), "{failure}");
    }
}

#[test]
fn a_damaged_run_record_is_set_aside_and_started_anew() {
    let dir = common::tempdir().unwrap();
    let store = Store::new(dir.path(), "bad");
    let record = RunRecord { id: "0123".into(), entry: "bad".into(), budget: "tiny".into(), overrides: vec![], config: serde_yaml::Value::Null, runs: vec![] };
    let entry = RunEntry {
        started: run_record::now(),
        finished: run_record::now(),
        seconds: 1.0,
        outcome: "complete".into(),
        host: run_record::host(),
        threads: 1,
        gemm: None,
        command: vec!["mbrl".into()],
        overrides: Some(vec![]),
        build: run_record::Build::current(),
    };
    store.append_run(record.clone(), entry.clone()).unwrap();
    let path = dir.path().join("bad/runs/0123.yaml");
    truncate_half(&path);
    let bad = std::fs::read(&path).unwrap();
    let err = store.run_record("0123").unwrap_err().to_string();
    assert!(err.contains(&path.display().to_string()) && err.contains("fix:"), "{err}");
    store.append_run(record, entry).unwrap();
    let aside = set_aside(&path);
    assert_eq!(aside.len(), 1, "the damaged record was overwritten, not set aside");
    assert_eq!(std::fs::read(&aside[0]).unwrap(), bad);
    assert_eq!(store.run_record("0123").unwrap().unwrap().runs.len(), 1);
}

#[test]
fn a_damaged_live_file_names_itself_and_the_fix() {
    let job = common::tiny_training_job(common::TINY_LEARNING, "tiny.yaml");
    let dir = common::tempdir().unwrap();
    let store = Store::new(dir.path(), &job.entry);
    store.restart_live(&job, &[], "rev").unwrap();
    let path = store.live_path(&job.id());
    for bad in [&b""[..], &b"env_steps,actor_return\n1,2,3,4\n\xff\n"[..]] {
        std::fs::write(&path, bad).unwrap();
        let err = store.metric(&job, "actor_return").unwrap_err().to_string();
        assert!(err.contains(&path.display().to_string()) && err.contains("fix:"), "{err}");
    }
}

/// `limit` in 512-byte blocks, checked to lie above `above` bytes and below `below`.
fn blocks_between(above: u64, below: u64) -> u64 {
    let n = above / 512 + 1;
    assert!(n * 512 < below, "no limit lies between {above} and {below} bytes");
    n
}

fn size(path: &Path) -> u64 {
    std::fs::metadata(path).unwrap().len()
}

#[test]
fn a_full_disk_fails_the_job_and_a_run_with_space_completes_it() {
    let dir = common::tempdir().unwrap();
    let catalogue = write_catalogue(dir.path());
    let jobs = jobs(&catalogue, "one");
    // Sizes from a run with space: the limit lets the small files (run
    // records, failure notes, the CSV) through and stops the job's Parquet.
    let reference = dir.path().join("reference");
    assert!(run_mbrl(&reference, &catalogue, "one", None).status.success());
    let rstore = Store::new(&reference, "bad");
    let record = reference.join("bad/runs").join(format!("{}.yaml", jobs[0].id()));
    let job_file = rstore.job_path(&jobs[0].id());
    let small = size(&record).max(size(&job_file.with_extension("csv"))) + 1024;
    let limit = blocks_between(small, size(&job_file));

    let results = dir.path().join("results");
    let store = Store::new(&results, "bad");
    let out = run_mbrl(&results, &catalogue, "one", Some(limit));
    assert!(!out.status.success(), "the run succeeded on a full disk");
    let path = store.job_path(&jobs[0].id());
    assert!(stderr(&out).contains(&path.display().to_string()), "the error does not name {}: {}", path.display(), stderr(&out));
    assert!(!path.exists(), "a job file was written past the limit");
    assert_eq!(store.failures(&jobs).len(), jobs.len(), "every job is recorded as failed");
    assert!(store.load_episodes(&jobs).unwrap().is_empty(), "nothing counts as done");
    assert_eq!(temporaries(&results), Vec::<PathBuf>::new(), "temporary files left behind");

    assert!(run_mbrl(&results, &catalogue, "one", None).status.success());
    assert_eq!(episodes(&store, &jobs), episodes(&rstore, &jobs));
    assert!(store.failures(&jobs).is_empty());

    // Every job complete: only the combined file is written, and it cannot be.
    let combined = results.join("bad/episodes-one.parquet");
    let old = std::fs::read(&combined).unwrap();
    let csv = size(&combined.with_extension("csv"));
    let out = run_mbrl(&results, &catalogue, "one", Some(blocks_between(csv, old.len() as u64)));
    assert!(!out.status.success());
    assert!(stderr(&out).contains(&combined.display().to_string()), "{}", stderr(&out));
    assert_eq!(std::fs::read(&combined).unwrap(), old, "the previous combined file is whole");
    assert_eq!(temporaries(&results), Vec::<PathBuf>::new(), "temporary files left behind");
}

#[test]
fn stale_temporary_files_of_dead_writers_are_removed() {
    let dir = common::tempdir().unwrap();
    let (catalogue, results) = (write_catalogue(dir.path()), dir.path().join("results"));
    let folder = results.join("bad/jobs");
    std::fs::create_dir_all(&folder).unwrap();
    // A process that has exited: its id names no live process.
    let mut child = Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    let live = std::process::id();
    let old = std::time::SystemTime::now() - std::time::Duration::from_secs(24 * 3600);
    let make = |name: String, aged: bool| {
        let p = folder.join(name);
        let f = std::fs::File::create(&p).unwrap();
        if aged {
            f.set_modified(old).unwrap();
        }
        p
    };
    let stale = make(format!("x.parquet.{dead}-0.tmp"), true);
    let recent = make(format!("y.parquet.{dead}-0.tmp"), false);
    let running = make(format!("z.parquet.{live}-0.tmp"), true);
    assert!(run_mbrl(&results, &catalogue, "one", None).status.success());
    assert!(!stale.exists(), "an old temporary file of a dead writer was kept");
    assert!(recent.exists(), "a recent temporary file may be another host's write in progress");
    assert!(running.exists(), "a live writer's temporary file was removed");
}
