//! The learner's logged values, declared once: each is one line of
//! `learner_metrics!` below, which gives its name (in the catalogue, the
//! curve files and checkpoints) and its axis label. Everything else — a
//! step's values, their sums and means between curve points, the curve's
//! columns, a catalogue's `metrics:` list, a figure's panel — reads that
//! list. A new metric is that line plus its computation in the learner
//! (`Losses::logged` and `LOGGED`).

use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

macro_rules! learner_metrics {
    ($( $(#[doc = $doc:literal])* $variant:ident => $name:literal, $label:literal; )*) => {
        /// A value the learner logs at each step.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum LearnerMetric { $( $(#[doc = $doc])* $variant, )* }

        impl LearnerMetric {
            /// Every metric, in declaration order (the order of a curve file's columns).
            pub const ALL: &'static [LearnerMetric] = &[$(LearnerMetric::$variant),*];

            /// The name in the catalogue, a curve file's column and a checkpoint.
            pub fn name(self) -> &'static str {
                match self { $(LearnerMetric::$variant => $name,)* }
            }

            /// The y axis' label of its panel.
            pub fn axis_label(self) -> &'static str {
                match self { $(LearnerMetric::$variant => $label,)* }
            }
        }
    };
}

learner_metrics! {
    CriticLoss => "critic_loss", "critic loss";
    /// The MPO policy loss with its α-weighted KL terms.
    PolicyLoss => "policy_loss", "MPO policy loss";
    BcLoss => "bc_loss", "policy BC loss";
    ProposalBcLoss => "proposal_bc_loss", "proposal BC loss";
    KlMean => "kl_mean", "KL of the mean";
    KlCov => "kl_cov", "KL of the covariance";
    /// The E-step's dual η.
    Temperature => "temperature", "MPO temperature";
    /// The M-step's multipliers α_μ and α_Σ.
    AlphaMean => "alpha_mean", "multiplier α_μ";
    AlphaCov => "alpha_cov", "multiplier α_Σ";
    /// Mean target-critic value of the sampled states.
    QMean => "q_mean", "mean target value";
    /// The E-step's realised KL over ε (acme's `kl_q_rel`).
    KlQRel => "kl_q_rel", "E-step KL over ε";
    /// The online policy's σ, averaged over the batch's states and the
    /// action's dimensions: how widely the actor explores.
    PolicyStd => "policy_std", "policy σ (mean)";
}

/// How many metrics there are.
pub const COUNT: usize = LearnerMetric::ALL.len();

/// The order checkpoints written before the metrics had names list them in.
const LISTED_ORDER: [LearnerMetric; 10] = {
    use LearnerMetric::*;
    [CriticLoss, PolicyLoss, BcLoss, ProposalBcLoss, KlMean, KlCov, Temperature, AlphaMean, AlphaCov, QMean]
};

impl LearnerMetric {
    /// The metric of a name, if one is declared.
    pub fn named(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|m| m.name() == name)
    }

    fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for LearnerMetric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One learner step's values, or their sum or mean over steps. Written as a
/// map by name; a metric a checkpoint predates reads as unknown (NaN, which
/// stays NaN as steps add to it, so the first curve point after such a
/// resume leaves it unmeasured rather than averaging a 0 in), and a name no
/// longer declared (a metric renamed or dropped) is left out, so old runs
/// resume. A non-finite value is written as null and reads back unknown.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LearnerMetrics([f64; COUNT]);

impl std::ops::Index<LearnerMetric> for LearnerMetrics {
    type Output = f64;
    fn index(&self, m: LearnerMetric) -> &f64 {
        &self.0[m.index()]
    }
}

impl std::ops::IndexMut<LearnerMetric> for LearnerMetrics {
    fn index_mut(&mut self, m: LearnerMetric) -> &mut f64 {
        &mut self.0[m.index()]
    }
}

impl std::ops::AddAssign for LearnerMetrics {
    fn add_assign(&mut self, o: Self) {
        self.0.iter_mut().zip(o.0).for_each(|(a, b)| *a += b);
    }
}

impl LearnerMetrics {
    /// Every metric unknown: what a stored sum starts from before the
    /// metrics it holds are read into it.
    const UNKNOWN: Self = Self([f64::NAN; COUNT]);

    /// Every metric divided by `n`: the mean of `n` summed steps.
    pub fn divided_by(self, n: f64) -> Self {
        Self(self.0.map(|v| v / n))
    }
}

impl FromIterator<(LearnerMetric, f64)> for LearnerMetrics {
    fn from_iter<I: IntoIterator<Item = (LearnerMetric, f64)>>(values: I) -> Self {
        let mut out = Self::default();
        values.into_iter().for_each(|(m, v)| out[m] = v);
        out
    }
}

/// Writes one value per declared metric, as a map by name.
fn write_by_name<S: Serializer, T: Serialize>(s: S, value: impl Fn(LearnerMetric) -> T) -> Result<S::Ok, S::Error> {
    let mut map = s.serialize_map(Some(COUNT))?;
    for &m in LearnerMetric::ALL {
        map.serialize_entry(m.name(), &value(m))?;
    }
    map.end()
}

/// Reads a map by name, handing each declared metric's value to `put` and
/// leaving a name no longer declared (or, flattened, a field of the point's own).
fn read_by_name<'de, A: MapAccess<'de>, T: Deserialize<'de>>(mut map: A, mut put: impl FnMut(LearnerMetric, T)) -> Result<(), A::Error> {
    while let Some(name) = map.next_key::<String>()? {
        match LearnerMetric::named(&name) {
            Some(m) => put(m, map.next_value()?),
            None => {
                map.next_value::<de::IgnoredAny>()?;
            }
        }
    }
    Ok(())
}

impl Serialize for LearnerMetrics {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        write_by_name(s, |m| self[m])
    }
}

/// Reads the map by name, or the list (empty before the first learner step)
/// of checkpoints written before the metrics had names.
impl<'de> Deserialize<'de> for LearnerMetrics {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Values;
        impl<'de> Visitor<'de> for Values {
            type Value = LearnerMetrics;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a map of learner metric names to numbers")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<LearnerMetrics, A::Error> {
                let mut out = LearnerMetrics::UNKNOWN;
                read_by_name(map, |m, v: Option<f64>| out[m] = v.unwrap_or(f64::NAN))?;
                Ok(out)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<LearnerMetrics, A::Error> {
                let mut values = vec![];
                while let Some(v) = seq.next_element::<f64>()? {
                    values.push(v);
                }
                match values.len() {
                    0 => Ok(LearnerMetrics::default()),
                    n if n == LISTED_ORDER.len() => {
                        let mut out = LearnerMetrics::UNKNOWN;
                        LISTED_ORDER.into_iter().zip(values).for_each(|(m, v)| out[m] = v);
                        Ok(out)
                    }
                    n => Err(de::Error::custom(format!("{n} listed learner metrics, expected {} or none", LISTED_ORDER.len()))),
                }
            }
        }
        d.deserialize_any(Values)
    }
}

/// A curve point's learner means since the previous point: none before the
/// first learner step, and none for a metric a stored curve predates.
/// Written as fields beside the point's own (`#[serde(flatten)]`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LearnerMeans([Option<f64>; COUNT]);

impl LearnerMeans {
    pub fn get(&self, m: LearnerMetric) -> Option<f64> {
        self.0[m.index()]
    }

    pub fn set(&mut self, m: LearnerMetric, v: Option<f64>) {
        self.0[m.index()] = v;
    }
}

/// A mean that is not finite (a metric the resumed checkpoint predates) is
/// not measured.
impl From<Option<LearnerMetrics>> for LearnerMeans {
    fn from(means: Option<LearnerMetrics>) -> Self {
        Self(std::array::from_fn(|i| means.map(|m| m.0[i]).filter(|v| v.is_finite())))
    }
}

impl Serialize for LearnerMeans {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        write_by_name(s, |m| self.get(m))
    }
}

/// Reads the learner's names among a point's fields and leaves the rest
/// (the flattened struct's unknown fields arrive here too).
impl<'de> Deserialize<'de> for LearnerMeans {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Means;
        impl<'de> Visitor<'de> for Means {
            type Value = LearnerMeans;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("learner metric names with numbers or null")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<LearnerMeans, A::Error> {
                let mut out = LearnerMeans::default();
                read_by_name(map, |m, v| out.set(m, v))?;
                Ok(out)
            }
        }
        d.deserialize_map(Means)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_metric_has_its_own_name_and_its_index_is_its_place() {
        let mut names: Vec<&str> = LearnerMetric::ALL.iter().map(|m| m.name()).collect();
        for (i, m) in LearnerMetric::ALL.iter().enumerate() {
            assert_eq!(m.index(), i);
            assert_eq!(LearnerMetric::named(m.name()), Some(*m));
        }
        names.sort();
        names.dedup();
        assert_eq!(names.len(), COUNT);
    }

    #[test]
    fn sums_and_means_round_trip_by_name_and_read_the_old_list() {
        let m: LearnerMetrics = LearnerMetric::ALL.iter().enumerate().map(|(i, &m)| (m, i as f64 + 0.5)).collect();
        let text = serde_json::to_string(&m).unwrap();
        assert!(text.contains("\"kl_q_rel\":10.5"), "{text}");
        assert_eq!(serde_json::from_str::<LearnerMetrics>(&text).unwrap(), m);
        let listed: LearnerMetrics = serde_json::from_str("[1,2,3,4,5,6,7,8,9,10]").unwrap();
        assert_eq!((listed[LearnerMetric::CriticLoss], listed[LearnerMetric::QMean]), (1.0, 10.0));
        assert!(listed[LearnerMetric::KlQRel].is_nan() && listed[LearnerMetric::PolicyStd].is_nan(), "metrics the list predates are unknown");
        assert_eq!(serde_json::from_str::<LearnerMetrics>("[]").unwrap(), LearnerMetrics::default());
        let dropped: LearnerMetrics = serde_json::from_str("{\"critic\":1,\"kl_mean\":2}").unwrap();
        for &m in LearnerMetric::ALL {
            assert!(if m == LearnerMetric::KlMean { dropped[m] == 2.0 } else { dropped[m].is_nan() }, "{m}: {}", dropped[m]);
        }
        assert!(serde_json::from_str::<LearnerMetrics>("[1,2]").is_err());
    }

    #[test]
    fn means_are_none_where_not_measured() {
        let m: LearnerMetrics = [(LearnerMetric::KlMean, 0.25)].into_iter().collect();
        let means = LearnerMeans::from(Some(m.divided_by(0.5)));
        assert_eq!(means.get(LearnerMetric::KlMean), Some(0.5));
        assert_eq!(LearnerMeans::from(None).get(LearnerMetric::KlMean), None);
    }

    /// A sum restored from a checkpoint that predates a metric leaves that
    /// metric unmeasured at the next point, however many steps add to it,
    /// and writes it as null.
    #[test]
    fn a_metric_the_checkpoint_predates_is_not_averaged_from_zero() {
        let mut sum: LearnerMetrics = serde_json::from_str("{\"kl_mean\":1.0}").unwrap();
        sum += [(LearnerMetric::KlMean, 1.0), (LearnerMetric::PolicyStd, 0.3)].into_iter().collect();
        let means = LearnerMeans::from(Some(sum.divided_by(2.0)));
        assert_eq!((means.get(LearnerMetric::KlMean), means.get(LearnerMetric::PolicyStd)), (Some(1.0), None));
        let text = serde_json::to_string(&sum).unwrap();
        assert!(text.contains("\"policy_std\":null") && text.contains("\"kl_mean\":2.0"), "{text}");
        assert!(serde_json::from_str::<LearnerMetrics>(&text).unwrap()[LearnerMetric::PolicyStd].is_nan());
    }
}
