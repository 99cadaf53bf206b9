//! The zero-mean Gaussian proposal with a fixed std in normalised action
//! units, clipped to the action range (`[-1, 1]` for every body).

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::Proposal;

pub struct Gaussian {
    std: f64,
    range: Vec<[f64; 2]>,
}

impl Gaussian {
    pub fn new(std: f64, range: &[[f64; 2]]) -> Self {
        Self { std, range: range.to_vec() }
    }
}

impl Proposal for Gaussian {
    fn action_len(&self) -> usize {
        self.range.len()
    }

    fn sample_batch(&self, _obs: &[f64], rng: &mut ChaCha8Rng, actions: &mut [f64]) {
        // Row by row, component by component: the draws' order is part of
        // every stored result, so a faster order would change every number.
        for row in actions.chunks_mut(self.range.len()) {
            for (a, [lo, hi]) in row.iter_mut().zip(&self.range) {
                let z: f64 = StandardNormal.sample(rng);
                *a = (self.std * z).clamp(*lo, *hi);
            }
        }
    }
}
