//! `mbrl`: run catalogue entries, render their tables, check the paper's claims.
//! Every command that takes an entry and a budget works from the entry's
//! plan (`Entry::plan`); the kind of entry is the plan's business.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};

use mbrl_amortize::bodies::BodyKind;
use mbrl_amortize::catalogue::{column_needs, Entry, Plan, Status};
use mbrl_amortize::nets::ComputeDevice;
use mbrl_amortize::report::{self, Reports};
use mbrl_amortize::results::Store;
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

/// Which of the bench's measurements to take.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum BenchPart {
    /// Raw stepping, SMC, CEM and `mujoco.rollout`.
    Planners,
    /// Learner steps per second and a training run's env steps per second.
    Learner,
    /// The planners through the learned model.
    LearnedModel,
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
        /// position in the plan is I modulo N.
        #[arg(long)]
        shard: Option<runner::Shard>,
        /// Run nothing: print each job's env steps, learner steps and planner
        /// rollouts, and the wall time they take at the rates `make bench`
        /// stored in the results folder.
        #[arg(long)]
        dry_run: bool,
        /// Where training jobs put their learner (overrides the budget's `device:`).
        #[arg(long, value_enum)]
        device: Option<ComputeDevice>,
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
        #[arg(long, default_value = "strong")]
        budget: String,
        #[arg(long, default_value = "assets/pretrained")]
        out: PathBuf,
        /// Evaluation episodes recorded in each manifest.
        #[arg(long, default_value_t = 10)]
        eval_episodes: usize,
        /// Only the learned models, from the policies already exported in `out`.
        #[arg(long)]
        models_only: bool,
        /// Where the agents' learners run (overrides the budget's `device:`).
        #[arg(long, value_enum)]
        device: Option<ComputeDevice>,
    },
    /// Render the entry's table (Markdown and LaTeX) from stored results.
    Table {
        catalogue: PathBuf,
        #[arg(long, default_value = "small")]
        budget: String,
    },
    /// Render a figure or learning entry (PNG, SVG and its numbers as Markdown) into `figures/`.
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
    /// List every catalogue entry with its status (runnable now, or what it leaves out).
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
        /// Only these measurements (all when absent).
        #[arg(long, value_enum)]
        only: Option<BenchPart>,
        /// A Python with `mujoco` installed: measure `mujoco.rollout` beside
        /// the planners (`make bench` makes one in .cache/bench-venv).
        #[arg(long)]
        rollout_python: Option<PathBuf>,
        /// Only this body's planner measurements.
        #[arg(long)]
        body: Option<BodyKind>,
        /// `cuda`: the learner steps on the GPU beside the CPU's, into
        /// bench_learner_cuda.csv (nothing else is measured).
        #[arg(long, value_enum)]
        device: Option<ComputeDevice>,
    },
    /// Export one learner step (initial weights, a batch, its E-step noise,
    /// candle's losses and steps/s) for scripts/bench_torch.py (`make bench-torch`).
    LearnerExport {
        #[arg(long, value_enum, default_value = "small")]
        networks: mbrl_amortize::bench::torch_export::Networks,
        #[arg(long, default_value_t = 256)]
        batch: usize,
        #[arg(long)]
        out: PathBuf,
        /// Seconds each of candle's 1- and 2-thread rates is measured over.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// `cuda`: candle's rate on the GPU too (the exported numbers stay the CPU's).
        #[arg(long, value_enum)]
        device: Option<ComputeDevice>,
    },
    /// List the jobs a budget expands to, and the columns left out.
    Jobs {
        catalogue: PathBuf,
        #[arg(long, default_value = "small")]
        budget: String,
    },
    /// How well a row's learned model ranks the proposal's rollouts against
    /// the ground truth, at states of one of the row's episodes.
    ModelAudit {
        catalogue: PathBuf,
        #[arg(long, default_value = "small")]
        budget: String,
        /// A row that plans with the pre-trained model.
        #[arg(long)]
        row: String,
        #[arg(long)]
        column: String,
        /// The job's episode to audit (its seeds, as the runner draws them).
        #[arg(long, default_value_t = 0)]
        episode: usize,
        /// States audited.
        #[arg(long, default_value_t = 10)]
        states: usize,
        /// Environment steps between audited states.
        #[arg(long, default_value_t = 10)]
        every: usize,
        /// Who acts in the audited episode: the proposal alone, or the row's planner.
        #[arg(long, value_enum, default_value = "proposal")]
        actor: mbrl_amortize::model_audit::Actor,
        /// The model the proposal chooses the sequences in (`learned`: as the planner does).
        #[arg(long, value_enum, default_value = "truth")]
        generate: mbrl_amortize::model_audit::Generator,
    },
}

/// mimalloc keeps freed pages for reuse; glibc hands the learner's large
/// temporaries back to the kernel and faults them in again every step.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// One thread pool for the run: `--threads`, else every core. candle's
/// element-wise ops would otherwise spin a pool of their own beside rayon's.
fn set_up_threads(threads: Option<usize>) -> Result<()> {
    if std::env::var_os("CANDLE_NUM_THREADS").is_none() {
        std::env::set_var("CANDLE_NUM_THREADS", "1");
    }
    let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    rayon::ThreadPoolBuilder::new().num_threads(threads).build_global().context("setting up the thread pool")?;
    // candle sizes its matrix products' parallelism by RAYON_NUM_THREADS; the
    // pool above is already built, so this only keeps each training job's
    // products on its own thread: split across a pool whose other thread is
    // busy with another job, they ran at under half the speed.
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    Ok(())
}

fn real_main() -> Result<ExitCode> {
    let cli = Cli::parse();
    set_up_threads(cli.threads)?;
    let results = cli.results;
    match cli.command {
        Command::Run { catalogue, budget, quiet, shard, dry_run, device } => {
            let entry = Entry::load(&catalogue)?;
            let plan = entry.plan(&budget)?;
            if dry_run {
                let costs = report::cost::plan_cost(&plan, &report::cost::Rates::load(&results))?;
                let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
                println!("# {} at `{budget}`: what it costs\n\n{}", entry.id, report::cost::markdown(&costs, cores));
                return Ok(ExitCode::SUCCESS);
            }
            let plan = plan.on_device(device)?;
            return run(&plan, &RunOptions { results_root: results, progress: !quiet, shard });
        }
        Command::Pretrain { catalogue, budget, out, eval_episodes, models_only, device } => {
            let entry = Entry::load(&catalogue)?;
            let plan = entry.plan(&budget)?.on_device(device)?;
            if !models_only {
                runner::pretrain::pretrain(&plan, &RunOptions { results_root: results.clone(), progress: true, shard: None }, &out, eval_episodes)?;
            }
            runner::pretrain_model::pretrain_models(&plan, &out, &results)?;
        }
        Command::Status { catalogue, budget } => {
            let entry = Entry::load(&catalogue)?;
            let plan = entry.plan(&budget)?;
            let cells = report::status::progress(&plan, &Store::new(&results, entry.store_name()))?;
            println!("{}", report::status::markdown(&plan, &cells));
        }
        Command::Slurm { catalogue, budget, shards, partition, time, cpus_per_task, mem, submit } => {
            let entry = Entry::load(&catalogue)?;
            // An unknown budget is refused now, not in every array task.
            let plan = entry.plan(&budget)?;
            let opts = runner::slurm::SlurmOptions { shards, partition, time, cpus_per_task, mem };
            slurm(&catalogue, &plan, &opts, &results, submit)?;
        }
        Command::Table { catalogue, budget } => {
            let entry = Entry::load(&catalogue)?;
            let plan = entry.plan(&budget)?;
            let table = report::table(&plan, &Store::new(&results, entry.store_name()))?;
            let written = Reports::tables(&results.join(&entry.id)).table(&entry.id, &table)?;
            println!("{}", table.markdown);
            eprintln!("wrote {}", list(&written));
        }
        Command::Figure { catalogue, budget, out } => {
            let entry = Entry::load(&catalogue)?;
            let plan = entry.plan(&budget)?;
            let figure = report::figure(&plan, &Store::new(&results, entry.store_name()))?;
            let written = Reports::figures(&out).figure(&entry.id, &figure)?;
            println!("{}", figure.markdown);
            eprintln!("wrote {}", list(&written));
        }
        Command::ModelError { entry, out } => {
            let figure = report::model_error_figure::render(&Store::new(&results, &entry))?;
            let written = Reports::figures(&out).figure("model_error", &figure)?;
            println!("{}", figure.markdown);
            eprintln!("wrote {}", list(&written));
        }
        Command::Check { catalogue, budget } => return check(&catalogue, &budget, &results),
        Command::List { dir } => {
            for entry in Entry::load_dir(&dir)? {
                let status = match entry.status() {
                    Status::Runnable { partial } if partial.is_empty() => "runnable now".to_string(),
                    Status::Runnable { partial } => format!("runnable now (leaves out {})", partial.join(", ")),
                    Status::Needs(needs) => format!("not runnable: every column is left out ({})", needs.join(", ")),
                };
                println!("{:<8} {:<10} {:<62} {status}", entry.id, format!("{:?}", entry.kind()).to_lowercase(), entry.title);
            }
        }
        Command::Poses { body, count, seed, out } => {
            let b = body.load()?;
            let poses = PoseSet::generate(b.as_ref(), count, seed)?;
            let path = out.unwrap_or_else(|| poses::default_path(body.name()));
            poses.save(&path, b.as_ref())?;
            eprintln!("wrote {} poses of the {} to {}", poses.len(), body.name(), path.display());
        }
        Command::Bench { out, quick, only, rollout_python, body, device } => {
            // `--device cuda`: the GPU's learner rows beside the CPU's, and nothing else.
            let gpu = device.filter(|d| *d == ComputeDevice::Cuda).map(|d| d.open()).transpose().map_err(anyhow::Error::msg)?;
            bench(&out, quick, only, rollout_python, body, gpu.as_ref())?
        }
        Command::LearnerExport { networks, batch, out, seconds, device } => {
            let gpu = device.map(|d| d.open()).transpose().map_err(anyhow::Error::msg)?.filter(|d| !d.is_cpu());
            mbrl_amortize::bench::torch_export::export(networks, batch, &out, seconds, gpu.as_ref())?;
            eprintln!("wrote {}", out.display());
        }
        Command::Jobs { catalogue, budget } => {
            let entry = Entry::load(&catalogue)?;
            jobs(&entry.plan(&budget)?)?;
        }
        Command::ModelAudit { catalogue, budget, row, column, episode, states, every, actor, generate } => {
            let entry = Entry::load(&catalogue)?;
            let plan = entry.plan(&budget)?;
            let mbrl_amortize::catalogue::Jobs::Evaluation(jobs) = &plan.jobs else {
                anyhow::bail!("{}: a learning entry has no planning rows to audit", catalogue.display());
            };
            let job = jobs.iter().find(|j| j.row == row && j.column == column).with_context(|| {
                let rows: std::collections::BTreeSet<_> = jobs.iter().map(|j| format!("{}/{}", j.row, j.column)).collect();
                format!("{}: no job of row `{row}` on column `{column}` at budget {budget} (row/column pairs: {})", catalogue.display(), rows.into_iter().collect::<Vec<_>>().join(", "))
            })?;
            println!("{}", mbrl_amortize::model_audit::audit(job, mbrl_amortize::model_audit::AuditOptions { episode, states, every, actor, generator: generate })?.markdown());
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn list(paths: &[PathBuf]) -> String {
    paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
}

/// Runs a plan; exits 1 when a job failed.
fn run(plan: &Plan, opts: &RunOptions) -> Result<ExitCode> {
    let start = std::time::Instant::now();
    let summary = runner::run(plan, opts)?;
    let dir = opts.results_root.join(plan.entry.store_name());
    eprintln!("{}: {summary} in {:.1} s, results in {}", plan.entry.id, start.elapsed().as_secs_f64(), dir.display());
    for (job, err) in &summary.failures {
        eprintln!("failed: {job}: {err}");
    }
    Ok(if summary.failures.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

fn slurm(catalogue: &Path, plan: &Plan, opts: &runner::slurm::SlurmOptions, results: &Path, submit: bool) -> Result<()> {
    let cwd = std::env::current_dir()?;
    let abs = |p: &Path| if p.is_absolute() { p.to_path_buf() } else { cwd.join(p) };
    let binary = std::env::current_exe().context("locating the mbrl binary")?;
    let scripts = runner::slurm::write_scripts(&abs(catalogue), plan, opts, &abs(results), &binary, &cwd)?;
    println!("wrote {} and {} (logs in {})", scripts.array.display(), scripts.finish.display(), scripts.logs.display());
    if submit {
        let (array, finish) = runner::slurm::submit(&scripts)?;
        println!("submitted array job {array} ({} tasks) and job {finish} after it", opts.shards);
    }
    Ok(())
}

/// `check`: an entry, or every entry of a folder (then also the combined
/// `results/claims.md`); `--budget a,b,c` decides each claim at the first
/// of them that decides it.
fn check(catalogue: &Path, budget: &str, results: &Path) -> Result<ExitCode> {
    let budgets: Vec<String> = budget.split(',').map(|b| b.trim().to_string()).filter(|b| !b.is_empty()).collect();
    let entries = if catalogue.is_dir() { Entry::load_dir(catalogue)? } else { vec![Entry::load(catalogue)?] };
    let checked = report::claims::check_entries(&entries, &budgets, results)?;
    let (all, written) = report::claims::write_claims(&checked, &budgets, results, catalogue.is_dir())?;
    for path in written {
        eprintln!("wrote {}", path.display());
    }
    println!("{all}");
    if report::claims::any_failed(&checked) {
        eprintln!("some claims failed");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn bench(out: &Path, quick: bool, only: Option<BenchPart>, rollout_python: Option<PathBuf>, body: Option<BodyKind>, gpu: Option<&mbrl_amortize::nets::Device>) -> Result<()> {
    use mbrl_amortize::bench;
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let wants = |part: BenchPart| if gpu.is_some() { part == BenchPart::Learner } else { only.is_none_or(|o| o == part) };
    if wants(BenchPart::Planners) {
        let rollout = rollout_python.map(|python| bench::rollout::RolloutBench {
            python,
            script: PathBuf::from("scripts/bench_rollout.py"),
            dir: out.with_file_name("bench_rollout"),
        });
        let rows = bench::run(quick, rollout.as_ref(), body)?;
        std::fs::write(out, bench::csv(&rows))?;
        println!("{}", bench::markdown(&rows));
        eprintln!("wrote {}", out.display());
    }
    if wants(BenchPart::Learner) {
        let learner = bench::learner::run(quick, gpu)?;
        let learner_out = out.with_file_name(if gpu.is_some() { "bench_learner_cuda.csv" } else { "bench_learner.csv" });
        std::fs::write(&learner_out, bench::learner::csv(&learner))?;
        println!("{}", bench::learner::markdown(&learner));
        eprintln!("wrote {}", learner_out.display());
    }
    if wants(BenchPart::LearnedModel) {
        // The pre-trained models' widths (experiments/pretrain.yaml), and the paper budget's.
        let mut rows = bench::learned_model::run(quick, &[128, 128])?;
        rows.extend(bench::learned_model::run(quick, &[256, 256])?);
        let model_out = out.with_file_name("bench_learned_model.csv");
        std::fs::write(&model_out, bench::learned_model::csv(&rows))?;
        println!("{}", bench::learned_model::markdown(&rows));
        eprintln!("wrote {}", model_out.display());
    }
    Ok(())
}

/// `jobs`: every job of the plan, one line each, then the columns it leaves out.
fn jobs(plan: &Plan) -> Result<()> {
    for line in plan.jobs.describe() {
        println!("{line}");
    }
    for col in &plan.entry.columns {
        if let Some(needs) = column_needs(col) {
            println!("column {}: leaves out {needs}", col.id);
        }
    }
    Ok(())
}
