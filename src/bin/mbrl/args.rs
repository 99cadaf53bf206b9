//! The command line's types: every command, and the arguments that name an
//! entry (`EntryArgs`) and select part of its plan (`SelectArgs`), shared by
//! every command that takes them.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

use mbrl_amortize::bodies::BodyKind;
use mbrl_amortize::catalogue::{parse_seeds, Override, Selection};
use mbrl_amortize::nets::ComputeDevice;

/// An entry at a budget, with overrides.
#[derive(Args, Clone, Debug)]
pub struct EntryArgs {
    /// A catalogue entry: its id (`table1`, `fig2`) or its YAML file.
    pub entry: String,
    #[arg(long, default_value = "small")]
    pub budget: String,
    /// Override a budget or series key, as YAML (repeatable): `--set
    /// learner.batch=64`, `--set seeds=3`, `--set sweep.samples=[250]`,
    /// `--set series.mpc_mpo.p_plan=0.2`. Checked as the file is; the
    /// overridden jobs get their own ids and results.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
    pub set: Vec<Override>,
}

/// Part of a plan (all of it when none is given).
#[derive(Args, Clone, Debug, Default)]
pub struct SelectArgs {
    /// Only these rows (comma-separated ids).
    #[arg(long, value_delimiter = ',')]
    pub rows: Option<Vec<String>>,
    /// Only these columns (comma-separated ids).
    #[arg(long, value_delimiter = ',')]
    pub columns: Option<Vec<String>>,
    /// Only these series of a learning entry (comma-separated ids).
    #[arg(long, value_delimiter = ',')]
    pub series: Option<Vec<String>>,
    /// Only these seeds of a learning entry: indices from 0, `0,2` or `0-3`.
    #[arg(long, value_parser = |s: &str| parse_seeds(s).map(SeedList))]
    pub seeds: Option<SeedList>,
}

/// `--seeds`' indices (a type of its own: clap reads an `Option<Vec<_>>` as repeated values).
#[derive(Clone, Debug, Default)]
pub struct SeedList(pub Vec<u64>);

impl SelectArgs {
    pub fn selection(&self) -> Selection {
        Selection { rows: self.rows.clone(), columns: self.columns.clone(), series: self.series.clone(), seeds: self.seeds.as_ref().map(|s| s.0.clone()) }
    }
}

pub fn parse_override(s: &str) -> Result<Override, String> {
    s.parse()
}

#[derive(Parser)]
#[command(name = "mbrl", version, about = "Reproduce Byravan et al. (ICLR 2022): run, tabulate, check")]
pub struct Cli {
    /// Folder holding results (one sub-folder per catalogue entry).
    #[arg(long, global = true, default_value = "results")]
    pub results: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    /// The catalogue folder, where an entry named by its id is looked up.
    #[arg(long, global = true, default_value = "experiments")]
    pub experiments: PathBuf,
    /// The matrix products' path: `portable` (the same numbers on any x86-64
    /// CPU with AVX2 and FMA) or `native` (gemm's fastest for this CPU,
    /// recorded in the results' revision; docs/benchmarks.md).
    #[arg(long, global = true, value_enum, env = "MBRL_GEMM", default_value = "portable")]
    pub gemm: mbrl_amortize::gemm_path::GemmPath,
    #[command(subcommand)]
    pub command: Command,
}

/// Which of the bench's measurements to take.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BenchPart {
    /// Raw stepping, SMC, CEM and `mujoco.rollout`.
    Planners,
    /// Learner steps per second and a training run's env steps per second.
    Learner,
    /// The planners through the learned model.
    LearnedModel,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run every unfinished job of a catalogue entry at a budget.
    Run {
        #[command(flatten)]
        entry: EntryArgs,
        #[command(flatten)]
        select: SelectArgs,
        /// Hide progress bars.
        #[arg(long)]
        quiet: bool,
        /// Run only shard I of N (0-based) of the budget's jobs: those whose
        /// position in the plan is I modulo N.
        #[arg(long)]
        shard: Option<mbrl_amortize::runner::Shard>,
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
        #[command(flatten)]
        entry: EntryArgs,
        #[command(flatten)]
        select: SelectArgs,
        /// Print JSON instead of Markdown.
        #[arg(long)]
        json: bool,
    },
    /// Write a SLURM job array for a budget (one task per shard, then a
    /// dependent job that renders and checks); `--submit` submits it.
    Slurm {
        #[command(flatten)]
        entry: EntryArgs,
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
    Pretrain(PretrainArgs),
    /// Refit the pre-trained models on their planner's own episodes (data
    /// aggregation, a deviation from the paper): the budget's `aggregate:` block.
    Aggregate(AggregateArgs),
    /// Render the entry's table (Markdown and LaTeX) from stored results.
    Table {
        #[command(flatten)]
        entry: EntryArgs,
    },
    /// Render a figure or learning entry (PNG, SVG and its numbers as Markdown) into `figures/`.
    Figure {
        #[command(flatten)]
        entry: EntryArgs,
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
        /// An entry (id or YAML file), or a folder of entries: every entry of
        /// the catalogue when absent.
        entry: Option<String>,
        /// A budget, or a comma-separated list: each claim is reported at the
        /// first of them that decides it.
        #[arg(long, default_value = "small")]
        budget: String,
        /// Override a budget or series key (repeatable; one entry only).
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
        set: Vec<Override>,
        /// Print JSON instead of Markdown.
        #[arg(long)]
        json: bool,
        /// Also fail when an entry's verdicts rest on results of several
        /// builds, or of a build from a work tree with uncommitted changes.
        #[arg(long)]
        strict: bool,
    },
    /// List every catalogue entry with its status (runnable now, or what it
    /// leaves out); with an entry, its budgets: description, jobs and cost.
    List {
        /// An entry (id or YAML file), or a folder of entries (the catalogue when absent).
        entry: Option<String>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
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
    /// Measure speed: raw mj_step, SMC, CEM and MPPI throughput, actions per second;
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
    /// Export one learner step (initial and updated weights, a whole and a
    /// padded batch with their E-step noise, candle's losses, gradients and
    /// steps/s) for scripts/bench_torch.py (`make bench-torch`).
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
    /// Time candle's learner step alone, as `learner-export` does, and print
    /// its steps/s: scripts/bench_torch.py calls it between its own timings,
    /// so that each round's ratio sees the same spell of a shared machine.
    LearnerRate {
        #[arg(long, value_enum, default_value = "small")]
        networks: mbrl_amortize::bench::torch_export::Networks,
        #[arg(long, default_value_t = 256)]
        batch: usize,
        #[arg(long, default_value_t = 1)]
        threads: usize,
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
    },
    /// Export the model learner's step (the Ant walking dynamics network, one
    /// synthetic batch, candle's losses and steps/s) for
    /// scripts/bench_torch_model.py's side-by-side with PyTorch.
    ModelExport {
        /// The group MLPs' hidden widths, comma-separated.
        #[arg(long, value_delimiter = ',', default_values_t = [128, 128])]
        hidden: Vec<usize>,
        #[arg(long, default_value_t = 256)]
        batch: usize,
        #[arg(long)]
        out: PathBuf,
        /// Seconds each of candle's 1- and 2-thread rates is measured over.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
    },
    /// Draw any stored metric of a learning entry's runs (a line per seed,
    /// each series' mean ± s.e.), live while they train, into `figures/<entry>_<metric>.*`.
    Plot {
        #[command(flatten)]
        entry: EntryArgs,
        #[command(flatten)]
        select: SelectArgs,
        /// A curve column: actor_return, proposal_return, any learner metric
        /// (critic_loss, policy_loss, kl_mean, temperature, …; the list in
        /// src/learning/metrics.rs), model_loss, env_steps_per_s,
        /// learner_steps_per_s, …
        #[arg(long, default_value = "actor_return")]
        metric: String,
        #[arg(long, default_value = "figures")]
        out: std::path::PathBuf,
    },
    /// Render one episode of an agent to MP4 (with ffmpeg) or GIF: a table
    /// or figure row on a column, or a learning entry's checkpoint (series,
    /// column, seed), through MuJoCo's offscreen renderer on headless EGL.
    Render(RenderArgs),
    /// One HTML page of every stored table, figure, claim, clip and run
    /// record (`make report`: results/index.html).
    Report {
        /// The budgets shown, where an entry has results at them; each claim at the first that decides it.
        #[arg(long, default_value = "small,medium")]
        budget: String,
        #[arg(long, default_value = "figures")]
        figures: std::path::PathBuf,
        /// The page (default: `index.html` in the results folder).
        #[arg(long)]
        out: Option<std::path::PathBuf>,
    },
    /// What differs between two sets of results: the cells, curve end points
    /// and claim verdicts. Each side is a results folder (at `--budget`) or a
    /// budget (in `--results`): `mbrl diff results-old results`, `mbrl diff small medium`.
    Diff {
        a: String,
        b: String,
        /// Only this entry (id or YAML file); every entry of the catalogue when absent.
        #[arg(long)]
        entry: Option<String>,
        /// The budget of a side given as a folder.
        #[arg(long, default_value = "small")]
        budget: String,
        /// Compare both sides' runs under these overrides (repeatable; one entry only).
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
        set: Vec<Override>,
    },
    /// Along each stored episode of a table's jobs: reward per step by
    /// tenth of the episode, uprightness, flips and sideways drift.
    Traces {
        #[command(flatten)]
        entry: EntryArgs,
        #[command(flatten)]
        select: SelectArgs,
    },
    /// List the jobs a budget expands to, and the columns left out.
    Jobs {
        #[command(flatten)]
        entry: EntryArgs,
        #[command(flatten)]
        select: SelectArgs,
    },
    /// How well a row's learned model ranks the proposal's rollouts against
    /// the ground truth, at states of one of the row's episodes.
    ModelAudit {
        /// A row that plans with the pre-trained model, and its column.
        #[command(flatten)]
        cell: CellArgs,
        /// The job's episode to audit (its seeds, as the runner draws them).
        #[arg(long, default_value_t = 0)]
        episode: usize,
        /// States audited.
        #[arg(long, default_value_t = 10)]
        states: usize,
        /// Environment steps between audited states.
        #[arg(long, default_value_t = 10)]
        every: usize,
        /// Who acts in the audited episode: the proposal alone, the row's planner, or the row's planner over the ground truth.
        #[arg(long, value_enum, default_value = "proposal")]
        actor: mbrl_amortize::model_audit::Actor,
        /// The model the proposal chooses the sequences in (`learned`: as the planner does).
        #[arg(long, value_enum, default_value = "truth")]
        generate: mbrl_amortize::model_audit::Generator,
    },
    /// How far a go-to-target-pose column's first targets are, and how close
    /// a row's agent comes to reaching them, over the row's own episodes.
    TargetProbe {
        /// A row and its go-to-target-pose column.
        #[command(flatten)]
        cell: CellArgs,
        /// Episodes probed, from the job's seed streams: its own episodes first, then further ones.
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        /// The curriculum phase the first target is drawn at (0: the text's formula read literally, under the agent).
        #[arg(long, default_value_t = mbrl_amortize::tasks::gttp::FIRST_PHASE)]
        first_phase: usize,
        /// Who acts: the row's agent, or zero actions.
        #[arg(long, value_enum, default_value = "row")]
        actor: mbrl_amortize::target_probe::ProbeActor,
    },
}

/// One cell of an entry at a budget: the job of `--row` on `--column`.
#[derive(Args)]
pub struct CellArgs {
    #[command(flatten)]
    pub entry: EntryArgs,
    /// The row (`model-audit`: one that plans with the pre-trained model).
    #[arg(long)]
    pub row: String,
    /// The column (`target-probe`: a go-to-target-pose one).
    #[arg(long)]
    pub column: String,
}

/// `mbrl aggregate`'s arguments.
#[derive(Args)]
pub struct AggregateArgs {
    /// The learning entry whose budget holds the `aggregate:` block.
    #[command(flatten)]
    pub entry: LearningEntryArgs,
    /// Only these of the block's columns (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub columns: Option<Vec<String>>,
    /// Where `make pretrain` put the models and proposals.
    #[arg(long, default_value = "assets/pretrained")]
    pub pretrained: PathBuf,
    #[arg(long, default_value = "assets/aggregated")]
    pub out: PathBuf,
    /// Where the curves go (`aggregation.png|svg|md`), drawn from the
    /// block's columns whose models are made.
    #[arg(long, default_value = "figures")]
    pub figures: PathBuf,
    /// Only draw the curves of the models already made.
    #[arg(long)]
    pub figure_only: bool,
}

/// `mbrl render`'s arguments.
#[derive(Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub entry: EntryArgs,
    /// The row whose agent acts (a table or figure entry).
    #[arg(long)]
    pub row: Option<String>,
    #[arg(long)]
    pub column: String,
    /// The series whose checkpoint acts (a learning entry), with `--seed`.
    #[arg(long)]
    pub series: Option<String>,
    /// The series' seed index (from 0).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The job's episode to play (its initial state and random stream).
    #[arg(long, default_value_t = 0)]
    pub episode: usize,
    /// Simulated seconds to render (the whole episode when absent).
    #[arg(long)]
    pub seconds: Option<f64>,
    #[arg(long, default_value_t = 480)]
    pub width: usize,
    #[arg(long, default_value_t = 360)]
    pub height: usize,
    /// Frames per simulated second.
    #[arg(long, default_value_t = 25)]
    pub fps: u32,
    /// The clip (`.mp4` or `.gif`); default `figures/clips/<entry>_<agent>_<column>.mp4`, `.gif` without ffmpeg.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Fail unless every frame shows something and the picture changes.
    #[arg(long)]
    pub check: bool,
    /// Leave out the overlay (time, return, agent and task in the top-left corner).
    #[arg(long)]
    pub no_overlay: bool,
}

/// `mbrl pretrain`'s arguments.
#[derive(Args)]
pub struct PretrainArgs {
    /// The learning entry whose agents are exported.
    #[command(flatten)]
    pub entry: LearningEntryArgs,
    #[arg(long, default_value = "assets/pretrained")]
    pub out: PathBuf,
    /// Evaluation episodes recorded in each manifest.
    #[arg(long, default_value_t = 10)]
    pub eval_episodes: usize,
    /// Only the learned models, from the policies already exported in `out`.
    #[arg(long)]
    pub models_only: bool,
    /// Where the agents' learners run (overrides the budget's `device:`).
    #[arg(long, value_enum)]
    pub device: Option<ComputeDevice>,
}

/// A learning entry at a budget, with overrides: `make pretrain`'s
/// `strong` agents unless named.
#[derive(Args, Clone, Debug)]
pub struct LearningEntryArgs {
    /// The learning entry (id or YAML file).
    #[arg(default_value = "pretrain")]
    pub entry: String,
    #[arg(long, default_value = "strong")]
    pub budget: String,
    /// Override a budget or series key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
    pub set: Vec<Override>,
}
