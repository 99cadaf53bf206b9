//! The model learner's step exported for the side-by-side with PyTorch
//! (`make bench-torch`, scripts/bench_torch_model.py): the structured
//! dynamics network's initial weights and scales, the bench's batch, the
//! multi-step loss candle computes from them before and after one Adam
//! step, the weights after it, and candle's model learner steps per second
//! on 1 and 2 threads in the same process. Walking (no FK network).

use std::collections::HashMap;
use std::path::Path;

use candle_core::Tensor;
use serde_json::json;

use super::learner::{model_learner_rate, ModelBench};
use super::with_threads;
use crate::nets::rows_to_tensor;
use crate::Error;

/// Writes `model.safetensors` (the dynamics network under `dynamics`),
/// `model_after.safetensors` (after one step), `batch.safetensors` and
/// `model_step.json` into `dir`.
pub fn export(hidden: &[usize], batch: usize, dir: &Path, seconds: f64) -> Result<(), Error> {
    let nn = |e: candle_core::Error| Error::Job(format!("model learner export: {e}"));
    let mut bench = ModelBench::new(hidden, false, batch)?;
    let net = bench.learner.members().next().expect("one network").clone();
    let layout = net.layout().clone();
    let (p, a, steps) = (layout.proprio_len, layout.action_len, bench.steps);
    // Per step t, the batch's [B, P] states and [B, A] actions, as the learner reads them.
    let column = |rows: &[Vec<f64>], t: usize, len: usize| rows_to_tensor(&rows.iter().flat_map(|r| r[t * len..(t + 1) * len].iter().copied()).collect::<Vec<f64>>(), len);
    let states = (0..steps).map(|t| column(&bench.states, t, p)).collect::<candle_core::Result<Vec<_>>>().map_err(nn)?;
    let actions = (0..steps - 1).map(|t| column(&bench.actions, t, a)).collect::<candle_core::Result<Vec<_>>>().map_err(nn)?;
    let scalar = |x: Tensor| -> Result<f64, Error> { Ok(x.to_scalar::<f32>().map_err(nn)? as f64) };
    let before = scalar(net.training_loss(&states, &actions).map_err(nn)?)?;
    let mut weights = HashMap::new();
    net.save_into("dynamics", &mut weights).map_err(nn)?;
    let step_loss = bench.learner.step(&ModelBench::batch(&bench.states, &bench.actions, steps)).map_err(nn)?.dynamics_loss;
    let after = scalar(net.training_loss(&states, &actions).map_err(nn)?)?;
    let mut updated = HashMap::new();
    net.save_into("dynamics", &mut updated).map_err(nn)?;

    std::fs::create_dir_all(dir).map_err(|e| Error::Results(format!("{}: {e}", dir.display())))?;
    candle_core::safetensors::save(&weights, dir.join("model.safetensors")).map_err(nn)?;
    candle_core::safetensors::save(&updated, dir.join("model_after.safetensors")).map_err(nn)?;
    let batch_tensors: HashMap<String, Tensor> = [("states", Tensor::stack(&states, 0)), ("actions", Tensor::stack(&actions, 0))]
        .into_iter()
        .map(|(k, v)| v.map(|v| (k.to_string(), v)))
        .collect::<candle_core::Result<_>>()
        .map_err(nn)?;
    candle_core::safetensors::save(&batch_tensors, dir.join("batch.safetensors")).map_err(nn)?;

    let mut rates = serde_json::Map::new();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| Error::Job(e.to_string()))?;
        let rate = with_threads(threads, || pool.install(|| model_learner_rate(hidden, false, batch, seconds)))?;
        rates.insert(threads.to_string(), json!(rate));
    }
    let groups: Vec<[usize; 2]> = layout.groups.iter().map(|g| [g.start, g.end]).collect();
    let meta = json!({
        "hidden": hidden,
        "batch": batch,
        "learning_rate": crate::learning::ModelConfig::default().learning_rate,
        "layout": { "groups": groups, "angles": layout.angles, "velocities": layout.velocities, "proprio": p, "actions": a, "dt": layout.dt },
        "loss": before,
        "loss_in_step": step_loss,
        "loss_after_one_step": after,
        "rust_steps_per_s": rates,
    });
    let text = serde_json::to_string_pretty(&meta).map_err(|e| Error::Results(e.to_string()))?;
    std::fs::write(dir.join("model_step.json"), text).map_err(|e| Error::Results(format!("{}: {e}", dir.join("model_step.json").display())))
}
