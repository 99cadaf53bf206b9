//! The matrix products' path (`--gemm`, `src/gemm_path.rs`) across CPUs.
//! gemm reads two things off the CPU: whether it has AVX-512 (its kernel)
//! and its cache sizes (its blocking: where a product's sums are split).
//! Overriding what it detects simulates other CPUs on this one. A short
//! MPO run whose weight gradients sum over 1,280 rows (past the 512 at
//! which the blocking may split them):
//! - `--gemm portable` gives the same curve and checkpoint, bit for bit,
//!   whatever the simulation says (it takes no kernel and no L1 from what
//!   is detected, and the L2 and L3 change no sum), and the committed
//!   checkpoint digest, which checks the CPU this test runs on against the
//!   one that pinned it;
//! - `--gemm native` gives different ones on two simulated AVX2 CPUs
//!   that differ only in their L1 (the positive control: the simulation
//!   reaches gemm, and the native path does depend on the CPU), and equals
//!   the portable path on the simulated AVX2 CPU with gemm's default caches.

mod common;

use std::path::Path;

use mbrl_amortize::gemm_path::{SIMULATED_AVX512_VAR, SIMULATED_CACHE_VAR};
use sha2::Digest;

const TRAINING: &str = r#"
entry: gemm_paths
title: a short learning run on simulated CPUs
kind: learning
needs: [learning]
columns:
  - {id: ant_walk_forward, label: Ant fwd, body: ant, task: walk_forward}
learning:
  x: env_steps
  metrics: [actor_return]
  seeds: 1
  series:
    - {id: mpo, label: MPO, settings: {}}
  budgets:
    tiny:
      description: 600 steps, 128 sequences of 10 a batch.
      seeds: 1
      env_steps: 600
      episode_length: 100
      eval_every: 600
      eval_episodes: 1
      checkpoint_every: 600
      learner:
        policy_hidden: [32]
        critic_hidden: [32]
        proposal_hidden: [32]
        batch: 128
        sequence: 10
        action_samples: 4
        min_replay_steps: 200
        replay_capacity: 1000
        actor_steps_per_learner_step: 8
"#;

/// The SHA-256 of the checkpoint's tensors on the portable path, pinned on
/// an AMD EPYC (AVX-512, 48 KiB 12-way L1d). A change to the learner, the
/// simulator or this run changes it on purpose: re-pin it from this test's
/// message. On a CPU where only this assertion fails, the portable path is
/// not portable there: report the CPU (`lscpu`).
const PORTABLE_DIGEST: &str = "fe2dd06c4cd3650e4af72c2a3e83ac1e9663e4315a471b943ecf15b8dcf7b968";

/// AVX2 with gemm's default caches (32 KiB 8-way L1), and with a 48 KiB 12-way L1.
const L1_32K_8: &str = "32768:8,262144:8,2097152:8";
const L1_48K_12: &str = "49152:12,1048576:16,33554432:16";

/// Runs the entry on `path`, as a CPU with `avx512` and `cache` (none: this
/// one's); returns the curve's rows (wall time aside) and the digest of the
/// checkpoint's tensors.
fn run(dir: &Path, name: &str, path: &str, avx512: Option<&str>, cache: Option<&str>) -> (Vec<String>, String) {
    let file = dir.join("gemm.yaml");
    std::fs::write(&file, TRAINING).unwrap();
    let results = dir.join(name);
    let mut cmd = common::mbrl(&results, &["--gemm", path, "--threads", "1", "run", file.to_str().unwrap(), "--budget", "tiny", "--quiet"]);
    cmd.env_remove("MBRL_GEMM").env_remove(SIMULATED_AVX512_VAR).env_remove(SIMULATED_CACHE_VAR);
    if let Some(v) = avx512 {
        cmd.env(SIMULATED_AVX512_VAR, v);
    }
    if let Some(v) = cache {
        cmd.env(SIMULATED_CACHE_VAR, v);
    }
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
    let entry = results.join("gemm_paths");
    let only = |sub: &str| std::fs::read_dir(entry.join(sub)).unwrap().map(|e| e.unwrap().path()).find(|p| sub == "checkpoints" || p.extension().is_some_and(|e| e == "csv")).unwrap();
    // The curve's numbers; its revision column (the last) names the path.
    let curve = common::csv_rows_without_wall(&only("curves")).iter().map(|row| row.rsplit_once(',').unwrap().0.to_string()).collect();
    let tensors = std::fs::read(only("checkpoints").join("tensors.safetensors")).unwrap();
    (curve, format!("{:x}", sha2::Sha256::digest(&tensors)))
}

#[test]
fn the_portable_path_gives_the_same_run_on_any_simulated_cpu_and_the_native_one_does_not() {
    let dir = common::tempdir().unwrap();
    let portable = run(dir.path(), "portable-here", "portable", None, None);
    let runs = [
        ("portable-avx2", run(dir.path(), "portable-avx2", "portable", Some("off"), Some(L1_48K_12))),
        ("portable-other-l1", run(dir.path(), "portable-other-l1", "portable", None, Some(L1_48K_12))),
        ("native-avx2-default-caches", run(dir.path(), "native-a", "native", Some("off"), Some(L1_32K_8))),
    ];
    for (name, r) in &runs {
        assert_eq!(r, &portable, "{name} differs from the portable path on this CPU");
    }
    let other_l1 = run(dir.path(), "native-b", "native", Some("off"), Some(L1_48K_12));
    assert_ne!(other_l1.1, portable.1, "the positive control: on AVX2 the native path's blocking follows the L1, so the checkpoints should differ");
    let rev = |name: &str| std::fs::read_to_string(std::fs::read_dir(dir.path().join(name).join("gemm_paths/curves")).unwrap().map(|e| e.unwrap().path()).find(|p| p.extension().is_some_and(|e| e == "csv")).unwrap()).unwrap().lines().last().unwrap().rsplit(',').next().unwrap().to_string();
    assert!(rev("native-b").ends_with("+gemm-native") && !rev("portable-here").contains("+gemm"), "the native path's results name it in their revision: {} / {}", rev("native-b"), rev("portable-here"));
    assert_eq!(portable.1, PORTABLE_DIGEST, "the portable path's checkpoint is not the pinned one (re-pin PORTABLE_DIGEST if the learner changed on purpose)");
}
