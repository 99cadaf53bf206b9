//! Branch-free `exp` and `tanh` for f32 that the compiler vectorises.
//! glibc's `expf`/`tanhf` are scalar calls, and in a learner step at
//! the small budget's layer sizes they cost more than the matrix products.

const LOG2E: f32 = std::f32::consts::LOG2_E;
const LN2_HI: f32 = 0.693_145_75;
const LN2_LO: f32 = 1.428_606_8e-6;

/// e^x to about 2e-7 relative error: x = n ln2 + r, |r| ≤ ln2/2, a degree-6
/// polynomial for e^r, 2^n through the exponent bits.
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 88.0);
    // Round to nearest by the 1.5·2²³ trick: `floor` is a library call on baseline x86-64.
    const ROUND: f32 = 12_582_912.0;
    let k = x * LOG2E + ROUND;
    let n = k - ROUND;
    let r = x - n * LN2_HI - n * LN2_LO;
    let p = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    // k's low mantissa bits hold n (offset by ROUND's): the same 2^n as
    // `n as i32` without a saturating float-to-int conversion, which kept
    // the loop from vectorising (1.8× faster on baseline x86-64).
    let ni = (k.to_bits() as i32).wrapping_sub(ROUND.to_bits() as i32);
    p * f32::from_bits((ni.wrapping_add(127) << 23) as u32)
}

/// tanh(x) = sign(x) (1 − e^{−2|x|}) / (1 + e^{−2|x|}).
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let t = exp(-2.0 * x.abs());
    ((1.0 - t) / (1.0 + t)).copysign(x)
}

/// ELU (α = 1): `x` above 0, `e^x − 1` otherwise.
#[inline(always)]
pub fn elu(x: f32) -> f32 {
    if x > 0.0 {
        x
    } else {
        exp(x) - 1.0
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn fast_exp_and_tanh_match_the_library_closely() {
        let mut x = -30.0f32;
        while x < 30.0 {
            let (e, want) = (super::exp(x), x.exp());
            assert!(((e - want) / want).abs() < 1e-6, "exp({x}) = {e}, want {want}");
            let (t, want) = (super::tanh(x), x.tanh());
            assert!((t - want).abs() < 1e-6, "tanh({x}) = {t}, want {want}");
            x += 0.01;
        }
        assert_eq!(super::tanh(0.0), 0.0);
        assert_eq!(super::exp(-200.0), super::exp(-87.0));
    }
}
