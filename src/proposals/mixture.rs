//! The proposal of proposal transfer (Sec. 5.4): a mixture of a reloaded
//! task-agnostic proposal (weight w) and the learned policy (1 − w). Each
//! row picks its component, then each component samples its rows in one
//! forward pass. With no reloaded component, or w = 0, it is the policy
//! alone and draws exactly what the policy would.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::Proposal;
use crate::nets::GaussianNet;

#[derive(Clone)]
pub struct Mixture {
    learned: GaussianNet,
    reloaded: Option<GaussianNet>,
    weight: f64,
    /// Observation row length given (each network reads its prefix).
    obs_len: usize,
}

impl Mixture {
    /// The learned policy alone.
    pub fn policy(learned: GaussianNet, obs_len: usize) -> Self {
        Self { learned, reloaded: None, weight: 0.0, obs_len }
    }

    /// The policy and a reloaded proposal, at weight 1 on the reloaded one.
    pub fn with_reloaded(learned: GaussianNet, reloaded: GaussianNet, obs_len: usize) -> Self {
        Self { learned, reloaded: Some(reloaded), weight: 1.0, obs_len }
    }

    /// The reloaded component's weight, clamped to [0, 1] (no effect without one).
    pub fn set_weight(&mut self, weight: f64) {
        self.weight = if self.reloaded.is_some() { weight.clamp(0.0, 1.0) } else { 0.0 };
    }

    pub fn weight(&self) -> f64 {
        self.weight
    }

    /// One action per row of `obs`, and, when asked, each action's log-density
    /// under the mixture, `log(w N_r(a) + (1 − w) N_l(a))`.
    pub fn sample_rows(&self, obs: &[f64], rng: &mut ChaCha8Rng, actions: &mut [f64], log_probs: Option<&mut [f64]>) -> candle_core::Result<()> {
        let reloaded = match &self.reloaded {
            Some(r) if self.weight > 0.0 => r,
            _ => return self.learned.act(obs, self.obs_len, rng, false, actions, log_probs),
        };
        let (o, a) = (self.obs_len, self.learned.actions());
        let rows = obs.len() / o;
        let from_reloaded: Vec<bool> = (0..rows).map(|_| rng.random::<f64>() < self.weight).collect();
        for (net, pick) in [(reloaded, true), (&self.learned, false)] {
            let idx: Vec<usize> = (0..rows).filter(|&i| from_reloaded[i] == pick).collect();
            if idx.is_empty() {
                continue;
            }
            let sub_obs: Vec<f64> = idx.iter().flat_map(|&i| obs[i * o..(i + 1) * o].iter().copied()).collect();
            let mut sub_actions = vec![0.0; idx.len() * a];
            net.act(&sub_obs, o, rng, false, &mut sub_actions, None)?;
            for (k, &i) in idx.iter().enumerate() {
                actions[i * a..(i + 1) * a].copy_from_slice(&sub_actions[k * a..(k + 1) * a]);
            }
        }
        if let Some(lp) = log_probs {
            let (mut lr, mut ll) = (vec![0.0; rows], vec![0.0; rows]);
            reloaded.log_probs(obs, o, actions, &mut lr)?;
            if self.weight < 1.0 {
                self.learned.log_probs(obs, o, actions, &mut ll)?;
            }
            for ((out, &r), &l) in lp.iter_mut().zip(&lr).zip(&ll) {
                *out = log_mix(self.weight, r, l);
            }
        }
        Ok(())
    }
}

/// `log(w e^r + (1 − w) e^l)`, stable for very negative log-densities.
fn log_mix(w: f64, r: f64, l: f64) -> f64 {
    if w >= 1.0 {
        return r;
    }
    let (x, y) = (w.ln() + r, (1.0 - w).ln() + l);
    let m = x.max(y);
    m + ((x - m).exp() + (y - m).exp()).ln()
}

impl Proposal for Mixture {
    fn action_len(&self) -> usize {
        self.learned.actions()
    }

    fn sample_batch(&self, obs: &[f64], rng: &mut ChaCha8Rng, actions: &mut [f64]) {
        self.sample_rows(obs, rng, actions, None).unwrap_or_else(|e| panic!("mixture proposal: {e}"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn nets() -> (GaussianNet, GaussianNet) {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        (GaussianNet::new(4, &[8], 2, &mut rng).unwrap(), GaussianNet::new(2, &[8], 2, &mut rng).unwrap())
    }

    #[test]
    fn without_weight_it_is_the_policy_draw_for_draw() {
        let (learned, reloaded) = nets();
        let obs: Vec<f64> = (0..12).map(|i| (i as f64 * 0.37).sin()).collect();
        let (mut a, mut b) = (vec![0.0; 6], vec![0.0; 6]);
        let (mut la, mut lb) = (vec![0.0; 3], vec![0.0; 3]);
        learned.act(&obs, 4, &mut ChaCha8Rng::seed_from_u64(5), false, &mut a, Some(&mut la)).unwrap();
        let mut mix = Mixture::with_reloaded(learned, reloaded, 4);
        mix.set_weight(0.0);
        mix.sample_rows(&obs, &mut ChaCha8Rng::seed_from_u64(5), &mut b, Some(&mut lb)).unwrap();
        assert_eq!(a, b);
        assert_eq!(la, lb);
    }

    #[test]
    fn at_full_weight_rows_come_from_the_reloaded_proposal_and_densities_mix() {
        let (learned, reloaded) = nets();
        let obs: Vec<f64> = (0..12).map(|i| (i as f64 * 0.37).cos()).collect();
        let mut mix = Mixture::with_reloaded(learned.clone(), reloaded.clone(), 4);
        let mut a = vec![0.0; 6];
        let mut lp = vec![0.0; 3];
        mix.sample_rows(&obs, &mut ChaCha8Rng::seed_from_u64(2), &mut a, Some(&mut lp)).unwrap();
        // Weight 1: the reloaded network's own density of what was drawn.
        let mut want = vec![0.0; 3];
        reloaded.log_probs(&obs, 4, &a, &mut want).unwrap();
        assert_eq!(lp, want);
        // Weight ½: log(½ e^r + ½ e^l) by hand.
        mix.set_weight(0.5);
        mix.sample_rows(&obs, &mut ChaCha8Rng::seed_from_u64(3), &mut a, Some(&mut lp)).unwrap();
        let (mut r, mut l) = (vec![0.0; 3], vec![0.0; 3]);
        reloaded.log_probs(&obs, 4, &a, &mut r).unwrap();
        learned.log_probs(&obs, 4, &a, &mut l).unwrap();
        for i in 0..3 {
            let by_hand = (0.5 * r[i].exp() + 0.5 * l[i].exp()).ln();
            assert!((lp[i] - by_hand).abs() < 1e-9, "{} vs {by_hand}", lp[i]);
        }
    }

    #[test]
    fn each_row_takes_its_components_draw() {
        let (learned, reloaded) = nets();
        let rows = 50;
        let obs: Vec<f64> = (0..rows * 4).map(|i| (i as f64 * 0.11).sin()).collect();
        let mut mix = Mixture::with_reloaded(learned.clone(), reloaded.clone(), 4);
        mix.set_weight(0.25);
        let mut a = vec![0.0; rows * 2];
        mix.sample_rows(&obs, &mut ChaCha8Rng::seed_from_u64(4), &mut a, None).unwrap();
        // The same draws by hand: one uniform per row, then the reloaded rows, then the learned ones.
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let picks: Vec<bool> = (0..rows).map(|_| rng.random::<f64>() < 0.25).collect();
        let share = picks.iter().filter(|&&p| p).count();
        assert!(share > 3 && share < 25, "about a quarter of the rows: {share}");
        for (net, pick) in [(&reloaded, true), (&learned, false)] {
            let idx: Vec<usize> = (0..rows).filter(|&i| picks[i] == pick).collect();
            let sub: Vec<f64> = idx.iter().flat_map(|&i| obs[i * 4..i * 4 + 4].to_vec()).collect();
            let mut want = vec![0.0; idx.len() * 2];
            net.act(&sub, 4, &mut rng, false, &mut want, None).unwrap();
            for (k, &i) in idx.iter().enumerate() {
                assert_eq!(&a[i * 2..i * 2 + 2], &want[k * 2..k * 2 + 2]);
            }
        }
    }
}
