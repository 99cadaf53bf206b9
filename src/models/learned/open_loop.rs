//! The open-loop error of a learned model along recorded episodes: from
//! each window's first state, the model rolls the logged actions, and each
//! predicted number is scored against the episode's in units of its
//! standard deviation over the episodes. What `make pretrain` measures on
//! fresh episodes of the exported policy, and `mbrl model-audit` along the
//! episodes of whoever acts (a planner's own, say).

use super::weights::{GroupError, OpenLoopError};
use super::LearnedModel;
use crate::models::Model;
use crate::obs::ObsLayout;

/// One episode of data: `steps + 1` observation rows, `steps` actions, and
/// whether each step achieved a goal (the task observation jumps to a new target then).
#[derive(Clone)]
pub struct Episode {
    pub obs: Vec<f64>,
    pub proprio: Vec<f64>,
    pub actions: Vec<f64>,
    pub achieved: Vec<bool>,
}

impl Episode {
    pub fn steps(&self) -> usize {
        self.achieved.len()
    }
}

/// Below this a held-out number's standard deviation is taken as this.
const MIN_STD: f64 = 1e-3;

/// Mean squared error against horizon, per number in units of its held-out
/// standard deviation, from every window of `horizon` steps of the held-out
/// episodes that achieves no goal on the way (the target jumps then).
pub fn open_loop_error(model: &mut LearnedModel, full: &ObsLayout, test: &[Episode], horizon: usize) -> Result<OpenLoopError, String> {
    let (ol, al) = (full.len(), model.action_len());
    let mut sum = vec![0.0; ol];
    let mut sq = vec![0.0; ol];
    let mut n = 0.0;
    for e in test {
        for row in e.obs.chunks(ol) {
            for i in 0..ol {
                sum[i] += row[i];
                sq[i] += row[i] * row[i];
            }
            n += 1.0;
        }
    }
    let std: Vec<f64> = (0..ol).map(|i| ((sq[i] / n - (sum[i] / n).powi(2)).max(0.0)).sqrt().max(MIN_STD)).collect();
    let starts: Vec<(usize, usize)> = test
        .iter()
        .enumerate()
        .flat_map(|(i, e)| (0..(e.steps() + 1).saturating_sub(horizon)).step_by(5).map(move |s| (i, s)))
        .filter(|&(i, s)| !test[i].achieved[s..s + horizon].iter().any(|&x| x))
        .collect();
    let quaternions = if full.names().contains(&"relative_body_orientations") { full.range("relative_body_orientations") } else { 0..0 };
    let rows = starts.len();
    if rows == 0 {
        return Err(format!("no held-out window of {horizon} steps (the held-out episodes are shorter, or reach a target within every window): raise `held_out` or lower `eval_horizon`"));
    }
    let mut states: Vec<f64> = starts.iter().flat_map(|&(i, s)| test[i].obs[s * ol..(s + 1) * ol].iter().copied()).collect();
    let start = states.clone();
    let mut next = vec![0.0; states.len()];
    // Per horizon and number: squared errors summed over windows.
    let (mut learned, mut still) = (vec![vec![0.0; ol]; horizon], vec![vec![0.0; ol]; horizon]);
    for h in 0..horizon {
        let actions: Vec<f64> = starts.iter().flat_map(|&(i, s)| test[i].actions[(s + h) * al..(s + h + 1) * al].iter().copied()).collect();
        model.step(&mut states, &actions, &mut next);
        for (w, &(i, s)) in starts.iter().enumerate() {
            let truth = &test[i].obs[(s + h + 1) * ol..(s + h + 2) * ol];
            let (mut pred, mut held) = (next[w * ol..(w + 1) * ol].to_vec(), start[w * ol..(w + 1) * ol].to_vec());
            // A quaternion and its negative are one rotation: score each on the truth's side.
            for q in quaternions.clone().step_by(4) {
                for row in [&mut pred, &mut held] {
                    if (0..4).map(|j| row[q + j] * truth[q + j]).sum::<f64>() < 0.0 {
                        row[q..q + 4].iter_mut().for_each(|x| *x = -*x);
                    }
                }
            }
            for k in 0..ol {
                learned[h][k] += ((pred[k] - truth[k]) / std[k]).powi(2);
                still[h][k] += ((held[k] - truth[k]) / std[k]).powi(2);
            }
        }
    }
    let mean = |per: &[f64], range: std::ops::Range<usize>| per[range.clone()].iter().sum::<f64>() / (range.len() * rows) as f64;
    Ok(OpenLoopError {
        horizons: (1..=horizon).collect(),
        learned: learned.iter().map(|per| mean(per, 0..ol)).collect(),
        hold_still: still.iter().map(|per| mean(per, 0..ol)).collect(),
        groups: full
            .groups()
            .iter()
            .map(|g| GroupError {
                name: g.name.to_string(),
                learned: learned.iter().map(|per| mean(per, g.offset..g.offset + g.len)).collect(),
                hold_still: still.iter().map(|per| mean(per, g.offset..g.offset + g.len)).collect(),
            })
            .collect(),
        windows: rows,
    })
}
