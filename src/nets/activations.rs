//! ELU (α = 1) and tanh as one fused op each way. candle builds ELU's
//! gradient from six temporaries (two masks, their casts, sums, products)
//! and calls glibc's scalar `expf`/`tanhf`; in a learner step these were the
//! largest costs, so forward and backward are each one vectorised pass here.

use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Result, Shape, Tensor};

use super::rows::f32_slice;
use super::dense::{bias_grad, bias_groups};
use super::{fast_math, wide};

/// `elu(x) = x` for x > 0, `e^x − 1` otherwise, f32 only.
pub fn elu(xs: &Tensor) -> Result<Tensor> {
    if !xs.device().is_cpu() {
        // The fused ops are CPU code; a GPU has candle's own kernels.
        return xs.elu(1.0);
    }
    xs.contiguous()?.apply_op1(Elu)
}

/// The gradient into an ELU's input from its output `res` and the gradient
/// into that output.
fn elu_grad(res: &Tensor, grad_res: &Tensor) -> Result<Tensor> {
    res.contiguous()?.apply_op2_no_bwd(&grad_res.contiguous()?, &EluGrad)
}


struct Elu;

impl CustomOp1 for Elu {
    fn name(&self) -> &'static str {
        "elu-fused"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = f32_slice(s, l, "activation")?;
        let y = wide::map(x, fast_math::elu);
        Ok((CpuStorage::F32(y), l.shape().clone()))
    }

    fn bwd(&self, _arg: &Tensor, res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some(elu_grad(res, grad_res)?))
    }
}

/// `grad · elu'(x)`, from the output `y`: elu' is 1 where y > 0, else y + 1.
struct EluGrad;

impl CustomOp2 for EluGrad {
    fn name(&self) -> &'static str {
        "elu-fused-grad"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (y, g) = (f32_slice(s1, l1, "activation")?, f32_slice(s2, l2, "activation")?);
        let out = wide::zip_map(y, g, |y, g| if y > 0.0 { g } else { g * (y + 1.0) });
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

/// `elu(x + b)` for `x` `[rows, h]` and a bias `b` `[h]`, or for `x`
/// `[groups, rows, h]` and `b` `[groups, 1, h]`: a dense layer's bias and its
/// ELU as one pass each way, with the bits of `elu(x.broadcast_add(b))` and
/// of its gradients (the bias's is the same sum over rows that candle's
/// broadcast takes). Other bias shapes (`[1, h]` on 2-D inputs, say) are
/// refused; zero rows give an empty result, as the unfused path does.
pub fn bias_elu(xs: &Tensor, bias: &Tensor) -> Result<Tensor> {
    if !xs.device().is_cpu() {
        return elu(&xs.broadcast_add(bias)?);
    }
    xs.contiguous()?.apply_op2(&bias.contiguous()?, BiasElu)
}

struct BiasElu;

impl CustomOp2 for BiasElu {
    fn name(&self) -> &'static str {
        "bias-elu-fused"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (x, b) = (f32_slice(s1, l1, "activation")?, f32_slice(s2, l2, "activation")?);
        let groups = bias_groups("bias elu", l1.shape(), l2.shape())?;
        Ok((CpuStorage::F32(wide::map_rows(x, b, groups, |v, c| fast_math::elu(v + c))), l1.shape().clone()))
    }

    fn bwd(&self, _xs: &Tensor, bias: &Tensor, res: &Tensor, grad_res: &Tensor) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let grad = elu_grad(res, grad_res)?;
        let grad_bias = bias_grad(&grad, bias)?;
        Ok((Some(grad), Some(grad_bias)))
    }
}

/// `tanh(x)`, f32 only.
pub fn tanh(xs: &Tensor) -> Result<Tensor> {
    if !xs.device().is_cpu() {
        return xs.tanh();
    }
    xs.contiguous()?.apply_op1(Tanh)
}

struct Tanh;

impl CustomOp1 for Tanh {
    fn name(&self) -> &'static str {
        "tanh-fused"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let y = wide::map(f32_slice(s, l, "activation")?, fast_math::tanh);
        Ok((CpuStorage::F32(y), l.shape().clone()))
    }

    fn bwd(&self, _arg: &Tensor, res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some(res.contiguous()?.apply_op2_no_bwd(&grad_res.contiguous()?, &TanhGrad)?))
    }
}

/// `grad · (1 − y²)`.
struct TanhGrad;

impl CustomOp2 for TanhGrad {
    fn name(&self) -> &'static str {
        "tanh-fused-grad"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (y, g) = (f32_slice(s1, l1, "activation")?, f32_slice(s2, l2, "activation")?);
        let out = wide::zip_map(y, g, |y, g| g * (1.0 - y * y));
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::DEVICE;
    use candle_core::Var;

    #[test]
    fn fused_elu_matches_candles_elu_and_its_gradient() {
        check(|x| elu(x), |x| x.elu(1.0));
    }

    #[test]
    fn fused_tanh_matches_candles_tanh_and_its_gradient() {
        check(|x| tanh(x), |x| x.tanh());
    }

    #[test]
    fn fused_bias_elu_gives_the_bits_of_the_broadcast_add_and_elu_and_of_their_gradients() {
        let x = Var::from_tensor(&Tensor::new(&[[-3.0f32, -0.5, 0.1], [0.25, 2.0, -1.0e-3], [-7.0, 0.0, 4.5], [1.5, -2.5, -0.0]], &DEVICE).unwrap()).unwrap();
        let b = Var::from_tensor(&Tensor::new(&[0.3f32, -0.7, 1.0e-3], &DEVICE).unwrap()).unwrap();
        let weights = Tensor::new(&[[1.0f32, -2.0, 0.5], [3.0, 0.25, -1.0], [-0.5, 1.5, 2.0], [0.75, -0.125, 1.0]], &DEVICE).unwrap();
        fused_and_unfused_agree(&x, &b, &weights);
        // Grouped: [groups, rows, h] with a bias row per group.
        let xg = Var::from_tensor(&x.as_tensor().reshape((2, 2, 3)).unwrap()).unwrap();
        let bg = Var::from_tensor(&Tensor::new(&[[[0.3f32, -0.7, 1.0e-3]], [[-1.0, 0.5, 2.0]]], &DEVICE).unwrap()).unwrap();
        fused_and_unfused_agree(&xg, &bg, &weights.reshape((2, 2, 3)).unwrap());
        assert!(bias_elu(xg.as_tensor(), b.as_tensor()).is_err());
        let empty = Tensor::zeros((0, 3), candle_core::DType::F32, &DEVICE).unwrap();
        assert_eq!(bias_elu(&empty, b.as_tensor()).unwrap().dims(), &[0, 3]);
        let empty_groups = Tensor::zeros((2, 0, 3), candle_core::DType::F32, &DEVICE).unwrap();
        assert_eq!(bias_elu(&empty_groups, bg.as_tensor()).unwrap().dims(), &[2, 0, 3]);
    }

    /// `bias_elu(x, b)` and `elu(x + b)`, each weighted by `w` and summed:
    /// the same bits forward, and in the gradients into `x` and `b`.
    fn fused_and_unfused_agree(x: &Var, b: &Var, w: &Tensor) {
        let run = |fused: bool| {
            let y = if fused { bias_elu(x.as_tensor(), b.as_tensor()) } else { elu(&x.as_tensor().broadcast_add(b.as_tensor()).unwrap()) }.unwrap();
            let grads = (&y * w).unwrap().sum_all().unwrap().backward().unwrap();
            let bits = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap().into_iter().map(f32::to_bits).collect::<Vec<_>>();
            (bits(&y), bits(grads.get(x).unwrap()), bits(grads.get(b).unwrap()))
        };
        assert_eq!(run(true), run(false));
    }

    fn check(ours: impl Fn(&Tensor) -> Result<Tensor>, theirs: impl Fn(&Tensor) -> Result<Tensor>) {
        let x = Var::from_tensor(&Tensor::new(&[-3.0f32, -0.5, 0.0, 0.25, 2.0], &DEVICE).unwrap()).unwrap();
        let ours = ours(x.as_tensor()).unwrap();
        let theirs = theirs(x.as_tensor()).unwrap();
        for (a, b) in ours.to_vec1::<f32>().unwrap().iter().zip(theirs.to_vec1::<f32>().unwrap()) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
        let g_ours = (ours * 3.0).unwrap().sum_all().unwrap().backward().unwrap();
        let g_theirs = (theirs * 3.0).unwrap().sum_all().unwrap().backward().unwrap();
        let (a, b) = (g_ours.get(&x).unwrap().to_vec1::<f32>().unwrap(), g_theirs.get(&x).unwrap().to_vec1::<f32>().unwrap());
        for (a, b) in a.iter().zip(&b) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
    }
}
