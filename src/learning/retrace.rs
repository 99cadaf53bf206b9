//! Retrace targets (Munos et al., 2016) for one sequence, computed backwards:
//!
//! ```text
//! G_{T-1} = r_{T-1} + γ d_{T-1} V'(s_T)
//! G_t     = r_t + γ d_t ( V'(s_{t+1}) + c_{t+1} (G_{t+1} − Q'(s_{t+1}, a_{t+1})) )
//! c_t     = λ · min(1, π(a_t|s_t) / μ(a_t|s_t))
//! ```
//! `d_t` is 0 when step t ended the episode (the body fell), else 1. A
//! padded step (mask 0, after a short episode's end) cuts the trace:
//! `c_{t+1} = 0` there, so the last real step bootstraps from V'(s_{t+1})
//! alone, and the padded steps' own targets reach no loss.

/// One sequence of `T` steps: `values` holds V'(s_0..s_T) (`T + 1`), the
/// others `T` numbers each.
pub struct Sequence<'a> {
    pub rewards: &'a [f64],
    pub continues: &'a [f64],
    /// Q'(s_t, a_t) of the logged actions.
    pub q: &'a [f64],
    pub values: &'a [f64],
    /// log π(a_t|s_t) − log μ(a_t|s_t).
    pub log_ratio: &'a [f64],
    /// 1 for a real step, 0 for padding.
    pub mask: &'a [f64],
}

/// The truncated importance weight `c = λ · min(1, π/μ)`.
pub fn trace_coefficient(lambda: f64, log_ratio: f64) -> f64 {
    lambda * log_ratio.min(0.0).exp()
}

/// Writes the `T` targets of `seq` into `out`.
pub fn targets(seq: &Sequence<'_>, gamma: f64, lambda: f64, out: &mut [f64]) {
    let t_len = seq.rewards.len();
    debug_assert_eq!(seq.values.len(), t_len + 1);
    let last = t_len - 1;
    out[last] = seq.rewards[last] + gamma * seq.continues[last] * seq.values[t_len];
    for t in (0..last).rev() {
        let c = if seq.mask[t + 1] == 0.0 { 0.0 } else { trace_coefficient(lambda, seq.log_ratio[t + 1]) };
        let next = seq.values[t + 1] + c * (out[t + 1] - seq.q[t + 1]);
        out[t] = seq.rewards[t] + gamma * seq.continues[t] * next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn three_steps(log_ratio: [f64; 3]) -> Vec<f64> {
        let seq = Sequence {
            rewards: &[1.0, 2.0, 3.0],
            continues: &[1.0, 1.0, 1.0],
            q: &[10.0, 20.0, 30.0],
            values: &[11.0, 21.0, 31.0, 41.0],
            log_ratio: &log_ratio,
            mask: &[1.0; 3],
        };
        let mut out = [0.0; 3];
        targets(&seq, 0.5, 0.9, &mut out);
        out.to_vec()
    }

    #[test]
    fn retrace_matches_a_hand_computed_sequence_with_c_below_one() {
        // π/μ = 0.5 at t = 1 and 0.25 at t = 2: c = 0.45 and 0.225.
        let g = three_steps([0.0, 0.5f64.ln(), 0.25f64.ln()]);
        let g2 = 3.0 + 0.5 * 41.0; // 23.5
        let g1 = 2.0 + 0.5 * (31.0 + 0.225 * (g2 - 30.0)); // 2 + 0.5 · 29.5375
        let g0 = 1.0 + 0.5 * (21.0 + 0.45 * (g1 - 20.0));
        for (a, b) in g.iter().zip([g0, g1, g2]) {
            assert!((a - b).abs() < 1e-12, "{g:?} vs {:?}", [g0, g1, g2]);
        }
    }

    #[test]
    fn retrace_truncates_the_importance_weight_at_one() {
        // π/μ = 4 at every step: c = λ = 0.9, not 3.6.
        let g = three_steps([4f64.ln(); 3]);
        let g2 = 23.5;
        let g1 = 2.0 + 0.5 * (31.0 + 0.9 * (g2 - 30.0));
        let g0 = 1.0 + 0.5 * (21.0 + 0.9 * (g1 - 20.0));
        for (a, b) in g.iter().zip([g0, g1, g2]) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn a_terminal_step_stops_the_bootstrap() {
        let seq = Sequence { rewards: &[1.0, 2.0], continues: &[1.0, 0.0], q: &[5.0, 6.0], values: &[5.0, 6.0, 100.0], log_ratio: &[0.0, 0.0], mask: &[1.0; 2] };
        let mut out = [0.0; 2];
        targets(&seq, 0.9, 1.0, &mut out);
        assert_eq!(out[1], 2.0);
        assert!((out[0] - (1.0 + 0.9 * (6.0 + (2.0 - 6.0)))).abs() < 1e-12);
    }

    #[test]
    fn padding_cuts_the_trace_and_the_last_real_step_bootstraps() {
        // Step 1 is real and not terminal (a time limit); steps 2.. are padding.
        let seq = Sequence {
            rewards: &[1.0, 2.0, 0.0],
            continues: &[1.0, 1.0, 0.0],
            q: &[5.0, 6.0, 99.0],
            values: &[5.0, 6.0, 7.0, 7.0],
            log_ratio: &[0.0; 3],
            mask: &[1.0, 1.0, 0.0],
        };
        let mut out = [0.0; 3];
        targets(&seq, 0.5, 1.0, &mut out);
        assert_eq!(out[1], 2.0 + 0.5 * 7.0, "V'(s_2) alone, no trace through the padding");
        assert!((out[0] - (1.0 + 0.5 * (6.0 + (out[1] - 6.0)))).abs() < 1e-12);
    }
}
