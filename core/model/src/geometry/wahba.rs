//! The stationary rotations of `tr(R X)` over SO(3) (Wahba's problem): the orientations at
//! which forces fixed in F0, applied at points fixed in the body, exert no moment.
//!
//! With `X = U S Vᵀ` they are `R = V D Uᵀ`, `D` one of four sign patterns with
//! `det D = sign det X` (the first one maximises `tr(R X)`). The equilibrium-family search
//! evaluates them a few hundred times per plate position, and nalgebra's iterative 3×3 SVD
//! was the largest part of its cost, so this computes them in closed form: the eigenvalues
//! of `XᵀX` by the trigonometric solution of its characteristic cubic, its eigenvectors by
//! cross products, and `R = V D S⁻¹ Vᵀ Xᵀ` (which needs no `U`). Where that is
//! ill-conditioned (close eigenvalues, a small singular value) it falls back to the SVD.

use crate::{Matrix3, Vector3};

/// The four stationary rotations, singular values in decreasing order:
/// patterns `[1, 1, d]`, `[1, -1, -d]`, `[-1, 1, -d]`, `[-1, -1, d]` with `d = sign det X`.
pub fn stationary_rotations(x: &Matrix3) -> Option<[Matrix3; 4]> {
    closed_form(x).or_else(|| by_svd(x))
}

fn patterns(d: f64) -> [Vector3; 4] {
    [
        Vector3::new(1.0, 1.0, d),
        Vector3::new(1.0, -1.0, -d),
        Vector3::new(-1.0, 1.0, -d),
        Vector3::new(-1.0, -1.0, d),
    ]
}

fn by_svd(x: &Matrix3) -> Option<[Matrix3; 4]> {
    let svd = x.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let v = vt.transpose();
    let d = (v * u.transpose()).determinant().signum();
    Some(patterns(d).map(|s| v * Matrix3::from_diagonal(&s) * u.transpose()))
}

fn closed_form(x: &Matrix3) -> Option<[Matrix3; 4]> {
    let a = x.transpose() * x;
    let scale = a.trace();
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    let e = eigenvalues(&a)?;
    // Well separated, and none near zero: the cross products and S⁻¹ are accurate.
    let gap = 1e-6 * e[0];
    if e[0] - e[1] < gap || e[1] - e[2] < gap || e[2] < 1e-8 * e[0] {
        return None;
    }
    let v1 = eigenvector(&a, e[0])?;
    let v3 = eigenvector(&a, e[2])?;
    let v2 = v3.cross(&v1);
    let v = Matrix3::from_columns(&[v1, v2, v3]);
    let d = x.determinant().signum();
    let s_inv = Vector3::new(1.0 / e[0].sqrt(), 1.0 / e[1].sqrt(), 1.0 / e[2].sqrt());
    let vt_xt = v.transpose() * x.transpose();
    Some(patterns(d).map(|p| v * Matrix3::from_diagonal(&p.component_mul(&s_inv)) * vt_xt))
}

/// Eigenvalues of a symmetric 3×3 matrix, decreasing.
fn eigenvalues(a: &Matrix3) -> Option<[f64; 3]> {
    let p1 = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
    let q = a.trace() / 3.0;
    let p2 = (a[(0, 0)] - q).powi(2) + (a[(1, 1)] - q).powi(2) + (a[(2, 2)] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p.is_nan() || p <= 0.0 {
        return None;
    }
    let b = (a - Matrix3::identity() * q) / p;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let e1 = q + 2.0 * p * phi.cos();
    let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    Some([e1, 3.0 * q - e1 - e3, e3])
}

/// Unit eigenvector of symmetric `a` for the simple eigenvalue `e`: the longest cross
/// product of two rows of `a - e I`.
fn eigenvector(a: &Matrix3, e: f64) -> Option<Vector3> {
    let m = a - Matrix3::identity() * e;
    let (r0, r1, r2) = (m.row(0).transpose(), m.row(1).transpose(), m.row(2).transpose());
    let c = [r0.cross(&r1), r0.cross(&r2), r1.cross(&r2)];
    let best = c
        .iter()
        .max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))?;
    let n = best.norm();
    (n > 0.0 && n.is_finite()).then(|| best / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn moment_free(x: &Matrix3, r: &Matrix3) -> f64 {
        // Stationary iff R X is symmetric (the derivative of tr(R X) along every ω vanishes).
        let m = r * x;
        (m - m.transpose()).norm() / x.norm()
    }

    proptest! {
        /// The closed form gives the SVD's four rotations, each a rotation and stationary.
        #[test]
        fn closed_form_equals_the_svd(v in proptest::collection::vec(-3.0f64..3.0, 9)) {
            let x = Matrix3::from_row_slice(&v);
            let by = by_svd(&x).unwrap();
            if let Some(cf) = closed_form(&x) {
                for (a, b) in cf.iter().zip(by.iter()) {
                    prop_assert!((a - b).norm() < 1e-6, "{a} vs {b}");
                    prop_assert!((a.transpose() * a - Matrix3::identity()).norm() < 1e-6);
                    prop_assert!((a.determinant() - 1.0).abs() < 1e-6);
                    prop_assert!(moment_free(&x, a) < 1e-6);
                }
                // The first pattern maximises tr(R X).
                prop_assert!(cf.iter().all(|r| (r * x).trace() <= (cf[0] * x).trace() + 1e-9));
            }
        }
    }

    /// Repeated singular values go to the SVD, and still give stationary rotations.
    #[test]
    fn degenerate_inputs_fall_back() {
        for x in [
            Matrix3::identity(),
            Matrix3::from_diagonal(&Vector3::new(2.0, 2.0, 1.0)),
        ] {
            assert!(closed_form(&x).is_none());
            for r in stationary_rotations(&x).unwrap() {
                assert!(moment_free(&x, &r) < 1e-9);
            }
        }
        assert!(stationary_rotations(&Matrix3::zeros())
            .is_none_or(|rs| rs.iter().all(|r| r.iter().all(|v| v.is_finite()))));
    }
}
