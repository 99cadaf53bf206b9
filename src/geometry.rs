//! Small rotation helpers: quaternions are (w, x, y, z), matrices row-major.

pub type Quat = [f64; 4];
pub type Vec3 = [f64; 3];

/// Rotation matrix (row-major) of a unit quaternion.
pub fn quat_to_mat(q: &[f64]) -> [f64; 9] {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    [
        1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
        2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
        2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y),
    ]
}

/// `R^T v` for a row-major rotation `R`: a world vector in the body frame.
pub fn to_body_frame(r: &[f64; 9], v: &[f64]) -> Vec3 {
    [
        r[0] * v[0] + r[3] * v[1] + r[6] * v[2],
        r[1] * v[0] + r[4] * v[1] + r[7] * v[2],
        r[2] * v[0] + r[5] * v[1] + r[8] * v[2],
    ]
}

/// `R v`.
pub fn rotate(r: &[f64; 9], v: &[f64]) -> Vec3 {
    [
        r[0] * v[0] + r[1] * v[1] + r[2] * v[2],
        r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
        r[6] * v[0] + r[7] * v[1] + r[8] * v[2],
    ]
}

pub fn quat_mul(a: &[f64], b: &[f64]) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

pub fn quat_conj(q: &[f64]) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

/// Rotation by `yaw` radians about the world z axis.
pub fn yaw_quat(yaw: f64) -> Quat {
    [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()]
}

/// `angle` wrapped into [−π, π).
pub fn wrap_angle(angle: f64) -> f64 {
    (angle + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

/// Heading of a frame: the angle of its x axis projected on the ground plane.
pub fn heading(q: &[f64]) -> f64 {
    let r = quat_to_mat(q);
    r[3].atan2(r[0])
}

/// Rotation angle (radians, in [0, π]) of `a⁻¹ b`: the quaternion difference `a ⊖ b`.
pub fn quat_angle(a: &[f64], b: &[f64]) -> f64 {
    let d = quat_mul(&quat_conj(a), b);
    2.0 * d[0].abs().min(1.0).acos()
}

/// Squared distance between quaternions, taking the closer of `b` and `-b`
/// (both are the same rotation).
pub fn quat_dist_sq(a: &[f64], b: &[f64]) -> f64 {
    let plus: f64 = (0..4).map(|i| (a[i] - b[i]).powi(2)).sum();
    let minus: f64 = (0..4).map(|i| (a[i] + b[i]).powi(2)).sum();
    plus.min(minus)
}

pub fn dist_sq(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum()
}

pub fn sub(a: &[f64], b: &[f64]) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The unit quaternion of rotation vector `w` (axis times angle in radians).
pub fn rotvec_quat(w: &[f64]) -> Quat {
    let angle = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    if angle < 1e-12 {
        // First order: the rotation is the identity to within 1e-24.
        return [1.0, 0.5 * w[0], 0.5 * w[1], 0.5 * w[2]];
    }
    let s = (angle / 2.0).sin() / angle;
    [(angle / 2.0).cos(), s * w[0], s * w[1], s * w[2]]
}
