//! A training run's curve: one point per evaluation, and the metrics a
//! catalogue entry names, each with what it reads, which panel it shares
//! and how it is drawn.

use serde::{Deserialize, Serialize};

/// One evaluation point of a training run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    pub env_steps: u64,
    pub learner_steps: u64,
    pub episodes: u64,
    /// Mean return and targets reached of the actor's episodes since the
    /// previous point (none before the first episode).
    pub actor_return: Option<f64>,
    pub actor_targets: Option<f64>,
    /// Mean return and targets of the policy's mean action alone (Fig. 2's dashed lines).
    pub proposal_return: f64,
    pub proposal_targets: f64,
    /// Learner means since the previous point (none before the first learner step).
    pub critic_loss: Option<f64>,
    pub policy_loss: Option<f64>,
    pub bc_loss: Option<f64>,
    pub proposal_bc_loss: Option<f64>,
    pub kl_mean: Option<f64>,
    pub kl_cov: Option<f64>,
    pub temperature: Option<f64>,
    /// The M-step's multipliers α_μ and α_Σ, and the E-step's realised KL
    /// over ε (acme's `kl_q_rel`); none in curves written before they were.
    pub alpha_mean: Option<f64>,
    pub alpha_cov: Option<f64>,
    pub kl_q_rel: Option<f64>,
    pub q_mean: Option<f64>,
    /// The learned model's multi-step loss (series that plan), and the
    /// fraction of the actor's steps the planner chose, since the previous point.
    pub model_loss: Option<f64>,
    pub planned_fraction: Option<f64>,
    /// Seconds since the run started, over all its resumptions.
    pub wall_s: f64,
}

/// A measurement of a curve point, by the name the catalogue uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    ActorReturn,
    ProposalReturn,
    /// The actor's targets reached (the same values as `actor_targets`).
    TargetsReached,
    ActorTargets,
    ProposalTargets,
    CriticLoss,
    KlMean,
    KlCov,
    Temperature,
    ModelLoss,
    PlannedFraction,
}

/// The panel a metric is drawn in, shared by the metrics of one quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MetricGroup {
    Return,
    Targets,
    CriticLoss,
    KlMean,
    KlCov,
    Temperature,
    Other,
}

impl MetricGroup {
    /// The y axis' label.
    pub fn axis_label(self) -> &'static str {
        match self {
            MetricGroup::Return => "episode return",
            MetricGroup::Targets => "targets reached per episode",
            MetricGroup::CriticLoss => "critic loss",
            MetricGroup::KlMean => "KL of the mean",
            MetricGroup::KlCov => "KL of the covariance",
            MetricGroup::Temperature => "MPO temperature",
            MetricGroup::Other => "value",
        }
    }

    /// Decimals a value of the group is written with.
    pub fn decimals(self) -> usize {
        match self {
            MetricGroup::Return => 1,
            MetricGroup::Targets => 2,
            _ => 4,
        }
    }
}

/// How a metric is drawn: the actor solid, the policy's mean action alone dashed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stroke {
    Solid,
    Dashed,
}

impl Metric {
    pub const ALL: [Metric; 11] = [
        Metric::ActorReturn,
        Metric::ProposalReturn,
        Metric::TargetsReached,
        Metric::ActorTargets,
        Metric::ProposalTargets,
        Metric::CriticLoss,
        Metric::KlMean,
        Metric::KlCov,
        Metric::Temperature,
        Metric::ModelLoss,
        Metric::PlannedFraction,
    ];

    /// The catalogue's name (the serde name).
    pub fn name(self) -> &'static str {
        match self {
            Metric::ActorReturn => "actor_return",
            Metric::ProposalReturn => "proposal_return",
            Metric::TargetsReached => "targets_reached",
            Metric::ActorTargets => "actor_targets",
            Metric::ProposalTargets => "proposal_targets",
            Metric::CriticLoss => "critic_loss",
            Metric::KlMean => "kl_mean",
            Metric::KlCov => "kl_cov",
            Metric::Temperature => "temperature",
            Metric::ModelLoss => "model_loss",
            Metric::PlannedFraction => "planned_fraction",
        }
    }

    /// The metric's value at `p` (none where it was not measured).
    pub fn of(self, p: &CurvePoint) -> Option<f64> {
        match self {
            Metric::ActorReturn => p.actor_return,
            Metric::ProposalReturn => Some(p.proposal_return),
            Metric::TargetsReached | Metric::ActorTargets => p.actor_targets,
            Metric::ProposalTargets => Some(p.proposal_targets),
            Metric::CriticLoss => p.critic_loss,
            Metric::KlMean => p.kl_mean,
            Metric::KlCov => p.kl_cov,
            Metric::Temperature => p.temperature,
            Metric::ModelLoss => p.model_loss,
            Metric::PlannedFraction => p.planned_fraction,
        }
    }

    pub fn group(self) -> MetricGroup {
        match self {
            Metric::ActorReturn | Metric::ProposalReturn => MetricGroup::Return,
            Metric::TargetsReached | Metric::ActorTargets | Metric::ProposalTargets => MetricGroup::Targets,
            Metric::CriticLoss => MetricGroup::CriticLoss,
            Metric::KlMean => MetricGroup::KlMean,
            Metric::KlCov => MetricGroup::KlCov,
            Metric::Temperature => MetricGroup::Temperature,
            Metric::ModelLoss | Metric::PlannedFraction => MetricGroup::Other,
        }
    }

    /// The policy's mean action alone is dashed; everything the actor or learner measured solid.
    pub fn stroke(self) -> Stroke {
        match self {
            Metric::ProposalReturn | Metric::ProposalTargets => Stroke::Dashed,
            _ => Stroke::Solid,
        }
    }

    /// Measured on the actor's own episodes (planner and policy, as the series acts).
    pub fn is_actor(self) -> bool {
        matches!(self, Metric::ActorReturn | Metric::ActorTargets | Metric::TargetsReached)
    }
}

impl std::fmt::Display for Metric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::Metric;

    /// `name()` is what the catalogue and the Markdown write, serde what the catalogue reads: they must agree.
    #[test]
    fn metric_names_are_the_serde_names() {
        for m in Metric::ALL {
            assert_eq!(serde_json::to_string(&m).unwrap(), format!("\"{}\"", m.name()));
        }
    }
}
