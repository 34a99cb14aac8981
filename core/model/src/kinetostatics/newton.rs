//! Newton's method with a Levenberg–Marquardt fallback on the 17 solver-form equations of
//! one slack layout: the inner solver of forward kinetostatics (`forward.rs` runs the slack
//! active set around it).

use super::forward::ForwardStatus;
use super::system::{col_scales, retract, solver_system, Layout, Matrix17, State, Vector17};
use super::Scales;
use crate::geometry::robot::Robot;
use crate::{Vector3, Vector8, N_CABLES};
use nalgebra::{Cholesky, SMatrix, SVector};

/// Newton stops once every dimensionless residual is below this (≈ 2e-14 m on a 0.2 m plate).
pub(super) const TOL_STOP: f64 = 1e-13;
/// A solve counts as converged below this dimensionless residual.
pub(super) const TOL_CONVERGED: f64 = 1e-10;

pub(super) struct NewtonOut {
    pub iterations: usize,
    pub status: ForwardStatus,
}

/// Newton with Levenberg–Marquardt fallback on the solver-form system for one layout.
///
/// Chord steps: once the steps are small the Jacobian hardly changes, so the last LU
/// factorisation is reused and trial points are evaluated without the Jacobian (a quarter
/// of the cost); the Jacobian is refactored after a large step, or when a chord step does
/// not contract. Warm-started, a tick costs two factorisations instead of four.
#[allow(clippy::too_many_arguments)]
pub(super) fn newton(
    robot: &Robot,
    sc: &Scales,
    x: &mut State,
    q_cmd: &Vector8,
    m_ext: &Vector3,
    lay: &Layout,
    phi_ref: &Vector3,
    max_iterations: usize,
) -> NewtonOut {
    /// Steps (dimensionless max norm) below which the next step reuses the factorisation.
    const CHORD: f64 = 1e-5;
    let cs = col_scales(sc);
    let mut j = Matrix17::zeros();
    let Some(mut f) = solver_system(robot, sc, x, q_cmd, m_ext, lay, phi_ref, Some(&mut j)) else {
        return NewtonOut {
            iterations: 0,
            status: ForwardStatus::Stalled,
        };
    };
    let mut lu = j.lu();
    // `j` and `lu` belong to the current `x` (else they are from an earlier iterate).
    let mut fresh = true;
    let mut merit = f.norm_squared();
    // 0: try the (chord) Newton step; > 0: Marquardt damping.
    let mut mu = 0.0_f64;
    for it in 0..max_iterations {
        if f.amax() <= TOL_STOP {
            return done(it);
        }
        let mut accepted = None;
        for _ in 0..24 {
            if mu > 0.0 && !fresh {
                solver_system(robot, sc, x, q_cmd, m_ext, lay, phi_ref, Some(&mut j));
                lu = j.lu();
                fresh = true;
            }
            let step = if mu == 0.0 {
                lu.solve(&(-f))
            } else {
                lm_step(&j, &f, mu)
            };
            if let Some(y) = step.filter(|y| y.iter().all(|v| v.is_finite())) {
                // The step as computed, then (if rejected) with the tensions refitted.
                for refit in [false, true] {
                    let mut xn = retract(x, &y, &cs);
                    if refit {
                        refit_tensions(robot, sc, &mut xn, m_ext, lay);
                    }
                    let Some(fn_) = solver_system(robot, sc, &xn, q_cmd, m_ext, lay, phi_ref, None) else {
                        continue;
                    };
                    let mn = fn_.norm_squared();
                    if mn < merit * (1.0 - 1e-4) || (mn <= merit && y.amax() < 1e-10) {
                        *x = xn;
                        // A chord step must contract well, or the Jacobian is renewed.
                        let contracted = mn < 1e-2 * merit;
                        f = fn_;
                        merit = mn;
                        accepted = Some((y.amax(), contracted));
                        break;
                    }
                }
                if accepted.is_some() {
                    mu = if mu < 1e-6 { 0.0 } else { mu * 0.1 };
                    break;
                }
            }
            if mu == 0.0 && !fresh {
                // A stale factorisation failed: renew it before damping.
                solver_system(robot, sc, x, q_cmd, m_ext, lay, phi_ref, Some(&mut j));
                lu = j.lu();
                fresh = true;
                continue;
            }
            mu = if mu == 0.0 { 1e-5 } else { mu * 8.0 };
            if mu > 1e12 {
                break;
            }
        }
        match accepted {
            Some((size, contracted)) => {
                fresh = false;
                if (size > CHORD || !contracted) && f.amax() > TOL_STOP {
                    solver_system(robot, sc, x, q_cmd, m_ext, lay, phi_ref, Some(&mut j));
                    lu = j.lu();
                    fresh = true;
                }
            }
            None => {
                // Rounding floor: nothing reduces a residual that is already a solution.
                if f.amax() <= TOL_CONVERGED {
                    return done(it + 1);
                }
                return NewtonOut {
                    iterations: it + 1,
                    status: ForwardStatus::Stalled,
                };
            }
        }
    }
    if f.amax() <= TOL_CONVERGED {
        return done(max_iterations);
    }
    NewtonOut {
        iterations: max_iterations,
        status: ForwardStatus::MaxIterations,
    }
}

fn done(iterations: usize) -> NewtonOut {
    NewtonOut {
        iterations,
        status: ForwardStatus::Converged,
    }
}

/// Variable projection: the tensions that best balance the plate at the pose of `x`
/// (least squares on the solver-form equilibrium rows, slack cables held at zero).
///
/// The equilibrium is bilinear in pose and tension, and near configurations where `W` is
/// nearly rank-deficient (where least-tilt solutions live, at high pretension) a small pose
/// error maps to newtons of tension: Newton's tension update then carries a large
/// pose×tension cross term and the full step is rejected. Refitting the tensions exactly
/// at each trial pose removes that term; it never raises the residual (the length rows do
/// not depend on `t`) and keeps Newton's quadratic convergence.
fn refit_tensions(robot: &Robot, sc: &Scales, x: &mut State, m_ext: &Vector3, lay: &Layout) {
    let Ok(c) = robot.cables(&x.pose) else { return };
    let rs = [sc.force, sc.force * sc.len, sc.force * sc.drum];
    let mut a = SMatrix::<f64, 9, 8>::zeros();
    for i in 0..N_CABLES {
        if !lay.taut[i] {
            continue;
        }
        let u = c.units[i];
        let m = c.anchors_f0[i].cross(&u);
        for k in 0..3 {
            a[(k, i)] = u[k] * sc.force / rs[0];
            a[(3 + k, i)] = m[k] * sc.force / rs[1];
            a[(6 + k, i)] = robot.w_c[(k, i)] * sc.force / rs[2];
        }
    }
    let mut b = SVector::<f64, 9>::zeros();
    let f = robot.gravity_vector() * robot.mass;
    let rc = x.pose.r * robot.center_of_mass;
    let wrist = robot.wrist.j_w.transpose() * (x.pose.r.transpose() * m_ext);
    for k in 0..3 {
        b[k] = -f[k] / rs[0];
        b[3 + k] = -rc.cross(&f)[k] / rs[1];
        b[6 + k] = -wrist[k] / rs[2];
    }
    // Pinned loops replace their torque row in the solver: leave it out here too.
    for k in 0..3 {
        if lay.pinned[k] {
            a.row_mut(6 + k).fill(0.0);
            b[6 + k] = 0.0;
        }
    }
    let mut ata = a.transpose() * a;
    for i in 0..N_CABLES {
        if !lay.taut[i] {
            ata[(i, i)] = 1.0;
        }
    }
    if let Some(ch) = Cholesky::new(ata) {
        let s = ch.solve(&(a.transpose() * b));
        if s.iter().all(|v| v.is_finite()) {
            for i in 0..N_CABLES {
                x.t[i] = if lay.taut[i] { s[i] * sc.force } else { 0.0 };
            }
        }
    }
}

/// Marquardt step `(J^T J + mu diag(J^T J)) y = -J^T f`.
fn lm_step(j: &Matrix17, f: &Vector17, mu: f64) -> Option<Vector17> {
    let jt = j.transpose();
    let mut a = jt * j;
    let dmax = a.diagonal().max();
    for k in 0..17 {
        a[(k, k)] += mu * a[(k, k)].max(1e-9 * dmax) + 1e-14 * dmax;
    }
    Cholesky::new(a).map(|c| c.solve(&(-(jt * f))))
}
