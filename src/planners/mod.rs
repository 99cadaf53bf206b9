//! Sample-based planners over a `Model`, a `Proposal` and a `Reward`, each
//! declared once in its own file and listed in `registry::PLANNERS`.

pub mod cem;
pub mod info;
pub mod mppi;
pub mod open_loop;
pub mod registry;
pub mod settings;
pub mod smc;

pub use cem::{Cem, CemConfig};
pub use mppi::{Mppi, MppiConfig};
pub use info::PlannerInfo;
pub use registry::{PlannerKind, PLANNERS};
pub use settings::{Key, KeyInfo, KeyType, SettingValue, Settings, KEYS};
pub use smc::{Smc, SmcConfig};

use rand_chacha::ChaCha8Rng;

use crate::models::Model;
use crate::proposals::Proposal;
use crate::tasks::Reward;

/// The planner's choice for the current state.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub action: Vec<f64>,
    /// Numerical warnings the model raised while planning.
    pub warnings: u64,
}

/// What a planner may use: the model to roll through, the proposal to sample
/// actions from, and the reward to rank rollouts by.
pub struct PlanningParts<'a> {
    pub model: &'a mut dyn Model,
    pub proposal: &'a dyn Proposal,
    pub reward: &'a dyn Reward,
    /// A state-value estimate, for planners that bootstrap with one (SMC);
    /// `None` ranks rollouts by rewards alone.
    pub value: Option<&'a dyn Value>,
}

/// A state-value estimate `V(s)` the planner adds to its advantages (value
/// bootstrapping, App. F): a learned critic's view of the states the model reaches.
pub trait Value: Send + Sync {
    /// `V` of each observation row of `obs`, into `out` (one number per row).
    fn values(&self, obs: &[f64], rng: &mut ChaCha8Rng, out: &mut [f64]);
    /// The discount between one step's value and the next.
    fn discount(&self) -> f64;
}

pub trait Planner: Send {
    /// Plans from model state `state` whose observation is `obs`.
    fn plan(&mut self, parts: PlanningParts<'_>, state: &[f64], obs: &[f64], rng: &mut ChaCha8Rng) -> Plan;
    /// Forgets anything kept from the previous plan (a new episode starts).
    fn reset(&mut self) {}
    /// What the next plan starts from, kept from this one (empty where
    /// nothing is): an episode cut short resumes from it bit for bit
    /// (`results::EpisodeProgress`). A planner that keeps anything between
    /// plans returns all of it here.
    fn carried(&self) -> Vec<f64> {
        vec![]
    }
    /// Takes back what [`Planner::carried`] returned, as if the plan that
    /// kept it had just been made.
    fn restore(&mut self, _carried: &[f64]) {}
}

/// [`Planner::carried`] of a planner that keeps its plan's mean while `warm`.
pub(crate) fn carried_mean(mean: &[f64], warm: bool) -> Vec<f64> {
    if warm {
        mean.to_vec()
    } else {
        vec![]
    }
}

/// [`Planner::restore`] of [`carried_mean`]: the mean back, and whether it is warm.
pub(crate) fn restore_mean(mean: &mut Vec<f64>, carried: &[f64]) -> bool {
    mean.clear();
    mean.extend_from_slice(carried);
    !carried.is_empty()
}

/// Copies row `i` of `src` (rows of `len`) to row `k` of `dst`.
pub(crate) fn copy_row(src: &[f64], i: usize, dst: &mut [f64], k: usize, len: usize) {
    dst[k * len..(k + 1) * len].copy_from_slice(&src[i * len..(i + 1) * len]);
}

/// Fills every row of `rows` with `row`.
pub(crate) fn fill_rows(rows: &mut [f64], row: &[f64]) {
    for r in rows.chunks_mut(row.len()) {
        r.copy_from_slice(row);
    }
}
