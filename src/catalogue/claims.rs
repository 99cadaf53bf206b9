//! The paper's claims as the catalogue states them: which rows and columns,
//! at which budgets, of which kind with that kind's thresholds.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::learning::curve::Metric;

/// A claim of the paper, checked over the best setting of each cell: the
/// fields every claim has, and its kind with the kind's own fields.
///
/// No `deny_unknown_fields` here: serde does not combine it with `flatten`.
/// Unknown keys are still refused, by [`ClaimKind`], which receives every
/// key this struct does not take.
#[derive(Clone, Debug, Deserialize)]
pub struct Claim {
    pub id: String,
    pub text: String,
    /// Rows the claim is about, in every one of `columns`.
    pub rows: Vec<String>,
    pub columns: Vec<String>,
    /// Budgets at which the claim is meaningful (all when absent); at others
    /// `check` still decides it over the numbers but marks the verdict
    /// indicative, and a FAIL there does not make `check` fail.
    pub budgets: Option<Vec<String>>,
    /// Learning entries: the metric and the range of environment steps the
    /// claim is about (checked once learning results exist).
    pub metric: Option<Metric>,
    pub env_steps: Option<[f64; 2]>,
    /// The positive control of a negative claim ("X does not help"): the id
    /// of a claim of the same entry, at the same budget, that shows the same
    /// machinery working. While it does not pass, the negative claim is
    /// `unsupported`: a broken planner would pass it too.
    pub control: Option<String>,
    /// Budgets at which the claim is known to fail, each with the reason (a
    /// part of the set-up that is not the paper's, e.g. the pre-trained
    /// proposals' strength). A failure there is still reported as FAIL, with
    /// the reason, but does not make `check` exit non-zero; a pass is a pass.
    pub known_failure: Option<BTreeMap<String, String>>,
    /// `kind:` and the fields that kind needs; a field of another kind is refused.
    #[serde(flatten)]
    pub kind: ClaimKind,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClaimKind {
    /// Every row beats `baseline` by at least `min_gap_per_step` (return per
    /// nominal episode step) and `min_z` (combined standard errors).
    Beats { baseline: String, min_gap_per_step: f64, min_z: f64 },
    /// Every row's return per step stays below `max_fraction` of the column's
    /// near-optimal return per step, that return being over `paper_episode_length` steps.
    BelowNearOptimal { max_fraction: f64, paper_episode_length: f64 },
    /// In a figure, every row's return at the largest x beats its return at
    /// the smallest x by at least `min_gap_per_step` and `min_z`.
    Increases { min_gap_per_step: f64, min_z: f64 },
    /// mean(row) / mean(baseline) lies in [`min_ratio`, `max_ratio`] for every row.
    Ratio { baseline: String, min_ratio: f64, max_ratio: f64 },
    /// Every row reaches a target in at most `max_fraction` of its episodes.
    ReachedAtMost { max_fraction: f64 },
}

impl ClaimKind {
    /// Claims that something does not help or stays low: a broken agent
    /// passes them too, so they need a positive `control`.
    pub fn is_negative(&self) -> bool {
        matches!(self, ClaimKind::BelowNearOptimal { .. } | ClaimKind::ReachedAtMost { .. })
    }

    /// The kind's name in the catalogue (`beats`, `below_near_optimal`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            ClaimKind::Beats { .. } => "beats",
            ClaimKind::BelowNearOptimal { .. } => "below_near_optimal",
            ClaimKind::Increases { .. } => "increases",
            ClaimKind::Ratio { .. } => "ratio",
            ClaimKind::ReachedAtMost { .. } => "reached_at_most",
        }
    }

    /// The kind's numbers by field name: each must be finite, since a
    /// comparison with NaN is false and would pass or fail a claim unseen.
    pub fn thresholds(&self) -> Vec<(&'static str, f64)> {
        match *self {
            ClaimKind::Beats { min_gap_per_step, min_z, .. } | ClaimKind::Increases { min_gap_per_step, min_z } => vec![("min_gap_per_step", min_gap_per_step), ("min_z", min_z)],
            ClaimKind::BelowNearOptimal { max_fraction, paper_episode_length } => vec![("max_fraction", max_fraction), ("paper_episode_length", paper_episode_length)],
            ClaimKind::Ratio { min_ratio, max_ratio, .. } => vec![("min_ratio", min_ratio), ("max_ratio", max_ratio)],
            ClaimKind::ReachedAtMost { max_fraction } => vec![("max_fraction", max_fraction)],
        }
    }

    /// The row every claimed row is compared with, for kinds that have one.
    pub fn baseline(&self) -> Option<&str> {
        match self {
            ClaimKind::Beats { baseline, .. } | ClaimKind::Ratio { baseline, .. } => Some(baseline),
            _ => None,
        }
    }
}

impl Claim {
    /// The claimed rows and the baseline, if any: every row whose cells decide the claim.
    pub fn rows_and_baseline(&self) -> impl Iterator<Item = &str> {
        self.rows.iter().map(String::as_str).chain(self.kind.baseline())
    }
}
