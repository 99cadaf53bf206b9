//! Learner speed: MPO(+BC) learner steps per second at batch 256 × T = 10
//! on synthetic replay (the networks' and step's cost alone), on 1 and 2
//! threads, and the environment steps per second of a short training run
//! (actor and learner together) at the small budget's settings.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::catalogue::Entry;
use crate::learning::{Batch, Dims, Learner, LearnerConfig, Replay, SequenceShape};
use crate::results::Store;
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
const ANT: Dims = Dims { obs: 40, proprio: 37, actions: 8 };

pub fn small_networks() -> LearnerConfig {
    LearnerConfig {
        policy_hidden: vec![128, 128],
        critic_hidden: vec![128, 128],
        proposal_hidden: vec![128, 128],
        action_samples: 10,
        ..LearnerConfig::default()
    }
}

fn learner_rate(config: &LearnerConfig, seconds: f64) -> Result<f64, Error> {
    let nn = |e: candle_core::Error| Error::Job(format!("learner bench: {e}"));
    let t = config.sequence;
    let mut replay = Replay::new(SequenceShape { steps: t, obs: ANT.obs, actions: ANT.actions }, 1000);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for _ in 0..1000 {
        let mut u = |n: usize| (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect::<Vec<f32>>();
        let seq = Batch { obs: u((t + 1) * ANT.obs), actions: u(t * ANT.actions), rewards: u(t), continues: vec![1.0; t], behaviour_log_prob: u(t) };
        replay.insert(&seq);
    }
    let mut learner = Learner::new(config.clone(), ANT, 0).map_err(nn)?;
    learner.step(&replay.sample(config.batch, &mut rng)).map_err(nn)?;
    let (start, mut n) = (Instant::now(), 0);
    while n < 2 || start.elapsed().as_secs_f64() < seconds {
        let batch = replay.sample(config.batch, &mut rng);
        learner.step(&batch).map_err(nn)?;
        n += 1;
    }
    Ok(n as f64 / start.elapsed().as_secs_f64())
}

/// A short training run of the fig13 `small` budget's first job.
fn training_rate(env_steps: u64) -> Result<(f64, usize), Error> {
    let entry = Entry::load(&crate::experiments_dir().join("fig13.yaml"))?;
    let plan = entry.plan("small")?;
    let mut job = plan.jobs.training().and_then(|j| j.first()).cloned().ok_or_else(|| Error::Job("fig13 `small` has no training job".into()))?;
    job.length.env_steps = env_steps;
    job.length.eval_every = env_steps;
    job.length.checkpoint_every = env_steps;
    let dir = std::env::temp_dir().join(format!("mbrl-bench-{}", std::process::id()));
    let store = Store::new(&dir, &job.entry);
    let start = Instant::now();
    let out = crate::runner::train::train(&job, &store, None);
    let rate = env_steps as f64 / start.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    out.map(|_| (rate, job.learner.batch))
}

pub fn run(quick: bool) -> Result<Vec<LearnerRow>, Error> {
    let seconds = if quick { 0.0 } else { 5.0 };
    let mut rows = vec![];
    let configs = [("small", small_networks()), ("paper", LearnerConfig::default())];
    for (name, config) in configs.iter().take(if quick { 1 } else { 2 }) {
        let config = LearnerConfig { batch: if quick { 4 } else { 256 }, ..config.clone() };
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| Error::Job(e.to_string()))?;
            // candle splits its matrix products by RAYON_NUM_THREADS (the
            // binary sets it to 1 for training jobs); measure both settings.
            let before = std::env::var_os("RAYON_NUM_THREADS");
            std::env::set_var("RAYON_NUM_THREADS", threads.to_string());
            let rate = pool.install(|| learner_rate(&config, seconds));
            match before {
                Some(v) => std::env::set_var("RAYON_NUM_THREADS", v),
                None => std::env::remove_var("RAYON_NUM_THREADS"),
            }
            let rate = rate?;
            rows.push(LearnerRow { what: "learner step".into(), networks: name.to_string(), threads, batch: config.batch, steps_per_s: rate });
        }
    }
    let (rate, batch) = training_rate(if quick { 300 } else { 5000 })?;
    rows.push(LearnerRow { what: "training run (env steps/s)".into(), networks: "small".into(), threads: 1, batch, steps_per_s: rate });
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
