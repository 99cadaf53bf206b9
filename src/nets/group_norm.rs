//! A group MLP's first-layer norm as one pass: each group's layer norm,
//! its scale and shift, tanh, and the copy that puts the groups first.
//! Composed of candle ops it takes eleven passes and as many new tensors
//! (a tenth of learned-model planning at 128-128). The forward pass does
//! each op's own arithmetic in its order (candle's own row sums, the
//! `affine` of its means and of the added eps), so it has their bits. The
//! backward pass, needed only in training, runs the composed ops again on
//! the same inputs and takes their gradients, so those have candle's bits
//! too.

use candle_core::cpu::kernels::VecOps;
use candle_core::{CpuStorage, CustomOp3, DType, Layout, Result, Shape, Tensor, Var, D};
use rayon::prelude::*;

use super::activations::tanh;
use super::fast_math;
use super::layer_norm::scale_and_shift;
use super::rows::f32_slice;
use super::wide::split_over_pool;

const EPS: f64 = 1e-5;

/// `tanh(norm(h) · scale + shift)` for `h` `[rows, groups, width]`, normed
/// over its last dimension, with `scale` and `shift` `[groups, width]`;
/// returned as `[groups, rows, width]`.
pub fn group_norm_tanh(h: &Tensor, scale: &Tensor, shift: &Tensor) -> Result<Tensor> {
    let shapes = h.rank() == 3 && h.dims()[1..] == *scale.dims() && scale.dims() == shift.dims();
    if !h.device().is_cpu() || h.dtype() != DType::F32 || !shapes {
        return composed(h, scale, shift);
    }
    h.contiguous()?.apply_op3(&scale.contiguous()?, &shift.contiguous()?, GroupNormTanh)
}

fn composed(h: &Tensor, scale: &Tensor, shift: &Tensor) -> Result<Tensor> {
    let mean = h.mean_keepdim(D::Minus1)?;
    let centred = h.broadcast_sub(&mean)?;
    let var = centred.sqr()?.mean_keepdim(D::Minus1)?;
    let normed = centred.broadcast_div(&(var + EPS)?.sqrt()?)?;
    tanh(&scale_and_shift(&normed, scale, shift)?)?.transpose(0, 1)?.contiguous()
}

struct GroupNormTanh;

/// candle's sum of a row, as its `sum_keepdim` over the last dimension takes it.
fn row_sum(row: &[f32]) -> f32 {
    let mut sum = 0f32;
    // SAFETY: the pointer and length are the slice's own.
    unsafe { f32::vec_reduce_sum(row.as_ptr(), &mut sum, row.len()) };
    sum
}

/// What one group's rows are normed with: the input `[rows, groups, width]`,
/// the group's scale and shift, and the `affine`s' constants.
struct Group<'a> {
    x: &'a [f32],
    scale: &'a [f32],
    shift: &'a [f32],
    g: usize,
    groups: usize,
    inv_width: f32,
    eps: f32,
}

/// Group `g`'s rows of the output, `[rows, width]`. Rust fuses no multiply
/// and add and no lane reads another, so the baseline and AVX2 copies give
/// the same bits.
#[inline(always)]
fn norm_group(block: &mut [f32], p: &Group<'_>) {
    let width = p.scale.len();
    let (mut centred, mut squares) = (vec![0f32; width], vec![0f32; width]);
    for (r, y) in block.chunks_exact_mut(width).enumerate() {
        let row = &p.x[(r * p.groups + p.g) * width..(r * p.groups + p.g + 1) * width];
        let mean = row_sum(row) * p.inv_width + 0.0;
        for ((c, q), &v) in centred.iter_mut().zip(squares.iter_mut()).zip(row) {
            *c = v - mean;
            *q = *c * *c;
        }
        let var = row_sum(&squares) * p.inv_width + 0.0;
        let std = (var * 1.0 + p.eps).sqrt();
        for (((y, &c), &a), &b) in y.iter_mut().zip(&centred).zip(p.scale).zip(p.shift) {
            *y = fast_math::tanh(c / std * a + b);
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn norm_group_avx2(block: &mut [f32], p: &Group<'_>) {
    norm_group(block, p)
}

impl CustomOp3 for GroupNormTanh {
    fn name(&self) -> &'static str {
        "group-norm-tanh"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout, s3: &CpuStorage, l3: &Layout) -> Result<(CpuStorage, Shape)> {
        let (x, a, b) = (f32_slice(s1, l1, "group norm input")?, f32_slice(s2, l2, "group norm scale")?, f32_slice(s3, l3, "group norm shift")?);
        let &[rows, groups, width] = l1.shape().dims() else { candle_core::bail!("group norm: input of shape {:?}", l1.shape()) };
        // `mean_keepdim`'s `* (1 / width)` and `+ eps` are candle `affine`s: `v * mul + add`.
        let inv_width = (1f64 / width as f64) as f32;
        let eps = EPS as f32;
        let mut out = vec![0f32; x.len()];
        if x.is_empty() {
            return Ok((CpuStorage::F32(out), Shape::from((groups, rows, width))));
        }
        let norm = |(g, block): (usize, &mut [f32])| {
            let group = Group { x, scale: &a[g * width..(g + 1) * width], shift: &b[g * width..(g + 1) * width], g, groups, inv_width, eps };
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2, checked just above.
                return unsafe { norm_group_avx2(block, &group) };
            }
            norm_group(block, &group)
        };
        if split_over_pool(x.len()) {
            out.par_chunks_mut(rows * width).enumerate().for_each(norm);
        } else {
            out.chunks_mut(rows * width).enumerate().for_each(norm);
        }
        Ok((CpuStorage::F32(out), Shape::from((groups, rows, width))))
    }

    fn bwd(&self, h: &Tensor, scale: &Tensor, shift: &Tensor, _res: &Tensor, grad: &Tensor) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (h, scale, shift) = (Var::from_tensor(&h.detach())?, Var::from_tensor(&scale.detach())?, Var::from_tensor(&shift.detach())?);
        let (h, scale, shift) = (h.as_tensor(), scale.as_tensor(), shift.as_tensor());
        let y = composed(h, scale, shift)?;
        // d(Σ y·g)/dy = g: the composed ops' own backward from `grad`.
        let grads = (y * grad.detach())?.sum_all()?.backward()?;
        let of = |t: &Tensor| grads.get(t).cloned();
        Ok((of(h), of(scale), of(shift)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    fn random(shape: &[usize]) -> Tensor {
        Tensor::randn(0f32, 1.5, shape, &Device::Cpu).unwrap()
    }

    fn bits(t: &Tensor) -> Vec<u32> {
        t.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn the_fused_norm_has_the_composed_ops_values_and_gradients_bit_for_bit() {
        for (rows, groups, width) in [(250, 5, 128), (7, 3, 13), (1, 1, 8)] {
            let h = Var::from_tensor(&random(&[rows, groups, width]).affine(1.0, 0.3).unwrap()).unwrap();
            let (a, b) = (Var::from_tensor(&random(&[groups, width])).unwrap(), Var::from_tensor(&random(&[groups, width])).unwrap());
            let weights = random(&[groups, rows, width]);
            let run = |y: Tensor| {
                let grads = (&y * &weights).unwrap().sum_all().unwrap().backward().unwrap();
                (bits(&y), [&h, &a, &b].map(|v| bits(grads.get(v.as_tensor()).unwrap())))
            };
            let ours = run(group_norm_tanh(h.as_tensor(), a.as_tensor(), b.as_tensor()).unwrap());
            let theirs = run(composed(h.as_tensor(), a.as_tensor(), b.as_tensor()).unwrap());
            assert!(ours.0 == theirs.0, "[{rows}, {groups}, {width}]: the outputs differ from the composed ops'");
            assert!(ours.1 == theirs.1, "[{rows}, {groups}, {width}]: the gradients differ from the composed ops'");
        }
    }
}
