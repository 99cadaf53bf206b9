//! The commands' bodies that are more than a call into the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};

use mbrl_amortize::bodies::BodyKind;
use mbrl_amortize::catalogue::{column_needs, Entry, Plan};
use mbrl_amortize::nets::ComputeDevice;
use mbrl_amortize::report::{self, Reports};
use mbrl_amortize::results::{override_sets, OverrideSet};
use mbrl_amortize::runner::{self, RunOptions};

use crate::args::{AggregateArgs, BenchPart, EntryArgs, LearningEntryArgs, PretrainArgs, RenderArgs, SelectArgs};

/// What every command reads: the results folder and the catalogue folder.
pub struct Ctx {
    pub results: PathBuf,
    pub experiments: PathBuf,
}

impl Ctx {
    pub fn run_options(&self, progress: bool, shard: Option<runner::Shard>) -> RunOptions {
        RunOptions { results_root: self.results.clone(), progress, shard }
    }

    fn store(&self, entry: &Entry) -> mbrl_amortize::results::Store {
        mbrl_amortize::results::Store::new(&self.results, entry.store_name())
    }
}

/// The comma-separated budgets of `--budget a,b`.
pub fn budget_list(budget: &str) -> Vec<String> {
    budget.split(',').map(|b| b.trim().to_string()).filter(|b| !b.is_empty()).collect()
}

impl EntryArgs {
    /// The named entry, read with the overrides at its budget.
    pub fn load(&self, experiments: &Path) -> Result<Entry> {
        let path = mbrl_amortize::catalogue::resolve(&self.entry, experiments)?;
        Ok(Entry::load_with(&path, &budget_list(&self.budget), &self.set)?)
    }
}

impl LearningEntryArgs {
    /// The named learning entry, read with the overrides at its budget.
    pub fn load(&self, experiments: &Path) -> Result<Entry> {
        let path = mbrl_amortize::catalogue::resolve(&self.entry, experiments)?;
        Ok(Entry::load_with(&path, &budget_list(&self.budget), &self.set)?)
    }
}

pub fn paths(paths: &[PathBuf]) -> String {
    paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
}

/// `run`: the selected jobs, or with `dry_run` what they cost; exits 1 when a job failed.
pub fn run(ctx: &Ctx, args: &EntryArgs, select: &SelectArgs, dry_run: bool, device: Option<ComputeDevice>, opts: &RunOptions) -> Result<ExitCode> {
    let entry = args.load(&ctx.experiments)?;
    let plan = entry.plan(&args.budget)?.select(&select.selection())?;
    if dry_run {
        let costs = report::cost::plan_cost(&plan, &report::cost::Rates::load(&ctx.results))?;
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        println!("# {} at `{}`: what it costs\n\n{}", entry.id, args.budget, report::cost::markdown(&costs, cores));
        return Ok(ExitCode::SUCCESS);
    }
    run_plan(&plan.on_device(device)?, opts)
}

/// `status`: per cell, as Markdown or JSON.
pub fn status(ctx: &Ctx, args: &EntryArgs, select: &SelectArgs, json: bool) -> Result<ExitCode> {
    let entry = args.load(&ctx.experiments)?;
    let plan = entry.plan(&args.budget)?.select(&select.selection())?;
    let store = ctx.store(&entry);
    let cells = report::status::progress(&plan, &store)?;
    let shown = OverrideSet::of(&entry.overrides);
    if json {
        let sets = store.override_sets(&entry.id, &args.budget)?;
        let mut value = report::status::json(&plan, &cells);
        value["overrides"] = serde_json::json!(shown.overrides);
        value["override_sets"] = sets.iter().map(|s| serde_json::json!({"overrides": s.overrides, "flags": s.flags(), "jobs": s.jobs})).collect();
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        println!("{}", report::with_overrides_line(&report::status::markdown(&plan, &cells), &shown));
        print!("{}", override_sets::markdown(&other_sets(&entry, &store, &args.budget)?, &args.budget, &format!("mbrl status {} --budget {}", entry.id, args.budget)));
    }
    Ok(ExitCode::SUCCESS)
}

/// The override sets stored for `entry` at `budget` (runs of their own:
/// see `results::override_sets`) other than the one it was read with.
fn other_sets(entry: &Entry, store: &mbrl_amortize::results::Store, budget: &str) -> Result<Vec<OverrideSet>> {
    let shown = OverrideSet::of(&entry.overrides);
    Ok(store.override_sets(&entry.id, budget)?.into_iter().filter(|s| s.overrides != shown.overrides).collect())
}

/// On stderr: the override sets stored for `entry` at `budget` other than
/// the one shown, and the command that shows one (`table` reads `mbrl
/// table table1 --budget small`).
fn note_other_sets(entry: &Entry, store: &mbrl_amortize::results::Store, budget: &str, command: &str) -> Result<()> {
    let others = other_sets(entry, store, budget)?;
    let command = match command {
        "diff" => format!("mbrl diff … --entry {}", entry.id),
        c => format!("mbrl {c} {} --budget {budget}", entry.id),
    };
    let text = override_sets::markdown(&others, budget, &command);
    if !text.is_empty() {
        eprint!("{text}");
    }
    Ok(())
}

/// `table`: Markdown, LaTeX and CSV into the entry's results folder.
pub fn table(ctx: &Ctx, args: &EntryArgs) -> Result<ExitCode> {
    let entry = args.load(&ctx.experiments)?;
    let store = ctx.store(&entry);
    let table = report::table(&entry.plan(&args.budget)?, &store)?;
    // A table under overrides is written beside the plain one, never over it.
    let name = OverrideSet::of(&entry.overrides).file_stem(&entry.id);
    let written = Reports::tables(&ctx.results.join(&entry.id)).table(&name, &table)?;
    println!("{}", table.markdown);
    eprintln!("wrote {}", paths(&written));
    note_other_sets(&entry, &store, &args.budget, "table")?;
    Ok(ExitCode::SUCCESS)
}

/// `figure`: PNG, SVG and the numbers into `out`.
pub fn figure(ctx: &Ctx, args: &EntryArgs, out: &Path) -> Result<ExitCode> {
    let entry = args.load(&ctx.experiments)?;
    let store = ctx.store(&entry);
    let figure = report::figure(&entry.plan(&args.budget)?, &store)?;
    let written = Reports::figures(out).figure(&OverrideSet::of(&entry.overrides).file_stem(&entry.id), &figure)?;
    println!("{}", figure.markdown);
    eprintln!("wrote {}", paths(&written));
    note_other_sets(&entry, &store, &args.budget, "figure")?;
    Ok(ExitCode::SUCCESS)
}

/// `plot`: one stored metric of the selected runs into `out`.
pub fn plot(ctx: &Ctx, args: &EntryArgs, select: &SelectArgs, metric: &str, out: &Path) -> Result<ExitCode> {
    let entry = args.load(&ctx.experiments)?;
    let plan = entry.plan(&args.budget)?.select(&select.selection())?;
    let figure = report::metric_plot::render(&plan, &ctx.store(&entry), metric)?;
    let written = Reports::figures(out).figure(&OverrideSet::of(&entry.overrides).file_stem(&format!("{}_{metric}", entry.id)), &figure)?;
    println!("{}", figure.markdown);
    eprintln!("wrote {}", paths(&written));
    Ok(ExitCode::SUCCESS)
}

/// `report`: the page of every entry of the catalogue.
pub fn report_page(ctx: &Ctx, budgets: &[String], figures: &Path, out: Option<PathBuf>) -> Result<ExitCode> {
    let entries = Entry::load_dir(&ctx.experiments)?;
    let out = out.unwrap_or_else(|| ctx.results.join("index.html"));
    let options = report::page::PageOptions { entries: &entries, results: &ctx.results, figures, budgets, out: &out };
    let page = report::page::write(&options)?;
    eprintln!("wrote {}: {} entries with results, {} figures, {} clips", out.display(), page.sections, page.images.len(), page.clips.len());
    Ok(ExitCode::SUCCESS)
}

/// `diff A B`: each side a results folder (at `budget`) or a budget (in the results folder).
pub fn diff(ctx: &Ctx, a: &str, b: &str, entry: Option<&str>, budget: &str, set: &[mbrl_amortize::catalogue::Override]) -> Result<ExitCode> {
    let side = |s: &str| match Path::new(s).is_dir() {
        true => report::diff::Side { root: PathBuf::from(s), budget: budget.to_string() },
        false => report::diff::Side { root: ctx.results.clone(), budget: s.to_string() },
    };
    let (a, b) = (side(a), side(b));
    let budgets = if set.is_empty() { vec![] } else { vec![a.budget.clone(), b.budget.clone()] };
    let (entries, _) = entries_named(entry, &ctx.experiments, &budgets, set)?;
    println!("{}", report::diff::diff(&entries, &a, &b)?);
    for e in &entries {
        for s in [&a, &b] {
            let store = mbrl_amortize::results::Store::new(&s.root, e.store_name());
            note_other_sets(e, &store, &s.budget, "diff")?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs a plan; exits 1 when a job failed.
pub fn run_plan(plan: &Plan, opts: &RunOptions) -> Result<ExitCode> {
    let start = std::time::Instant::now();
    let summary = runner::run(plan, opts)?;
    let dir = opts.results_root.join(plan.entry.store_name());
    eprintln!("{}: {summary} in {:.1} s, results in {}", plan.entry.id, start.elapsed().as_secs_f64(), dir.display());
    for (job, err) in &summary.failures {
        eprintln!("failed: {job}: {err}");
    }
    Ok(if summary.failures.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

pub fn slurm(catalogue: &Path, plan: &Plan, opts: &runner::slurm::SlurmOptions, results: &Path, submit: bool) -> Result<ExitCode> {
    let cwd = std::env::current_dir()?;
    let abs = |p: &Path| if p.is_absolute() { p.to_path_buf() } else { cwd.join(p) };
    let binary = std::env::current_exe().context("locating the mbrl binary")?;
    let scripts = runner::slurm::write_scripts(&abs(catalogue), plan, opts, &abs(results), &binary, &cwd)?;
    println!("wrote {} and {} (logs in {})", scripts.array.display(), scripts.finish.display(), scripts.logs.display());
    if submit {
        let (array, finish) = runner::slurm::submit(&scripts)?;
        println!("submitted array job {array} ({} tasks) and job {finish} after it", opts.shards);
    }
    Ok(ExitCode::SUCCESS)
}

/// The entries `check` and `list` work on: one named entry, a folder's, or
/// the whole catalogue's; and whether they are a folder's (all of them).
pub fn entries_named(name: Option<&str>, experiments: &Path, budgets: &[String], set: &[mbrl_amortize::catalogue::Override]) -> Result<(Vec<Entry>, bool)> {
    let dir = match name {
        None => experiments.to_path_buf(),
        Some(n) if Path::new(n).is_dir() => PathBuf::from(n),
        Some(n) => {
            let path = mbrl_amortize::catalogue::resolve(n, experiments)?;
            return Ok((vec![Entry::load_with(&path, budgets, set)?], false));
        }
    };
    if !set.is_empty() {
        anyhow::bail!("--set: overrides apply to one entry; name it (e.g. `mbrl check table1 --set episodes=2`)");
    }
    Ok((Entry::load_dir(&dir)?, true))
}

/// `check`: an entry, or every entry of a folder (then also the combined
/// `results/claims.md`); `--budget a,b,c` decides each claim at the first
/// of them that decides it. `strict` also fails an entry whose verdicts
/// rest on several builds' results, or on a dirty build's.
pub fn check(entries: &[Entry], all: bool, budgets: &[String], results: &Path, json: bool, strict: bool) -> Result<ExitCode> {
    let checked = report::claims::check_entries(entries, budgets, results)?;
    let (markdown, written) = report::claims::write_claims(&checked, budgets, results, all)?;
    for path in written {
        eprintln!("wrote {}", path.display());
    }
    if !all {
        for entry in entries {
            for budget in budgets.iter().filter(|b| entry.has_budget(b)) {
                note_other_sets(entry, &mbrl_amortize::results::Store::new(results, entry.store_name()), budget, "check")?;
            }
        }
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&report::claims::json(&checked))?);
    } else {
        println!("{markdown}");
    }
    let mixed: Vec<String> = if strict { checked.iter().filter_map(report::claims::revision_problem).collect() } else { vec![] };
    for problem in &mixed {
        eprintln!("--strict: {problem}");
    }
    if report::claims::any_failed(&checked) {
        eprintln!("some claims failed");
        return Ok(ExitCode::from(1));
    }
    Ok(if mixed.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// `list`: every entry with its status, or one entry's budgets.
pub fn list(entries: &[Entry], all: bool, results: &Path, json: bool) -> Result<ExitCode> {
    if all {
        let lines = report::listing::entries(entries);
        if json {
            println!("{}", serde_json::to_string_pretty(&lines)?);
        } else {
            print!("{}", report::listing::entries_text(&lines));
        }
        return Ok(ExitCode::SUCCESS);
    }
    let entry = &entries[0];
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let budgets = report::listing::budgets(entry, &report::cost::Rates::load(results), cores)?;
    if json {
        let lines = report::listing::entries(std::slice::from_ref(entry));
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({"entry": lines[0], "cores": cores, "budgets": budgets}))?);
    } else {
        print!("{}", report::listing::budgets_text(entry, &budgets, cores));
    }
    Ok(ExitCode::SUCCESS)
}

pub fn bench(out: &Path, quick: bool, only: Option<BenchPart>, rollout_python: Option<PathBuf>, body: Option<BodyKind>, gpu: Option<&mbrl_amortize::nets::Device>) -> Result<ExitCode> {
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
    Ok(ExitCode::SUCCESS)
}

/// `jobs`: every job of the plan, one line each, then the columns it leaves out.
pub fn jobs(plan: &Plan) {
    for line in plan.jobs.describe() {
        println!("{line}");
    }
    for col in &plan.entry.columns {
        if let Some(needs) = column_needs(col) {
            println!("column {}: leaves out {needs}", col.id);
        }
    }
}

/// Who `render` shows: a row on a column, or a series' seed on a column.
struct RenderAgent {
    row: Option<String>,
    column: String,
    series: Option<String>,
    seed: u64,
}

/// `render`: the agent's episode as a clip; with `check`, exits 1 unless
/// every frame shows something and the picture changes.
pub fn render(ctx: &Ctx, args: &RenderArgs) -> Result<ExitCode> {
    let entry = args.entry.load(&ctx.experiments)?;
    let plan = entry.plan(&args.entry.budget)?;
    let caption = (!args.no_overlay).then(|| mbrl_amortize::render::Caption::of(&entry, args.row.as_deref(), args.series.as_deref(), args.seed, &args.column));
    let options = mbrl_amortize::render::RenderOptions { episode: args.episode, seconds: args.seconds, width: args.width, height: args.height, fps: args.fps, caption };
    let who = RenderAgent { row: args.row.clone(), column: args.column.clone(), series: args.series.clone(), seed: args.seed };
    render_clip(&plan, &who, &options, args.out.clone(), args.check, &ctx.results)
}

/// `aggregate`: refits the budget's `aggregate:` columns (unless
/// `figure_only`), then draws the curves of the models made.
pub fn aggregate(ctx: &Ctx, args: &AggregateArgs) -> Result<ExitCode> {
    let entry = args.entry.load(&ctx.experiments)?;
    let plan = entry.plan(&args.entry.budget)?;
    let out = &args.out;
    if !args.figure_only {
        for m in runner::aggregate::aggregate(&plan, args.columns.as_deref(), &args.pretrained, out, &ctx.results)? {
            let r = m.aggregation.as_ref().and_then(|a| a.rounds.last()).map(|r| r.returns()).unwrap_or_default();
            println!("{}: {} training steps of data, {} learner steps; last round's returns {r:?} -> {}", m.column, m.data_steps, m.learner_steps, out.join(&m.column).display());
        }
    }
    let made: Vec<String> = runner::aggregate::block_columns(&plan)?.into_iter().filter(|c| out.join(c).join("model.json").exists()).collect();
    let figure = report::aggregation_figure::render(out, &made)?;
    let written = Reports::figures(&args.figures).figure("aggregation", &figure)?;
    println!("{}", figure.markdown);
    eprintln!("wrote {}", paths(&written));
    Ok(ExitCode::SUCCESS)
}

/// Renders `who`'s episode of `plan` as a clip (see [`render`]).
fn render_clip(plan: &Plan, who: &RenderAgent, options: &mbrl_amortize::render::RenderOptions, out: Option<PathBuf>, check: bool, results: &Path) -> Result<ExitCode> {
    use mbrl_amortize::catalogue::Selection;
    use mbrl_amortize::render::{self, Agent};
    let store = mbrl_amortize::results::Store::new(results, plan.entry.store_name());
    if who.row.is_some() && who.series.is_some() {
        anyhow::bail!("--row and --series name two agents: give one");
    }
    let (agent, name) = match (&who.row, &who.series, &plan.jobs) {
        (Some(row), None, mbrl_amortize::catalogue::Jobs::Evaluation(_)) => (Agent::Job(plan.cell_job(row, &who.column)?), row.clone()),
        (None, Some(series), mbrl_amortize::catalogue::Jobs::Training(_)) => {
            let selection = Selection { series: Some(vec![series.clone()]), columns: Some(vec![who.column.clone()]), seeds: Some(vec![who.seed]), rows: None };
            let jobs = plan.clone().select(&selection)?.jobs;
            let jobs = jobs.training().expect("a learning plan");
            if jobs.len() > 1 {
                let variants: Vec<String> = jobs.iter().map(|j| j.variant()).collect();
                anyhow::bail!("series `{series}` runs {} variants on `{}` ({}): pick one (fix: --set to a single value)", jobs.len(), who.column, variants.join(", "));
            }
            let job = jobs[0].clone();
            let name = format!("{series}_seed{}", who.seed);
            return finish(render::render(&Agent::Checkpoint { job: &job, store: &store }, options)?, plan, who, options, &name, out, check);
        }
        (Some(_), _, mbrl_amortize::catalogue::Jobs::Training(_)) => anyhow::bail!("{}: a learning entry's agents are its series' checkpoints (fix: --series S --seed K, not --row)", plan.entry.id),
        (_, Some(_), mbrl_amortize::catalogue::Jobs::Evaluation(_)) => anyhow::bail!("{}: a table's or figure's agents are its rows (fix: --row R, not --series)", plan.entry.id),
        (None, None, _) => anyhow::bail!("name the agent: --row R (a table or figure) or --series S (a learning entry's checkpoint)"),
    };
    finish(render::render(&agent, options)?, plan, who, options, &name, out, check)
}

/// Saves the clip, and beside it its record (what it shows, what the agent earned over it).
fn finish(clip: mbrl_amortize::render::Clip, plan: &Plan, who: &RenderAgent, options: &mbrl_amortize::render::RenderOptions, name: &str, out: Option<PathBuf>, check: bool) -> Result<ExitCode> {
    use mbrl_amortize::render;
    let column = &who.column;
    let stem = OverrideSet::of(&plan.entry.overrides).file_stem(&format!("{}_{name}_{column}", plan.entry.id));
    let path = out.unwrap_or_else(|| PathBuf::from("figures/clips").join(format!("{stem}.{}", render::encode::Format::available().extension())));
    mbrl_amortize::results::ClipRecord::remove_beside(&path)?;
    render::save(&clip, &path)?;
    let labels = options.caption.clone().unwrap_or_else(|| render::Caption::of(plan.entry, who.row.as_deref(), who.series.as_deref(), who.seed, column));
    let mut record = mbrl_amortize::results::ClipRecord {
        entry: plan.entry.id.clone(),
        budget: plan.budget.name().to_string(),
        overrides: plan.entry.overrides.iter().map(|o| o.to_string()).collect(),
        agent: who.row.clone().unwrap_or_else(|| format!("{} seed {}", who.series.as_deref().unwrap_or_default(), who.seed)),
        agent_label: labels.agent,
        column: column.clone(),
        task_label: labels.task,
        episode: options.episode,
        steps: clip.steps,
        ret: clip.ret,
        git_rev: runner::results_rev().to_string(),
        clip: String::new(),
        sha256: String::new(),
    };
    record.save_beside(&path)?;
    let measured = render::check(&clip);
    eprintln!(
        "wrote {}: {} frames at {} fps, {} control steps, return {:.1}; least brightness spread {:.1}, first-to-last difference {:.1}",
        path.display(),
        clip.frames.len(),
        clip.fps,
        clip.steps,
        clip.ret,
        measured.least_spread,
        measured.first_to_last
    );
    if check && !measured.passes() {
        eprintln!("the clip fails its check: a blank frame (spread ≤ 5) or a picture that does not change (difference ≤ 0.5)");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// `traces`: per stored episode of a table's or figure's jobs, the reward by
/// tenth of the episode, uprightness, flips and drift.
pub fn traces(ctx: &Ctx, args: &EntryArgs, select: &SelectArgs) -> Result<ExitCode> {
    let entry = args.load(&ctx.experiments)?;
    let plan = entry.plan(&args.budget)?.select(&select.selection())?;
    let jobs = plan.jobs.evaluation().ok_or_else(|| mbrl_amortize::Error::NotBuilt(format!("{}: traces are kept for a table's or a figure's episodes, not for training runs", entry.id)))?;
    let store = mbrl_amortize::results::Store::new(&ctx.results, entry.store_name());
    let rows = report::traces::summaries(&store, jobs)?;
    if rows.is_empty() {
        eprintln!("{}: no traces stored at budget `{}` (fix: `mbrl run {} --budget {}` first; runs of earlier builds kept none)", entry.id, args.budget, entry.id, args.budget);
        return Ok(ExitCode::FAILURE);
    }
    print!("{}", report::traces::markdown(&rows));
    Ok(ExitCode::SUCCESS)
}

/// `pretrain`: trains (resuming) the entry's agents unless `models_only`,
/// then exports each column's proposal, policy and learned model.
pub fn pretrain(ctx: &Ctx, args: &PretrainArgs) -> Result<ExitCode> {
    let entry = args.entry.load(&ctx.experiments)?;
    let plan = entry.plan(&args.entry.budget)?.on_device(args.device)?;
    if !args.models_only {
        runner::pretrain::pretrain(&plan, &ctx.run_options(true, None), &args.out, args.eval_episodes)?;
    }
    runner::pretrain::pretrain_models(&plan, &args.out, &ctx.results)?;
    Ok(ExitCode::SUCCESS)
}
