//! `mbrl traces`: what each job's stored episode traces show along the
//! episode: reward per step by tenth of the episode, uprightness, flips and
//! sideways drift (`results::traces`).

use crate::job::EvalSpec;
use crate::results::traces::TraceStep;
use crate::results::Store;
use crate::Error;

/// Segments an episode is cut into for the reward-along-the-episode columns.
pub const SEGMENTS: usize = 10;

/// One job's traces, summarised over its stored episodes.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceSummary {
    pub label: String,
    pub episodes: usize,
    /// Mean episode return, and its standard error over the episodes.
    pub ret: [f64; 2],
    /// Mean reward per step in each tenth of the episode (over the episodes that reach it).
    pub segments: Vec<f64>,
    /// The lowest uprightness seen (1 upright, −1 on its back).
    pub min_upright: f64,
    /// Fraction of steps with the root's up axis below the horizon.
    pub inverted: f64,
    /// Times the up axis went from above the horizon to below it, per episode.
    pub flips: f64,
    /// The largest |y| (m): how far the root drifted across the walking axis.
    pub max_drift: f64,
    /// Mean root height (m) in the first and the last tenth of the episode.
    pub height: [f64; 2],
    /// Mean root-mean-square action in the first and the last tenth.
    pub action_rms: [f64; 2],
}

/// Summarises `steps` of every stored episode of `job`; `None` when none is stored.
pub fn summarise(label: String, episodes: &[Vec<TraceStep>]) -> Option<TraceSummary> {
    let steps: usize = episodes.iter().map(Vec::len).sum();
    if steps == 0 {
        return None;
    }
    let longest = episodes.iter().map(Vec::len).max().unwrap_or(0);
    let mut sums = vec![(0.0, 0usize); SEGMENTS];
    for ep in episodes {
        for (i, s) in ep.iter().enumerate() {
            let seg = (i * SEGMENTS / longest).min(SEGMENTS - 1);
            sums[seg].0 += s.reward;
            sums[seg].1 += 1;
        }
    }
    let all = episodes.iter().flatten();
    // The mean of `f` over the first or the last tenth of every episode.
    let tenth = |last: bool, f: &dyn Fn(&TraceStep) -> f64| {
        let vals: Vec<f64> = episodes
            .iter()
            .flat_map(|ep| {
                let n = (ep.len() / SEGMENTS).max(1).min(ep.len());
                let part = if last { &ep[ep.len() - n..] } else { &ep[..n] };
                part.iter().map(f)
            })
            .collect();
        vals.iter().sum::<f64>() / vals.len().max(1) as f64
    };
    let height = [tenth(false, &|s| s.z), tenth(true, &|s| s.z)];
    let action_rms = [tenth(false, &|s| s.action_rms), tenth(true, &|s| s.action_rms)];
    let flips: usize = episodes.iter().map(|ep| ep.windows(2).filter(|w| w[0].upright >= 0.0 && w[1].upright < 0.0).count()).sum();
    let returns: Vec<f64> = episodes.iter().map(|ep| ep.iter().map(|s| s.reward).sum()).collect();
    let n = returns.len() as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let se = if returns.len() > 1 { (returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt() } else { f64::NAN };
    Some(TraceSummary {
        label,
        episodes: episodes.len(),
        ret: [mean, se],
        segments: sums.iter().map(|(s, n)| if *n == 0 { f64::NAN } else { s / *n as f64 }).collect(),
        min_upright: all.clone().map(|s| s.upright).fold(f64::INFINITY, f64::min),
        inverted: all.clone().filter(|s| s.upright < 0.0).count() as f64 / steps as f64,
        flips: flips as f64 / episodes.len() as f64,
        max_drift: all.map(|s| s.y.abs()).fold(0.0, f64::max),
        height,
        action_rms,
    })
}

/// The summaries of `jobs`' stored traces, in the jobs' order.
pub fn summaries(store: &Store, jobs: &[EvalSpec]) -> Result<Vec<TraceSummary>, Error> {
    let mut out = vec![];
    for job in jobs {
        let id = job.id();
        let mut episodes = vec![];
        for k in 0..job.episodes {
            match store.load_trace(&id, k)? {
                Some(t) => episodes.push(t),
                None => break,
            }
        }
        if let Some(s) = summarise(format!("{} / {} {}", job.row, job.column, settings(job)), &episodes) {
            out.push(s);
        }
    }
    Ok(out)
}

/// The job's settings that are set, `key=value` (`horizon=10 samples=250 …`).
fn settings(job: &EvalSpec) -> String {
    let value = serde_json::to_value(&job.params).expect("parameters serialise");
    let set = value.as_object().into_iter().flatten().filter(|(_, v)| !v.is_null());
    set.map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" ")
}

/// The summaries as a Markdown table.
pub fn markdown(rows: &[TraceSummary]) -> String {
    let segs: Vec<String> = (0..SEGMENTS).map(|i| format!("{}-{}%", i * 100 / SEGMENTS, (i + 1) * 100 / SEGMENTS)).collect();
    let mut s = format!(
        "| job | episodes | return | reward per step, by tenth of the episode: {} | min upright | inverted | flips / episode | max drift (m) | height (m), first → last tenth | action rms, first → last tenth |\n|---|---|---|{}---|---|---|---|---|---|\n",
        segs.join(", "),
        "---|"
    );
    for r in rows {
        let segs: Vec<String> = r.segments.iter().map(|v| format!("{v:.2}")).collect();
        let ret = if r.ret[1].is_nan() { format!("{:.0}", r.ret[0]) } else { format!("{:.0} ± {:.0}", r.ret[0], r.ret[1]) };
        s += &format!(
            "| {} | {} | {ret} | {} | {:.2} | {:.1} % | {:.1} | {:.2} | {:.2} → {:.2} | {:.2} → {:.2} |\n",
            r.label,
            r.episodes,
            segs.join(" "),
            r.min_upright,
            100.0 * r.inverted,
            r.flips,
            r.max_drift,
            r.height[0],
            r.height[1],
            r.action_rms[0],
            r.action_rms[1]
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(reward: f64, upright: f64, y: f64) -> TraceStep {
        TraceStep { reward, upright, x: 0.0, y, z: 0.5 + upright, action_rms: reward }
    }

    #[test]
    fn a_fading_gait_and_a_flip_show() {
        let ep: Vec<TraceStep> = (0..100).map(|i| if i < 50 { step(1.0, 1.0, 0.1) } else { step(0.0, -0.5, -1.5) }).collect();
        let s = summarise("x".into(), &[ep]).unwrap();
        assert_eq!(s.ret[0], 50.0);
        assert_eq!(s.segments[0], 1.0);
        assert_eq!(s.segments[9], 0.0);
        assert_eq!((s.flips, s.inverted, s.min_upright, s.max_drift), (1.0, 0.5, -0.5, 1.5));
        assert_eq!((s.height, s.action_rms), ([1.5, 0.0], [1.0, 0.0]));
        assert!(summarise("none".into(), &[]).is_none());
    }
}
