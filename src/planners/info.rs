//! What a planner declares of itself, once, in its own file: its name, its
//! table label, the keys it takes, the model steps one action costs, and
//! how it is built from a job's settings.

use super::settings::{Key, Settings};
use super::Planner;

/// A planner's declaration.
pub struct PlannerInfo {
    /// Its name in catalogues, results files and job hashes (`smc`).
    pub name: &'static str,
    /// How tables name it (`SMC`).
    pub label: &'static str,
    /// The keys it needs, in the order a sweep's grid combines them.
    pub keys: &'static [Key],
    /// Flags it may take: unset is off, and stays out of a job's hash.
    pub options: &'static [Key],
    /// Model steps one action costs at these settings (every rollout's
    /// steps over every iteration), for cost estimates and equal-compute
    /// comparisons.
    pub model_steps: fn(&Settings) -> Result<u64, String>,
    /// The planner at these settings, over actions in `action_range`.
    pub build: fn(&Settings, &[[f64; 2]]) -> Result<Box<dyn Planner>, String>,
    /// Whether it adds a value function's `V(s)` to what it ranks by
    /// (`PlanningParts::value`; value bootstrapping in the actor loop).
    pub uses_value: bool,
}

/// Flags every planner takes, swept after its own: the ground-truth
/// model's fall termination (a fallen particle earns no further reward).
pub const COMMON_OPTIONS: [Key; 1] = [Key::FallTermination];

