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

/// Count of numerical warnings (bad qacc, qpos, qvel) on `data` since
/// they were last cleared (each control step clears them).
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

/// Zeroes the counts [`numerical_warnings`] reads. A count is not a
/// running total to take differences of: when MuJoCo resets diverged data
/// it clears every count and sets its own warning's to 1, so a difference
/// would depend on what the same `MjData` stepped before (and underflow).
fn clear_numerical_warnings(data: &mut Data) {
    // SAFETY: plain counters in the data this function borrows mutably.
    let warnings = unsafe { &mut data.ffi_mut().warning };
    for w in NUMERICAL_WARNINGS {
        warnings[w as usize].number = 0;
    }
}

/// Applies `ctrl` and advances `substeps` physics steps (one control step).
/// Returns the number of numerical warnings MuJoCo raised meanwhile.
pub fn control_step(data: &mut Data, ctrl: &[f64], substeps: usize) -> u64 {
    advance(data, ctrl, substeps, false)
}

/// `substeps` physics steps under `ctrl`, the first finishing a half step
/// [`stage_step`] computed when `first_half_done`; returns the warnings raised.
fn advance(data: &mut Data, ctrl: &[f64], substeps: usize, first_half_done: bool) -> u64 {
    clear_numerical_warnings(data);
    data.ctrl_mut().copy_from_slice(ctrl);
    if first_half_done {
        data.step2();
    } else {
        data.step();
    }
    for _ in 1..substeps {
        data.step();
    }
    numerical_warnings(data)
}

/// Whether `scene`'s integrator lets [`control_step_staged`] split its
/// first step (Euler and the implicit ones do; RK4 does not, its `mj_step`
/// is no `mj_step1` + `mj_step2`).
pub fn can_stage(scene: &Scene) -> bool {
    scene.opt().integrator != mujoco_rs::mujoco_c::mjtIntegrator::mjINT_RK4 as i32
}

/// Whether `mj_step1`'s checks would find the position or velocity bad
/// (`mju_isBad`: NaN or beyond `mjMAXVAL`) and reset the data: a state to
/// observe as it is, not stage.
pub fn state_is_bad(data: &Data) -> bool {
    let bad = |x: &f64| x.is_nan() || x.abs() > mujoco_rs::mujoco_c::mjMAXVAL;
    data.qpos().iter().any(bad) || data.qvel().iter().any(bad)
}

/// The first half of `mj_step` (`mj_step1`: its position and velocity
/// stages, kinematics among them) at `data`'s current state. What observing
/// the state needs, and what [`control_step_staged`] then does not redo.
pub fn stage_step(data: &mut Data) {
    data.step1();
}

/// [`control_step`] from a state whose first half step [`stage_step`] has
/// already computed: the first physics step finishes it (`mj_step2`), the
/// rest are whole `mj_step`s. `mj_step` is `mj_step1` then `mj_step2` (for
/// the Euler and implicit integrators every scene here uses), and nothing in
/// `mj_step1` reads the controls, so this steps bit for bit as
/// [`control_step`] does.
pub fn control_step_staged(data: &mut Data, ctrl: &[f64], substeps: usize) -> u64 {
    // `mj_step1` raised nothing: it ran only on a state that is not bad.
    advance(data, ctrl, substeps, true)
}
