//! Small rigid-body helpers on MuJoCo's (w, x, y, z) quaternions.

/// Rotation matrix (row-major) of a unit quaternion.
#[inline]
pub fn quat_to_mat(q: [f64; 4]) -> [[f64; 3]; 3] {
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// `R^T v`: a world vector in the body frame.
#[inline]
pub fn world_to_body(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
        r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
        r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
    ]
}

/// Roll, pitch, yaw (x-y-z Euler angles as Extreme Parkour's
/// `euler_from_quaternion`), each in [-pi, pi].
#[inline]
pub fn rpy(q: [f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [roll, pitch, yaw]
}

/// Quaternion of a rotation about z.
#[inline]
pub fn yaw_quat(yaw: f64) -> [f64; 4] {
    [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()]
}

/// Wraps an angle to [-pi, pi].
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let r = (a + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI;
    if r <= -std::f64::consts::PI {
        r + two_pi
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_and_rotation_agree() {
        let q = yaw_quat(0.7);
        let [r, p, y] = rpy(q);
        assert!(r.abs() < 1e-12 && p.abs() < 1e-12 && (y - 0.7).abs() < 1e-12);
        let m = quat_to_mat(q);
        // World +x seen from a body yawed by 0.7 points to -0.7.
        let b = world_to_body(&m, [1.0, 0.0, 0.0]);
        assert!((b[0] - 0.7f64.cos()).abs() < 1e-12 && (b[1] + 0.7f64.sin()).abs() < 1e-12);
        assert!((wrap_pi(3.5) - (3.5 - std::f64::consts::TAU)).abs() < 1e-12);
        assert!((wrap_pi(-0.2) + 0.2).abs() < 1e-12);
    }
}
