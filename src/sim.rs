//! MuJoCo glue: compiling a scene, snapshotting and restoring physics state,
//! stepping with substeps, and counting MuJoCo's numerical warnings.

use std::sync::{Arc, Once};

use mujoco_rs::mujoco_c::{mjtState, mjtWarning};
use mujoco_rs::prelude::*;

/// A compiled MuJoCo model shared by every `MjData` that simulates it.
pub type Scene = Arc<MjModel>;

/// The MuJoCo data type used throughout: owns its `mjData`, shares the model.
pub type Data = MjData<Scene>;

/// The state components saved and restored for planning. `INTEGRATION`
/// includes the solver warm-start, so a restored state steps bit for bit like
/// the original.
pub const STATE_SPEC: u32 = mjtState::mjSTATE_INTEGRATION as u32;

/// Warnings that mean the simulation went numerically wrong (the paper's `*`).
const NUMERICAL_WARNINGS: [mjtWarning; 3] = [
    mjtWarning::mjWARN_BADQACC,
    mjtWarning::mjWARN_BADQPOS,
    mjtWarning::mjWARN_BADQVEL,
];

static QUIET: Once = Once::new();

/// Routes MuJoCo's log through a handler that drops warnings (they are counted
/// per `MjData` instead, see [`numerical_warnings`]) and prints errors.
pub fn quiet_mujoco_log() {
    fn handler(message: &MjLogMessage) {
        if matches!(message.level(), MjtLogLevel::mjLOG_ERROR) {
            eprintln!("MuJoCo error: {}", message.subject());
        }
    }
    // SAFETY: `Once` runs this before any caller goes on to use MuJoCo.
    QUIET.call_once(|| unsafe { set_log_handler(handler) });
}

/// Compiles a scene from MJCF text; `origin` names where the text came from.
pub fn compile(xml: &str, origin: &str) -> Result<Scene, crate::Error> {
    quiet_mujoco_log();
    MjModel::from_xml_string(xml)
        .map(Arc::new)
        .map_err(|e| crate::Error::Scene(format!("{origin}: {e}")))
}

/// Total count of numerical warnings (bad qacc, qpos, qvel) raised so far on `data`.
pub fn numerical_warnings(data: &Data) -> u64 {
    let warnings = &data.ffi().warning;
    NUMERICAL_WARNINGS
        .iter()
        .map(|w| warnings[*w as usize].number.max(0) as u64)
        .sum()
}

/// Number of floats in one saved physics state of `scene`.
pub fn state_len(scene: &Scene) -> usize {
    scene.state_size(STATE_SPEC)
}

/// Writes the physics state of `data` into `out` (length [`state_len`]).
pub fn save_state(data: &Data, out: &mut [f64]) {
    data.read_state_into(STATE_SPEC, out);
}

/// Restores a state saved by [`save_state`].
pub fn restore_state(data: &mut Data, state: &[f64]) {
    data.set_state(state, STATE_SPEC)
        .expect("a state saved from the same scene has the right length");
}

/// Applies `ctrl` and advances `substeps` physics steps (one control step).
/// Returns the number of numerical warnings MuJoCo raised meanwhile.
pub fn control_step(data: &mut Data, ctrl: &[f64], substeps: usize) -> u64 {
    let before = numerical_warnings(data);
    data.ctrl_mut().copy_from_slice(ctrl);
    for _ in 0..substeps {
        data.step();
    }
    numerical_warnings(data) - before
}
