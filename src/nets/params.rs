//! Named trainable parameters, initialised from a seeded RNG (candle's own
//! initialisers draw from an unseeded one), kept in creation order so that
//! optimisers and checkpoints see them in one fixed order.

use std::collections::HashMap;

use candle_core::{DType, Device, Result, Tensor, Var};
use candle_nn::{LayerNorm, Linear};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::DEVICE;

/// Cloning shares the parameters (a view that sees every update), it does not copy them.
#[derive(Clone)]
pub struct ParamSet {
    entries: Vec<(String, Var)>,
    device: Device,
}

impl Default for ParamSet {
    fn default() -> Self {
        Self::on(&DEVICE)
    }
}

/// `t` on `device`: a copy of its own either way (never storage shared with `t`).
fn copied_to(t: &Tensor, device: &Device) -> Result<Tensor> {
    if t.device().same_device(device) {
        t.copy()
    } else {
        t.to_device(device)
    }
}

impl ParamSet {
    /// Parameters on the CPU.
    pub fn new() -> Self {
        Self::default()
    }

    /// Parameters on `device`; their initial values are drawn on the CPU
    /// all the same, so a seed gives the same network on every device.
    pub fn on(device: &Device) -> Self {
        Self { entries: vec![], device: device.clone() }
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    /// A new parameter of `shape` holding `values`.
    pub fn add(&mut self, name: impl Into<String>, values: Vec<f32>, shape: &[usize]) -> Result<Tensor> {
        let var = Var::from_tensor(&Tensor::from_vec(values, shape, &self.device)?)?;
        let t = var.as_tensor().clone();
        self.entries.push((name.into(), var));
        Ok(t)
    }

    /// A dense layer `in → out`, weights and biases uniform in ±1/√in (PyTorch's default).
    pub fn linear(&mut self, name: &str, inputs: usize, outputs: usize, rng: &mut ChaCha8Rng) -> Result<Linear> {
        let bound = 1.0 / (inputs as f32).sqrt();
        let mut uniform = |n: usize| (0..n).map(|_| rng.random_range(-bound..bound)).collect::<Vec<f32>>();
        let w = uniform(inputs * outputs);
        let b = uniform(outputs);
        let w = self.add(format!("{name}.weight"), w, &[outputs, inputs])?;
        let b = self.add(format!("{name}.bias"), b, &[outputs])?;
        Ok(Linear::new(w, Some(b)))
    }

    /// A dense layer whose weights are `weight_scale` times the default's and
    /// whose biases are `bias` (an output head with a chosen starting point).
    pub fn linear_with(&mut self, name: &str, inputs: usize, outputs: usize, rng: &mut ChaCha8Rng, weight_scale: f32, bias: &[f32]) -> Result<Linear> {
        let bound = weight_scale / (inputs as f32).sqrt();
        let w = (0..inputs * outputs).map(|_| rng.random_range(-bound..bound)).collect::<Vec<f32>>();
        let w = self.add(format!("{name}.weight"), w, &[outputs, inputs])?;
        let b = self.add(format!("{name}.bias"), bias.to_vec(), &[outputs])?;
        Ok(Linear::new(w, Some(b)))
    }

    /// Layer normalisation over `size` features with a learned scale and shift.
    pub fn layer_norm(&mut self, name: &str, size: usize) -> Result<LayerNorm> {
        let w = self.add(format!("{name}.weight"), vec![1.0; size], &[size])?;
        let b = self.add(format!("{name}.bias"), vec![0.0; size], &[size])?;
        Ok(LayerNorm::new(w, b, 1e-5))
    }

    pub fn vars(&self) -> impl Iterator<Item = &Var> {
        self.entries.iter().map(|(_, v)| v)
    }

    pub fn named(&self) -> impl Iterator<Item = (&str, &Var)> {
        self.entries.iter().map(|(n, v)| (n.as_str(), v))
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Number of scalar parameters.
    pub fn size(&self) -> usize {
        self.entries.iter().map(|(_, v)| v.elem_count()).sum()
    }

    /// Sets every parameter to the value of the same-named one in `other`
    /// (target networks: same architecture, copied every few hundred steps).
    pub fn copy_from(&self, other: &ParamSet) -> Result<()> {
        for ((name, dst), (oname, src)) in self.entries.iter().zip(&other.entries) {
            debug_assert_eq!(name, oname);
            dst.set(&copied_to(src.as_tensor(), dst.device())?)?;
        }
        Ok(())
    }

    /// Writes every parameter into `map` under `prefix.name`, on the CPU
    /// (so checkpoints and exports read the same from every device).
    pub fn save_into(&self, prefix: &str, map: &mut HashMap<String, Tensor>) -> Result<()> {
        for (name, v) in &self.entries {
            map.insert(format!("{prefix}.{name}"), copied_to(v.as_tensor(), &Device::Cpu)?);
        }
        Ok(())
    }

    /// Reads every parameter from `map`; a missing name or a wrong shape is an error.
    pub fn load_from(&self, prefix: &str, map: &HashMap<String, Tensor>) -> Result<()> {
        for (name, v) in &self.entries {
            let key = format!("{prefix}.{name}");
            let t = map.get(&key).ok_or_else(|| candle_core::Error::Msg(format!("no tensor `{key}`")))?;
            if t.dims() != v.dims() {
                return Err(candle_core::Error::Msg(format!(
                    "tensor `{key}` has shape {:?}, the network expects {:?}",
                    t.dims(),
                    v.dims()
                )));
            }
            v.set(&t.to_dtype(DType::F32)?.to_device(v.device())?)?;
        }
        Ok(())
    }
}
