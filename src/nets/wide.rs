//! Element-wise loops compiled twice: for baseline x86-64 (4 lanes) and,
//! picked at run time where the CPU has it, for AVX2 (8 lanes). Rust never
//! fuses a multiply and an add on its own, and no lane reads another, so
//! both copies give the same bits: the numbers do not depend on the CPU.

/// `f` of each element.
pub fn map<F: Fn(f32) -> f32>(x: &[f32], f: F) -> Vec<f32> {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { map_avx2(x, f) };
    }
    map_baseline(x, f)
}

/// `f` of each pair of elements; `a` and `b` have one length.
pub fn zip_map<F: Fn(f32, f32) -> f32>(a: &[f32], b: &[f32], f: F) -> Vec<f32> {
    assert_eq!(a.len(), b.len(), "zip_map over slices of two lengths");
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { zip_map_avx2(a, b, f) };
    }
    zip_map_baseline(a, b, f)
}

/// `f(x, b)` of each element of `x` and its column's number of `b`: `x` is
/// `groups` equal blocks of rows, block g's rows of `b.len() / groups`
/// numbers each, paired with b's g-th such row (one bias per group, added to
/// each of its rows, say).
pub fn map_rows<F: Fn(f32, f32) -> f32>(x: &[f32], b: &[f32], groups: usize, f: F) -> Vec<f32> {
    if x.is_empty() {
        return Vec::new();
    }
    let whole = groups > 0 && b.len() % groups == 0 && b.len() > 0 && x.len() % b.len() == 0;
    assert!(whole, "map_rows: {} numbers in {groups} groups of rows of {} / {groups}", x.len(), b.len());
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { map_rows_avx2(x, b, groups, f) };
    }
    map_rows_baseline(x, b, groups, f)
}

// A plain loop over slices, not `collect`: the AVX2 copies must inline all
// of it, and `collect`'s machinery stays an out-of-line baseline call.
#[inline(always)]
fn map_baseline<F: Fn(f32) -> f32>(x: &[f32], f: F) -> Vec<f32> {
    let mut out = Vec::with_capacity(x.len());
    for (o, &v) in out.spare_capacity_mut()[..x.len()].iter_mut().zip(x) {
        o.write(f(v));
    }
    // SAFETY: each of the x.len() elements was written just above.
    unsafe { out.set_len(x.len()) };
    out
}

#[inline(always)]
fn zip_map_baseline<F: Fn(f32, f32) -> f32>(a: &[f32], b: &[f32], f: F) -> Vec<f32> {
    let mut out = Vec::with_capacity(a.len());
    for ((o, &x), &y) in out.spare_capacity_mut()[..a.len()].iter_mut().zip(a).zip(b) {
        o.write(f(x, y));
    }
    // SAFETY: each of the a.len() elements was written just above (b is as long).
    unsafe { out.set_len(a.len()) };
    out
}

#[inline(always)]
fn map_rows_baseline<F: Fn(f32, f32) -> f32>(x: &[f32], b: &[f32], groups: usize, f: F) -> Vec<f32> {
    let (block, width) = (x.len() / groups, b.len() / groups);
    let mut out = Vec::with_capacity(x.len());
    let blocks = out.spare_capacity_mut()[..x.len()].chunks_mut(block).zip(x.chunks(block)).zip(b.chunks(width));
    for ((out_block, x_block), bias) in blocks {
        for (out_row, x_row) in out_block.chunks_mut(width).zip(x_block.chunks(width)) {
            for ((o, &v), &c) in out_row.iter_mut().zip(x_row).zip(bias) {
                o.write(f(v, c));
            }
        }
    }
    // SAFETY: each of the x.len() elements was written just above (x is whole rows).
    unsafe { out.set_len(x.len()) };
    out
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn map_rows_avx2<F: Fn(f32, f32) -> f32>(x: &[f32], b: &[f32], groups: usize, f: F) -> Vec<f32> {
    map_rows_baseline(x, b, groups, f)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn map_avx2<F: Fn(f32) -> f32>(x: &[f32], f: F) -> Vec<f32> {
    map_baseline(x, f)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn zip_map_avx2<F: Fn(f32, f32) -> f32>(a: &[f32], b: &[f32], f: F) -> Vec<f32> {
    zip_map_baseline(a, b, f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::fast_math;

    /// Inputs over the activations' whole range, odd in length (a tail past the last full vector).
    fn inputs() -> Vec<f32> {
        (0..10_007).map(|i| (i as f32 - 5_003.0) * 0.0173 + (i % 7) as f32 * 1e-3).collect()
    }

    /// On a CPU without AVX2 both sides are the baseline copy, and this
    /// checks only the loops against the plain per-element results.
    #[test]
    fn both_copies_give_the_same_bits() {
        let x = inputs();
        let y: Vec<f32> = x.iter().rev().map(|v| v * 0.5).collect();
        let elu = fast_math::elu;
        let grad = |y: f32, g: f32| g * (1.0 - y * y);
        let bits = |v: Vec<f32>| v.into_iter().map(f32::to_bits).collect::<Vec<_>>();
        assert_eq!(bits(map(&x, fast_math::tanh)), bits(map_baseline(&x, fast_math::tanh)));
        assert_eq!(bits(map(&x, elu)), bits(map_baseline(&x, elu)));
        assert_eq!(bits(zip_map(&x, &y, grad)), bits(zip_map_baseline(&x, &y, grad)));
        let bias: Vec<f32> = (0..53).map(|i| i as f32 * 0.01 - 0.2).collect();
        let rows = &x[..53 * 188];
        let add_elu = |v: f32, b: f32| elu(v + b);
        assert_eq!(bits(map_rows(rows, &bias, 1, add_elu)), bits(map_rows_baseline(rows, &bias, 1, add_elu)));
        let each: Vec<f32> = rows.iter().enumerate().map(|(i, &v)| elu(v + bias[i % 53])).collect();
        assert_eq!(bits(map_rows(rows, &bias, 1, add_elu)), bits(each));
        // Four groups of 47 rows of 53, a bias row each.
        let biases: Vec<f32> = (0..4 * 53).map(|i| i as f32 * 0.003 - 0.3).collect();
        let grouped: Vec<f32> = rows.iter().enumerate().map(|(i, &v)| elu(v + biases[(i / (47 * 53)) * 53 + i % 53])).collect();
        assert_eq!(bits(map_rows(rows, &biases, 4, add_elu)), bits(grouped));
        assert!(map_rows(&[], &bias, 1, add_elu).is_empty());
    }
}
