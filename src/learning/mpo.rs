//! MPO's policy-improvement terms (Abdolmaleki et al., 2018) on tensors:
//! the E-step's temperature dual and weights, and the M-step's decoupled
//! KL trust regions for a diagonal Gaussian (closed forms, summed over
//! action dimensions, averaged over states).

use candle_core::{Result, Tensor, D};

use crate::nets::gaussian::softplus;

/// A positive dual variable from its unconstrained parameter: softplus + 1e-8.
pub fn positive(raw: &Tensor) -> Result<Tensor> {
    softplus(raw)? + 1e-8
}

/// The inverse of [`positive`], for initial values.
pub fn raw_for(value: f64) -> f64 {
    (value.exp_m1()).ln()
}

/// `L_η = η ε + η · mean_i [logsumexp_j (Q_ij / η) − log N]` for `q` `[states, N]`
/// (held fixed) and `eta` `[1]`.
pub fn temperature_loss(q: &Tensor, eta: &Tensor, epsilon: f64) -> Result<Tensor> {
    let n = q.dim(1)? as f64;
    let lse = q.broadcast_div(eta)?.log_sum_exp(1)?.mean_all()?;
    ((eta * epsilon)? + eta.broadcast_mul(&(lse - n.ln())?)?)?.sum_all()
}

/// E-step weights `softmax_j (Q_ij / η)`, `[states, N]`, without gradient.
pub fn weights(q: &Tensor, eta: &Tensor) -> Result<Tensor> {
    Ok(candle_nn::ops::softmax(&q.broadcast_div(&eta.detach())?, D::Minus1)?.detach())
}

/// The E-step's realised KL over its bound, acme's `kl_q_rel`:
/// `mean_i Σ_j w_ij log(N w_ij) / ε` for weights `[states, N]` (KL(q ‖ π')
/// with π' weighing each of its N samples 1/N). 1 when the dual binds.
pub fn relative_e_step_kl(weights: &Tensor, epsilon: f64) -> Result<Tensor> {
    let n = weights.dim(1)? as f64;
    // w log(N w) → 0 as w → 0: clamped inside the log only.
    let log_ratio = (weights * n)?.clamp(1e-30, f64::MAX)?.log()?;
    (weights * log_ratio)?.sum(D::Minus1)?.mean_all()? / epsilon
}

/// `mean_s Σ_d (μ_d − μ'_d)² / (2 σ'_d²)`: KL(π' ‖ N(μ, σ')).
pub fn kl_mean(mean: &Tensor, target_mean: &Tensor, target_std: &Tensor) -> Result<Tensor> {
    ((mean - target_mean)?.sqr()? / (target_std.sqr()? * 2.0)?)?.sum(D::Minus1)?.mean_all()
}

/// `mean_s Σ_d ½ [σ'²/σ² − 1 + log(σ²/σ'²)]`: KL(π' ‖ N(μ', σ)).
pub fn kl_cov(std: &Tensor, target_std: &Tensor) -> Result<Tensor> {
    let ratio = (target_std.sqr()? / std.sqr()?)?;
    (((&ratio - 1.0)? - ratio.log()?)? * 0.5)?.sum(D::Minus1)?.mean_all()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::optim::Adam;
    use crate::nets::DEVICE;
    use candle_core::Var;

    #[test]
    fn the_temperature_dual_meets_its_kl_bound_on_a_toy_q() {
        // Four states, eight actions drawn from π' (so π' weighs each 1/N).
        let q: Vec<f32> = (0..32).map(|i| ((i * 7) % 11) as f32 * 0.5 + (i / 8) as f32).collect();
        let q = Tensor::from_vec(q, (4, 8), &DEVICE).unwrap();
        let epsilon = 0.1;
        let raw = Var::from_tensor(&Tensor::new(&[raw_for(1.0) as f32], &DEVICE).unwrap()).unwrap();
        let mut opt = Adam::new([&raw], 0.05, None).unwrap();
        for _ in 0..3000 {
            let eta = positive(raw.as_tensor()).unwrap();
            let loss = temperature_loss(&q, &eta, epsilon).unwrap();
            opt.step(&loss.backward().unwrap()).unwrap();
        }
        let eta = positive(raw.as_tensor()).unwrap();
        let w = weights(&q, &eta).unwrap().to_vec2::<f32>().unwrap();
        let n = 8.0f64;
        let kl: f64 = w.iter().map(|row| row.iter().map(|&x| x as f64 * (x as f64 * n).ln()).sum::<f64>()).sum::<f64>() / 4.0;
        assert!((kl - epsilon).abs() < 0.02, "KL(q‖π') = {kl}, bound {epsilon}");
        let rel = relative_e_step_kl(&weights(&q, &eta).unwrap(), epsilon).unwrap().to_scalar::<f32>().unwrap() as f64;
        assert!((rel - kl / epsilon).abs() < 1e-4, "kl_q_rel {rel} against {}", kl / epsilon);
        let uniform = Tensor::full(0.125f32, (4, 8), &DEVICE).unwrap();
        assert!(relative_e_step_kl(&uniform, epsilon).unwrap().to_scalar::<f32>().unwrap().abs() < 1e-6, "uniform weights: no KL");
    }

    #[test]
    fn decoupled_kls_match_their_closed_forms() {
        let m = Tensor::new(&[[0.5f32, -0.2]], &DEVICE).unwrap();
        let tm = Tensor::new(&[[0.1f32, 0.3]], &DEVICE).unwrap();
        let s = Tensor::new(&[[0.4f32, 1.5]], &DEVICE).unwrap();
        let ts = Tensor::new(&[[0.2f32, 1.0]], &DEVICE).unwrap();
        let km = kl_mean(&m, &tm, &ts).unwrap().to_scalar::<f32>().unwrap() as f64;
        let want_m = 0.16 / (2.0 * 0.04) + 0.25 / 2.0;
        assert!((km - want_m).abs() < 1e-5, "{km} vs {want_m}");
        let kc = kl_cov(&s, &ts).unwrap().to_scalar::<f32>().unwrap() as f64;
        let kl1 = |sigma: f64, target: f64| 0.5 * (target * target / (sigma * sigma) - 1.0 + (sigma * sigma / (target * target)).ln());
        let want_c = kl1(0.4, 0.2) + kl1(1.5, 1.0);
        assert!((kc - want_c).abs() < 1e-5, "{kc} vs {want_c}");
        // Both vanish when the online policy equals the target.
        assert!(kl_mean(&tm, &tm, &ts).unwrap().to_scalar::<f32>().unwrap().abs() < 1e-7);
        assert!(kl_cov(&ts, &ts).unwrap().to_scalar::<f32>().unwrap().abs() < 1e-7);
    }
}
