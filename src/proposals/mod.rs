//! Proposal distributions over actions, conditioned on the observation.

pub mod gaussian;
pub mod mixture;
pub mod network;

pub use gaussian::Gaussian;

use rand_chacha::ChaCha8Rng;

pub trait Proposal: Send + Sync {
    fn action_len(&self) -> usize;
    /// Draws one action per row into `actions` (rows of `action_len()`
    /// numbers), row `i` for the observation in row `i` of `obs` (rows of the
    /// observation length), all at once: a learned proposal evaluates the
    /// whole batch in one forward pass. A proposal that ignores observations
    /// may be given an empty `obs`.
    fn sample_batch(&self, obs: &[f64], rng: &mut ChaCha8Rng, actions: &mut [f64]);
    /// Draws one action for observation `obs`: a batch of one row.
    fn sample(&self, obs: &[f64], rng: &mut ChaCha8Rng, action: &mut [f64]) {
        self.sample_batch(obs, rng, action);
    }
}
