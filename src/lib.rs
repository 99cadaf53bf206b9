//! mbrl-amortize: a harness that reproduces *Evaluating model-based planning
//! and planner amortization for continuous control* (Byravan et al., ICLR 2022).
//!
//! Data flows one way: catalogue → plan of typed jobs → runner (env + agent)
//! → results store → report (tables, figures, claims). `job` holds the
//! typed jobs, their settings and the `Job` trait all of them share.
//!
//! The modules in layers, lowest first: each imports only the modules
//! before it, on its line and the lines above (`tests/layers.rs` reads this
//! list and every `crate::` path of `src/`, and fails on an upward import
//! or a cycle between the files of a module).
//!
//! ```text
//! build_info gemm_path files text font
//! fault geometry nets obs
//! sim bodies tasks env
//! pretrained models proposals planners
//! job learning evaluation_agent
//! results
//! catalogue runner
//! model_audit target_probe render report
//! bench
//! ```

pub mod evaluation_agent;
pub mod bench;
pub mod bodies;
pub mod build_info;
pub mod catalogue;
pub mod env;
pub mod fault;
pub mod files;
pub mod font;
pub mod gemm_path;
pub mod geometry;
pub mod job;
pub mod learning;
pub mod model_audit;
pub mod models;
pub mod nets;
pub mod obs;
pub mod planners;
pub mod pretrained;
pub mod proposals;
pub mod render;
pub mod report;
pub mod results;
pub mod runner;
pub mod sim;
pub mod target_probe;
pub mod tasks;
pub mod text;

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{file}: {msg}")]
    Catalogue { file: String, msg: String },
    #[error("scene: {0}")]
    Scene(String),
    /// An entry none of whose columns this build runs.
    #[error("{0}")]
    NotBuilt(String),
    #[error("job: {0}")]
    Job(String),
    /// A learner device that cannot be had (a build without CUDA, no GPU, a library missing).
    #[error("{0}")]
    Device(String),
    #[error("results: {0}")]
    Results(String),
    /// `mbrl render`: no OpenGL context, an encoder that failed, an unknown agent.
    #[error("render: {0}")]
    Render(String),
}

/// The catalogue folder: `$MBRL_EXPERIMENTS_DIR`, else the crate's `experiments/`.
pub fn experiments_dir() -> PathBuf {
    std::env::var_os("MBRL_EXPERIMENTS_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments"))
}

/// Folder of model assets: `$MBRL_ASSET_DIR`, else the crate's `assets/`.
pub fn asset_dir() -> PathBuf {
    std::env::var_os("MBRL_ASSET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets"))
}
