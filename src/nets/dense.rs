//! A dense layer, `x · Wᵀ + b`, as candle-nn's `Linear::forward` computes
//! it, with the bias added by an op whose backward pass sums the bias's
//! gradient row-wise (`reduce`) in place of candle's element-by-element
//! broadcast sum. Forward and gradients have `Linear`'s bits.

use candle_core::{CpuStorage, CustomOp2, Layout, Module, Result, Shape, Tensor};
use candle_nn::Linear;

use super::rows::f32_slice;
use super::{reduce, wide};

/// `layer.forward(x)`, with the bias fused on the CPU for contiguous inputs
/// of rank 2 to 4 (`Linear`'s own reshape-then-multiply paths).
pub fn dense(layer: &Linear, x: &Tensor) -> Result<Tensor> {
    let Some(bias) = layer.bias() else { return layer.forward(x) };
    if !x.device().is_cpu() || !x.is_contiguous() || !(2..=4).contains(&x.rank()) {
        return layer.forward(x);
    }
    let dims = x.dims();
    let k = dims[dims.len() - 1];
    let rows = x.elem_count() / k.max(1);
    let product = if x.rank() == 2 { x.matmul(&layer.weight().t()?)? } else { x.reshape((rows, k))?.matmul(&layer.weight().t()?)? };
    let mut out_dims = dims.to_vec();
    *out_dims.last_mut().expect("rank ≥ 2") = product.dim(1)?;
    bias_add(&product, bias)?.reshape(out_dims)
}

/// `x.broadcast_add(b)` for `x` `[rows, h]` and `b` `[h]`, or `x`
/// `[groups, rows, h]` and `b` `[groups, 1, h]`.
pub fn bias_add(x: &Tensor, bias: &Tensor) -> Result<Tensor> {
    if !x.device().is_cpu() {
        return x.broadcast_add(bias);
    }
    x.contiguous()?.apply_op2(&bias.contiguous()?, BiasAdd)
}

struct BiasAdd;


impl CustomOp2 for BiasAdd {
    fn name(&self) -> &'static str {
        "bias-add"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (x, b) = (f32_slice(s1, l1, "bias add")?, f32_slice(s2, l2, "bias add")?);
        let groups = bias_groups("bias add", l1.shape(), l2.shape())?;
        Ok((CpuStorage::F32(wide::map_rows(x, b, groups, |v, c| v + c)), l1.shape().clone()))
    }

    fn bwd(&self, _x: &Tensor, bias: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<(Option<Tensor>, Option<Tensor>)> {
        Ok((Some(grad_res.clone()), Some(bias_grad(grad_res, bias)?)))
    }
}

/// How many bias rows a fused bias op adds: 1 for inputs `[rows, h]` and a
/// bias `[h]`, g for `[g, rows, h]` and `[g, 1, h]`; other shapes are refused.
pub(crate) fn bias_groups(op: &str, x: &Shape, bias: &Shape) -> Result<usize> {
    match (x.dims(), bias.dims()) {
        ([_, h], [hb]) if h == hb && *h > 0 => Ok(1),
        ([g, _, h], [gb, 1, hb]) if g == gb && h == hb && *h > 0 && *g > 0 => Ok(*g),
        (xd, bd) => candle_core::bail!("{op}: a bias of shape {bd:?} for inputs of shape {xd:?}"),
    }
}

/// The gradient into a bias from the gradient into the sum, as candle's
/// broadcast backward takes it: the sum over the rows it was added to.
pub(crate) fn bias_grad(grad: &Tensor, bias: &Tensor) -> Result<Tensor> {
    if bias.rank() == 3 {
        reduce::sum_keepdim(grad, &[1])
    } else {
        reduce::sum_keepdim(grad, &[0])?.reshape(bias.shape())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    fn random(shape: &[usize]) -> Tensor {
        Tensor::rand(-1f32, 1f32, shape, &Device::Cpu).unwrap()
    }

    fn bits(t: &Tensor) -> Vec<u32> {
        t.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn a_fused_dense_layer_has_linears_outputs_and_gradients_bit_for_bit() {
        for shape in [vec![256usize, 40], vec![3, 7, 40], vec![2, 3, 5, 40], vec![1, 40]] {
            let (w, b) = (Var::from_tensor(&random(&[24, 40])).unwrap(), Var::from_tensor(&random(&[24])).unwrap());
            let x = Var::from_tensor(&random(&shape)).unwrap();
            let layer = Linear::new(w.as_tensor().clone(), Some(b.as_tensor().clone()));
            let weights = random(&[24]);
            let run = |y: Tensor| {
                let grads = y.broadcast_mul(&weights).unwrap().sum_all().unwrap().backward().unwrap();
                let g = |v: &Var| bits(grads.get(v.as_tensor()).unwrap());
                (bits(&y), g(&w), g(&b), g(&x))
            };
            let ours = run(dense(&layer, x.as_tensor()).unwrap());
            let theirs = run(layer.forward(x.as_tensor()).unwrap());
            assert!(ours == theirs, "inputs {shape:?}: outputs or gradients differ from Linear's");
        }
    }

    #[test]
    fn a_bias_of_another_shape_is_refused() {
        let x = random(&[4, 6]);
        let err = bias_add(&x, &random(&[1, 6])).unwrap_err().to_string();
        assert!(err.contains("bias of shape [1, 6]"), "{err}");
    }

    #[test]
    fn a_bias_per_group_has_the_broadcasts_values_and_gradients() {
        let (x, b) = (Var::from_tensor(&random(&[3, 70, 12])).unwrap(), Var::from_tensor(&random(&[3, 1, 12])).unwrap());
        let weights = random(&[3, 70, 12]);
        let run = |y: Tensor| {
            let grads = (&y * &weights).unwrap().sum_all().unwrap().backward().unwrap();
            (bits(&y), bits(grads.get(x.as_tensor()).unwrap()), bits(grads.get(b.as_tensor()).unwrap()))
        };
        let ours = run(bias_add(x.as_tensor(), b.as_tensor()).unwrap());
        let theirs = run(x.as_tensor().broadcast_add(b.as_tensor()).unwrap());
        assert!(ours == theirs, "a bias per group: values or gradients differ from the broadcast's");
    }
}
