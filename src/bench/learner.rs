//! Learner speed: MPO(+BC) learner steps per second at batch 256 × T = 10
//! on synthetic replay (the networks' and step's cost alone), on 1 and 2
//! threads, and the environment steps per second of a short training run
//! (actors and learner together) at the small budget's settings, with 1, 2
//! and 4 lockstep actors.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use candle_core::Device;

use crate::catalogue::Entry;
use crate::learning::{Batch, Dims, Learner, LearnerConfig, Replay, SequenceShape};
use crate::results::Store;
use super::with_threads;
use crate::Error;

#[derive(Clone, Debug)]
pub struct LearnerRow {
    /// `learner step` or `training run`.
    pub what: String,
    /// The layer sizes' name: `small` (the CI budgets') or `paper` (acme's defaults).
    pub networks: String,
    pub threads: usize,
    pub batch: usize,
    pub steps_per_s: f64,
}

/// The Ant's walking observation and action sizes.
pub(crate) const ANT: Dims = Dims { obs: 40, proprio: 37, actions: 8 };


/// Synthetic replay of the Ant's sizes for `config`'s sequence length.
pub(crate) fn synthetic_replay(config: &LearnerConfig, rng: &mut ChaCha8Rng) -> Replay {
    let t = config.sequence;
    let mut replay = Replay::new(SequenceShape { steps: t, obs: ANT.obs, actions: ANT.actions }, 1000);
    for _ in 0..1000 {
        let mut u = |n: usize| (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect::<Vec<f32>>();
        let seq = Batch::whole(u((t + 1) * ANT.obs), u(t * ANT.actions), u(t), vec![1.0; t], u(t));
        replay.insert(&seq);
    }
    replay
}

/// Learner steps per second at `config` on `device`, over at least `seconds`.
pub(crate) fn learner_rate(config: &LearnerConfig, device: &Device, seconds: f64) -> Result<f64, Error> {
    let nn = |e: candle_core::Error| Error::Job(format!("learner bench: {e}"));
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let replay = synthetic_replay(config, &mut rng);
    let mut learner = Learner::on(device, config.clone(), ANT, 0).map_err(nn)?;
    learner.step(&replay.sample(config.batch, &mut rng).expect("a filled replay")).map_err(nn)?;
    let (start, mut n) = (Instant::now(), 0);
    while n < 2 || start.elapsed().as_secs_f64() < seconds {
        let batch = replay.sample(config.batch, &mut rng).expect("a filled replay");
        learner.step(&batch).map_err(nn)?;
        n += 1;
    }
    Ok(n as f64 / start.elapsed().as_secs_f64())
}

/// A short training run of `entry`'s `small` budget's first job of
/// `series`, with `actors` lockstep actors (1: the budget's own actor and
/// learner interleaved).
fn training_rate(entry: &str, series: &str, env_steps: u64, actors: usize) -> Result<(f64, usize), Error> {
    let entry = Entry::load(&crate::experiments_dir().join(format!("{entry}.yaml")))?;
    let plan = entry.plan("small")?;
    let first = plan.jobs.training().and_then(|j| j.iter().find(|j| j.series == series));
    let mut job = first.cloned().ok_or_else(|| Error::Job(format!("{} `small` has no `{series}` job", entry.id)))?;
    job.length.env_steps = env_steps;
    job.length.eval_every = env_steps;
    job.length.checkpoint_every = env_steps;
    job.length.actors = actors;
    let dir = std::env::temp_dir().join(format!("mbrl-bench-{}-{series}-{actors}", std::process::id()));
    let store = Store::new(&dir, &job.entry);
    let start = Instant::now();
    let out = crate::runner::train::train(&job, &store, None);
    let rate = env_steps as f64 / start.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    out.map(|_| (rate, job.learner.batch))
}

/// Model learner steps per second (the multi-step loss of the dynamics
/// network, and the FK network's for GTTP) on random sequences of the Ant.
/// The model learner the bench steps: the Ant's, fresh from seed 0, unit
/// scales, with one synthetic batch of `batch` sequences of T + 1 states
/// uniform in ±0.5 (and their T actions).
pub(super) struct ModelBench {
    pub learner: crate::learning::ModelLearner,
    pub states: Vec<Vec<f64>>,
    pub actions: Vec<Vec<f64>>,
    pub steps: usize,
}

impl ModelBench {
    pub fn new(hidden: &[usize], gttp: bool, batch: usize) -> Result<Self, Error> {
        use crate::learning::{ModelConfig, ModelLearner};
        use crate::models::learned::{DynamicsLayout, Scales};
        let nn = |e: candle_core::Error| Error::Job(format!("model learner bench: {e}"));
        let body = crate::bodies::BodyKind::Ant.load()?;
        let config = ModelConfig { hidden: hidden.to_vec(), kinematics_hidden: hidden.to_vec(), batch, ..ModelConfig::default() };
        let layout = DynamicsLayout::of(body.as_ref());
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let learner = ModelLearner::build(&body, gttp, Scales::unit(layout.proprio_len), &config, &mut rng).map_err(nn)?;
        let (p, a, t) = (layout.proprio_len, layout.action_len, config.sequence);
        let mut u = |n: usize| (0..n).map(|_| rng.random_range(-0.5..0.5)).collect::<Vec<f64>>();
        let states: Vec<Vec<f64>> = (0..batch).map(|_| u((t + 1) * p)).collect();
        let actions: Vec<Vec<f64>> = (0..batch).map(|_| u(t * a)).collect();
        Ok(Self { learner, states, actions, steps: t + 1 })
    }

    pub fn batch<'a>(states: &'a [Vec<f64>], actions: &'a [Vec<f64>], steps: usize) -> crate::learning::model_learner::ModelBatch<'a> {
        crate::learning::model_learner::ModelBatch { states: states.iter().map(Vec::as_slice).collect(), actions: actions.iter().map(Vec::as_slice).collect(), steps }
    }
}

/// Model learner steps per second on that batch (after one warm-up step).
pub(super) fn model_learner_rate(hidden: &[usize], gttp: bool, batch: usize, seconds: f64) -> Result<f64, Error> {
    let nn = |e: candle_core::Error| Error::Job(format!("model learner bench: {e}"));
    let ModelBench { mut learner, states, actions, steps } = ModelBench::new(hidden, gttp, batch)?;
    let sequences = ModelBench::batch(&states, &actions, steps);
    learner.step(&sequences).map_err(nn)?;
    let (start, mut n) = (Instant::now(), 0);
    while n < 2 || start.elapsed().as_secs_f64() < seconds {
        learner.step(&sequences).map_err(nn)?;
        n += 1;
    }
    Ok(n as f64 / start.elapsed().as_secs_f64())
}

/// The learner rows on the CPU and, with `gpu`, the same steps on it
/// (`learner step (cuda)`); a GPU bench takes only these rows.
pub fn run(quick: bool, gpu: Option<&Device>) -> Result<Vec<LearnerRow>, Error> {
    let seconds = if quick { 0.0 } else { 5.0 };
    let mut rows = vec![];
    let configs = [("small", LearnerConfig::small_networks()), ("paper", LearnerConfig::default())];
    for (name, config) in configs.iter().take(if quick { 1 } else { 2 }) {
        let config = LearnerConfig { batch: if quick { 4 } else { 256 }, ..config.clone() };
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| Error::Job(e.to_string()))?;
            // candle splits its matrix products by RAYON_NUM_THREADS (the
            // binary sets it to 1 for training jobs); measure both settings.
            let rate = with_threads(threads, || pool.install(|| learner_rate(&config, &Device::Cpu, seconds)))?;
            rows.push(LearnerRow { what: "learner step".into(), networks: name.to_string(), threads, batch: config.batch, steps_per_s: rate });
        }
        if let Some(gpu) = gpu {
            let rate = with_threads(1, || learner_rate(&config, gpu, seconds))?;
            rows.push(LearnerRow { what: "learner step (cuda)".into(), networks: name.to_string(), threads: 1, batch: config.batch, steps_per_s: rate });
        }
    }
    if gpu.is_some() {
        return Ok(rows);
    }
    // The model trained alongside a planning run, at its default batch.
    for hidden in [vec![128, 128], vec![256, 256]].into_iter().take(if quick { 1 } else { 2 }) {
        for gttp in [false, true] {
            let batch = if quick { 4 } else { 256 };
            let rate = with_threads(1, || model_learner_rate(&hidden, gttp, batch, seconds))?;
            let what = format!("model learner step ({})", if gttp { "gttp" } else { "walking" });
            let widths: Vec<String> = hidden.iter().map(usize::to_string).collect();
            rows.push(LearnerRow { what, networks: widths.join("-"), threads: 1, batch, steps_per_s: rate });
        }
    }
    // Env steps per second against the number of lockstep actors, on the
    // whole pool: how far parallel actors carry a run on this machine. The
    // MPO run's learner is its cost; the planning run's actors are (its
    // first 1000 steps, before the learner starts, act without planning).
    let threads = rayon::current_num_threads();
    let runs = [("fig13", "mpo", "training run, MPO", 5000), ("fig2", "mpc_mpo", "training run, MPC+MPO", 3000)];
    for (entry, series, what, steps) in runs.into_iter().take(if quick { 1 } else { 2 }) {
        for actors in [1, 2, 4].into_iter().take(if quick { 2 } else { 3 }) {
            let (rate, batch) = training_rate(entry, series, if quick { 400 } else { steps }, actors)?;
            let what = format!("{what}, {actors} actor{} (env steps/s)", if actors == 1 { "" } else { "s" });
            rows.push(LearnerRow { what, networks: "small".into(), threads: if actors == 1 { 1 } else { threads }, batch, steps_per_s: rate });
        }
    }
    Ok(rows)
}

pub fn markdown(rows: &[LearnerRow]) -> String {
    let mut out = String::from("| what | networks | threads | batch × T | steps/s |\n|---|---|---|---|---|\n");
    for r in rows {
        out.push_str(&format!("| {} | {} | {} | {} × 10 | {:.2} |\n", r.what, r.networks, r.threads, r.batch, r.steps_per_s));
    }
    out
}

pub fn csv(rows: &[LearnerRow]) -> String {
    let mut out = String::from("what,networks,threads,batch,steps_per_s\n");
    for r in rows {
        out.push_str(&format!("{},{},{},{},{}\n", r.what, r.networks, r.threads, r.batch, r.steps_per_s));
    }
    out
}
