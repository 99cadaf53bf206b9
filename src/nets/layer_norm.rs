//! Layer normalisation over the last dimension that trains. candle-nn's
//! `LayerNorm::forward` takes, for contiguous input, a fused op recorded
//! without a backward pass (`apply_op3_no_bwd`): no gradient reaches the
//! norm's scale and shift nor anything before it, so a network's first layer
//! would never learn. Here the forward pass is the same fused arithmetic on
//! the CPU (bit for bit: networks trained before give the same outputs) and
//! the backward pass is written out; elsewhere it is composed of tensor ops.

use candle_core::{CpuStorage, CustomOp2, CustomOp3, DType, Layout, Result, Shape, Tensor, D};
use rayon::prelude::*;

use super::reduce;
use super::rows::f32_slice;
use super::wide;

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


/// Rows are taken `BLOCK` at a time, their running sums interleaved: each
/// row's sum is still one sequential chain, in candle's order, but eight
/// chains are in flight at once where one would wait on each addition.
const BLOCK: usize = 8;

/// Each of `L` rows' mean and 1/√(var + eps), as candle's fused op computes
/// them (one pass, f32).
#[inline(always)]
fn moments<const L: usize>(rows: [&[f32]; L], eps: f32) -> [(f32, f32); L] {
    let (mut sum, mut sum2) = ([0f32; L], [0f32; L]);
    let n = rows[0].len();
    for j in 0..n {
        for l in 0..L {
            let v = rows[l][j];
            sum[l] += v;
            sum2[l] += v * v;
        }
    }
    std::array::from_fn(|l| {
        let mean = sum[l] / n as f32;
        (mean, (sum2[l] / n as f32 - mean * mean + eps).sqrt().recip())
    })
}

/// `f(row, its moments, its index in the block)` for each row of a block
/// of at most `BLOCK` rows of `n`.
#[inline(always)]
fn each_row(block: &[f32], n: usize, eps: f32, mut f: impl FnMut(&[f32], (f32, f32), usize)) {
    if block.len() == BLOCK * n {
        let rows: [&[f32]; BLOCK] = std::array::from_fn(|l| &block[l * n..(l + 1) * n]);
        for (l, m) in moments(rows, eps).into_iter().enumerate() {
            f(rows[l], m, l);
        }
    } else {
        for (l, row) in block.chunks_exact(n).enumerate() {
            f(row, moments([row], eps)[0], l);
        }
    }
}

struct Fused {
    eps: f32,
}

impl CustomOp3 for Fused {
    fn name(&self) -> &'static str {
        "layer-norm-trained"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout, s3: &CpuStorage, l3: &Layout) -> Result<(CpuStorage, Shape)> {
        let (x, scale, shift) = (f32_slice(s1, l1, "layer norm input")?, f32_slice(s2, l2, "layer norm scale")?, f32_slice(s3, l3, "layer norm shift")?);
        let n = scale.len();
        let mut y = Vec::with_capacity(x.len());
        let out = &mut y.spare_capacity_mut()[..x.len()];
        let norm = |(out, block): (&mut [std::mem::MaybeUninit<f32>], &[f32])| {
            each_row(block, n, self.eps, |x, (mean, inv_std), l| {
                for ((y, &x), (&a, &b)) in out[l * n..(l + 1) * n].iter_mut().zip(x).zip(scale.iter().zip(shift)) {
                    y.write((x - mean) * inv_std * a + b);
                }
            });
        };
        if wide::split_over_pool(x.len()) {
            out.par_chunks_mut(BLOCK * n).zip(x.par_chunks(BLOCK * n)).for_each(norm);
        } else {
            out.chunks_mut(BLOCK * n).zip(x.chunks(BLOCK * n)).for_each(norm);
        }
        // SAFETY: every row of every block was written just above.
        unsafe { y.set_len(x.len()) };
        Ok((CpuStorage::F32(y), l1.shape().clone()))
    }

    fn bwd(&self, x: &Tensor, scale: &Tensor, _shift: &Tensor, _y: &Tensor, grad: &Tensor) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let grad = grad.contiguous()?;
        let ones = scale.ones_like()?;
        // x̂ = (x − mean)/σ, by the same fused pass with unit scale and no shift.
        let normed = x.apply_op3_no_bwd(&ones, &ones.zeros_like()?, &Fused { eps: self.eps })?;
        let d_x = x.apply_op3_no_bwd(scale, &grad, &InputGrad { eps: self.eps })?;
        let d_scale = reduce::sum_product_keepdim(&grad, &normed, &[0])?.reshape(scale.shape())?;
        let d_shift = reduce::sum_keepdim(&grad, &[0])?.reshape(scale.shape())?;
        Ok((Some(d_x), Some(d_scale), Some(d_shift)))
    }
}

/// `x.broadcast_mul(scale)?.broadcast_add(shift)` for `x` `[rows, …]` and
/// `scale`, `shift` of `x`'s shape less its first dimension (a group layer
/// norm's per-group scale and shift, `[groups, width]`): one pass each
/// way, with the bits of the two broadcasts and of their gradients.
pub fn scale_and_shift(x: &Tensor, scale: &Tensor, shift: &Tensor) -> Result<Tensor> {
    let one_row = x.rank() >= 2 && x.dims()[1..] == *scale.dims() && scale.dims() == shift.dims();
    if !x.device().is_cpu() || x.dtype() != DType::F32 || !one_row {
        return x.broadcast_mul(scale)?.broadcast_add(shift);
    }
    x.contiguous()?.apply_op3(&scale.contiguous()?, &shift.contiguous()?, ScaleShift)
}

struct ScaleShift;

impl CustomOp3 for ScaleShift {
    fn name(&self) -> &'static str {
        "scale-and-shift"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout, s3: &CpuStorage, l3: &Layout) -> Result<(CpuStorage, Shape)> {
        let (x, a, b) = (f32_slice(s1, l1, "scale and shift input")?, f32_slice(s2, l2, "scale")?, f32_slice(s3, l3, "shift")?);
        if a.is_empty() || x.len() % a.len() != 0 {
            candle_core::bail!("scale and shift: {} numbers in rows of {}", x.len(), a.len());
        }
        // Two passes, each rounding as its broadcast op does.
        let scaled = wide::map_rows(x, a, 1, |v, a| v * a);
        Ok((CpuStorage::F32(wide::map_rows(&scaled, b, 1, |v, b| v + b)), l1.shape().clone()))
    }

    fn bwd(&self, x: &Tensor, scale: &Tensor, _shift: &Tensor, _y: &Tensor, grad: &Tensor) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let rows = x.dim(0)?;
        let flat = |t: &Tensor| t.contiguous()?.reshape((rows, scale.elem_count()));
        let (g, xs) = (flat(grad)?, flat(x)?);
        let d_x = g.apply_op2_no_bwd(&scale.flatten_all()?, &ScaleRows)?.reshape(x.shape())?;
        let d_scale = reduce::sum_product_keepdim(&g, &xs, &[0])?.reshape(scale.shape())?;
        let d_shift = reduce::sum_keepdim(&g, &[0])?.reshape(scale.shape())?;
        Ok((Some(d_x), Some(d_scale), Some(d_shift)))
    }
}

/// `g · a` per column, for `g` `[rows, n]` and `a` `[n]`.
struct ScaleRows;

impl CustomOp2 for ScaleRows {
    fn name(&self) -> &'static str {
        "scale-rows"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (g, a) = (f32_slice(s1, l1, "scale rows input")?, f32_slice(s2, l2, "scale rows scale")?);
        Ok((CpuStorage::F32(wide::map_rows(g, a, 1, |g, a| g * a)), l1.shape().clone()))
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
        let (x, scale, grad) = (f32_slice(s1, l1, "layer norm input")?, f32_slice(s2, l2, "layer norm scale")?, f32_slice(s3, l3, "layer norm gradient")?);
        let n = scale.len();
        let mut dx = vec![0f32; x.len()];
        let each = |((x, g), dx): ((&[f32], &[f32]), &mut [f32])| {
            if x.len() == BLOCK * n {
                input_grad::<BLOCK>(x, g, scale, dx, self.eps);
            } else {
                for ((x, g), dx) in x.chunks_exact(n).zip(g.chunks_exact(n)).zip(dx.chunks_exact_mut(n)) {
                    input_grad::<1>(x, g, scale, dx, self.eps);
                }
            }
        };
        if wide::split_over_pool(x.len()) {
            x.par_chunks(BLOCK * n).zip(grad.par_chunks(BLOCK * n)).zip(dx.par_chunks_mut(BLOCK * n)).for_each(each);
        } else {
            x.chunks(BLOCK * n).zip(grad.chunks(BLOCK * n)).zip(dx.chunks_mut(BLOCK * n)).for_each(each);
        }
        Ok((CpuStorage::F32(dx), l1.shape().clone()))
    }
}

/// `InputGrad` over `L` rows of `scale.len()`, their sums interleaved as
/// `moments`' are.
#[inline(always)]
fn input_grad<const L: usize>(x: &[f32], g: &[f32], scale: &[f32], dx: &mut [f32], eps: f32) {
    let n = scale.len();
    let xs: [&[f32]; L] = std::array::from_fn(|l| &x[l * n..(l + 1) * n]);
    let gs: [&[f32]; L] = std::array::from_fn(|l| &g[l * n..(l + 1) * n]);
    let stats = moments(xs, eps);
    let (mut m1, mut m2) = ([0f32; L], [0f32; L]);
    for (j, &a) in scale.iter().enumerate() {
        for l in 0..L {
            let (mean, inv_std) = stats[l];
            let ga = gs[l][j] * a;
            m1[l] += ga;
            m2[l] += ga * (xs[l][j] - mean) * inv_std;
        }
    }
    for (l, dx) in dx.chunks_exact_mut(n).enumerate() {
        let ((mean, inv_std), m1, m2) = (stats[l], m1[l] / n as f32, m2[l] / n as f32);
        for (((dx, &x), &g), &a) in dx.iter_mut().zip(xs[l]).zip(gs[l]).zip(scale) {
            *dx = inv_std * (g * a - m1 - (x - mean) * inv_std * m2);
        }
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
        // Two whole blocks of rows and five more.
        let x = Tensor::from_vec(values(21 * 16, 1), (21, 16), &DEVICE).unwrap();
        let (a, b) = (Tensor::from_vec(values(16, 2), 16, &DEVICE).unwrap(), Tensor::from_vec(values(16, 3), 16, &DEVICE).unwrap());
        let ours = layer_norm(&x, &a, &b, 1e-5).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let candles = candle_nn::ops::layer_norm(&x, &a, &b, 1e-5).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(ours, candles);
    }

    /// Past the pool's threshold the rows are cut over the pool: on one
    /// thread and on two the output is candle's fused one, and the input's
    /// gradient is the same, bit for bit.
    #[test]
    fn a_long_input_gives_the_same_bits_on_one_and_two_threads() {
        let (rows, n) = (600, 128);
        let x = Var::from_tensor(&Tensor::from_vec(values(rows * n, 12), (rows, n), &DEVICE).unwrap()).unwrap();
        let (a, b) = (Tensor::from_vec(values(n, 13), n, &DEVICE).unwrap(), Tensor::from_vec(values(n, 14), n, &DEVICE).unwrap());
        let weights = Tensor::from_vec(values(rows * n, 15), (rows, n), &DEVICE).unwrap();
        let bits = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let run = || {
            let y = layer_norm(&x, &a, &b, 1e-5).unwrap();
            let grads = (y.tanh().unwrap() * &weights).unwrap().sum_all().unwrap().backward().unwrap();
            (bits(&y), bits(grads.get(&x).unwrap()))
        };
        let [one, two] = [1, 2].map(|threads| rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(run));
        assert!(x.elem_count() >= 64 * 1024, "the input must be long enough to be cut over the pool");
        assert_eq!(one.0, bits(&candle_nn::ops::layer_norm(&x, &a, &b, 1e-5).unwrap()), "one thread: not candle's fused forward pass");
        assert!(one == two, "one and two threads give other bits");
    }

    #[test]
    fn a_group_scale_and_shift_has_the_broadcasts_values_and_gradients() {
        let x = Var::from_tensor(&Tensor::from_vec(values(300 * 3 * 16, 8), (300, 3, 16), &DEVICE).unwrap()).unwrap();
        let a = Var::from_tensor(&Tensor::from_vec(values(48, 9), (3, 16), &DEVICE).unwrap()).unwrap();
        let b = Var::from_tensor(&Tensor::from_vec(values(48, 10), (3, 16), &DEVICE).unwrap()).unwrap();
        let weights = Tensor::from_vec(values(300 * 48, 11), (300, 3, 16), &DEVICE).unwrap();
        let bits = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let run = |y: Tensor| {
            let grads = (y.tanh().unwrap() * &weights).unwrap().sum_all().unwrap().backward().unwrap();
            (bits(&y), [&x, &a, &b].map(|v| bits(grads.get(v).unwrap())))
        };
        let ours = run(scale_and_shift(&x, &a, &b).unwrap());
        let theirs = run(x.broadcast_mul(&a).unwrap().broadcast_add(&b).unwrap());
        assert!(ours == theirs, "values or gradients differ from the two broadcasts'");
    }

    #[test]
    fn gradients_reach_the_input_the_scale_and_the_shift_as_the_composed_norm_gives_them() {
        let x = Var::from_tensor(&Tensor::from_vec(values(13 * 12, 4), (13, 12), &DEVICE).unwrap()).unwrap();
        let a = Var::from_tensor(&Tensor::from_vec(values(12, 5), 12, &DEVICE).unwrap()).unwrap();
        let b = Var::from_tensor(&Tensor::from_vec(values(12, 6), 12, &DEVICE).unwrap()).unwrap();
        let weights = Tensor::from_vec(values(13 * 12, 7), (13, 12), &DEVICE).unwrap();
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
