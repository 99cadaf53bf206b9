//! Neural-network pieces (candle, CPU, f32): parameters, layers, heads and
//! row <-> tensor conversion. The bottom of the import graph: proposals,
//! models and the learner use it; it uses nothing of the harness.

pub mod critic;
pub mod activations;
pub mod dense;
pub mod device;
pub mod expectation;
pub mod fast_math;
pub mod gaussian;
pub mod group_mlp;
pub mod group_norm;
pub mod layer_norm;
pub mod libm_exp;
pub mod mlp;
pub mod params;
pub mod reduce;
pub mod rows;
pub mod wide;

pub use critic::DistributionalCritic;
pub use device::ComputeDevice;
pub use gaussian::{diag_gaussian_log_prob, softplus, GaussianNet};
pub use group_mlp::GroupMlp;
pub use mlp::Mlp;
pub use params::ParamSet;
pub use rows::{rows_to_tensor, tensor_to_rows};

pub use candle_core::{Device, Result, Tensor};

/// Networks run in f32 on the CPU, except the learner's on `--device cuda`.
pub const DEVICE: Device = Device::Cpu;
