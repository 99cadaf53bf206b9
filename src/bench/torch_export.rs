//! The learner step exported for the side-by-side with PyTorch
//! (`make bench-torch`, scripts/bench_torch.py): the initial weights, one
//! batch and its E-step noise, the losses candle computes from them (and
//! after one update, on a second draw of noise), and
//! candle's learner steps per second on 1 and 2 threads in the same process,
//! so the ratio compares two runs on one machine.

use std::collections::HashMap;
use std::path::Path;

use candle_core::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::json;

use super::learner::{learner_rate, synthetic_replay, ANT};
use super::with_threads;
use crate::learning::{Learner, LearnerConfig};
use crate::Error;

/// Which networks: the small budgets' or the paper's (acme's sizes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Networks {
    Small,
    Paper,
}

impl Networks {
    fn name(self) -> &'static str {
        match self {
            Self::Small => "small",
            Self::Paper => "paper",
        }
    }

    fn config(self, batch: usize) -> LearnerConfig {
        let base = match self {
            Self::Small => LearnerConfig::small_networks(),
            Self::Paper => LearnerConfig::default(),
        };
        LearnerConfig { batch, ..base }
    }
}

/// Writes `learner.safetensors`, `batch.safetensors` and `step.json` into
/// `dir`; with `gpu`, candle's rate on it too (under `cuda`).
pub fn export(networks: Networks, batch: usize, dir: &Path, seconds: f64, gpu: Option<&Device>) -> Result<(), Error> {
    let nn = |e: candle_core::Error| Error::Job(format!("learner export: {e}"));
    let config = networks.config(batch);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let replay = synthetic_replay(&config, &mut rng);
    let sample = replay.sample(batch, &mut rng).expect("a filled replay");
    let mut learner = Learner::new(config.clone(), ANT, 0).map_err(nn)?;
    let noise = learner.draw_noise(&sample).map_err(nn)?;
    let losses = learner.losses(&sample, &noise).map_err(nn)?;
    // Saved before the update below changes the weights.
    let mut weights = HashMap::new();
    learner.save_into(&mut weights).map_err(nn)?;
    // One update, then the losses again on fresh draws: what the backward
    // pass, the clipping and Adam did (at init the policy is its target, so
    // the M-step's KL terms are 0 and only this check sees them).
    learner.step_with_noise(&sample, &noise).map_err(nn)?;
    let mut updated = HashMap::new();
    learner.save_into(&mut updated).map_err(nn)?;
    let noise_after = learner.draw_noise(&sample).map_err(nn)?;
    let after = learner.losses(&sample, &noise_after).map_err(nn)?;

    std::fs::create_dir_all(dir).map_err(|e| Error::Results(format!("{}: {e}", dir.display())))?;
    candle_core::safetensors::save(&weights, dir.join("learner.safetensors")).map_err(nn)?;
    candle_core::safetensors::save(&updated, dir.join("learner_after.safetensors")).map_err(nn)?;
    let (m, t) = (sample.obs.len() / ANT.obs, config.sequence);
    let cpu = Device::Cpu;
    let flat = |v: &[f32], shape: &[usize]| Tensor::from_slice(v, shape, &cpu);
    let tensors: HashMap<String, Tensor> = [
        ("obs", flat(&sample.obs, &[m, ANT.obs])),
        ("actions", flat(&sample.actions, &[batch * t, ANT.actions])),
        ("rewards", flat(&sample.rewards, &[batch * t])),
        ("continues", flat(&sample.continues, &[batch * t])),
        ("behaviour_log_prob", flat(&sample.behaviour_log_prob, &[batch * t])),
        ("noise", Ok(noise)),
        ("noise_after", Ok(noise_after)),
    ]
    .into_iter()
    .map(|(k, v)| v.map(|v| (k.to_string(), v)))
    .collect::<candle_core::Result<_>>()
    .map_err(nn)?;
    candle_core::safetensors::save(&tensors, dir.join("batch.safetensors")).map_err(nn)?;

    let scalar = |x: &Tensor| -> Result<f64, Error> { Ok(x.flatten_all().and_then(|x| x.to_vec1::<f32>()).map_err(nn)?[0] as f64) };
    let values = |l: &crate::learning::Losses| -> Result<serde_json::Value, Error> {
        Ok(json!({
            "critic": scalar(&l.critic)?, "policy": scalar(&l.policy)?, "bc": scalar(&l.bc)?,
            "proposal_bc": scalar(&l.proposal_bc)?, "eta": scalar(&l.eta_loss)?, "alpha": scalar(&l.alpha_loss)?,
            "total": scalar(&l.total)?, "kl_mean": scalar(&l.kl_mean)?, "kl_cov": scalar(&l.kl_cov)?,
            "temperature": scalar(&l.eta)?, "alpha_mean": scalar(&l.alpha_mean)?, "alpha_cov": scalar(&l.alpha_cov)?,
            "q_mean": l.q_mean, "kl_q_rel": scalar(&l.kl_q_rel)?,
        }))
    };
    let mut rates = serde_json::Map::new();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| Error::Job(e.to_string()))?;
        let rate = with_threads(threads, || pool.install(|| learner_rate(&config, &cpu, seconds)))?;
        rates.insert(threads.to_string(), json!(rate));
    }
    if let Some(gpu) = gpu {
        rates.insert("cuda".into(), json!(with_threads(1, || learner_rate(&config, gpu, seconds))?));
    }
    let step = json!({
        "networks": networks.name(),
        "dims": { "obs": ANT.obs, "proprio": ANT.proprio, "actions": ANT.actions },
        "config": config,
        "losses": values(&losses)?,
        "losses_after_one_step": values(&after)?,
        "rust_steps_per_s": rates,
    });
    let text = serde_json::to_string_pretty(&step).map_err(|e| Error::Results(e.to_string()))?;
    std::fs::write(dir.join("step.json"), text).map_err(|e| Error::Results(format!("{}: {e}", dir.join("step.json").display())))
}
