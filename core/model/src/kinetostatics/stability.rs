//! Stability of a forward-kinetostatic equilibrium.
//!
//! The motors hold `q`; the plate is free to move along whatever the taut cables allow.
//! The equilibrium is a minimum of the potential `V(x)` (gravity `M g z_c`, and the work of
//! `m_ext` on the wheel angles) under the unilateral constraints `q_i(x) <= q_cmd_i`, with
//! the tensions as Lagrange multipliers: `L(x) = V(x) + t · (q(x) - q_cmd)`. Its gradient in
//! `x = [dp; dtheta; dphi]` is `-(plate rows of W t + w_e; W_c t + J_w^T R^T m_ext)`, which
//! is zero at equilibrium, so its Hessian at fixed `t` is minus the pose derivative of the
//! equilibrium rows we already have analytically. The equilibrium is stable when that
//! Hessian is positive definite on the null space of the taut cables' constraint Jacobian
//! `dq_i/dx` (the motions that keep every taut cable's `q` fixed): second-order sufficient
//! conditions of the constrained minimum.
//!
//! The null-space basis comes from the eigenvectors of `C^T C` with (relatively) zero
//! eigenvalue; the reduced Hessian is embedded in a 9×9 matrix padded with a large diagonal,
//! so everything stays fixed-size.
//!
//! Coordinates are dimensionless (translations in plate sizes `L`, wheel angles in
//! `L / r_d`), the Hessian is reported in joules: `min_eigenvalue` is the second derivative
//! of the potential along the softest allowed unit motion.

use super::system::{solver_system, Layout, Matrix17, State};
use super::Scales;
use crate::geometry::robot::Robot;
use crate::{Vector3, Vector8, N_CABLES};
use nalgebra::{SMatrix, SymmetricEigen};

type Matrix9 = SMatrix<f64, 9, 9>;

/// Whether the plate returns to this equilibrium after a small push.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stability {
    /// The reduced Hessian is positive definite (`min_eigenvalue > 1e-9 M g L`).
    pub stable: bool,
    /// Smallest eigenvalue of the reduced Hessian (J, dimensionless coordinates, see the
    /// module doc); NaN when not computed.
    pub min_eigenvalue: f64,
    /// Dimension of the space of motions the taut cables allow (1 with all cables taut).
    pub free_motions: usize,
}

impl Stability {
    /// Not computed (the solve did not converge, or the option was off).
    pub fn unknown() -> Self {
        Self {
            stable: false,
            min_eigenvalue: f64::NAN,
            free_motions: 0,
        }
    }
}

pub(crate) fn stability(
    robot: &Robot,
    sc: &Scales,
    x: &State,
    q_cmd: &Vector8,
    m_ext: &Vector3,
    lay: &Layout,
) -> Stability {
    let mut j = Matrix17::zeros();
    if solver_system(robot, sc, x, q_cmd, m_ext, lay, &x.phi, Some(&mut j)).is_none() {
        return Stability::unknown();
    }
    // Constraint rows over x = [p/L; theta; phi r_d / L]: taut lengths, pinned wheels.
    let mut ctc = Matrix9::zeros();
    for i in 0..N_CABLES {
        if lay.taut[i] {
            let r = j.fixed_view::<1, 9>(i, 0);
            ctc += r.transpose() * r;
        }
    }
    for k in 0..3 {
        if lay.pinned[k] {
            ctc[(6 + k, 6 + k)] += 1.0;
        }
    }
    if let Some(z) = single_null_vector(&j, lay) {
        // The common case, every cable taut: one free motion, one curvature.
        let h = hessian(&j, lay);
        let min = (z.transpose() * h * z)[(0, 0)];
        return Stability {
            stable: min > 1e-9,
            min_eigenvalue: min * sc.force * sc.len,
            free_motions: 1,
        };
    }
    let eig = SymmetricEigen::new(ctc);
    let scale = eig.eigenvalues.amax().max(1e-12);
    let h = hessian(&j, lay);
    let mut z = Matrix9::zeros();
    let mut m = 0;
    for c in 0..9 {
        if eig.eigenvalues[c] <= 1e-10 * scale {
            z.set_column(m, &eig.eigenvectors.column(c));
            m += 1;
        }
    }
    if m == 0 {
        return Stability {
            stable: true,
            min_eigenvalue: f64::INFINITY,
            free_motions: 0,
        };
    }
    let mut hr = z.transpose() * h * z;
    let pad = 1.0 + 2.0 * h.norm();
    for c in m..9 {
        hr[(c, c)] = pad;
    }
    let ev = SymmetricEigen::new(hr).eigenvalues;
    let min = ev.min();
    Stability {
        stable: min > 1e-9,
        min_eigenvalue: min * sc.force * sc.len,
        free_motions: m,
    }
}

/// Hessian of the Lagrangian in the dimensionless `x`: `-M g L` times the solver Jacobian's
/// equilibrium rows (their row and column scales multiply to `M g L` for every row; we work
/// in units of `M g L`), symmetrised: it is symmetric at equilibrium up to the
/// non-conservative part of a constant `m_ext`.
fn hessian(j: &Matrix17, lay: &Layout) -> Matrix9 {
    let mut h = Matrix9::zeros();
    for a in 0..9 {
        for b in 0..9 {
            h[(a, b)] = -j[(8 + a, b)];
        }
    }
    for k in 0..3 {
        if lay.pinned[k] {
            // Its row is the pin, not a torque; the null space has no phi_k component anyway.
            for b in 0..9 {
                h[(6 + k, b)] = 0.0;
                h[(b, 6 + k)] = 0.0;
            }
        }
    }
    (h + h.transpose()) * 0.5
}

/// With all eight cables taut the constraint Jacobian is 8×9: if it has full rank its null
/// space is one vector, the projection of a unit vector off the range of `C^T` (QR). `None`
/// otherwise (slack cables, rank deficiency): the general eigen-decomposition handles it.
fn single_null_vector(j: &Matrix17, lay: &Layout) -> Option<SMatrix<f64, 9, 1>> {
    if lay.taut.iter().any(|&t| !t) || lay.pinned.iter().any(|&p| p) {
        return None;
    }
    let ct = SMatrix::<f64, 9, 8>::from_fn(|r, c| j[(c, r)]);
    let qr = ct.qr();
    let d = qr.r().diagonal();
    if d.iter().any(|v| v.abs() <= 1e-8 * d.amax()) {
        return None;
    }
    let q = qr.q();
    let p = Matrix9::identity() - q * q.transpose();
    let k = (0..9).max_by(|&a, &b| p.column(a).norm_squared().total_cmp(&p.column(b).norm_squared()))?;
    Some(p.column(k).normalize())
}
