//! Where the learner's networks live: the CPU (every build) or an NVIDIA
//! GPU (the `cuda` build). Actors, planners and evaluation always run on the
//! CPU, from weights copied off the learner.

use candle_core::Device;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ComputeDevice {
    #[default]
    Cpu,
    /// The first CUDA device (`CUDA_VISIBLE_DEVICES` picks another).
    Cuda,
}

impl std::fmt::Display for ComputeDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Cpu => "cpu",
            Self::Cuda => "cuda",
        })
    }
}

impl ComputeDevice {
    /// candle's device, or why it cannot be had (a build without CUDA, or a
    /// driver, GPU or cuBLAS that will not load), with what to do about it.
    pub fn open(self) -> Result<Device, String> {
        match self {
            Self::Cpu => Ok(Device::Cpu),
            Self::Cuda => open_cuda(),
        }
    }
}

/// `a()` and `b()`: on the CPU side by side on the rayon pool (one thread
/// runs them one after the other); on a GPU one after the other, since its
/// kernels queue on one stream from one host thread.
pub fn side_by_side<A: Send, B: Send>(device: &Device, a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    if device.is_cpu() {
        rayon::join(a, b)
    } else {
        (a(), b())
    }
}

/// `f` of each item, in the items' order: over the rayon pool on the CPU,
/// one after the other on a GPU (as [`side_by_side`]). The first error wins.
pub fn map_each<T: Sync, R: Send>(device: &Device, items: &[T], f: impl Fn(&T) -> candle_core::Result<R> + Sync + Send) -> candle_core::Result<Vec<R>> {
    use rayon::prelude::*;
    if device.is_cpu() {
        items.par_iter().map(f).collect()
    } else {
        items.iter().map(f).collect()
    }
}

/// candle's error without the backtrace it may carry.
#[cfg(feature = "cuda")]
fn first_line(e: &candle_core::Error) -> String {
    let text = e.to_string();
    let line = text.lines().next().unwrap_or_default();
    line.trim_end_matches('(').trim_end().to_string()
}

#[cfg(feature = "cuda")]
fn open_cuda() -> Result<Device, String> {
    let device = Device::new_cuda(0).map_err(|e| {
        format!(
            "--device cuda: the CUDA driver found no usable GPU ({}). Check `nvidia-smi`; the binary needs the driver's libcuda.so.1 \
             and the CUDA 13 runtime, cuBLAS, cuRAND and NVRTC libraries on LD_LIBRARY_PATH (docs/gpu.md)",
            first_line(&e)
        )
    })?;
    // A product goes through cuBLAS: one now finds a library that will not load before any job starts.
    let probe = candle_core::Tensor::ones((2, 2), candle_core::DType::F32, &device).and_then(|a| a.matmul(&a)).and_then(|p| p.sum_all()?.to_scalar::<f32>());
    match probe {
        Ok(v) if v == 8.0 => Ok(device),
        Ok(v) => Err(format!("--device cuda: a 2×2 product on the GPU gave {v}, not 8: the GPU or its cuBLAS is not working")),
        Err(e) => Err(format!("--device cuda: cuBLAS failed on the GPU ({}); put the CUDA 13 libraries (libcublas.so.13, libcublasLt.so.13) on LD_LIBRARY_PATH", first_line(&e))),
    }
}

#[cfg(not(feature = "cuda"))]
fn open_cuda() -> Result<Device, String> {
    Err("--device cuda: this binary was built without the `cuda` feature; build the CUDA binary with `make build-cuda` \
         and run it (target-cuda/mbrl-cuda, or $CARGO_TARGET_DIR-cuda/mbrl-cuda)"
        .into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cpu_always_opens_and_names_parse() {
        assert!(ComputeDevice::Cpu.open().unwrap().is_cpu());
        let d: ComputeDevice = serde_yaml::from_str("cuda").unwrap();
        assert_eq!(d, ComputeDevice::Cuda);
        assert!(serde_yaml::from_str::<ComputeDevice>("gpu").is_err());
    }

    #[cfg(not(feature = "cuda"))]
    #[test]
    fn cuda_without_the_feature_says_how_to_build_it() {
        let e = ComputeDevice::Cuda.open().unwrap_err();
        assert!(e.contains("make build-cuda"), "{e}");
    }
}
