//! What a training run keeps between steps: its seeds, the sums since the
//! last curve point, the state a checkpoint holds, and the measurement of a
//! curve point (an evaluation of the policy's mean action).

use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::derive_seed;
use crate::env::Env;
use crate::job::{RunLength, TrainSpec};
use crate::learning::learner::LearnerState;
use crate::learning::rng_state::RngState;
use crate::learning::{checkpoint, Learner, LearnerMetrics, ModelLearner, RateLimiter, Replay};
use crate::nets::GaussianNet;
use crate::results::{CurvePoint, Store};
use crate::Error;

/// Sums since the last curve point.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(super) struct Accumulator {
    pub episodes: u64,
    pub ret: f64,
    pub targets: f64,
    /// Learner steps, and their metrics summed.
    pub steps: u64,
    pub metrics: LearnerMetrics,
    /// The model's multi-step loss summed over its steps; actor steps, and those the planner chose.
    #[serde(default)]
    pub model_loss: f64,
    #[serde(default)]
    pub model_steps: u64,
    #[serde(default)]
    pub acted: u64,
    #[serde(default)]
    pub planned: u64,
}

impl Accumulator {
    pub fn add_metrics(&mut self, m: &LearnerMetrics) {
        self.metrics += *m;
        self.steps += 1;
    }

    fn mean_metrics(&self) -> Option<LearnerMetrics> {
        (self.steps > 0).then(|| self.metrics.divided_by(self.steps as f64))
    }
}

/// Everything of a run that is not a tensor, as a checkpoint keeps it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct RunState {
    pub env_steps: u64,
    pub episodes: u64,
    pub next_eval: u64,
    pub next_checkpoint: u64,
    pub wall_s: f64,
    pub limiter: RateLimiter,
    pub learner: LearnerState,
    pub actor_rng: RngState,
    pub replay_rng: RngState,
    pub acc: Accumulator,
    pub curve: Vec<CurvePoint>,
    pub replay_kept: bool,
    /// Each lockstep actor's random stream (none for a one-actor run).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub actor_rngs: Vec<RngState>,
    /// The env step at which the learned model was made (its data starts
    /// there), for a run that learns one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_since: Option<u64>,
    /// The env steps at which the run resumed from a checkpoint: where
    /// replay was left out, it held only the steps since the last of them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub resumed_at: Vec<u64>,
}

/// The seeds of a run, derived from its configuration hash.
pub struct Seeds {
    pub learner: u64,
    pub actor: u64,
    pub replay: u64,
    /// Episode `k`'s initial state and goals: `episode(k)`.
    pub episode_base: u64,
}

impl Seeds {
    /// Common random numbers: seed k of a column draws the same initial
    /// networks (of the same sizes), the same episodes and the same actor
    /// noise in every series and entry, so series differ by what they do,
    /// not by their draws, and a learning claim can compare seed with seed.
    pub fn of(job: &TrainSpec) -> Self {
        let (body, task) = (serde_json::to_string(&job.body).unwrap_or_default(), serde_json::to_string(&job.task).unwrap_or_default());
        Self::from(derive_seed(&["training", &body, &task, &job.seed.to_string()]))
    }

    pub fn from(base: u64) -> Self {
        let mix = |k: u64| base.wrapping_mul(0x9e37_79b9_7f4a_7c15).wrapping_add(k.wrapping_mul(0xbf58_476d_1ce4_e5b9));
        Self { learner: mix(1), actor: mix(2), replay: mix(3), episode_base: mix(4) }
    }

    pub(super) fn episode(&self, k: u64) -> u64 {
        self.episode_base ^ k.wrapping_mul(0x94d0_49bb_1331_11eb)
    }

    /// Evaluation episodes: their own seeds, the same at every point of the curve.
    pub fn eval_episode(&self, k: u64) -> u64 {
        self.episode(u64::MAX - k)
    }
}

/// Where a training job keeps its checkpoint: `<entry>/checkpoints/<id>`.
pub fn checkpoint_dir(store: &Store, job: &TrainSpec) -> PathBuf {
    store.dir().join("checkpoints").join(job.id())
}

/// The parts of a run a checkpoint saves.
pub(super) struct Saved<'a> {
    pub state: &'a RunState,
    pub learner: &'a Learner,
    pub model: Option<&'a ModelLearner>,
    pub replay: &'a Replay,
    pub actor_rng: &'a ChaCha8Rng,
    pub replay_rng: &'a ChaCha8Rng,
}

/// Writes a checkpoint: the networks (and replay, where kept) as tensors,
/// the rest as the run's state with the random streams where they are now.
pub(super) fn save(dir: &Path, parts: Saved, started: Instant) -> Result<(), Error> {
    let nn = |e: candle_core::Error| Error::Job(format!("checkpoint: {e}"));
    let mut tensors = std::collections::HashMap::new();
    parts.learner.save_into(&mut tensors).map_err(nn)?;
    if let Some(m) = parts.model {
        m.save_into("model", &mut tensors).map_err(nn)?;
    }
    if parts.state.replay_kept {
        parts.replay.save_into(&mut tensors).map_err(nn)?;
    }
    let mut saved = parts.state.clone();
    saved.learner = parts.learner.state();
    saved.actor_rng = RngState::of(parts.actor_rng);
    saved.replay_rng = RngState::of(parts.replay_rng);
    saved.wall_s = parts.state.wall_s + started.elapsed().as_secs_f64();
    checkpoint::save(dir, &tensors, &saved)
}

/// The curve point now: the actor's and learner's means since the last
/// point, and an evaluation of the policy's mean action (`policy`: the
/// learner's, or its CPU copy where the learner is on a GPU).
pub(super) fn measure(env: &mut Env, policy: &GaussianNet, learner_steps: u64, state: &mut RunState, length: &RunLength, seeds: &Seeds, started: Instant) -> candle_core::Result<CurvePoint> {
    let (ret, targets) = evaluate(env, policy, length, seeds)?;
    let acc = std::mem::take(&mut state.acc);
    let n = acc.episodes.max(1) as f64;
    let m = acc.mean_metrics();
    Ok(CurvePoint {
        env_steps: state.env_steps,
        learner_steps,
        episodes: state.episodes,
        actor_return: (acc.episodes > 0).then(|| acc.ret / n),
        actor_targets: (acc.episodes > 0).then(|| acc.targets / n),
        proposal_return: ret,
        proposal_targets: targets,
        learner: m.into(),
        model_loss: (acc.model_steps > 0).then(|| acc.model_loss / acc.model_steps as f64),
        planned_fraction: (acc.acted > 0).then(|| acc.planned as f64 / acc.acted as f64),
        wall_s: state.wall_s + started.elapsed().as_secs_f64(),
    })
}

/// Mean return and targets of the policy's mean action over the evaluation episodes.
fn evaluate(env: &mut Env, policy: &GaussianNet, length: &RunLength, seeds: &Seeds) -> candle_core::Result<(f64, f64)> {
    let mut unused = ChaCha8Rng::seed_from_u64(0);
    let (mut total, mut targets) = (0.0, 0.0);
    for k in 0..length.eval_episodes {
        crate::fault::point(crate::fault::Phase::Evaluate);
        let episode = net_episode(env, policy, seeds.eval_episode(k as u64), length.episode_length, &mut unused, false)?;
        total += episode.ret;
        targets += episode.targets as f64;
    }
    let n = length.eval_episodes.max(1) as f64;
    Ok((total / n, targets / n))
}

/// What one episode of a network acting alone earned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct NetEpisode {
    pub ret: f64,
    /// Targets reached (go-to-target-pose; 0 elsewhere).
    pub targets: usize,
    /// Steps taken: the episode's length, or fewer where it ended (a fall).
    pub steps: usize,
}

/// One episode of `net` acting alone from the reset of `seed`: its mean
/// action, or (`sample`) draws from its Gaussian.
pub(crate) fn net_episode(
    env: &mut Env,
    net: &crate::nets::GaussianNet,
    seed: u64,
    episode_length: usize,
    rng: &mut ChaCha8Rng,
    sample: bool,
) -> candle_core::Result<NetEpisode> {
    let obs_len = env.layout().len();
    let mut action = vec![0.0; net.actions()];
    let mut obs = env.reset(seed).to_vec();
    let (mut ret, mut steps) = (0.0, 0);
    while steps < episode_length {
        net.act(&obs, obs_len, rng, !sample, &mut action, None)?;
        let step = env.step(&action);
        ret += step.reward;
        steps += 1;
        obs.clear();
        obs.extend_from_slice(env.obs());
        if step.terminated {
            break;
        }
    }
    Ok(NetEpisode { ret, targets: env.achieved(), steps })
}

#[cfg(test)]
mod tests {
    use super::{Accumulator, RunState};
    use crate::learning::LearnerMetric;

    /// The committed pre-training checkpoints read back as they were
    /// written: every curve field and every summed metric, by name.
    #[test]
    fn the_committed_checkpoints_read_back_field_for_field() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/pretrain/checkpoints");
        let mut read = 0;
        // The committed checkpoints' folders are named by job id (16 hex
        // digits); a run's `.tmp`, `.old` or set-aside folders are not.
        let committed = |p: &std::path::Path| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.len() == 16 && n.bytes().all(|b| b.is_ascii_hexdigit()));
        for entry in std::fs::read_dir(&dir).unwrap() {
            let folder = entry.unwrap().path();
            let path = folder.join("state.json");
            if !committed(&folder) || !path.exists() {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            let stored: serde_json::Value = serde_json::from_str(&text).unwrap();
            let state: RunState = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let again = serde_json::to_value(&state).unwrap();
            let points = |v: &serde_json::Value| v["curve"].as_array().unwrap().clone();
            for (a, s) in points(&again).iter().zip(points(&stored)) {
                same_but_newer_metrics(a, &s, &path);
            }
            same_but_newer_metrics(&again["acc"]["metrics"], &stored["acc"]["metrics"], &path);
            let last = state.curve.last().unwrap();
            assert_eq!(last.learner.get(LearnerMetric::CriticLoss), stored["curve"].as_array().unwrap().last().unwrap()["critic_loss"].as_f64());
            read += 1;
        }
        assert!(read >= 2, "{read} checkpoints under {}", dir.display());
    }

    /// `again` holds every field of `stored` with its value, and beside them
    /// only learner metrics declared since the checkpoint was written, as
    /// null (a curve point, or a sum, that never measured them).
    fn same_but_newer_metrics(again: &serde_json::Value, stored: &serde_json::Value, path: &std::path::Path) {
        let (again, stored) = (again.as_object().unwrap(), stored.as_object().unwrap());
        for (name, value) in stored {
            assert_eq!(again.get(name), Some(value), "{}: {name}", path.display());
        }
        for (name, value) in again.iter().filter(|(n, _)| !stored.contains_key(*n)) {
            assert!(LearnerMetric::named(name).is_some() && value.is_null(), "{}: {name} = {value}", path.display());
        }
    }

    /// A checkpoint from before the metrics had names still resumes.
    #[test]
    fn an_accumulator_of_the_listed_form_reads_back() {
        let old = r#"{"episodes":2,"ret":3.0,"targets":0.0,"steps":2,"metrics":[1,2,3,4,5,6,7,8,9,10]}"#;
        let acc: Accumulator = serde_json::from_str(old).unwrap();
        use crate::learning::LearnerMetric::{CriticLoss, QMean, Temperature};
        assert_eq!((acc.metrics[CriticLoss], acc.metrics[Temperature], acc.metrics[QMean]), (1.0, 7.0, 10.0));
        let fresh: Accumulator = serde_json::from_str(r#"{"episodes":0,"ret":0.0,"targets":0.0,"steps":0,"metrics":[]}"#).unwrap();
        assert_eq!(fresh, Accumulator::default());
        // The metrics the list predates are unknown (NaN, written as null): compared as written.
        let text = serde_json::to_string(&acc).unwrap();
        let round: Accumulator = serde_json::from_str(&text).unwrap();
        assert_eq!(serde_json::to_string(&round).unwrap(), text);
        assert!(serde_json::from_str::<Accumulator>(r#"{"episodes":0,"ret":0.0,"targets":0.0,"steps":0,"metrics":[1,2]}"#).is_err());
    }
}
