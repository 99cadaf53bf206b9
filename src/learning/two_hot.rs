//! Two-hot projection of scalar targets onto the critic's support (App. E.1):
//! a target between bins k and k+1 puts `(z_{k+1} − G)/Δ` on k and
//! `(G − z_k)/Δ` on k+1, so the mass is 1 and the mean is G (after clipping
//! G to the support).

/// Appends the `bins` probabilities of `target` on `[lo, hi]` to `out`.
pub fn project(target: f64, bins: usize, [lo, hi]: [f64; 2], out: &mut Vec<f32>) {
    let start = out.len();
    out.resize(start + bins, 0.0);
    let delta = (hi - lo) / (bins - 1) as f64;
    let g = target.clamp(lo, hi);
    let pos = (g - lo) / delta;
    let k = (pos.floor() as usize).min(bins - 2);
    let upper = pos - k as f64;
    out[start + k] = (1.0 - upper) as f32;
    out[start + k + 1] = upper as f32;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn projected(g: f64) -> Vec<f32> {
        let mut out = vec![];
        project(g, 101, [0.0, 300.0], &mut out);
        out
    }

    #[test]
    fn two_hot_keeps_mass_and_mean() {
        for g in [0.0, 1.0, 7.3, 150.0, 299.9, 300.0] {
            let p = projected(g);
            let mass: f64 = p.iter().map(|&x| x as f64).sum();
            let mean: f64 = p.iter().enumerate().map(|(k, &x)| x as f64 * 3.0 * k as f64).sum();
            assert!((mass - 1.0).abs() < 1e-6, "mass {mass} at {g}");
            assert!((mean - g).abs() < 1e-4, "mean {mean} at {g}");
            assert!(p.iter().filter(|&&x| x > 0.0).count() <= 2);
        }
    }

    #[test]
    fn two_hot_clips_targets_outside_the_support_to_its_edges() {
        let below = projected(-20.0);
        assert_eq!(below[0], 1.0);
        let above = projected(1e6);
        assert_eq!(above[100], 1.0);
        assert_eq!(above.iter().sum::<f32>(), 1.0);
    }
}
