//! `--device`: what a learner device that cannot be had does, in the
//! default build and in the `cuda` build on a machine without a GPU (the
//! stub driver from `make build-cuda` on LD_LIBRARY_PATH), and what a GPU,
//! where one answers, computes against the CPU.

mod common;

use std::process::Command;

use mbrl_amortize::learning::{Batch, Dims, Learner, LearnerConfig, LearnerMetric};
use mbrl_amortize::nets::ComputeDevice;

fn mbrl(args: &[&str], results: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mbrl")).current_dir(env!("CARGO_MANIFEST_DIR")).arg("--results").arg(results).args(args).output().unwrap()
}

#[test]
fn a_learner_device_that_cannot_be_had_stops_the_run_before_any_work() {
    if ComputeDevice::Cuda.open().is_ok() {
        return; // a GPU answers: the next test compares it with the CPU
    }
    let dir = common::tempdir().unwrap();
    let out = mbrl(&["run", "experiments/fig13.yaml", "--budget", "small", "--device", "cuda", "--quiet"], dir.path());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "ran without a GPU: {stderr}");
    let expected = if cfg!(feature = "cuda") { "no usable GPU" } else { "make build-cuda" };
    assert!(stderr.contains("--device cuda") && stderr.contains(expected), "{stderr}");
    // Before any work: no job wrote anything.
    let written = walk(dir.path());
    assert!(written.is_empty(), "wrote {written:?}");
}

#[test]
fn an_evaluation_entry_has_no_learner_to_move() {
    let dir = common::tempdir().unwrap();
    let out = mbrl(&["run", "experiments/table1.yaml", "--budget", "small", "--device", "cuda", "--quiet"], dir.path());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("runs no learner"), "{stderr}");
}

#[test]
fn a_gpu_learner_matches_the_cpu_learner_where_a_gpu_answers() {
    let Ok(gpu) = ComputeDevice::Cuda.open() else { return };
    let dims = Dims { obs: 6, proprio: 4, actions: 2 };
    let config = LearnerConfig { policy_hidden: vec![16], critic_hidden: vec![16], proposal_hidden: vec![16], batch: 4, sequence: 3, action_samples: 5, ..LearnerConfig::default() };
    let (t, b) = (3, 4);
    let u = |n: usize, k: usize| (0..n).map(|i| ((i * 7919 + k * 104_729) % 2000) as f32 / 1000.0 - 1.0).collect::<Vec<f32>>();
    let batch = Batch::whole(u(b * (t + 1) * 6, 1), u(b * t * 2, 2), u(b * t, 3), vec![1.0; b * t], vec![-1.0; b * t]);
    let mut cpu = Learner::new(config.clone(), dims, 3).unwrap();
    let mut cuda = Learner::on(&gpu, config, dims, 3).unwrap();
    for _ in 0..3 {
        let (a, g) = (cpu.step(&batch).unwrap(), cuda.step(&batch).unwrap());
        for m in [LearnerMetric::CriticLoss, LearnerMetric::PolicyLoss, LearnerMetric::BcLoss, LearnerMetric::ProposalBcLoss] {
            let (x, y) = (a[m], g[m]);
            assert!((x - y).abs() <= 1e-3 * x.abs().max(1.0), "cpu {x} against cuda {y}");
        }
    }
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut files = vec![];
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            files.extend(walk(&p));
        } else {
            files.push(p);
        }
    }
    files
}
