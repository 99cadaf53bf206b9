//! Layer normalisation over the last dimension that trains. candle-nn's
//! `LayerNorm::forward` takes, for contiguous input, a fused op recorded
//! without a backward pass (`apply_op3_no_bwd`): no gradient reaches the
//! norm's scale and shift nor anything before it, so a network's first layer
//! would never learn. Here the forward pass is the same fused arithmetic on
//! the CPU (bit for bit: networks trained before give the same outputs) and
//! the backward pass is written out; elsewhere it is composed of tensor ops.

use candle_core::{CpuStorage, CustomOp3, DType, Layout, Result, Shape, Tensor, D};
use rayon::prelude::*;

/// `(x − mean) / √(var + eps) · scale + shift` per row of `x` `[rows, n]`,
/// with `scale` and `shift` `[n]`.
pub fn layer_norm(x: &Tensor, scale: &Tensor, shift: &Tensor, eps: f32) -> Result<Tensor> {
    if x.device().is_cpu() && x.dtype() == DType::F32 {
        return x.contiguous()?.apply_op3(scale, shift, Fused { eps });
    }
    let centred = x.broadcast_sub(&x.mean_keepdim(D::Minus1)?)?;
    let var = centred.sqr()?.mean_keepdim(D::Minus1)?;
    centred.broadcast_div(&(var + eps as f64)?.sqrt()?)?.broadcast_mul(scale)?.broadcast_add(shift)
}

fn contiguous<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> Result<&'a [f32]> {
    let (start, end) = l.contiguous_offsets().ok_or_else(|| candle_core::Error::Msg(format!("layer norm: non-contiguous {what}")))?;
    Ok(&s.as_slice::<f32>()?[start..end])
}

/// A row's mean and 1/√(var + eps), as candle's fused op computes them (one pass, f32).
fn moments(row: &[f32], eps: f32) -> (f32, f32) {
    let (mut sum, mut sum2) = (0f32, 0f32);
    for &v in row {
        sum += v;
        sum2 += v * v;
    }
    let n = row.len() as f32;
    let mean = sum / n;
    (mean, (sum2 / n - mean * mean + eps).sqrt().recip())
}

struct Fused {
    eps: f32,
}

impl CustomOp3 for Fused {
    fn name(&self) -> &'static str {
        "layer-norm-trained"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout, s3: &CpuStorage, l3: &Layout) -> Result<(CpuStorage, Shape)> {
        let (x, scale, shift) = (contiguous(s1, l1, "input")?, contiguous(s2, l2, "scale")?, contiguous(s3, l3, "shift")?);
        let n = scale.len();
        let mut y = vec![0f32; x.len()];
        x.par_chunks(n).zip(y.par_chunks_mut(n)).for_each(|(x, y)| {
            let (mean, inv_std) = moments(x, self.eps);
            for ((y, &x), (&a, &b)) in y.iter_mut().zip(x).zip(scale.iter().zip(shift)) {
                *y = (x - mean) * inv_std * a + b;
            }
        });
        Ok((CpuStorage::F32(y), l1.shape().clone()))
    }

    fn bwd(&self, x: &Tensor, scale: &Tensor, _shift: &Tensor, _y: &Tensor, grad: &Tensor) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let grad = grad.contiguous()?;
        let ones = scale.ones_like()?;
        // x̂ = (x − mean)/σ, by the same fused pass with unit scale and no shift.
        let normed = x.apply_op3_no_bwd(&ones, &ones.zeros_like()?, &Fused { eps: self.eps })?;
        let d_x = x.apply_op3_no_bwd(scale, &grad, &InputGrad { eps: self.eps })?;
        let d_scale = (&grad * &normed)?.sum(0)?;
        let d_shift = grad.sum(0)?;
        Ok((Some(d_x), Some(d_scale), Some(d_shift)))
    }
}

/// `∂L/∂x = (1/σ)(g·a − mean(g·a) − x̂ · mean(g·a·x̂))` per row, for
/// inputs (x, scale a, output gradient g).
struct InputGrad {
    eps: f32,
}

impl CustomOp3 for InputGrad {
    fn name(&self) -> &'static str {
        "layer-norm-trained-grad"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout, s3: &CpuStorage, l3: &Layout) -> Result<(CpuStorage, Shape)> {
        let (x, scale, grad) = (contiguous(s1, l1, "input")?, contiguous(s2, l2, "scale")?, contiguous(s3, l3, "gradient")?);
        let n = scale.len();
        let mut dx = vec![0f32; x.len()];
        x.par_chunks(n).zip(grad.par_chunks(n)).zip(dx.par_chunks_mut(n)).for_each(|((x, g), dx)| {
            let (mean, inv_std) = moments(x, self.eps);
            let (mut m1, mut m2) = (0f32, 0f32);
            for ((&x, &g), &a) in x.iter().zip(g).zip(scale) {
                let ga = g * a;
                m1 += ga;
                m2 += ga * (x - mean) * inv_std;
            }
            let (m1, m2) = (m1 / n as f32, m2 / n as f32);
            for (((dx, &x), &g), &a) in dx.iter_mut().zip(x).zip(g).zip(scale) {
                *dx = inv_std * (g * a - m1 - (x - mean) * inv_std * m2);
            }
        });
        Ok((CpuStorage::F32(dx), l1.shape().clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::DEVICE;
    use candle_core::Var;

    fn values(n: usize, seed: usize) -> Vec<f32> {
        (0..n).map(|i| (((i * 7919 + seed * 104_729) % 1000) as f32 / 250.0 - 2.0) * (1.0 + (i % 3) as f32)).collect()
    }

    #[test]
    fn the_forward_pass_is_candles_fused_one_bit_for_bit() {
        let x = Tensor::from_vec(values(6 * 16, 1), (6, 16), &DEVICE).unwrap();
        let (a, b) = (Tensor::from_vec(values(16, 2), 16, &DEVICE).unwrap(), Tensor::from_vec(values(16, 3), 16, &DEVICE).unwrap());
        let ours = layer_norm(&x, &a, &b, 1e-5).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let candles = candle_nn::ops::layer_norm(&x, &a, &b, 1e-5).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(ours, candles);
    }

    #[test]
    fn gradients_reach_the_input_the_scale_and_the_shift_as_the_composed_norm_gives_them() {
        let x = Var::from_tensor(&Tensor::from_vec(values(5 * 12, 4), (5, 12), &DEVICE).unwrap()).unwrap();
        let a = Var::from_tensor(&Tensor::from_vec(values(12, 5), 12, &DEVICE).unwrap()).unwrap();
        let b = Var::from_tensor(&Tensor::from_vec(values(12, 6), 12, &DEVICE).unwrap()).unwrap();
        let weights = Tensor::from_vec(values(5 * 12, 7), (5, 12), &DEVICE).unwrap();
        let loss = |y: Tensor| (y.tanh().unwrap() * &weights).unwrap().sum_all().unwrap();
        let ours = loss(layer_norm(&x, &a, &b, 1e-5).unwrap()).backward().unwrap();
        let composed = loss(candle_nn::ops::layer_norm_slow(&x, &a, &b, 1e-5).unwrap()).backward().unwrap();
        for v in [&x, &a, &b] {
            let (g, h) = (ours.get(v).expect("a gradient").flatten_all().unwrap().to_vec1::<f32>().unwrap(), composed.get(v).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap());
            for (g, h) in g.iter().zip(&h) {
                assert!((g - h).abs() <= 1e-4 * h.abs().max(1.0), "{g} against {h}");
            }
            assert!(g.iter().any(|g| g.abs() > 1e-3), "a vanishing gradient: {g:?}");
        }
    }
}
