//! A distribution's expected value from its logits, `Σ_k softmax(x)_k z_k`
//! per row, as one pass over each row. candle's own path (softmax, a
//! broadcast product, a sum) makes two `[rows, bins]` tensors on the way;
//! this does the same arithmetic in the same order, through candle's own
//! reductions, so its bits are candle's. No gradient flows through it: its
//! callers (the target critic's values, a planner's bootstrapped values) need
//! none.

use candle_core::cpu::kernels::VecOps;
use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};
use rayon::prelude::*;

use super::libm_exp;
use super::wide::split_over_pool;

/// `[rows, bins]` logits → `[rows]` expected values over `support`.
pub fn softmax_expectation(logits: &Tensor, support: &[f32]) -> Result<Tensor> {
    logits.contiguous()?.apply_op1_no_bwd(&SoftmaxExpectation { support })
}

struct SoftmaxExpectation<'a> {
    support: &'a [f32],
}

impl CustomOp1 for SoftmaxExpectation<'_> {
    fn name(&self) -> &'static str {
        "softmax-expectation"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let (rows, bins) = l.shape().dims2()?;
        if bins != self.support.len() || bins == 0 {
            candle_core::bail!("softmax expectation: {bins} logits per row, {} values", self.support.len());
        }
        let (start, end) = l.contiguous_offsets().ok_or_else(|| candle_core::Error::Msg("softmax expectation: non-contiguous logits".into()))?;
        let logits = &s.as_slice::<f32>()?[start..end];
        let mut out = vec![0f32; rows];
        let each = |scratch: &mut Vec<f32>, (value, row): (&mut f32, &[f32])| *value = expectation(row, self.support, scratch);
        if split_over_pool(logits.len()) {
            out.par_iter_mut().zip(logits.par_chunks(bins)).for_each_init(|| vec![0f32; bins], each);
        } else {
            let mut scratch = vec![0f32; bins];
            out.iter_mut().zip(logits.chunks(bins)).for_each(|pair| each(&mut scratch, pair));
        }
        Ok((CpuStorage::F32(out), Shape::from(rows)))
    }
}

/// candle_nn's `softmax_last_dim` for one row (max, e^(x − max), their sum,
/// each divided by it), then the product with the support and candle's sum
/// over the last dimension.
fn expectation(row: &[f32], support: &[f32], scratch: &mut [f32]) -> f32 {
    let n = row.len();
    let mut max = f32::NEG_INFINITY;
    // SAFETY: `row` and `scratch` hold `n` > 0 numbers.
    unsafe { f32::vec_reduce_max(row.as_ptr(), &mut max, n) };
    for (e, &x) in scratch.iter_mut().zip(row) {
        *e = x - max;
    }
    libm_exp::exp_in_place(scratch);
    let mut sum = 0f32;
    unsafe { f32::vec_reduce_sum(scratch.as_ptr(), &mut sum, n) };
    for (e, &z) in scratch.iter_mut().zip(support) {
        *e = *e / sum * z;
    }
    let mut value = 0f32;
    unsafe { f32::vec_reduce_sum(scratch.as_ptr(), &mut value, n) };
    value
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::DEVICE;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_fused_expectation_gives_candles_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let bits = |t: &Tensor| t.to_vec1::<f32>().unwrap().into_iter().map(f32::to_bits).collect::<Vec<_>>();
        for bins in [2, 7, 51, 101] {
            let support: Vec<f32> = (0..bins).map(|k| 300.0 * k as f32 / (bins - 1) as f32).collect();
            let logits: Vec<f32> = (0..333 * bins).map(|_| rng.random_range(-20.0f32..20.0)).collect();
            let logits = Tensor::from_vec(logits, (333, bins), &DEVICE).unwrap();
            let z = Tensor::from_slice(&support, (1, bins), &DEVICE).unwrap();
            let want = candle_nn::ops::softmax_last_dim(&logits).unwrap().broadcast_mul(&z).unwrap().sum(1).unwrap();
            let got = softmax_expectation(&logits, &support).unwrap();
            assert_eq!(bits(&got), bits(&want), "bins {bins}");
        }
        // 1000 rows of 101 bins are cut over the pool: one thread and two give candle's bits.
        let logits: Vec<f32> = (0..1000 * 101).map(|_| rng.random_range(-20.0f32..20.0)).collect();
        let logits = Tensor::from_vec(logits, (1000, 101), &DEVICE).unwrap();
        let support: Vec<f32> = (0..101).map(|k| 3.0 * k as f32 - 150.0).collect();
        let z = Tensor::from_slice(&support, (1, 101), &DEVICE).unwrap();
        let want = candle_nn::ops::softmax_last_dim(&logits).unwrap().broadcast_mul(&z).unwrap().sum(1).unwrap();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let got = pool.install(|| softmax_expectation(&logits, &support)).unwrap();
            assert_eq!(bits(&got), bits(&want), "1000 rows on {threads} threads");
        }
        let wrong = Tensor::zeros((3, 4), candle_core::DType::F32, &DEVICE).unwrap();
        assert!(softmax_expectation(&wrong, &[1.0, 2.0]).is_err());
    }
}
