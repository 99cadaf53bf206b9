//! Embodiments: each builds its MuJoCo scene and reads its proprioception.

pub mod ant;

use rand_chacha::ChaCha8Rng;

use crate::obs::ObsLayout;
use crate::sim::{Data, Scene};

/// A simulated robot: its scene, control timing and egocentric proprioception.
pub trait Body: Send + Sync {
    fn name(&self) -> &'static str;
    fn scene(&self) -> &Scene;
    /// Physics steps per control step.
    fn substeps(&self) -> usize;
    /// Seconds per control step.
    fn control_dt(&self) -> f64 {
        self.scene().opt().timestep * self.substeps() as f64
    }
    /// Control range `[low, high]` of each actuator.
    fn ctrl_range(&self) -> &[[f64; 2]];
    fn action_len(&self) -> usize {
        self.ctrl_range().len()
    }
    /// Named groups of the proprioceptive observation.
    fn proprio_layout(&self) -> &ObsLayout;
    /// Writes proprioception; `data`'s kinematics must be current.
    fn observe_proprio(&self, data: &Data, out: &mut [f64]);
    /// Sets an initial state drawn from `rng`, with kinematics computed.
    fn reset(&self, data: &mut Data, rng: &mut ChaCha8Rng);
    /// Row-major rotation of the root frame in the world.
    fn root_rotation(&self, data: &Data) -> [f64; 9];
}
