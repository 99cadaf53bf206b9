//! e^x for f32 with the bits of glibc's `expf`, eight at a time. The
//! critic's expected value (candle's softmax) calls `expf` once per bin,
//! and that scalar call was the largest single cost of a small learner
//! step after the matrix products. glibc's `expf` (since 2.27) works in
//! f64: x·32/ln2 rounded by adding 1.5·2⁵², a 32-entry table of 2^(i/32),
//! and a degree-3 polynomial, then one rounding to f32. Its FMA build,
//! which every CPU with AVX2 and FMA runs, fuses five of those steps; the
//! same steps with `mul_add` in an AVX2 + FMA loop give its bits (checked
//! against the library over every f32 by hand, and over a stride in the
//! tests). Arguments outside its main range (|x| ≥ 88, NaN, infinities)
//! and CPUs without AVX2 and FMA go to the library itself.

/// `exp` of each element, in place.
pub fn exp_in_place(xs: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has AVX2 and FMA, checked just above.
        return unsafe { exp_avx2_fma(xs) };
    }
    xs.iter_mut().for_each(|x| *x = x.exp());
}

/// 2^(i/32) as f64 bits, less i << 47 (glibc's `__exp2f_data.tab`).
const TABLE: [u64; 32] = [
    0x3ff0000000000000, 0x3fefd9b0d3158574, 0x3fefb5586cf9890f, 0x3fef9301d0125b51, 0x3fef72b83c7d517b, 0x3fef54873168b9aa, 0x3fef387a6e756238,
    0x3fef1e9df51fdee1, 0x3fef06fe0a31b715, 0x3feef1a7373aa9cb, 0x3feedea64c123422, 0x3feece086061892d, 0x3feebfdad5362a27, 0x3feeb42b569d4f82,
    0x3feeab07dd485429, 0x3feea47eb03a5585, 0x3feea09e667f3bcd, 0x3fee9f75e8ec5f74, 0x3feea11473eb0187, 0x3feea589994cce13, 0x3feeace5422aa0db,
    0x3feeb737b0cdc5e5, 0x3feec49182a3f090, 0x3feed503b23e255d, 0x3feee89f995ad3ad, 0x3feeff76f2fb5e47, 0x3fef199bdd85529c, 0x3fef3720dcef9069,
    0x3fef5818dcfba487, 0x3fef7c97337b9b5f, 0x3fefa4afa2a490da, 0x3fefd0765b6e4540,
];
/// 32 / ln 2, the rounding shift 1.5·2⁵², and the polynomial's coefficients.
const INV_LN2_N: u64 = 0x40471547652b82fe;
const SHIFT: u64 = 0x4338000000000000;
const C: [u64; 3] = [0x3ebc6af84b912394, 0x3f2ebfce50fac4f3, 0x3f962e42ff0c52d6];

/// glibc's main path, |x| < 88, read off x's exponent and top three mantissa bits.
#[inline(always)]
fn in_main_range(x: f32) -> bool {
    (x.to_bits() >> 20) & 0x7ff <= 0x42a
}

#[inline(always)]
fn main_path(x: f32) -> f32 {
    let (inv_ln2_n, shift) = (f64::from_bits(INV_LN2_N), f64::from_bits(SHIFT));
    let xd = f64::from(x);
    let kd = inv_ln2_n.mul_add(xd, shift);
    let ki = kd.to_bits();
    let kd = kd - shift;
    let r = inv_ln2_n.mul_add(xd, -kd);
    let s = f64::from_bits(TABLE[(ki % 32) as usize].wrapping_add(ki << 47));
    let z = f64::from_bits(C[0]).mul_add(r, f64::from_bits(C[1]));
    let r2 = r * r;
    let y = f64::from_bits(C[2]).mul_add(r, 1.0);
    (z.mul_add(r2, y) * s) as f32
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn exp_avx2_fma(xs: &mut [f32]) {
    const BLOCK: usize = 64;
    for block in xs.chunks_mut(BLOCK) {
        let mut args = [0f32; BLOCK];
        args[..block.len()].copy_from_slice(block);
        for (y, &x) in block.iter_mut().zip(&args) {
            *y = main_path(x);
        }
        for (y, &x) in block.iter_mut().zip(&args) {
            if !in_main_range(x) {
                *y = x.exp();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(patterns: impl Iterator<Item = u32>) -> usize {
        let xs: Vec<f32> = patterns.map(f32::from_bits).collect();
        let mut ours = xs.clone();
        exp_in_place(&mut ours);
        let wrong = xs.iter().zip(&ours).filter(|(x, y)| x.exp().to_bits() != y.to_bits() && !(x.exp().is_nan() && y.is_nan())).count();
        assert_eq!(wrong, 0, "{wrong} of {} arguments differ from the library's expf", xs.len());
        xs.len()
    }

    #[test]
    fn every_strided_argument_has_the_librarys_bits() {
        // Every 4099th bit pattern (both signs, every exponent), and every
        // pattern around 0 and near the main range's edges.
        let checked = check((0..=u32::MAX / 4099).map(|i| i * 4099));
        assert!(checked > 1_000_000);
        check((0..1u32 << 16).chain((0x42a0_0000..0x42b1_0000).step_by(7)).chain((0xc2a0_0000..0xc2d0_0000).step_by(7)));
    }

    /// Every f32, about a minute on one core: `cargo test --release -- --ignored every_f32`.
    #[test]
    #[ignore]
    fn every_f32_has_the_librarys_bits() {
        for high in 0..=u16::MAX as u32 {
            check((0..1u32 << 16).map(|low| high << 16 | low));
        }
    }
}
