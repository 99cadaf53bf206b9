//! `mbrl`: run catalogue entries, render their tables, check the paper's claims.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use mbrl_amortize::bodies::BodyKind;
use mbrl_amortize::catalogue::{Entry, EntryKind, Status};
use mbrl_amortize::report::{self, Verdict};
use mbrl_amortize::results::{EpisodeRecord, Store};
use mbrl_amortize::runner::{self, RunOptions};
use mbrl_amortize::tasks::poses::{self, PoseSet};

#[derive(Parser)]
#[command(name = "mbrl", version, about = "Reproduce Byravan et al. (ICLR 2022): run, tabulate, check")]
struct Cli {
    /// Folder holding results (one sub-folder per catalogue entry).
    #[arg(long, global = true, default_value = "results")]
    results: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run every unfinished job of a catalogue entry at a budget.
    Run {
        catalogue: PathBuf,
        #[arg(long, default_value = "small")]
        budget: String,
        /// Hide progress bars.
        #[arg(long)]
        quiet: bool,
        /// Run only shard I of N (0-based) of the budget's jobs: those whose
        /// position in the expansion is I modulo N.
        #[arg(long)]
        shard: Option<runner::Shard>,
    },
    /// How far a budget's jobs are: done, started, failed, left per row and column.
    Status {
        catalogue: PathBuf,
        #[arg(long, default_value = "small")]
        budget: String,
    },
    /// Write a SLURM job array for a budget (one task per shard, then a
    /// dependent job that renders and checks); `--submit` submits it.
    Slurm {
        catalogue: PathBuf,
        #[arg(long, default_value = "small")]
        budget: String,
        /// Array tasks (shards).
        #[arg(long)]
        shards: usize,
        #[arg(long)]
        partition: Option<String>,
        /// Wall time per task (`HH:MM:SS`).
        #[arg(long)]
        time: Option<String>,
        /// CPUs per task (each task runs that many threads).
        #[arg(long, default_value_t = 1)]
        cpus_per_task: usize,
        /// Memory per task (`4G`).
        #[arg(long)]
        mem: Option<String>,
        /// Submit with sbatch and print the job ids.
        #[arg(long)]
        submit: bool,
    },
    /// Train a learning entry's agents (resuming), then export each column's
    /// pre-trained proposal and policy with a manifest.
    Pretrain {
        #[arg(default_value = "experiments/pretrain.yaml")]
        catalogue: PathBuf,
        #[arg(long, default_value = "pretrain")]
        budget: String,
        #[arg(long, default_value = "assets/pretrained")]
        out: PathBuf,
        /// Evaluation episodes recorded in each manifest.
        #[arg(long, default_value_t = 10)]
        eval_episodes: usize,
        /// Only the learned models, from the policies already exported in `out`.
        #[arg(long)]
        models_only: bool,
    },
    /// Render the entry's table (Markdown and LaTeX) from stored results.
    Table {
        catalogue: PathBuf,
        #[arg(long, default_value = "small")]
        budget: String,
    },
    /// Render a figure entry (PNG, SVG and its numbers as Markdown) into `figures/`.
    Figure {
        catalogue: PathBuf,
        #[arg(long, default_value = "small")]
        budget: String,
        #[arg(long, default_value = "figures")]
        out: PathBuf,
    },
    /// Draw the learned models' open-loop error against horizon (`make pretrain`'s evaluation) into `figures/model_error.*`.
    ModelError {
        #[arg(long, default_value = "pretrain")]
        entry: String,
        #[arg(long, default_value = "figures")]
        out: PathBuf,
    },
    /// Check the claims of an entry, or of every entry of a folder (also
    /// writing `results/claims.md`); exits non-zero when one fails.
    Check {
        catalogue: PathBuf,
        /// A budget, or a comma-separated list: each claim is reported at the
        /// first of them that decides it.
        #[arg(long, default_value = "small")]
        budget: String,
    },
    /// List every catalogue entry with its status (runnable now, or what it needs).
    List {
        #[arg(default_value = "experiments")]
        dir: PathBuf,
    },
    /// Regenerate a body's reference poses for go-to-target-pose (assets/poses/<body>.csv).
    Poses {
        #[arg(long)]
        body: BodyKind,
        #[arg(long, default_value_t = 200)]
        count: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output file (default: the asset path the task loads).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Measure speed: raw mj_step, SMC and CEM throughput, actions per second;
    /// learner steps per second and a training run's env steps per second.
    Bench {
        /// CSV output.
        #[arg(long, default_value = "results/bench.csv")]
        out: PathBuf,
        /// Very short measurements (a smoke test, not numbers to report).
        #[arg(long)]
        quick: bool,
        /// Only the learner's measurements.
        #[arg(long)]
        learner_only: bool,
        /// Only the learned-model planner's measurements.
        #[arg(long)]
        learned_model_only: bool,
        /// A Python with `mujoco` installed: measure `mujoco.rollout` beside
        /// the planners (`make bench` makes one in .cache/bench-venv).
        #[arg(long)]
        rollout_python: Option<PathBuf>,
        /// Only the planners' measurements (raw stepping, SMC, CEM, mujoco.rollout).
        #[arg(long)]
        planners_only: bool,
        /// Only this body's planner measurements.
        #[arg(long)]
        body: Option<mbrl_amortize::bodies::BodyKind>,
    },
    /// List the jobs a budget expands to, and what is not runnable yet.
    Jobs {
        catalogue: PathBuf,
        #[arg(long, default_value = "small")]
        budget: String,
    },
}

fn main() -> ExitCode {
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// Refuses an entry that cannot run yet, saying what it needs.
fn ensure_runnable(entry: &Entry) -> Result<()> {
    if let Status::Needs(needs) = entry.status() {
        anyhow::bail!("{} is not runnable yet: it needs {}", entry.entry, needs.join(", "));
    }
    Ok(())
}

/// The stored episodes of every job `budget` expands to.
fn load_episodes(entry: &Entry, budget: &str, results_root: &std::path::Path) -> Result<Vec<EpisodeRecord>> {
    Ok(Store::new(results_root, &entry.entry).load_episodes(&entry.expand(budget)?)?)
}

fn real_main() -> Result<ExitCode> {
    let cli = Cli::parse();
    // candle's element-wise ops otherwise spin a thread pool of their own
    // beside rayon's; one thread each keeps a training job on one core.
    if std::env::var_os("CANDLE_NUM_THREADS").is_none() {
        std::env::set_var("CANDLE_NUM_THREADS", "1");
    }
    let threads = cli.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    rayon::ThreadPoolBuilder::new().num_threads(threads).build_global().context("setting up the thread pool")?;
    // candle sizes its matrix products' parallelism by RAYON_NUM_THREADS; the
    // pool above is already built, so this only keeps each training job's
    // products on its own thread: split across a pool whose other thread is
    // busy with another job, they ran at under half the speed.
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    match cli.command {
        Command::Run { catalogue, budget, quiet, shard } if Entry::load(&catalogue)?.kind == EntryKind::Learning => {
            let entry = Entry::load(&catalogue)?;
            let opts = RunOptions { results_root: cli.results.clone(), progress: !quiet, shard };
            let start = std::time::Instant::now();
            let summary = runner::train::run_training(&entry, &budget, &opts)?;
            eprintln!(
                "{}: {} training jobs ({} already complete) in {:.1} s, curves in {}",
                entry.entry,
                summary.jobs,
                summary.skipped,
                start.elapsed().as_secs_f64(),
                cli.results.join(entry.store_name()).join("curves").display()
            );
            if !summary.failures.is_empty() {
                for (job, err) in &summary.failures {
                    eprintln!("failed: {job}: {err}");
                }
                return Ok(ExitCode::from(1));
            }
        }
        Command::Pretrain { catalogue, budget, out, eval_episodes, models_only } => {
            let entry = Entry::load(&catalogue)?;
            let opts = RunOptions { results_root: cli.results.clone(), progress: true, shard: None };
            if !models_only {
                runner::pretrain::pretrain(&entry, &budget, &opts, &out, eval_episodes)?;
            }
            runner::pretrain_model::pretrain_models(&entry, &budget, &out, &cli.results)?;
        }
        Command::Status { catalogue, budget } => {
            let entry = Entry::load(&catalogue)?;
            ensure_runnable(&entry)?;
            let cells = report::status::progress(&entry, &budget, &cli.results)?;
            println!("{}", report::status::markdown(&entry, &budget, &cells));
        }
        Command::Slurm { catalogue, budget, shards, partition, time, cpus_per_task, mem, submit } => {
            let entry = Entry::load(&catalogue)?;
            ensure_runnable(&entry)?;
            // Refuse an unknown budget now, not in every array task.
            if entry.kind == EntryKind::Learning {
                entry.expand_training(&budget)?;
            } else {
                entry.expand(&budget)?;
            }
            let opts = runner::slurm::SlurmOptions { shards, partition, time, cpus_per_task, mem };
            let cwd = std::env::current_dir()?;
            let abs = |p: &std::path::Path| if p.is_absolute() { p.to_path_buf() } else { cwd.join(p) };
            let binary = std::env::current_exe().context("locating the mbrl binary")?;
            let scripts = runner::slurm::write_scripts(&abs(&catalogue), &entry, &budget, &opts, &abs(&cli.results), &binary, &cwd)?;
            println!("wrote {} and {} (logs in {})", scripts.array.display(), scripts.finish.display(), scripts.logs.display());
            if submit {
                let (array, finish) = runner::slurm::submit(&scripts)?;
                println!("submitted array job {array} ({shards} tasks) and job {finish} after it");
            }
        }
        Command::Run { catalogue, budget, quiet, shard } => {
            let entry = Entry::load(&catalogue)?;
            let opts = RunOptions { results_root: cli.results.clone(), progress: !quiet, shard };
            let start = std::time::Instant::now();
            let summary = runner::run(&entry, &budget, &opts)?;
            eprintln!(
                "{}: {} jobs ({} already complete), {} episodes run in {:.1} s, results in {}",
                entry.entry,
                summary.jobs,
                summary.skipped,
                summary.episodes_run,
                start.elapsed().as_secs_f64(),
                cli.results.join(&entry.entry).display()
            );
            if !summary.failures.is_empty() {
                for (job, err) in &summary.failures {
                    eprintln!("failed: {job}: {err}");
                }
                return Ok(ExitCode::from(1));
            }
        }
        Command::Table { catalogue, budget } => {
            let entry = Entry::load(&catalogue)?;
            ensure_runnable(&entry)?;
            entry.budget(&budget)?;
            let (store, jobs) = (Store::new(&cli.results, &entry.entry), entry.expand(&budget)?);
            let (records, failures) = (store.load_episodes(&jobs)?, store.failures(&jobs));
            let dir = cli.results.join(&entry.entry);
            std::fs::create_dir_all(&dir)?;
            let md = report::markdown_table(&entry, &budget, &records, &failures);
            std::fs::write(dir.join(format!("{}.md", entry.entry)), &md)?;
            let tex = report::latex_table(&entry, &budget, &records, &failures);
            std::fs::write(dir.join(format!("{}.tex", entry.entry)), tex)?;
            println!("{md}");
            eprintln!("wrote {}", dir.join(format!("{}.md", entry.entry)).display());
        }
        Command::Figure { catalogue, budget, out } if Entry::load(&catalogue)?.kind == EntryKind::Learning => {
            let entry = Entry::load(&catalogue)?;
            let md = report::render_learning_curves(&entry, &budget, &Store::new(&cli.results, entry.store_name()), &out)?;
            println!("{md}");
            eprintln!("wrote {}/{}.png, .svg and .md", out.display(), entry.entry);
        }
        Command::ModelError { entry, out } => {
            let md = report::model_error::render_model_error(&Store::new(&cli.results, &entry), &out)?;
            println!("{md}");
            eprintln!("wrote {}/model_error.png, .svg and .md", out.display());
        }
        Command::Figure { catalogue, budget, out } => {
            let entry = Entry::load(&catalogue)?;
            ensure_runnable(&entry)?;
            entry.budget(&budget)?;
            let records = load_episodes(&entry, &budget, &cli.results)?;
            let md = report::render_figure(&entry, &budget, &records, &out)?;
            println!("{md}");
            eprintln!("wrote {}/{}.png, .svg and .md", out.display(), entry.entry);
        }
        Command::Check { catalogue, budget } => {
            // A folder checks every entry in it and writes the combined report too.
            // `--budget a,b,c`: each claim at the first of them that decides it.
            let budgets: Vec<String> = budget.split(',').map(|b| b.trim().to_string()).filter(|b| !b.is_empty()).collect();
            let entries = if catalogue.is_dir() { Entry::load_dir(&catalogue)? } else { vec![Entry::load(&catalogue)?] };
            let mut all = String::new();
            let mut failed = false;
            let mut checked = vec![];
            for entry in &entries {
                let has = |b: &str| match &entry.learning {
                    Some(l) => l.budgets.contains_key(b),
                    None => entry.budgets.contains_key(b),
                };
                // The first budget always (its verdicts stand where none decides); the others where the entry has them.
                let tried: Vec<&String> = budgets.iter().enumerate().filter(|(i, b)| *i == 0 || has(b)).map(|(_, b)| b).collect();
                let mut per_budget = vec![];
                for b in &tried {
                    let results = if entry.learning.is_some() {
                        let runs = if has(b) && entry.status().runnable() {
                            let store = Store::new(&cli.results, entry.store_name());
                            let jobs = entry.expand_training(b)?;
                            jobs.into_iter().map(|j| Ok((j.clone(), store.load_curve(&j)?))).collect::<Result<Vec<_>>>()?
                        } else {
                            vec![]
                        };
                        report::check_learning_claims(entry, b, &runs)
                    } else if has(b) && entry.status().runnable() {
                        let records = load_episodes(entry, b, &cli.results)?;
                        report::check_claims(entry, b, &records)
                    } else {
                        report::check_claims(entry, b, &[])
                    };
                    per_budget.push(((*b).clone(), results));
                }
                let chosen: Vec<(String, report::ClaimResult)> = (0..entry.claims.len())
                    .map(|k| {
                        let decided = per_budget.iter().find(|(_, rs)| !matches!(rs[k].verdict, Verdict::NotRunnable(_)));
                        let (b, rs) = decided.unwrap_or(&per_budget[0]);
                        (b.clone(), rs[k].clone())
                    })
                    .collect();
                failed |= chosen.iter().any(|(_, r)| r.verdict == Verdict::Fail);
                let md = report::claims_markdown(entry, &chosen);
                if entry.status().runnable() {
                    let dir = cli.results.join(&entry.entry);
                    std::fs::create_dir_all(&dir)?;
                    std::fs::write(dir.join("claims.md"), &md)?;
                }
                all.push_str(&md);
                checked.extend(chosen.into_iter().map(|(b, r)| (entry, b, r)));
            }
            if catalogue.is_dir() {
                std::fs::create_dir_all(&cli.results)?;
                let summary = report::claims_summary(&budgets, &checked);
                all = format!("{summary}\n{all}");
                std::fs::write(cli.results.join("claims.md"), &all)?;
                eprintln!("wrote {}", cli.results.join("claims.md").display());
            }
            println!("{all}");
            if failed {
                eprintln!("some claims failed");
                return Ok(ExitCode::from(1));
            }
        }
        Command::List { dir } => {
            for entry in Entry::load_dir(&dir)? {
                let status = match entry.status() {
                    Status::Runnable { partial } if partial.is_empty() => "runnable now".to_string(),
                    Status::Runnable { partial } => format!("runnable now (some parts need {})", partial.join(", ")),
                    Status::Needs(needs) => format!("needs {}", needs.join(", ")),
                };
                println!("{:<8} {:<10} {:<62} {status}", entry.entry, format!("{:?}", entry.kind).to_lowercase(), entry.title);
            }
        }
        Command::Poses { body, count, seed, out } => {
            let b = body.load()?;
            let poses = PoseSet::generate(b.as_ref(), count, seed)?;
            let path = out.unwrap_or_else(|| poses::default_path(body.name()));
            poses.save(&path, b.as_ref())?;
            eprintln!("wrote {} poses of the {} to {}", poses.len(), body.name(), path.display());
        }
        Command::Bench { out, quick, learner_only, learned_model_only, rollout_python, planners_only, body } => {
            if let Some(dir) = out.parent() {
                std::fs::create_dir_all(dir)?;
            }
            if !learner_only && !learned_model_only {
                let rollout = rollout_python.map(|python| mbrl_amortize::bench::rollout::RolloutBench {
                    python,
                    script: std::path::PathBuf::from("scripts/bench_rollout.py"),
                    dir: out.with_file_name("bench_rollout"),
                });
                let rows = mbrl_amortize::bench::run(quick, rollout.as_ref(), body)?;
                std::fs::write(&out, mbrl_amortize::bench::csv(&rows))?;
                println!("{}", mbrl_amortize::bench::markdown(&rows));
                eprintln!("wrote {}", out.display());
            }
            if !learned_model_only && !planners_only {
                let learner = mbrl_amortize::bench::learner::run(quick)?;
                let learner_out = out.with_file_name("bench_learner.csv");
                std::fs::write(&learner_out, mbrl_amortize::bench::learner::csv(&learner))?;
                println!("{}", mbrl_amortize::bench::learner::markdown(&learner));
                eprintln!("wrote {}", learner_out.display());
            }
            if !learner_only && !planners_only {
                // The pre-trained models' widths (experiments/pretrain.yaml), and the paper budget's.
                let mut rows = mbrl_amortize::bench::learned_model::run(quick, &[128, 128])?;
                rows.extend(mbrl_amortize::bench::learned_model::run(quick, &[256, 256])?);
                let model_out = out.with_file_name("bench_learned_model.csv");
                std::fs::write(&model_out, mbrl_amortize::bench::learned_model::csv(&rows))?;
                println!("{}", mbrl_amortize::bench::learned_model::markdown(&rows));
                eprintln!("wrote {}", model_out.display());
            }
        }
        Command::Jobs { catalogue, budget } if Entry::load(&catalogue)?.kind == EntryKind::Learning => {
            let entry = Entry::load(&catalogue)?;
            for job in entry.expand_training(&budget)? {
                println!("{} {} {} {} seed={} env_steps={}", job.id(), job.series, job.column, job.variant(), job.seed, job.length.env_steps);
            }
            for s in entry.learning.iter().flat_map(|l| &l.series) {
                if let Some(n) = s.needs() {
                    println!("series {}: needs {n}", s.id);
                }
            }
        }
        Command::Jobs { catalogue, budget } => {
            let entry = Entry::load(&catalogue)?;
            for job in entry.expand(&budget)? {
                println!("{} {} {} {}", job.id(), job.row, job.column, serde_json::to_string(&job.params)?);
            }
            for row in &entry.rows {
                let needs = Entry::row_needs(row);
                if !needs.is_empty() {
                    println!("row {}: needs {}", row.id, needs.join(", "));
                }
            }
            for col in &entry.columns {
                let needs = Entry::column_needs(col);
                if !needs.is_empty() {
                    println!("column {}: needs {}", col.id, needs.join(", "));
                }
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
