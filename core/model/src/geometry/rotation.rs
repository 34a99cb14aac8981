//! Orientation conventions of MODEL.md: roll/pitch/yaw with `R = Rz(yaw) Ry(pitch) Rx(roll)`,
//! ZYX Euler angles for the sphere, and the parasitic inclination `theta_e`.

use crate::{Matrix3, Vector3};

/// `R = Rz(yaw) · Ry(pitch) · Rx(roll)`, angles in radians.
pub fn rot_rpy(roll: f64, pitch: f64, yaw: f64) -> Matrix3 {
    rot_z(yaw) * rot_y(pitch) * rot_x(roll)
}

/// Rotation about x by `a` radians.
pub fn rot_x(a: f64) -> Matrix3 {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about y by `a` radians.
pub fn rot_y(a: f64) -> Matrix3 {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about z by `a` radians.
pub fn rot_z(a: f64) -> Matrix3 {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// A rotation taking the z axis onto `axis` (any one: the drawings that use it, cylinders
/// and wheels, are symmetric about their axis).
pub fn z_onto(axis: &Vector3) -> Matrix3 {
    let z = axis.normalize();
    let helper = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x = helper.cross(&z).normalize();
    let y = z.cross(&x);
    Matrix3::from_columns(&[x, y, z])
}

/// ZYX Euler angles `[roll, pitch, yaw]` of `r` (inverse of [`rot_rpy`] for |pitch| < 90 deg).
///
/// Near gimbal lock (|pitch| = 90 deg) roll and yaw are not separable; we put all of it
/// into yaw with roll 0, a common and documented choice.
pub fn rpy_of(r: &Matrix3) -> Vector3 {
    let sp = (-r[(2, 0)]).clamp(-1.0, 1.0);
    let pitch = sp.asin();
    let cp = (r[(2, 1)].powi(2) + r[(2, 2)].powi(2)).sqrt();
    if cp < 1e-12 {
        let yaw = (-r[(0, 1)]).atan2(r[(1, 1)]);
        return Vector3::new(0.0, pitch, yaw);
    }
    let roll = r[(2, 1)].atan2(r[(2, 2)]);
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    Vector3::new(roll, pitch, yaw)
}

/// Parasitic inclination `theta_e = arccos((tr R - 1) / 2)` in `[0, pi]`.
///
/// The argument is clamped: rounding can push it a hair outside [-1, 1] near the identity.
pub fn theta_e(r: &Matrix3) -> f64 {
    ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos()
}

/// Skew-symmetric matrix of `v`, so that `skew(v) * x = v × x`.
pub fn skew(v: &Vector3) -> Matrix3 {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Rotation matrix of the rotation vector `w` (axis times angle), by Rodrigues' formula.
pub fn exp_so3(w: &Vector3) -> Matrix3 {
    let th = w.norm();
    let k = skew(w);
    if th < 1e-9 {
        // Second-order series keeps finite differences accurate near zero.
        return Matrix3::identity() + k + k * k * 0.5;
    }
    Matrix3::identity() + k * (th.sin() / th) + k * k * ((1.0 - th.cos()) / (th * th))
}

/// Re-orthonormalise a nearly orthonormal matrix (polar projection via SVD).
pub fn orthonormalize(r: &Matrix3) -> Matrix3 {
    let svd = r.svd(true, true);
    let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v_t"));
    let mut m = u * vt;
    if m.determinant() < 0.0 {
        let mut u2 = u;
        u2.column_mut(2).neg_mut();
        m = u2 * vt;
    }
    m
}

/// Rotation vector of a rotation matrix (inverse of `exp_so3`), for the plate's rate.
pub fn log_so3(r: &Matrix3) -> Vector3 {
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let c = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let s = v.norm();
    let th = s.atan2(c);
    if th < 1e-6 {
        // sin θ ≈ θ: the skew part is the rotation vector to O(θ³).
        return v * (1.0 + th * th / 6.0);
    }
    if th < std::f64::consts::PI - 1e-6 {
        return v * (th / s);
    }
    // Near π: the axis from the symmetric part, R + I = 2 k kᵀ (up to O(π − θ)).
    let b = (r + Matrix3::identity()) * 0.5;
    let col = (0..3)
        .max_by(|&a, &c| b[(a, a)].total_cmp(&b[(c, c)]))
        .unwrap_or(0);
    let mut k: Vector3 = b.column(col).into_owned();
    k /= k.norm().max(f64::MIN_POSITIVE);
    if k.dot(&v) < 0.0 {
        k = -k;
    }
    k * th
}

/// Re-orthonormalises a rotation drifted by rounding (Gram–Schmidt on the columns: cheap,
/// and exact enough for a matrix a few ulps from orthonormal).
pub fn gram_schmidt(r: &Matrix3) -> Matrix3 {
    let c0 = r.column(0).normalize();
    let c1 = (r.column(1) - c0 * c0.dot(&r.column(1))).normalize();
    let c2 = c0.cross(&c1);
    Matrix3::from_columns(&[c0, c1, c2])
}

/// `[w, x, y, z]` of a rotation matrix (Shepperd's method).
pub fn quaternion_of(r: &Matrix3) -> [f64; 4] {
    let t = r.trace();
    let q = if t > 0.0 {
        let s = (t + 1.0).sqrt() * 2.0;
        [
            0.25 * s,
            (r[(2, 1)] - r[(1, 2)]) / s,
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(1, 0)] - r[(0, 1)]) / s,
        ]
    } else if r[(0, 0)] > r[(1, 1)] && r[(0, 0)] > r[(2, 2)] {
        let s = (1.0 + r[(0, 0)] - r[(1, 1)] - r[(2, 2)]).sqrt() * 2.0;
        [
            (r[(2, 1)] - r[(1, 2)]) / s,
            0.25 * s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
        ]
    } else if r[(1, 1)] > r[(2, 2)] {
        let s = (1.0 + r[(1, 1)] - r[(0, 0)] - r[(2, 2)]).sqrt() * 2.0;
        [
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            0.25 * s,
            (r[(1, 2)] + r[(2, 1)]) / s,
        ]
    } else {
        let s = (1.0 + r[(2, 2)] - r[(0, 0)] - r[(1, 1)]).sqrt() * 2.0;
        [
            (r[(1, 0)] - r[(0, 1)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
            (r[(1, 2)] + r[(2, 1)]) / s,
            0.25 * s,
        ]
    };
    if q[0] < 0.0 {
        [-q[0], -q[1], -q[2], -q[3]]
    } else {
        q
    }
}

/// The rotation matrix of a quaternion `[w, x, y, z]`, normalised first (so a slightly
/// off-unit sample still gives a rotation); a zero or non-finite one gives the identity,
/// so a display or a check never turns a bad sample into NaNs.
pub fn matrix_of(q: &[f64; 4]) -> Matrix3 {
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    let [w, x, y, z] = if n > 0.0 && n.is_finite() {
        q.map(|c| c / n)
    } else {
        [1.0, 0.0, 0.0, 0.0]
    };
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn rpy_round_trip(r in -3.1f64..3.1, p in -1.5f64..1.5, y in -3.1f64..3.1) {
            let m = rot_rpy(r, p, y);
            let e = rpy_of(&m);
            prop_assert!((rot_rpy(e.x, e.y, e.z) - m).norm() < 1e-9);
            prop_assert!((m.transpose() * m - Matrix3::identity()).norm() < 1e-12);
            prop_assert!((m.determinant() - 1.0).abs() < 1e-12);
        }

        #[test]
        fn theta_e_is_rotation_angle(x in -1.0f64..1.0, y in -1.0f64..1.0, z in -1.0f64..1.0, a in 0.0f64..3.1) {
            let axis = Vector3::new(x, y, z);
            prop_assume!(axis.norm() > 1e-3);
            let w = axis.normalize() * a;
            prop_assert!((theta_e(&exp_so3(&w)) - a).abs() < 1e-7);
        }
    }

    #[test]
    fn rpy_order_is_z_y_x() {
        // A pure yaw then pure pitch must compose as Rz * Ry.
        let m = rot_rpy(0.0, 0.3, 0.5);
        assert!((m - rot_z(0.5) * rot_y(0.3)).norm() < 1e-15);
        let e = rot_rpy(0.2, 0.0, 0.0) * Vector3::y();
        assert!((e - Vector3::new(0.0, 0.2f64.cos(), 0.2f64.sin())).norm() < 1e-15);
    }
}
