//! Reference sets of target poses for go-to-target-pose.
//!
//! The paper's sets (Ant: states of expert go-to-target policies; OP3: CMU
//! mocap retargeted) cannot be had here. Ours are poses each body reaches
//! under its own dynamics: from a reset, drive the joints towards random
//! target angles (`Body::pose_target`, `Body::pose_control`: a PD controller
//! on the Ant's torque motors, the OP3's own position actuators) until the
//! body settles, and keep the state if it is upright and still. `mbrl poses`
//! regenerates them; the shipped files are in `assets/poses/`.

use std::path::{Path, PathBuf};

use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::bodies::Body;
use crate::geometry::{heading, quat_mul, quat_to_mat, yaw_quat};
use crate::sim::{self, Data};
use crate::Error;

/// Seconds a random joint target is held before the pose is read.
pub const SETTLE_SECONDS: f64 = 1.5;
/// A settled pose has every generalised velocity below this (m/s or rad/s).
pub const STILL_SPEED: f64 = 0.25;
/// An upright pose has its root z axis within ~37° of the world z axis.
pub const UPRIGHT_COS: f64 = 0.8;

/// Root height, heading-free root orientation and joint angles of each pose.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseSet {
    /// Per pose: `[root_z, qw, qx, qy, qz, joint angles...]`.
    pub poses: Vec<Vec<f64>>,
}

pub fn default_path(body: &str) -> PathBuf {
    crate::asset_dir().join("poses").join(format!("{body}.csv"))
}

impl PoseSet {
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// Loads a pose file and checks it against the body: column count and joint limits.
    pub fn load(path: &Path, body: &dyn Body) -> Result<Self, Error> {
        let err = |msg: String| Error::Scene(format!("{}: {msg}", path.display()));
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(format!("{e} (regenerate with `make poses`)")))?;
        let joints = body.joint_qpos().len();
        let mut poses = vec![];
        for (i, line) in text.lines().enumerate().skip(1).filter(|(_, l)| !l.trim().is_empty()) {
            let vals: Vec<f64> = line
                .split(',')
                .map(|v| v.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| err(format!("line {}: {e}", i + 1)))?;
            if vals.len() != 5 + joints {
                return Err(err(format!("line {}: {} values, want 5 + {joints} joints", i + 1, vals.len())));
            }
            for (j, (q, [lo, hi])) in vals[5..].iter().zip(body.joint_range()).enumerate() {
                if *q < lo - 1e-6 || *q > hi + 1e-6 {
                    return Err(err(format!("line {}: joint {j} = {q} outside [{lo}, {hi}]", i + 1)));
                }
            }
            poses.push(vals);
        }
        if poses.is_empty() {
            return Err(err("no poses".into()));
        }
        Ok(Self { poses })
    }

    pub fn save(&self, path: &Path, body: &dyn Body) -> Result<(), Error> {
        let mut text = String::from("root_z,qw,qx,qy,qz");
        for j in 0..body.joint_qpos().len() {
            text.push_str(&format!(",joint{j}"));
        }
        text.push('\n');
        for p in &self.poses {
            let row: Vec<String> = p.iter().map(|v| format!("{v:.6}")).collect();
            text.push_str(&row.join(","));
            text.push('\n');
        }
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| Error::Scene(format!("{}: {e}", dir.display())))?;
        }
        std::fs::write(path, text).map_err(|e| Error::Scene(format!("{}: {e}", path.display())))
    }

    /// Writes pose `i` into `qpos`, root at `(x, y)` with heading `yaw`.
    pub fn place(&self, i: usize, body: &dyn Body, x: f64, y: f64, yaw: f64, qpos: &mut [f64]) {
        let p = &self.poses[i];
        qpos[0] = x;
        qpos[1] = y;
        qpos[2] = p[0];
        let q = quat_mul(&yaw_quat(yaw), &p[1..5]);
        let n = (q.iter().map(|v| v * v).sum::<f64>()).sqrt();
        for k in 0..4 {
            qpos[3 + k] = q[k] / n;
        }
        for (&a, v) in body.joint_qpos().iter().zip(&p[5..]) {
            qpos[a] = *v;
        }
    }

    /// Generates `count` settled, upright poses of `body` from `seed`.
    pub fn generate(body: &dyn Body, count: usize, seed: u64) -> Result<Self, Error> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut data = Data::new(body.scene().clone());
        let steps = (SETTLE_SECONDS / body.control_dt()).round() as usize;
        let mut poses = vec![];
        let mut tries = 0;
        while poses.len() < count {
            tries += 1;
            if tries > 50 * count {
                return Err(Error::Scene(format!(
                    "{}: only {} of {count} poses settled upright in {tries} tries",
                    body.name(),
                    poses.len()
                )));
            }
            body.reset(&mut data, &mut rng);
            let target = body.pose_target(&mut rng);
            let mut ctrl = vec![0.0; body.ctrl_range().len()];
            let mut diverged = false;
            for _ in 0..steps {
                body.pose_control(&data, &target, &mut ctrl);
                diverged |= sim::control_step(&mut data, &ctrl, body.substeps()) > 0;
            }
            data.kinematics();
            let upright = quat_to_mat(&data.qpos()[3..7])[8] > UPRIGHT_COS;
            let still = data.qvel().iter().all(|v| v.abs() < STILL_SPEED);
            if diverged || !upright || !still || body.has_fallen(&data) {
                continue;
            }
            let qpos = data.qpos();
            let tilt = quat_mul(&yaw_quat(-heading(&qpos[3..7])), &qpos[3..7]);
            let mut pose = vec![qpos[2], tilt[0], tilt[1], tilt[2], tilt[3]];
            for (&a, [lo, hi]) in body.joint_qpos().iter().zip(body.joint_range()) {
                pose.push(qpos[a].clamp(*lo, *hi));
            }
            poses.push(pose);
        }
        Ok(Self { poses })
    }
}

/// Uniform draw in `[lo, hi)` (or `lo` when the range is empty).
pub fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}
