//! What the planners over open-loop action sequences (CEM, MPPI) share: the
//! first plan from one proposal rollout through the model, the previous
//! plan shifted one step on, and candidates drawn around a Gaussian and
//! rolled through the model for their returns.

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::{fill_rows, PlanningParts};

/// The buffers of an open-loop planner, kept between plans (no allocation per plan).
#[derive(Default)]
pub struct OpenLoop {
    /// `samples` candidate sequences of H actions, row after row.
    pub candidates: Vec<f64>,
    /// Each candidate's return over the horizon.
    pub returns: Vec<f64>,
    states: Vec<f64>,
    obs: Vec<f64>,
    next_obs: Vec<f64>,
}

impl OpenLoop {
    /// `mean` (H actions) from one rollout of the proposal through the
    /// model from `state`; returns the model's warnings.
    pub fn from_proposal(&mut self, parts: &mut PlanningParts<'_>, state: &[f64], obs: &[f64], h: usize, mean: &mut Vec<f64>, rng: &mut ChaCha8Rng) -> u64 {
        let (ol, al) = (parts.model.obs_len(), parts.model.action_len());
        let mut warnings = 0;
        mean.resize(h * al, 0.0);
        self.states.clear();
        self.states.extend_from_slice(state);
        self.obs.clear();
        self.obs.extend_from_slice(obs);
        self.next_obs.resize(ol, 0.0);
        for t in 0..h {
            let a = &mut mean[t * al..(t + 1) * al];
            parts.proposal.sample(&self.obs, rng, a);
            if t + 1 < h {
                warnings += parts.model.step(&mut self.states, a, &mut self.next_obs);
                std::mem::swap(&mut self.obs, &mut self.next_obs);
            }
        }
        warnings
    }

    /// Draws every candidate from N(mean, std²) clipped to `action_range`,
    /// rolls each through the model over the whole horizon from `state`, and
    /// leaves their returns in [`OpenLoop::returns`]; returns the warnings.
    #[allow(clippy::too_many_arguments)]
    pub fn sample_and_roll(&mut self, parts: &mut PlanningParts<'_>, state: &[f64], obs: &[f64], mean: &[f64], std: &[f64], action_range: &[[f64; 2]], samples: usize, rng: &mut ChaCha8Rng) -> u64 {
        let (sl, ol, al) = (parts.model.state_len(), parts.model.obs_len(), parts.model.action_len());
        let plan_len = mean.len();
        self.candidates.resize(samples * plan_len, 0.0);
        self.returns.resize(samples, 0.0);
        self.states.resize(samples * sl, 0.0);
        self.obs.resize(samples * ol, 0.0);
        for c in self.candidates.chunks_mut(plan_len) {
            for (j, x) in c.iter_mut().enumerate() {
                let z: f64 = StandardNormal.sample(rng);
                let [lo, hi] = action_range[j % al];
                *x = (mean[j] + std[j] * z).clamp(lo, hi);
            }
        }
        fill_rows(&mut self.states, state);
        fill_rows(&mut self.obs, obs);
        self.returns.iter_mut().for_each(|r| *r = 0.0);
        parts.model.rollout(&mut self.states, &mut self.obs, &self.candidates, plan_len / al, parts.reward, &mut self.returns)
    }
}

/// The previous plan's mean one step on, the new last step at the middle
/// of the action range (as MJPC and mbrl-lib warm-start).
pub fn shift_forward(mean: &mut [f64], action_range: &[[f64; 2]]) {
    let (n, al) = (mean.len(), action_range.len());
    mean.copy_within(al.., 0);
    for (j, x) in mean[n - al..].iter_mut().enumerate() {
        let [lo, hi] = action_range[j];
        *x = 0.5 * (lo + hi);
    }
}
