//! Elastic relaxation: the robust start of forward kinetostatics.
//!
//! Newton on the 17 equations needs a start near a solution with the right slack set. Far
//! from one (a cold start, a large jump of `q`, an arrangement that balances only with
//! slack cables) it can wander. The plate itself does something simpler: it falls to a
//! minimum of its potential. We imitate it with stiff unilateral cables,
//!
//! `e(y) = z_c / L + (kappa / 2) sum_i max(0, r_i)^2`, `r_i = (q_i(x) - q_cmd_i) / L`,
//!
//! whose minima are stable equilibria (as long as the taut cables hold the plate up), and
//! whose cables with `r_i <= 0` are exactly the slack ones; the tensions are
//! `t_i = kappa M g max(0, r_i)`. Its gradient is minus the solver-form equilibrium rows at
//! those tensions and its Hessian the cable term `kappa sum grad r grad r^T` plus the
//! geometric stiffness we already have analytically (`stability.rs`). Damped Newton, with
//! the stiffness raised in steps so each stage starts close to its minimum; Newton on the
//! exact equations then polishes.
//!
//! The stiffness goes up to `1e10` (tension in weights per plate size of stretch) because
//! near configurations where `W` loses rank a stretch error maps to large tension errors,
//! and Newton's basin there is narrow: at `1e6` the relaxed tensions can still be newtons
//! off. When even that stiffness leaves a cable stretched by a visible amount, no rigid
//! pose meets the commanded lengths (`ForwardStatus::Overstretched`). The sphere moment is
//! left out here (it has no potential once the plate turns) and comes back in the polishing.

use super::system::{col_scales, retract, solver_system, Layout, Matrix17, State, Vector17};
use super::Scales;
use crate::geometry::robot::Robot;
use crate::{Vector3, Vector8, N_CABLES};
use nalgebra::{Cholesky, SMatrix, SVector};

type Matrix9 = SMatrix<f64, 9, 9>;
type Vector9 = SVector<f64, 9>;

/// Stiffness stages (dimensionless: tension in weights per plate size of stretch).
const STAGES: [f64; 5] = [1e2, 1e4, 1e6, 1e8, 1e10];

struct Local {
    e: f64,
    grad: Vector9,
    hess: Matrix9,
}

fn local(robot: &Robot, sc: &Scales, x: &mut State, q_cmd: &Vector8, kappa: f64) -> Option<Local> {
    let c = robot.cables(&x.pose).ok()?;
    let q = robot.motor_coordinates_from_lengths(&c.lengths, &x.phi);
    let mut e = (x.pose.p + x.pose.r * robot.center_of_mass).z / sc.len;
    let mut r = Vector8::zeros();
    for i in 0..N_CABLES {
        r[i] = (q[i] - q_cmd[i]) / sc.len;
        let s = r[i].max(0.0);
        x.t[i] = kappa * s * sc.force;
        e += 0.5 * kappa * s * s;
    }
    let mut j = Matrix17::zeros();
    let lay = Layout::all_taut();
    let f = solver_system(robot, sc, x, q_cmd, &Vector3::zeros(), &lay, &x.phi, Some(&mut j))?;
    let grad = Vector9::from_fn(|k, _| -f[8 + k]);
    let mut hess = Matrix9::from_fn(|a, b| -j[(8 + a, b)]);
    hess = (hess + hess.transpose()) * 0.5;
    for i in 0..N_CABLES {
        if r[i] > 0.0 {
            let row = j.fixed_view::<1, 9>(i, 0);
            hess += row.transpose() * row * kappa;
        }
    }
    Some(Local { e, grad, hess })
}

/// Relaxes `x` to a minimum of the elastic potential; returns the slack set it implies.
pub(crate) fn relax(
    robot: &Robot,
    sc: &Scales,
    x: &mut State,
    q_cmd: &Vector8,
    iterations: &mut usize,
) -> Option<[bool; N_CABLES]> {
    let cs = col_scales(sc);
    for &kappa in &STAGES {
        let mut cur = local(robot, sc, x, q_cmd, kappa)?;
        let mut mu = 1e-3;
        for _ in 0..100 {
            *iterations += 1;
            if cur.grad.amax() <= 1e-13 * kappa {
                break;
            }
            let dmax = cur.hess.diagonal().amax().max(1e-12);
            let mut accepted = false;
            while mu < 1e12 {
                let mut a = cur.hess;
                for k in 0..9 {
                    a[(k, k)] += mu * (a[(k, k)].abs() + 1e-6 * dmax);
                }
                if let Some(ch) = Cholesky::new(a) {
                    let dy = ch.solve(&(-cur.grad));
                    let mut y = Vector17::zeros();
                    y.fixed_rows_mut::<9>(0).copy_from(&dy);
                    let mut xn = retract(x, &y, &cs);
                    if let Some(n) = local(robot, sc, &mut xn, q_cmd, kappa) {
                        if n.e < cur.e || (n.e <= cur.e + 1e-15 && dy.amax() < 1e-12) {
                            *x = xn;
                            cur = n;
                            mu = (mu * 0.25).max(1e-12);
                            accepted = dy.amax() > 1e-14;
                            break;
                        }
                    }
                }
                mu *= 4.0;
            }
            if !accepted {
                break;
            }
        }
    }
    let c = robot.cables(&x.pose).ok()?;
    let q = robot.motor_coordinates_from_lengths(&c.lengths, &x.phi);
    Some(std::array::from_fn(|i| q[i] <= q_cmd[i]))
}
