//! Proposal distributions over actions, conditioned on the observation.

pub mod gaussian;

pub use gaussian::Gaussian;

use rand_chacha::ChaCha8Rng;

pub trait Proposal: Send + Sync {
    fn action_len(&self) -> usize;
    /// Draws one action for observation `obs` into `action`.
    fn sample(&self, obs: &[f64], rng: &mut ChaCha8Rng, action: &mut [f64]);
}
