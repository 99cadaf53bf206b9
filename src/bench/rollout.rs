//! The side-by-side with MuJoCo's own `rollout` (Python bindings,
//! multithreaded): the tool a researcher would pick to roll out many
//! particles. The bench writes the compiled scene (MJB), the planner's
//! root state and S Gaussian control sequences of H control steps (each
//! control held for the body's substeps); `scripts/bench_rollout.py`,
//! run by the interpreter `make bench` sets up, rolls them out and prints
//! its physics steps per second.

use std::path::{Path, PathBuf};
use std::process::Command;

use mujoco_rs::mujoco_c::mjtState;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::bodies::Body;
use crate::proposals::{Gaussian, Proposal};
use crate::sim::Data;
use crate::Error;

/// Where the comparison runs: the interpreter (with `mujoco` installed) and the script.
#[derive(Clone, Debug)]
pub struct RolloutBench {
    pub python: PathBuf,
    pub script: PathBuf,
    pub dir: PathBuf,
}

fn write_f64(path: &Path, values: &[f64]) -> Result<(), Error> {
    let bytes: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(path, bytes).map_err(|e| Error::Results(format!("{}: {e}", path.display())))
}

impl RolloutBench {
    /// `mujoco.rollout`'s physics steps per second for `body`, S sequences
    /// of H control steps, on `threads` threads: one measurement of
    /// `seconds` after a warm-up (the bench's rounds repeat it).
    pub fn rate(&self, body: &dyn Body, samples: usize, horizon: usize, threads: usize, seconds: f64) -> Result<f64, Error> {
        std::fs::create_dir_all(&self.dir).map_err(|e| Error::Results(format!("{}: {e}", self.dir.display())))?;
        let (mjb, state, control) = (self.dir.join(format!("{}.mjb", body.name())), self.dir.join("state.f64"), self.dir.join("control.f64"));
        body.scene().save_to_file(&mjb).map_err(|e| Error::Scene(format!("{}: {e:?}", mjb.display())))?;
        let mut data = Data::new(body.scene().clone());
        body.reset(&mut data, &mut ChaCha8Rng::seed_from_u64(0));
        let spec = mjtState::mjSTATE_FULLPHYSICS as u32;
        let mut root = vec![0.0; body.scene().state_size(spec)];
        data.read_state_into(spec, &mut root);
        write_f64(&state, &root)?;
        // The bench's planner controls: Gaussian (σ = 1, clipped) normalised actions.
        let (proposal, mut rng) = (Gaussian::new(1.0, &body.action_range()), ChaCha8Rng::seed_from_u64(1));
        let (mut action, mut ctrl) = (vec![0.0; body.action_len()], vec![0.0; body.action_len()]);
        let mut controls = Vec::with_capacity(samples * horizon * body.substeps() * ctrl.len());
        for _ in 0..samples * horizon {
            proposal.sample(&[], &mut rng, &mut action);
            body.action_to_ctrl(&action, &mut ctrl);
            for _ in 0..body.substeps() {
                controls.extend_from_slice(&ctrl);
            }
        }
        write_f64(&control, &controls)?;
        let nstep = horizon * body.substeps();
        let out = Command::new(&self.python)
            .arg(&self.script)
            .args([&mjb, &state, &control].map(|p| p.as_os_str().to_owned()))
            .args([samples.to_string(), nstep.to_string(), threads.to_string(), seconds.to_string(), "1".into()])
            .output()
            .map_err(|e| Error::Job(format!("{}: {e} (make bench creates it)", self.python.display())))?;
        if !out.status.success() {
            return Err(Error::Job(format!("{}: {}", self.script.display(), String::from_utf8_lossy(&out.stderr).trim())));
        }
        let text = String::from_utf8_lossy(&out.stdout);
        text.trim().parse().map_err(|_| Error::Job(format!("{}: printed `{}`, not a rate", self.script.display(), text.trim())))
    }
}
