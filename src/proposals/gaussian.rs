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

    fn sample(&self, _obs: &[f64], rng: &mut ChaCha8Rng, action: &mut [f64]) {
        for (a, [lo, hi]) in action.iter_mut().zip(&self.range) {
            let z: f64 = StandardNormal.sample(rng);
            *a = (self.std * z).clamp(*lo, *hi);
        }
    }
}
