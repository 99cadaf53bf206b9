//! `mbrl slurm`: one SLURM job array per sweep, as submitit and hydra's
//! submitit launcher lay it out: N array tasks, each `mbrl run --shard
//! $SLURM_ARRAY_TASK_ID/N` with its CPUs as threads, one log per task,
//! requeued on preemption (a requeued task resumes: finished jobs are kept,
//! unfinished ones restart from their stored episodes or checkpoints); then
//! one dependent job (`afterok`) that renders the table or figure and runs
//! `check`.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::catalogue::{EntryKind, Plan};
use crate::Error;

/// The resources of each array task.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    pub shards: usize,
    pub partition: Option<String>,
    /// Wall time per task, SLURM's forms (`HH:MM:SS`, `D-HH`, minutes).
    pub time: Option<String>,
    pub cpus_per_task: usize,
    /// Memory per task, SLURM's forms (`4G`, `4000M`).
    pub mem: Option<String>,
}

/// The two scripts written, and the folder of the task logs.
#[derive(Clone, Debug)]
pub struct Scripts {
    pub array: PathBuf,
    pub finish: PathBuf,
    pub logs: PathBuf,
}

fn quote(p: &Path) -> String {
    quote_str(&p.display().to_string())
}

fn quote_str(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

fn header(name: &str, opts: &SlurmOptions, cpus: usize, log: &Path) -> String {
    let mut s = format!("#!/bin/bash\n#SBATCH --job-name={name}\n#SBATCH --cpus-per-task={cpus}\n#SBATCH --output={}\n", log.display());
    if let Some(p) = &opts.partition {
        s += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(t) = &opts.time {
        s += &format!("#SBATCH --time={t}\n");
    }
    if let Some(m) = &opts.mem {
        s += &format!("#SBATCH --mem={m}\n");
    }
    s
}

/// Writes `<results>/<entry>/slurm/<budget>/array.sbatch` and
/// `finish.sbatch` for `catalogue` (the entry's YAML file) at `budget`.
/// The scripts run `binary` in `workdir` (both absolute), with the
/// environment `sbatch` passes on (by default, the submitting shell's).
pub fn write_scripts(catalogue: &Path, plan: &Plan, opts: &SlurmOptions, results: &Path, binary: &Path, workdir: &Path) -> Result<Scripts, Error> {
    let (entry, budget) = (plan.entry, plan.budget.name());
    if opts.shards == 0 || opts.cpus_per_task == 0 {
        return Err(Error::Job("--shards and --cpus-per-task must be at least 1".into()));
    }
    // Scripts of an overridden plan get a folder of their own, named by the set.
    let folder = crate::results::OverrideSet::of(&entry.overrides).file_stem(budget);
    let dir = results.join(entry.store_name()).join("slurm").join(folder);
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| Error::Results(format!("{}: {e}", logs.display())))?;
    let name = format!("mbrl-{}-{budget}", entry.id);
    let (bin, res, cwd) = (quote(binary), quote(results), quote(workdir));
    // The entry and its overrides, as every task and the finishing job read it.
    let cat = std::iter::once(quote(catalogue)).chain(entry.overrides.iter().map(|o| format!("--set {}", quote_str(&o.to_string())))).collect::<Vec<_>>().join(" ");
    let n = opts.shards;
    // Every task computes on the submitting process's products' path.
    let gemm = crate::gemm_path::current().name();
    let array = format!(
        "{}#SBATCH --array=0-{}\n#SBATCH --requeue\n#SBATCH --open-mode=append\n\
         # Task I runs shard I of {n}; a requeued task resumes its shard.\n\
         set -euo pipefail\ncd {cwd}\n\
         exec {bin} --results {res} --gemm {gemm} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" run {cat} --budget {budget} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\"\n",
        header(&name, opts, opts.cpus_per_task, &logs.join("%A_%a.out")),
        n - 1
    );
    let render = match entry.kind() {
        EntryKind::Table => format!("{bin} --results {res} table {cat} --budget {budget} > /dev/null"),
        _ => format!("{bin} --results {res} figure {cat} --budget {budget} --out {} > /dev/null", quote(&workdir.join("figures"))),
    };
    let finish = format!(
        "{}# After every array task succeeded: render, then check the claims.\n\
         set -euo pipefail\ncd {cwd}\n{render}\n\
         exec {bin} --results {res} check {cat} --budget {budget}\n",
        header(&format!("{name}-finish"), &SlurmOptions { time: None, ..opts.clone() }, 1, &logs.join("%j_finish.out"))
    );
    let scripts = Scripts { array: dir.join("array.sbatch"), finish: dir.join("finish.sbatch"), logs };
    for (path, text) in [(&scripts.array, array), (&scripts.finish, finish)] {
        std::fs::write(path, text).map_err(|e| Error::Results(format!("{}: {e}", path.display())))?;
    }
    Ok(scripts)
}

/// `sbatch --parsable` with `args`: the job id it prints.
fn sbatch(args: &[&str]) -> Result<String, Error> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .output()
        .map_err(|e| Error::Job(format!("running sbatch: {e} (is SLURM installed and on PATH?)")))?;
    if !out.status.success() {
        return Err(Error::Job(format!("sbatch {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim())));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    Ok(text.trim().split(';').next().unwrap_or_default().to_string())
}

/// Submits the array, then the finishing job after it: their job ids.
pub fn submit(scripts: &Scripts) -> Result<(String, String), Error> {
    let array = sbatch(&[&scripts.array.display().to_string()])?;
    let finish = sbatch(&[&format!("--dependency=afterok:{array}"), "--kill-on-invalid-dep=yes", &scripts.finish.display().to_string()])?;
    Ok((array, finish))
}
