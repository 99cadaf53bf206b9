//! The learner step exported for the side-by-side with PyTorch
//! (`make bench-torch`, scripts/bench_torch.py): the initial weights and
//! those after one update, two batches (whole sequences; and padded ones
//! with terminal steps, as short episodes give) with their E-step noise,
//! the losses and gradients candle computes from each, and candle's learner
//! steps per second on 1 and 2 threads in the same process, so the ratio
//! compares two runs on one machine.

use std::collections::HashMap;
use std::path::Path;

use candle_core::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;

use super::learner::{learner_rate, synthetic_replay, ANT};
use super::with_threads;
use crate::learning::{Batch, Learner, LearnerConfig, Losses, Replay, SequenceShape, SequenceWriter, Transition};
use crate::Error;

/// Which networks: the small budgets' or the paper's (acme's sizes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Networks {
    Small,
    Paper,
}

impl Networks {
    pub fn name(self) -> &'static str {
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

/// Writes into `dir`: `learner.safetensors` (the initial learner) and
/// `learner_after.safetensors` (after one update on the whole batch),
/// `batch.safetensors` (whole sequences, with the noise of the first step
/// and of the step after it), `padded.safetensors` (the padded batch and its
/// noise), `grads.safetensors` (the gradients of the whole loss, which the
/// step's two backward passes give bit for bit, before clipping: `init.`, `padded.` and `after.` each followed by the
/// parameter's name) and `step.json`; with `gpu`, candle's rate on it too
/// (under `cuda`).
pub fn export(networks: Networks, batch: usize, dir: &Path, seconds: f64, gpu: Option<&Device>) -> Result<(), Error> {
    let config = networks.config(batch);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let whole = synthetic_replay(&config, &mut rng).sample(batch, &mut rng).expect("a filled replay");
    let padded = padded_replay(&config, &mut rng).sample(batch, &mut rng).expect("a filled replay");
    let padding = padding_of(&padded, config.sequence)?;
    let mut learner = Learner::new(config.clone(), ANT, 0).map_err(nn)?;
    let noise = learner.draw_noise(&whole).map_err(nn)?;
    let padded_noise = learner.draw_noise(&padded).map_err(nn)?;
    let mut weights = HashMap::new();
    learner.save_into(&mut weights).map_err(nn)?;
    let mut grads = HashMap::new();
    let losses = learner.losses(&whole, &noise).map_err(nn)?;
    named_gradients(&learner, &losses, "init", &mut grads)?;
    let losses_padded = learner.losses(&padded, &padded_noise).map_err(nn)?;
    named_gradients(&learner, &losses_padded, "padded", &mut grads)?;
    // One update, then the losses and gradients again on fresh draws: at
    // init the policy is its target, so the M-step's KL terms are 0 and only
    // the moved weights give them a value and a gradient.
    learner.step_with_noise(&whole, &noise).map_err(nn)?;
    let mut updated = HashMap::new();
    learner.save_into(&mut updated).map_err(nn)?;
    let noise_after = learner.draw_noise(&whole).map_err(nn)?;
    let after = learner.losses(&whole, &noise_after).map_err(nn)?;
    named_gradients(&learner, &after, "after", &mut grads)?;

    std::fs::create_dir_all(dir).map_err(|e| Error::Results(format!("{}: {e}", dir.display())))?;
    let save = |map: &HashMap<String, Tensor>, name: &str| candle_core::safetensors::save(map, dir.join(name)).map_err(nn);
    save(&weights, "learner.safetensors")?;
    save(&updated, "learner_after.safetensors")?;
    save(&grads, "grads.safetensors")?;
    save(&batch_tensors(&whole, config.sequence, [("noise", noise), ("noise_after", noise_after)])?, "batch.safetensors")?;
    save(&batch_tensors(&padded, config.sequence, [("noise", padded_noise)])?, "padded.safetensors")?;

    let mut rates = serde_json::Map::new();
    for threads in [1, 2] {
        rates.insert(threads.to_string(), json!(cpu_rate(networks, batch, threads, seconds)?));
    }
    if let Some(gpu) = gpu {
        rates.insert("cuda".into(), json!(with_threads(1, || learner_rate(&config, gpu, seconds))?));
    }
    let step = json!({
        "networks": networks.name(),
        "dims": { "obs": ANT.obs, "proprio": ANT.proprio, "actions": ANT.actions },
        "config": config,
        "losses": loss_values(&losses)?,
        "losses_padded": loss_values(&losses_padded)?,
        "padding": padding,
        "losses_after_one_step": loss_values(&after)?,
        "rust_steps_per_s": rates,
    });
    let text = serde_json::to_string_pretty(&step).map_err(|e| Error::Results(e.to_string()))?;
    std::fs::write(dir.join("step.json"), text).map_err(|e| Error::Results(format!("{}: {e}", dir.join("step.json").display())))
}

/// Candle's learner steps/s on the CPU on `threads` threads, its matrix
/// products split as many ways, over at least `seconds`.
pub fn cpu_rate(networks: Networks, batch: usize, threads: usize, seconds: f64) -> Result<f64, Error> {
    let config = networks.config(batch);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| Error::Job(e.to_string()))?;
    with_threads(threads, || pool.install(|| learner_rate(&config, &Device::Cpu, seconds)))
}

fn nn(e: candle_core::Error) -> Error {
    Error::Job(format!("learner export: {e}"))
}

/// A replay of synthetic episodes of 1 to 3T steps, half of them ending in
/// a terminal step, cut into sequences as the actors cut theirs: its batches
/// hold padded sequences (mask 0 after a short episode's end) and terminal
/// steps (continue 0) beside whole ones.
fn padded_replay(config: &LearnerConfig, rng: &mut ChaCha8Rng) -> Replay {
    let shape = SequenceShape { steps: config.sequence, obs: ANT.obs, actions: ANT.actions };
    let mut replay = Replay::new(shape, 1000);
    let mut writer = SequenceWriter::new(shape);
    let uniform = |rng: &mut ChaCha8Rng, n: usize| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect::<Vec<f64>>();
    while replay.len() < 1000 {
        let (len, terminal) = (rng.random_range(1..=3 * shape.steps), rng.random_bool(0.5));
        let mut obs = uniform(rng, ANT.obs);
        for k in 0..len {
            let (action, next_obs) = (uniform(rng, ANT.actions), uniform(rng, ANT.obs));
            let (behaviour_log_prob, reward) = (rng.random_range(-2.0..0.0), rng.random_range(0.0..2.0));
            let tr = Transition { obs: &obs, action: &action, behaviour_log_prob, reward, terminal: terminal && k + 1 == len, next_obs: &next_obs };
            if let Some(seq) = writer.push(&tr) {
                replay.insert(&seq);
            }
            obs = next_obs;
        }
        if let Some(seq) = writer.finish() {
            replay.insert(&seq);
        }
    }
    replay
}

/// How much of `batch` is padding and how many of its steps are terminal;
/// an error where either is none (the batch would not test them).
fn padding_of(batch: &Batch, t: usize) -> Result<serde_json::Value, Error> {
    let padded = batch.mask.chunks(t).filter(|m| m.contains(&0.0)).count();
    let terminal = batch.continues.iter().zip(&batch.mask).filter(|&(&c, &m)| c == 0.0 && m == 1.0).count();
    if padded == 0 || terminal == 0 {
        return Err(Error::Job(format!(
            "learner export: the padded batch holds {padded} padded sequences and {terminal} terminal steps; it needs both (fix: a larger --batch, e.g. 64 or more)"
        )));
    }
    let real = batch.mask.iter().filter(|&&m| m == 1.0).count();
    Ok(json!({ "padded_sequences": padded, "terminal_steps": terminal, "real_steps": real, "steps": batch.mask.len() }))
}

/// The gradients of `losses.total` for every trained parameter, under
/// `prefix.<name>`; a parameter the backward pass does not reach is an error.
fn named_gradients(learner: &Learner, losses: &Losses, prefix: &str, out: &mut HashMap<String, Tensor>) -> Result<(), Error> {
    let grads = losses.total.backward().map_err(nn)?;
    for (name, var) in learner.trained_params() {
        let g = grads.get(var).ok_or_else(|| Error::Job(format!("learner export: no gradient reaches `{name}`")))?;
        out.insert(format!("{prefix}.{name}"), g.to_device(&Device::Cpu).map_err(nn)?);
    }
    Ok(())
}

/// A batch's fields as tensors (the mask included), with `noise` beside them.
fn batch_tensors<const N: usize>(b: &Batch, t: usize, noise: [(&str, Tensor); N]) -> Result<HashMap<String, Tensor>, Error> {
    let (m, steps) = (b.obs.len() / ANT.obs, b.rewards.len());
    debug_assert_eq!(steps % t, 0);
    let flat = |v: &[f32], shape: &[usize]| Tensor::from_slice(v, shape, &Device::Cpu).map_err(nn);
    let mut map = HashMap::from([
        ("obs".to_string(), flat(&b.obs, &[m, ANT.obs])?),
        ("actions".to_string(), flat(&b.actions, &[steps, ANT.actions])?),
        ("rewards".to_string(), flat(&b.rewards, &[steps])?),
        ("continues".to_string(), flat(&b.continues, &[steps])?),
        ("behaviour_log_prob".to_string(), flat(&b.behaviour_log_prob, &[steps])?),
        ("mask".to_string(), flat(&b.mask, &[steps])?),
    ]);
    map.extend(noise.into_iter().map(|(k, v)| (k.to_string(), v)));
    Ok(map)
}

fn loss_values(l: &Losses) -> Result<serde_json::Value, Error> {
    let scalar = |x: &Tensor| -> Result<f64, Error> { Ok(x.flatten_all().and_then(|x| x.to_vec1::<f32>()).map_err(nn)?[0] as f64) };
    Ok(json!({
        "critic": scalar(&l.critic)?, "policy": scalar(&l.policy)?, "bc": scalar(&l.bc)?,
        "proposal_bc": scalar(&l.proposal_bc)?, "eta": scalar(&l.eta_loss)?, "alpha": scalar(&l.alpha_loss)?,
        "total": scalar(&l.total)?, "kl_mean": scalar(&l.kl_mean)?, "kl_cov": scalar(&l.kl_cov)?,
        "temperature": scalar(&l.eta)?, "alpha_mean": scalar(&l.alpha_mean)?, "alpha_cov": scalar(&l.alpha_cov)?,
        "q_mean": l.q_mean, "kl_q_rel": scalar(&l.kl_q_rel)?,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_padded_batch_holds_padding_and_terminal_steps_and_a_whole_one_is_refused() {
        let config = Networks::Small.config(64);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let padded = padded_replay(&config, &mut rng).sample(64, &mut rng).expect("a filled replay");
        let counts = padding_of(&padded, config.sequence).expect("padding and terminal steps");
        assert!(counts["real_steps"].as_u64() < counts["steps"].as_u64(), "{counts}");
        // Padding as the actors' writer makes it: nothing after a sequence's first padded step is real.
        for mask in padded.mask.chunks(config.sequence) {
            assert!(mask.windows(2).all(|w| w[0] >= w[1]), "{mask:?}");
        }
        let whole = synthetic_replay(&config, &mut rng).sample(64, &mut rng).expect("a filled replay");
        assert!(padding_of(&whole, config.sequence).is_err());
    }
}
