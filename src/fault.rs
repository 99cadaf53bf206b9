//! Fault points for the kill soak: with `MBRL_KILL_AT=<phase>:<n>` set, the
//! process kills itself with SIGKILL at its n-th arrival at a point of that
//! phase, as `kill -9` at that moment would, leaving whatever a real kill
//! leaves (half-written temporary files, a checkpoint half swapped). A leaf
//! module: every layer may mark its points, and none pays more than one
//! load and compare per point while the variable is unset.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

/// `<phase>:<n>`: kill at the n-th (from 1) arrival at a point of `phase`.
pub const KILL_AT_VAR: &str = "MBRL_KILL_AT";

/// Where a fault point sits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// An actor's environment step (training and evaluation).
    Act,
    /// Between a learner update and the learned model's.
    Learn,
    /// Inside a checkpoint write: after its files, and between its renames.
    Checkpoint,
    /// Between the episodes of a curve point's evaluation.
    Evaluate,
    /// Inside a results file write: after the temporary file, and between
    /// the CSV's and the Parquet's renames.
    ResultsFile,
}

impl Phase {
    pub const ALL: [Phase; 5] = [Phase::Act, Phase::Learn, Phase::Checkpoint, Phase::Evaluate, Phase::ResultsFile];

    pub fn name(self) -> &'static str {
        match self {
            Phase::Act => "act",
            Phase::Learn => "learn",
            Phase::Checkpoint => "checkpoint",
            Phase::Evaluate => "evaluate",
            Phase::ResultsFile => "results-file",
        }
    }
}

fn target() -> Option<(Phase, u64)> {
    static TARGET: OnceLock<Option<(Phase, u64)>> = OnceLock::new();
    *TARGET.get_or_init(|| {
        let v = std::env::var(KILL_AT_VAR).ok()?;
        let (name, n) = v.split_once(':')?;
        let phase = Phase::ALL.into_iter().find(|p| p.name() == name)?;
        Some((phase, n.parse().ok()?))
    })
}

/// A fault point of `phase`: the n-th arrival kills the process.
pub fn point(phase: Phase) {
    static ARRIVALS: AtomicU64 = AtomicU64::new(0);
    let Some((at, n)) = target() else { return };
    if at == phase && ARRIVALS.fetch_add(1, Ordering::SeqCst) + 1 == n {
        // SAFETY: kill(2) on this process's own pid has no memory effects.
        unsafe {
            libc::kill(libc::getpid(), libc::SIGKILL);
        }
    }
}
