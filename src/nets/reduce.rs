//! Sums over a tensor's leading or middle dimensions. candle's `sum` over
//! any dimension but the last walks the whole input one element at a
//! time, with two integer divisions per element to find its output slot;
//! the learner's backward passes take such a sum for every bias and every
//! layer norm (15 % of a small learner step). Here the same sums are
//! row-wise additions, in candle's order: each output starts at 0 and adds
//! its inputs in ascending index order, so the bits are candle's.

use candle_core::{CpuStorage, CustomOp1, CustomOp2, DType, Layout, Result, Shape, Tensor};
use rayon::prelude::*;

use super::rows::f32_slice;

/// `t.sum_keepdim(dims)`, with candle's bits. `dims` must be sorted; the
/// fast path takes a contiguous run of them that stops before the last
/// dimension, on f32 CPU tensors. Anything else is candle's own.
pub fn sum_keepdim(t: &Tensor, dims: &[usize]) -> Result<Tensor> {
    match Block::of(t, dims) {
        Some(block) => t.contiguous()?.apply_op1_no_bwd(&SumBlock(block)),
        None => t.sum_keepdim(dims),
    }
}

/// `(a · b).sum_keepdim(dims)` for two tensors of one shape, with the bits
/// of the product taken first and then summed, without the product tensor.
pub fn sum_product_keepdim(a: &Tensor, b: &Tensor, dims: &[usize]) -> Result<Tensor> {
    match Block::of(a, dims) {
        Some(block) if a.shape() == b.shape() && b.dtype() == DType::F32 => {
            a.contiguous()?.apply_op2_no_bwd(&b.contiguous()?, &SumProductBlock(block))
        }
        _ => (a * b)?.sum_keepdim(dims),
    }
}

/// `x.unsqueeze(0)?.broadcast_as((n, ..x.dims()))` as a contiguous copy,
/// whose backward pass sums the `n` copies' gradients as candle's broadcast
/// does, in `sum_keepdim`'s order.
pub fn repeat_leading(x: &Tensor, n: usize) -> Result<Tensor> {
    if !x.device().is_cpu() || x.dtype() != DType::F32 {
        let mut dims = vec![n];
        dims.extend_from_slice(x.dims());
        return x.unsqueeze(0)?.broadcast_as(dims);
    }
    x.contiguous()?.apply_op1(RepeatLeading(n))
}

struct RepeatLeading(usize);

impl CustomOp1 for RepeatLeading {
    fn name(&self) -> &'static str {
        "repeat-leading"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = f32_slice(s, l, "repeat")?;
        let mut dims = vec![self.0];
        dims.extend_from_slice(l.shape().dims());
        Ok((CpuStorage::F32(x.repeat(self.0)), Shape::from(dims)))
    }

    fn bwd(&self, x: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some(sum_keepdim(grad_res, &[0])?.reshape(x.shape())?))
    }
}

/// A tensor seen as `[outer, reduced, inner]`, summed over the middle: the
/// dimensions `first..=last` of its shape.
#[derive(Clone, Copy, Debug)]
struct Block {
    outer: usize,
    reduced: usize,
    inner: usize,
    first: usize,
    last: usize,
}

impl Block {
    fn of(t: &Tensor, dims: &[usize]) -> Option<Self> {
        let shape = t.dims();
        let (&first, &last) = (dims.first()?, dims.last()?);
        let run = dims.windows(2).all(|w| w[1] == w[0] + 1);
        if !t.device().is_cpu() || t.dtype() != DType::F32 || !run || last + 1 >= shape.len() {
            return None;
        }
        Some(Self {
            outer: shape[..first].iter().product(),
            reduced: shape[first..=last].iter().product(),
            inner: shape[last + 1..].iter().product(),
            first,
            last,
        })
    }

    fn out_shape(&self, input: &Shape) -> Shape {
        let mut out = input.dims().to_vec();
        out[self.first..=self.last].iter_mut().for_each(|d| *d = 1);
        Shape::from(out)
    }

    /// Each output row starts at 0 and `add`s into it, in ascending order,
    /// its input rows of `a` (and of `b`, where not empty).
    fn sum(&self, a: &[f32], b: &[f32], add: impl Fn(&mut [f32], &[f32], &[f32]) + Sync) -> Vec<f32> {
        let mut out = vec![0f32; self.outer * self.inner];
        if self.inner == 0 {
            return out;
        }
        // Columns cut into as many pieces as the pool has threads, each
        // summed over every row by one thread: the order per output is kept.
        let threads = if a.len() >= PARALLEL_FROM { rayon::current_num_threads() } else { 1 };
        let width = self.inner.div_ceil(threads).next_multiple_of(8).min(self.inner);
        let pieces: Vec<(usize, usize, &mut [f32])> = out
            .chunks_exact_mut(self.inner)
            .enumerate()
            .flat_map(|(o, row)| row.chunks_mut(width).enumerate().map(move |(k, acc)| (o, k * width, acc)))
            .collect();
        let piece = |(o, from, acc): (usize, usize, &mut [f32])| {
            for r in 0..self.reduced {
                let start = (o * self.reduced + r) * self.inner + from;
                let cols = start..start + acc.len();
                add(acc, &a[cols.clone()], if b.is_empty() { &[] } else { &b[cols] });
            }
        };
        if threads > 1 {
            pieces.into_par_iter().for_each(piece);
        } else {
            pieces.into_iter().for_each(piece);
        }
        out
    }
}

/// Inputs shorter than this are summed on the calling thread.
const PARALLEL_FROM: usize = 64 * 1024;


struct SumBlock(Block);

impl CustomOp1 for SumBlock {
    fn name(&self) -> &'static str {
        "sum-block"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = f32_slice(s, l, "sum")?;
        let out = self.0.sum(x, &[], |acc, x, _| acc.iter_mut().zip(x).for_each(|(a, &x)| *a += x));
        Ok((CpuStorage::F32(out), self.0.out_shape(l.shape())))
    }
}

struct SumProductBlock(Block);

impl CustomOp2 for SumProductBlock {
    fn name(&self) -> &'static str {
        "sum-product-block"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (a, b) = (f32_slice(s1, l1, "sum")?, f32_slice(s2, l2, "sum")?);
        let out = self.0.sum(a, b, |acc, a, b| acc.iter_mut().zip(a.iter().zip(b)).for_each(|(s, (&a, &b))| *s += a * b));
        Ok((CpuStorage::F32(out), self.0.out_shape(l1.shape())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    fn random(shape: &[usize], seed: u64) -> Tensor {
        let n: usize = shape.iter().product();
        let mut state = seed;
        let values: Vec<f32> = (0..n)
            .map(|_| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 3.0
            })
            .collect();
        Tensor::from_vec(values, shape, &Device::Cpu).unwrap()
    }

    fn bits(t: &Tensor) -> Vec<u32> {
        t.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn block_sums_give_candles_bits_and_shapes() {
        let cases: [(&[usize], &[usize]); 6] =
            [(&[256, 128], &[0]), (&[7, 33, 5], &[1]), (&[7, 33, 5], &[0, 1]), (&[4, 3, 2, 6], &[1, 2]), (&[1, 9], &[0]), (&[0, 4], &[0])];
        for (k, (shape, dims)) in cases.iter().enumerate() {
            let (a, b) = (random(shape, k as u64), random(shape, 100 + k as u64));
            let ours = sum_keepdim(&a, dims).unwrap();
            let theirs = a.sum_keepdim(*dims).unwrap();
            assert_eq!(ours.dims(), theirs.dims(), "{shape:?} over {dims:?}");
            assert_eq!(bits(&ours), bits(&theirs), "{shape:?} over {dims:?}");
            let ours = sum_product_keepdim(&a, &b, dims).unwrap();
            let theirs = (&a * &b).unwrap().sum_keepdim(*dims).unwrap();
            assert_eq!(bits(&ours), bits(&theirs), "the product, {shape:?} over {dims:?}");
        }
    }

    #[test]
    fn on_two_threads_the_sums_are_the_same() {
        let (a, b) = (random(&[2_600, 101], 21), random(&[2_600, 101], 22));
        let sums = || (bits(&sum_keepdim(&a, &[0]).unwrap()), bits(&sum_product_keepdim(&a, &b, &[0]).unwrap()));
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(sums);
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(sums);
        assert!(one == two, "the sums depend on the thread count");
        assert_eq!(one.0, bits(&a.sum_keepdim(0).unwrap()));
    }

    #[test]
    fn a_repeat_has_the_broadcasts_values_and_gradient() {
        let x = candle_core::Var::from_tensor(&random(&[37, 8], 11)).unwrap();
        let weights = random(&[10, 37, 8], 12);
        let run = |y: Tensor| {
            let grads = (&y * &weights).unwrap().sum_all().unwrap().backward().unwrap();
            (bits(&y), bits(grads.get(x.as_tensor()).unwrap()))
        };
        let ours = run(repeat_leading(x.as_tensor(), 10).unwrap());
        let theirs = run(x.as_tensor().unsqueeze(0).unwrap().broadcast_as((10, 37, 8)).unwrap());
        assert!(ours == theirs, "a repeat's values or gradient differ from the broadcast's");
    }

    #[test]
    fn a_strided_input_and_the_last_dimension_are_summed_as_candle_sums_them() {
        let a = random(&[6, 10], 7);
        let t = a.t().unwrap();
        assert_eq!(bits(&sum_keepdim(&t, &[0]).unwrap()), bits(&t.sum_keepdim(0).unwrap()));
        assert_eq!(bits(&sum_keepdim(&a, &[1]).unwrap()), bits(&a.sum_keepdim(1).unwrap()));
        assert_eq!(bits(&sum_keepdim(&a, &[0, 1]).unwrap()), bits(&a.sum_keepdim((0, 1)).unwrap()));
    }
}
