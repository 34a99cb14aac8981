//! Unit tests of the family search's pieces.

use super::site::Site;
use super::*;
use crate::equilibrium::scan::reduced;

/// The residual is `Robot::eval`'s, and its Jacobian is its derivative.
#[test]
fn residual_matches_the_model_and_its_jacobian_the_finite_differences() {
    let robot = Robot::default_robot();
    let p = Vector3::new(1.7, 1.4, 1.9);
    let site = Site::new(&robot, &p);
    let th = Vector3::new(0.2, -0.3, 0.5);
    let r = exp_so3(&th);
    let tau = Vector5::new(30.0, 60.0, 12.0, 90.0, 45.0);
    let (res, j) = site.residual(&r, &tau).unwrap();
    let (m, w) = reduced(&robot, &p, &th).unwrap();
    assert!((res - (m * tau + w)).norm() < 1e-9);
    let h = 1e-6;
    for a in 0..3 {
        let mut d = Vector3::zeros();
        d[a] = h;
        let (rp, _) = site.residual(&(exp_so3(&d) * r), &tau).unwrap();
        let (rm, _) = site.residual(&(exp_so3(&-d) * r), &tau).unwrap();
        let fd = (rp - rm) / (2.0 * h);
        assert!((fd - j.column(a)).norm() < 1e-5 * (1.0 + fd.norm()), "column {a}");
    }
    for g in 0..5 {
        assert!((m.column(g) - j.column(3 + g)).norm() < 1e-12);
    }
}

/// Projected points balance exactly, and the stationary orientations of the frozen
/// moment balance are stationary: `Σ (R x) × f = 0`.
#[test]
fn wahba_orientations_balance_the_frozen_moments_and_projection_balances_all() {
    let robot = Robot::default_robot();
    let p = Vector3::new(2.0, 1.75, 1.5);
    let site = Site::new(&robot, &p);
    let u = site.directions(None).unwrap();
    let samples = site.samples(&u);
    assert!(!samples.is_empty());
    let mut projected = 0;
    for (tau, fixed) in samples.iter().take(4) {
        for r in site.wahba(&u, tau).unwrap() {
            let mut m = (r * robot.center_of_mass).cross(&site.weight);
            for g in 0..5 {
                for i in site.cables(g) {
                    m += (r * robot.b[i]).cross(&(u[i] * tau[g]));
                }
            }
            assert!(m.norm() < 1e-9, "moment {m}");
            assert!((r.determinant() - 1.0).abs() < 1e-9);
            if let Some((rp, tp)) = site.project(r, *tau, *fixed) {
                let (res, _) = site.residual(&rp, &tp).unwrap();
                assert!(res.norm() <= site.tol);
                projected += 1;
            }
        }
    }
    assert!(projected > 0);
}
