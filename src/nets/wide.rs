//! Element-wise loops compiled twice: for baseline x86-64 (4 lanes) and,
//! picked at run time where the CPU has it, for AVX2 (8 lanes). Rust never
//! fuses a multiply and an add on its own, and no lane reads another, so
//! both copies give the same bits: the numbers do not depend on the CPU.
//! Large inputs are cut into chunks over the rayon pool's threads; each
//! element is still computed alone, so the bits do not depend on the
//! thread count either.

use std::mem::MaybeUninit;

use rayon::prelude::*;

/// Inputs shorter than this stay on the calling thread (candle's own
/// threshold for its parallel element-wise ops), and longer ones go in
/// chunks of about `CHUNK` numbers.
const PARALLEL_FROM: usize = 64 * 1024;
const CHUNK: usize = 16 * 1024;

/// Whether a pass over `len` numbers is cut over the pool: only a long one
/// on a pool of several threads. A short one stays on the calling thread:
/// from a thread outside the pool (a planner on the main thread), handing
/// it over and waiting cost two context switches, about what a
/// 250-row pass itself takes.
pub fn split_over_pool(len: usize) -> bool {
    len >= PARALLEL_FROM && rayon::current_num_threads() > 1
}

/// `f` of each element.
pub fn map<F: Fn(f32) -> f32 + Sync>(x: &[f32], f: F) -> Vec<f32> {
    in_chunks(x.len(), 1, |out, at| {
        let x = &x[at..at + out.len()];
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { map_avx2(out, x, &f) };
        }
        map_baseline(out, x, &f)
    })
}

/// `f` of each pair of elements; `a` and `b` have one length.
pub fn zip_map<F: Fn(f32, f32) -> f32 + Sync>(a: &[f32], b: &[f32], f: F) -> Vec<f32> {
    assert_eq!(a.len(), b.len(), "zip_map over slices of two lengths");
    in_chunks(a.len(), 1, |out, at| {
        let (a, b) = (&a[at..at + out.len()], &b[at..at + out.len()]);
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { zip_map_avx2(out, a, b, &f) };
        }
        zip_map_baseline(out, a, b, &f)
    })
}

/// `f(x, b)` of each element of `x` and its column's number of `b`: `x` is
/// `groups` equal blocks of rows, block g's rows of `b.len() / groups`
/// numbers each, paired with b's g-th such row (one bias per group, added to
/// each of its rows, say).
pub fn map_rows<F: Fn(f32, f32) -> f32 + Sync>(x: &[f32], b: &[f32], groups: usize, f: F) -> Vec<f32> {
    if x.is_empty() {
        return Vec::new();
    }
    let whole = groups > 0 && b.len() % groups == 0 && b.len() > 0 && x.len() % b.len() == 0;
    assert!(whole, "map_rows: {} numbers in {groups} groups of rows of {} / {groups}", x.len(), b.len());
    let rows = Rows { width: b.len() / groups, per_group: x.len() / b.len() };
    in_chunks(x.len(), rows.width, |out, at| {
        let x = &x[at..at + out.len()];
        let first = at / rows.width;
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { map_rows_avx2(out, x, b, rows, first, &f) };
        }
        map_rows_baseline(out, x, b, rows, first, &f)
    })
}

/// `len` outputs written by `kernel(chunk, offset of its first output)`:
/// all at once, or in chunks of whole multiples of `unit` over the pool.
fn in_chunks<K: Fn(&mut [MaybeUninit<f32>], usize) + Sync>(len: usize, unit: usize, kernel: K) -> Vec<f32> {
    let mut out = Vec::with_capacity(len);
    let spare = &mut out.spare_capacity_mut()[..len];
    if split_over_pool(len) {
        let chunk = CHUNK.div_ceil(unit) * unit;
        spare.par_chunks_mut(chunk).enumerate().for_each(|(i, part)| kernel(part, i * chunk));
    } else {
        kernel(spare, 0);
    }
    // SAFETY: each kernel writes every element of its chunk, and the chunks cover all `len`.
    unsafe { out.set_len(len) };
    out
}

/// How `map_rows`' input is cut: rows of `width`, `per_group` rows per bias row.
#[derive(Clone, Copy)]
struct Rows {
    width: usize,
    per_group: usize,
}

// Plain loops over slices, not `collect`: the AVX2 copies must inline all
// of it, and `collect`'s machinery stays an out-of-line baseline call.
#[inline(always)]
fn map_baseline<F: Fn(f32) -> f32>(out: &mut [MaybeUninit<f32>], x: &[f32], f: &F) {
    for (o, &v) in out.iter_mut().zip(x) {
        o.write(f(v));
    }
}

#[inline(always)]
fn zip_map_baseline<F: Fn(f32, f32) -> f32>(out: &mut [MaybeUninit<f32>], a: &[f32], b: &[f32], f: &F) {
    for ((o, &x), &y) in out.iter_mut().zip(a).zip(b) {
        o.write(f(x, y));
    }
}

/// Rows `first..` of `map_rows`' input.
#[inline(always)]
fn map_rows_baseline<F: Fn(f32, f32) -> f32>(out: &mut [MaybeUninit<f32>], x: &[f32], b: &[f32], rows: Rows, first: usize, f: &F) {
    for (r, (out_row, x_row)) in out.chunks_mut(rows.width).zip(x.chunks(rows.width)).enumerate() {
        let g = (first + r) / rows.per_group;
        let bias = &b[g * rows.width..(g + 1) * rows.width];
        for ((o, &v), &c) in out_row.iter_mut().zip(x_row).zip(bias) {
            o.write(f(v, c));
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn map_rows_avx2<F: Fn(f32, f32) -> f32>(out: &mut [MaybeUninit<f32>], x: &[f32], b: &[f32], rows: Rows, first: usize, f: &F) {
    map_rows_baseline(out, x, b, rows, first, f)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn map_avx2<F: Fn(f32) -> f32>(out: &mut [MaybeUninit<f32>], x: &[f32], f: &F) {
    map_baseline(out, x, f)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn zip_map_avx2<F: Fn(f32, f32) -> f32>(out: &mut [MaybeUninit<f32>], a: &[f32], b: &[f32], f: &F) {
    zip_map_baseline(out, a, b, f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::fast_math;

    /// Inputs over the activations' whole range, odd in length (a tail past the last full vector).
    fn inputs(len: usize) -> Vec<f32> {
        (0..len).map(|i| (i as f32 - len as f32 / 2.0) * 0.0173 + (i % 7) as f32 * 1e-3).collect()
    }

    fn bits(v: Vec<f32>) -> Vec<u32> {
        v.into_iter().map(f32::to_bits).collect()
    }

    /// Each copy, chunked or not, against the plain per-element results. On
    /// a CPU without AVX2 this checks the baseline copy alone.
    fn check(len: usize) {
        let x = inputs(len);
        let y: Vec<f32> = x.iter().rev().map(|v| v * 0.5).collect();
        let elu = fast_math::elu;
        let grad = |y: f32, g: f32| g * (1.0 - y * y);
        let each = |f: &dyn Fn(f32) -> f32| bits(x.iter().map(|&v| f(v)).collect());
        assert_eq!(bits(map(&x, fast_math::tanh)), each(&fast_math::tanh));
        assert_eq!(bits(map(&x, elu)), each(&elu));
        assert_eq!(bits(zip_map(&x, &y, grad)), bits(x.iter().zip(&y).map(|(&a, &b)| grad(a, b)).collect()));
        let bias: Vec<f32> = (0..53).map(|i| i as f32 * 0.01 - 0.2).collect();
        let rows = &x[..53 * (len / 53 / 4 * 4)];
        let add_elu = |v: f32, b: f32| elu(v + b);
        let each: Vec<f32> = rows.iter().enumerate().map(|(i, &v)| elu(v + bias[i % 53])).collect();
        assert_eq!(bits(map_rows(rows, &bias, 1, add_elu)), bits(each));
        // Four groups of rows of 53, a bias row each.
        let per_group = rows.len() / 4;
        let biases: Vec<f32> = (0..4 * 53).map(|i| i as f32 * 0.003 - 0.3).collect();
        let grouped: Vec<f32> = rows.iter().enumerate().map(|(i, &v)| elu(v + biases[(i / per_group) * 53 + i % 53])).collect();
        assert_eq!(bits(map_rows(rows, &biases, 4, add_elu)), bits(grouped));
        assert!(map_rows(&[], &bias, 1, add_elu).is_empty());
    }

    #[test]
    fn every_copy_gives_each_elements_own_bits() {
        check(10_007);
    }

    /// Past `PARALLEL_FROM`, on one thread and on two: chunks that end
    /// inside a row of 53 or a group would put a bias on the wrong numbers.
    #[test]
    fn chunked_over_two_threads_the_bits_are_the_same() {
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| check(3 * PARALLEL_FROM + 4_321));
        }
    }
}
