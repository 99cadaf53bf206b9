//! Adam (no weight decay) with its moments in the open, so a checkpoint can
//! save and restore them; gradients clipped by their global norm first.
//! candle's `AdamW` decays weights by default and keeps its moments private.

use std::collections::HashMap;

use candle_core::{backprop::GradStore, Device, Result, Tensor, Var};
use crate::nets::device::map_each;
use crate::nets::ParamSet;

pub struct Adam {
    lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    /// Largest global gradient norm; larger gradients are scaled down to it.
    max_grad_norm: Option<f64>,
    vars: Vec<Var>,
    m: Vec<Var>,
    v: Vec<Var>,
    step: u64,
}

impl Adam {
    pub fn new<'a>(vars: impl IntoIterator<Item = &'a Var>, lr: f64, max_grad_norm: Option<f64>) -> Result<Self> {
        let vars: Vec<Var> = vars.into_iter().cloned().collect();
        let zeros = |v: &Var| Var::from_tensor(&v.as_tensor().zeros_like()?);
        let m = vars.iter().map(zeros).collect::<Result<Vec<_>>>()?;
        let v = vars.iter().map(zeros).collect::<Result<Vec<_>>>()?;
        Ok(Self { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8, max_grad_norm, vars, m, v, step: 0 })
    }

    pub fn for_params(params: &ParamSet, lr: f64, max_grad_norm: Option<f64>) -> Result<Self> {
        Self::new(params.vars(), lr, max_grad_norm)
    }

    /// One update from `grads`; parameters without a gradient stay. Returns
    /// the global gradient norm before clipping.
    pub fn step(&mut self, grads: &GradStore) -> Result<f64> {
        let gs: Vec<Option<Tensor>> = self.vars.iter().map(|v| grads.get(v).cloned()).collect();
        // Each gradient's sum of squares in f32, summed in f64 in parameter
        // order: read off the device in one transfer, not one per parameter.
        // Each parameter's work is its own, so it is spread over the pool;
        // the sums are still added in parameter order.
        // On a GPU one after the other, from one host thread.
        let present: Vec<&Tensor> = gs.iter().flatten().collect();
        let device = self.vars.first().map_or(Device::Cpu, |v| v.device().clone());
        let sums = map_each(&device, &present, |g| g.sqr()?.sum_all()?.reshape(1))?;
        let sq: f64 = if sums.is_empty() { 0.0 } else { Tensor::cat(&sums, 0)?.to_vec1::<f32>()?.into_iter().map(f64::from).sum() };
        let norm = sq.sqrt();
        let scale = match self.max_grad_norm {
            Some(max) if norm > max => max / norm,
            _ => 1.0,
        };
        self.step += 1;
        let t = self.step as i32;
        let (c1, c2) = (1.0 - self.beta1.powi(t), 1.0 - self.beta2.powi(t));
        let (beta1, beta2, eps, lr) = (self.beta1, self.beta2, self.eps, self.lr);
        let adam_update = |&(((var, g), m), v): &(((&Var, &Option<Tensor>), &Var), &Var)| -> Result<()> {
            let Some(g) = g else { return Ok(()) };
            let g = (g * scale)?;
            let m_new = ((m.as_tensor() * beta1)? + (&g * (1.0 - beta1))?)?;
            let v_new = ((v.as_tensor() * beta2)? + (g.sqr()? * (1.0 - beta2))?)?;
            let update = ((&m_new / c1)? / ((&v_new / c2)?.sqrt()? + eps)?)?;
            var.set(&(var.as_tensor() - (update * lr)?)?)?;
            m.set(&m_new)?;
            v.set(&v_new)
        };
        let each: Vec<_> = self.vars.iter().zip(&gs).zip(&self.m).zip(&self.v).collect();
        map_each(&device, &each, adam_update)?;
        Ok(norm)
    }

    pub fn save_into(&self, prefix: &str, map: &mut HashMap<String, Tensor>) -> Result<()> {
        for (i, (m, v)) in self.m.iter().zip(&self.v).enumerate() {
            map.insert(format!("{prefix}.m.{i}"), m.as_tensor().to_device(&Device::Cpu)?.copy()?);
            map.insert(format!("{prefix}.v.{i}"), v.as_tensor().to_device(&Device::Cpu)?.copy()?);
        }
        map.insert(format!("{prefix}.step"), super::checkpoint::u64_tensor(self.step)?);
        Ok(())
    }

    pub fn load_from(&mut self, prefix: &str, map: &HashMap<String, Tensor>) -> Result<()> {
        let get = |k: String| map.get(&k).cloned().ok_or_else(|| candle_core::Error::Msg(format!("checkpoint has no `{k}`")));
        for (i, (m, v)) in self.m.iter().zip(&self.v).enumerate() {
            m.set(&get(format!("{prefix}.m.{i}"))?.to_device(m.device())?)?;
            v.set(&get(format!("{prefix}.v.{i}"))?.to_device(v.device())?)?;
        }
        self.step = super::checkpoint::read_u64(map, &format!("{prefix}.step"))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::DEVICE;

    #[test]
    fn adam_descends_a_quadratic_and_clips_its_gradient() {
        let x = Var::from_tensor(&Tensor::new(&[3.0f32, -2.0], &DEVICE).unwrap()).unwrap();
        let mut opt = Adam::new([&x], 0.1, Some(1.0)).unwrap();
        let mut first_norm = 0.0;
        for i in 0..200 {
            let loss = x.as_tensor().sqr().unwrap().sum_all().unwrap();
            let norm = opt.step(&loss.backward().unwrap()).unwrap();
            if i == 0 {
                first_norm = norm;
            }
        }
        assert!((first_norm - (36.0f64 + 16.0).sqrt()).abs() < 1e-4);
        for v in x.as_tensor().to_vec1::<f32>().unwrap() {
            assert!(v.abs() < 0.05, "{v}");
        }
    }
}
