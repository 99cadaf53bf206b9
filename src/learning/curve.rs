//! A training run's curve: one point per evaluation, and the metrics a
//! catalogue entry names, each with what it reads, which panel it shares
//! and how it is drawn.

use serde::{Deserialize, Serialize};

pub use super::metrics::{LearnerMeans, LearnerMetric};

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
    /// The learner's means since the previous point (none before the first learner step).
    #[serde(flatten)]
    pub learner: LearnerMeans,
    /// The learned model's multi-step loss (series that plan), and the
    /// fraction of the actor's steps the planner chose, since the previous point.
    pub model_loss: Option<f64>,
    pub planned_fraction: Option<f64>,
    /// Seconds since the run started, over all its resumptions.
    pub wall_s: f64,
}

/// A measurement of a curve point, by the name the catalogue uses: the
/// actor's and the policy's episodes, any of the learner's metrics, the
/// model's loss and the planner's share.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Metric {
    ActorReturn,
    ProposalReturn,
    /// The actor's targets reached (the same values as `actor_targets`).
    TargetsReached,
    ActorTargets,
    ProposalTargets,
    Learner(LearnerMetric),
    ModelLoss,
    PlannedFraction,
}

/// The panel a metric is drawn in, shared by the metrics of one quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MetricGroup {
    Return,
    Targets,
    Learner(LearnerMetric),
    Other,
}

impl MetricGroup {
    /// The y axis' label.
    pub fn axis_label(self) -> &'static str {
        match self {
            MetricGroup::Return => "episode return",
            MetricGroup::Targets => "targets reached per episode",
            MetricGroup::Learner(m) => m.axis_label(),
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
    /// Every metric, the learner's in their declared order.
    pub fn all() -> Vec<Metric> {
        use Metric::*;
        let learner = LearnerMetric::ALL.iter().map(|&m| Learner(m));
        [ActorReturn, ProposalReturn, TargetsReached, ActorTargets, ProposalTargets].into_iter().chain(learner).chain([ModelLoss, PlannedFraction]).collect()
    }

    /// The catalogue's name.
    pub fn name(self) -> &'static str {
        match self {
            Metric::ActorReturn => "actor_return",
            Metric::ProposalReturn => "proposal_return",
            Metric::TargetsReached => "targets_reached",
            Metric::ActorTargets => "actor_targets",
            Metric::ProposalTargets => "proposal_targets",
            Metric::Learner(m) => m.name(),
            Metric::ModelLoss => "model_loss",
            Metric::PlannedFraction => "planned_fraction",
        }
    }

    /// The metric of a name, if there is one.
    pub fn named(name: &str) -> Option<Metric> {
        Metric::all().into_iter().find(|m| m.name() == name)
    }

    /// The metric's value at `p` (none where it was not measured).
    pub fn of(self, p: &CurvePoint) -> Option<f64> {
        match self {
            Metric::ActorReturn => p.actor_return,
            Metric::ProposalReturn => Some(p.proposal_return),
            Metric::TargetsReached | Metric::ActorTargets => p.actor_targets,
            Metric::ProposalTargets => Some(p.proposal_targets),
            Metric::Learner(m) => p.learner.get(m),
            Metric::ModelLoss => p.model_loss,
            Metric::PlannedFraction => p.planned_fraction,
        }
    }

    pub fn group(self) -> MetricGroup {
        match self {
            Metric::ActorReturn | Metric::ProposalReturn => MetricGroup::Return,
            Metric::TargetsReached | Metric::ActorTargets | Metric::ProposalTargets => MetricGroup::Targets,
            Metric::Learner(m) => MetricGroup::Learner(m),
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

impl Serialize for Metric {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Metric {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        Metric::named(&name).ok_or_else(|| {
            let names: Vec<&str> = Metric::all().into_iter().map(Metric::name).collect();
            serde::de::Error::custom(format!("unknown metric `{name}`, expected one of {}", names.join(", ")))
        })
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
    fn metric_names_are_the_serde_names_and_each_names_one_metric() {
        let all = Metric::all();
        for m in &all {
            assert_eq!(serde_json::to_string(m).unwrap(), format!("\"{}\"", m.name()));
            assert_eq!(serde_json::from_str::<Metric>(&format!("\"{}\"", m.name())).unwrap(), *m);
        }
        let mut names: Vec<_> = all.iter().map(|m| m.name()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), all.len());
        let err = serde_json::from_str::<Metric>("\"critic\"").unwrap_err().to_string();
        assert!(err.contains("unknown metric `critic`") && err.contains("kl_q_rel"), "{err}");
    }

    /// A point's learner means are written as its own fields, by name, and
    /// a point stored before some metric existed reads none for it.
    #[test]
    fn a_point_keeps_its_learner_means_as_fields() {
        use super::{CurvePoint, LearnerMetric};
        let mut p = CurvePoint { env_steps: 7, ..CurvePoint::default() };
        p.learner.set(LearnerMetric::CriticLoss, Some(1.5));
        let v = serde_json::to_value(&p).unwrap();
        assert_eq!(v["critic_loss"], 1.5);
        assert!(v["kl_q_rel"].is_null());
        assert_eq!(serde_json::from_value::<CurvePoint>(v.clone()).unwrap(), p);
        let mut old = v;
        old.as_object_mut().unwrap().remove("kl_q_rel");
        old.as_object_mut().unwrap().insert("a_field_since_removed".into(), 3.into());
        assert_eq!(serde_json::from_value::<CurvePoint>(old).unwrap(), p);
    }
}
