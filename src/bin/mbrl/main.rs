//! `mbrl`: run catalogue entries, render their tables, check the paper's claims.
//! Every command that takes an entry and a budget works from the entry's
//! plan (`Entry::plan`); the kind of entry is the plan's business.

mod args;
mod commands;

use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;

use args::{Cli, Command};
use commands::{budget_list, paths, Ctx};
use mbrl_amortize::nets::ComputeDevice;
use mbrl_amortize::report::{self, Reports};
use mbrl_amortize::results::Store;
use mbrl_amortize::runner;
use mbrl_amortize::tasks::poses::{self, PoseSet};

/// mimalloc keeps freed pages for reuse; glibc hands the learner's large
/// temporaries back to the kernel and faults them in again every step.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// mimalloc's `mi_option_purge_delay`: the same index in its v2 and v3 headers.
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;

/// Freed pages stay with the process. By default mimalloc (v3) hands pages
/// free for a second back to the kernel, and the learner's temporaries,
/// freed and made again every step (on two threads, often by the other
/// thread's heap), were faulted in and zeroed again: 13 % of a small learner
/// step's time in the kernel's `clear_page`, 30 times the page faults. The
/// resident size stays at its peak instead. `MIMALLOC_PURGE_DELAY` (or its
/// older name `MIMALLOC_RESET_DELAY`), where set, is left to rule.
fn keep_freed_pages() {
    if !purge_delay_set_by_env() {
        // SAFETY: first thing in main, before any other thread exists
        // (mimalloc's option setters are not thread safe).
        unsafe { libmimalloc_sys::mi_option_set(MI_OPTION_PURGE_DELAY, -1) }
    }
}

/// Whether the environment sets mimalloc's purge delay, under its name or
/// its older one.
fn purge_delay_set_by_env() -> bool {
    ["MIMALLOC_PURGE_DELAY", "MIMALLOC_RESET_DELAY"].iter().any(|v| std::env::var_os(v).is_some())
}

fn main() -> ExitCode {
    keep_freed_pages();
    on_closed_pipe(OnClosedPipe::End);
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// What a write into a pipe whose reader has gone does to the process.
#[derive(Clone, Copy)]
enum OnClosedPipe {
    /// Ends it, quietly, as it ends any Unix filter (`mbrl check --json |
    /// head`). Rust starts with SIGPIPE ignored, so `println!` would panic
    /// on the broken pipe instead (exit 101).
    End,
    /// A write error, for a process that writes into a child's pipe and
    /// reports the child's failure itself.
    Error,
}

fn on_closed_pipe(what: OnClosedPipe) {
    let disposition = match what {
        OnClosedPipe::End => libc::SIG_DFL,
        OnClosedPipe::Error => libc::SIG_IGN,
    };
    // SAFETY: called on the main thread before the command's work starts;
    // it sets one of the two dispositions a process has for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, disposition);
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
    cli.gemm.apply()?;
    set_up_threads(cli.threads)?;
    let ctx = Ctx { results: cli.results, experiments: cli.experiments };
    match cli.command {
        Command::Run { entry, select, quiet, shard, dry_run, device } => commands::run(&ctx, &entry, &select, dry_run, device, &ctx.run_options(!quiet, shard)),
        Command::Pretrain(args) => commands::pretrain(&ctx, &args),
        Command::Aggregate(args) => commands::aggregate(&ctx, &args),
        Command::Status { entry, select, json } => commands::status(&ctx, &entry, &select, json),
        Command::Slurm { entry: args, shards, partition, time, cpus_per_task, mem, submit } => {
            let entry = args.load(&ctx.experiments)?;
            // An unknown budget is refused now, not in every array task.
            let plan = entry.plan(&args.budget)?;
            let opts = runner::slurm::SlurmOptions { shards, partition, time, cpus_per_task, mem };
            commands::slurm(&entry.source, &plan, &opts, &ctx.results, submit)
        }
        Command::Table { entry } => commands::table(&ctx, &entry),
        Command::Figure { entry, out } => commands::figure(&ctx, &entry, &out),
        Command::ModelError { entry, out } => {
            let figure = report::model_error_figure::render(&Store::new(&ctx.results, &entry))?;
            let written = Reports::figures(&out).figure("model_error", &figure)?;
            println!("{}", figure.markdown);
            eprintln!("wrote {}", paths(&written));
            Ok(ExitCode::SUCCESS)
        }
        Command::Check { entry, budget, set, json, strict } => {
            let budgets = budget_list(&budget);
            let (entries, all) = commands::entries_named(entry.as_deref(), &ctx.experiments, &budgets, &set)?;
            commands::check(&entries, all, &budgets, &ctx.results, json, strict)
        }
        Command::List { entry, json } => {
            let (entries, all) = commands::entries_named(entry.as_deref(), &ctx.experiments, &[], &[])?;
            commands::list(&entries, all, &ctx.results, json)
        }
        Command::Poses { body, count, seed, out } => {
            let b = body.load()?;
            let poses = PoseSet::generate(b.as_ref(), count, seed)?;
            let path = out.unwrap_or_else(|| poses::default_path(body.name()));
            poses.save(&path, b.as_ref())?;
            eprintln!("wrote {} poses of the {} to {}", poses.len(), body.name(), path.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench { out, quick, only, rollout_python, body, device } => {
            // `--device cuda`: the GPU's learner rows beside the CPU's, and nothing else.
            let gpu = device.filter(|d| *d == ComputeDevice::Cuda).map(|d| d.open()).transpose().map_err(anyhow::Error::msg)?;
            commands::bench(&out, quick, only, rollout_python, body, gpu.as_ref())
        }
        Command::LearnerExport { networks, batch, out, seconds, device } => {
            let gpu = device.map(|d| d.open()).transpose().map_err(anyhow::Error::msg)?.filter(|d| !d.is_cpu());
            mbrl_amortize::bench::torch_export::export(networks, batch, &out, seconds, gpu.as_ref())?;
            eprintln!("wrote {}", out.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::LearnerRate { networks, batch, threads, seconds } => {
            let rate = mbrl_amortize::bench::torch_export::cpu_rate(networks, batch, threads, seconds)?;
            println!("{}", serde_json::json!({ "networks": networks.name(), "batch": batch, "threads": threads, "steps_per_s": rate }));
            Ok(ExitCode::SUCCESS)
        }
        Command::ModelExport { hidden, batch, out, seconds } => {
            mbrl_amortize::bench::model_export::export(&hidden, batch, &out, seconds)?;
            eprintln!("wrote {}", out.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Plot { entry, select, metric, out } => commands::plot(&ctx, &entry, &select, &metric, &out),
        Command::Render(args) => {
            // Frames go into ffmpeg's stdin: an ffmpeg that stops early is
            // reported with its own message, not by a silent end.
            on_closed_pipe(OnClosedPipe::Error);
            commands::render(&ctx, &args)
        }
        Command::Report { budget, figures, out } => commands::report_page(&ctx, &budget_list(&budget), &figures, out),
        Command::Diff { a, b, entry, budget, set } => commands::diff(&ctx, &a, &b, entry.as_deref(), &budget, &set),
        Command::Traces { entry, select } => commands::traces(&ctx, &entry, &select),
        Command::Jobs { entry: args, select } => {
            let entry = args.load(&ctx.experiments)?;
            commands::jobs(&entry.plan(&args.budget)?.select(&select.selection())?);
            Ok(ExitCode::SUCCESS)
        }
        Command::ModelAudit { cell, episode, states, every, actor, generate } => {
            let entry = cell.entry.load(&ctx.experiments)?;
            let plan = entry.plan(&cell.entry.budget)?;
            let options = mbrl_amortize::model_audit::AuditOptions { episode, states, every, actor, generator: generate };
            println!("{}", mbrl_amortize::model_audit::audit(plan.cell_job(&cell.row, &cell.column)?, options)?.markdown());
            Ok(ExitCode::SUCCESS)
        }
        Command::TargetProbe { cell, episodes, first_phase, actor } => {
            let entry = cell.entry.load(&ctx.experiments)?;
            let plan = entry.plan(&cell.entry.budget)?;
            let rows = mbrl_amortize::target_probe::probe(plan.cell_job(&cell.row, &cell.column)?, first_phase, episodes, actor)?;
            println!("{}", mbrl_amortize::target_probe::markdown(&rows, first_phase));
            Ok(ExitCode::SUCCESS)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_option_set_is_mimallocs_purge_delay() {
        if purge_delay_set_by_env() {
            return;
        }
        // SAFETY: reading an option; the one test of this binary.
        let get = || unsafe { libmimalloc_sys::mi_option_get(MI_OPTION_PURGE_DELAY) };
        // mimalloc v3's default purge delay (1000 ms, src/options.c); its neighbours default to 1 and 0.
        assert_eq!(get(), 1000);
        keep_freed_pages();
        assert_eq!(get(), -1);
    }
}
