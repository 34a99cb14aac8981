//! Tests of forward kinetostatics: the equations, the Jacobian, slack cables, stability.
//! Shared fixtures for the other test files live here too.

use super::system::{col_scales, Layout, State};
use super::*;
use crate::geometry::kinematics::Pose;
use crate::geometry::rotation::exp_so3;
use crate::{Vector3, Vector8, N_CABLES};
use nalgebra::{SMatrix, SymmetricEigen};

/// The reference robot of these tests: `configs/lifting-loops.toml`, the default geometry with
/// an arrangement whose loops lift (stable equilibria, moderate tilt). A config of its own
/// so the tests do not move when someone writes a new arrangement into creator.toml.
pub(super) const FIXTURE: &str = include_str!("../../../../configs/lifting-loops.toml");

pub(super) fn fixture() -> Robot {
    Robot::from_toml_str(FIXTURE, "fixture").unwrap()
}

pub(super) fn point(robot: &Robot, f: [f64; 3]) -> Vector3 {
    robot.workspace_min + (robot.workspace_max - robot.workspace_min).component_mul(&Vector3::from(f))
}

/// The equilibrium at `f` (fractions of the workspace box) from inverse kinetostatics.
pub(super) fn equilibrium_at(robot: &Robot, f: [f64; 3]) -> InverseSolution {
    let inv = inverse(
        robot,
        &point(robot, f),
        &Vector3::zeros(),
        &Vector3::zeros(),
        None,
        &InverseOptions::default(),
    );
    assert!(
        inv.feasible && inv.status == InverseStatus::Optimal,
        "{f:?}: {:?}",
        inv.status
    );
    inv
}

pub(super) fn guess_of(inv: &InverseSolution) -> Guess {
    Guess {
        pose: inv.pose,
        phi: inv.phi,
        tensions: inv.tensions,
        slack: [false; N_CABLES],
    }
}

/// Central finite differences of [`forward_residual`] in the Jacobian's coordinates.
pub(super) fn fd_jacobian(robot: &Robot, pose: &Pose, phi: &Vector3, t: &Vector8, m: &Vector3) -> Matrix17 {
    let q0 = Vector8::zeros();
    let h = 1e-6;
    let mut j = Matrix17::zeros();
    for c in 0..17 {
        let at = |s: f64| {
            let (mut pp, mut ph, mut tt) = (*pose, *phi, *t);
            match c {
                0..=2 => pp.p[c] += s,
                3..=5 => {
                    let mut d = Vector3::zeros();
                    d[c - 3] = s;
                    pp.r = exp_so3(&d) * pose.r;
                }
                6..=8 => ph[c - 6] += s,
                _ => tt[c - 9] += s,
            }
            forward_residual(robot, &pp, &ph, &tt, &q0, m).unwrap()
        };
        j.set_column(c, &((at(h) - at(-h)) / (2.0 * h)));
    }
    j
}

#[test]
fn analytic_jacobian_equals_finite_differences() {
    let robot = fixture();
    for (k, (p, rpy, m)) in [
        ([1.5, 1.2, 2.0], [0.1, -0.05, 0.2], [0.0, 0.0, 0.0]),
        ([2.5, 2.2, 1.0], [-0.3, 0.2, -0.6], [0.3, -0.2, 0.1]),
        ([0.8, 2.9, 3.1], [0.5, 0.4, 1.5], [-1.0, 0.5, 2.0]),
    ]
    .into_iter()
    .enumerate()
    {
        let pose = Pose::from_rpy(Vector3::from(p), rpy[0], rpy[1], rpy[2]);
        let phi = Vector3::new(0.1, -0.2, 0.3);
        let t = Vector8::from_fn(|i, _| 10.0 + 7.0 * i as f64 + k as f64);
        let m = Vector3::from(m);
        let j = forward_jacobian(&robot, &pose, &t, &m).unwrap();
        let jfd = fd_jacobian(&robot, &pose, &phi, &t, &m);
        let err = (j - jfd).amax();
        assert!(err < 1e-6 * (1.0 + j.amax()), "case {k}: |J - J_fd| = {err:e}");
        // The length block is -W^T (q_dot = -W^T xi), the tension block is W.
        let ev = robot.eval(&pose, &m).unwrap();
        assert!((j.fixed_view::<9, 8>(8, 9) - ev.w).amax() < 1e-15);
    }
}

#[test]
fn solver_form_jacobian_equals_finite_differences_with_slack_cables() {
    // The solver's own system (torque-form wrist rows, pins for slack cables and loops).
    let robot = fixture();
    let sc = Scales::of(&robot);
    let cs = col_scales(&sc);
    let x = State {
        pose: Pose::from_rpy(Vector3::new(1.5, 1.2, 2.0), 0.1, -0.05, 0.2),
        phi: Vector3::new(0.1, -0.2, 0.3),
        t: Vector8::from_fn(|i, _| 10.0 + i as f64),
    };
    let m = Vector3::new(0.3, -0.2, 0.1);
    let q = Vector8::repeat(2.0);
    let slack_sets = [
        [false; 8],
        [true, true, false, true, false, false, false, true],
        [false, false, false, false, true, false, true, false],
    ];
    for slack in slack_sets {
        let lay = Layout::from_slack(&robot, &slack);
        let mut j = Matrix17::zeros();
        system::solver_system(&robot, &sc, &x, &q, &m, &lay, &x.phi, Some(&mut j)).unwrap();
        let h = 1e-6;
        let mut jfd = Matrix17::zeros();
        for c in 0..17 {
            let f = |s: f64| {
                let mut y = Vector17::zeros();
                y[c] = s;
                let xs = system::retract(&x, &y, &cs);
                system::solver_system(&robot, &sc, &xs, &q, &m, &lay, &x.phi, None).unwrap()
            };
            jfd.set_column(c, &((f(h) - f(-h)) / (2.0 * h)));
        }
        assert!((j - jfd).amax() < 1e-7, "{slack:?}: {:e}", (j - jfd).amax());
    }
}

/// Checks that `s` solves the equations in force for `q_cmd`: taut cables at their length,
/// slack cables at zero tension and not stretched, equilibrium, no pushing cable.
pub(super) fn assert_solves(robot: &Robot, s: &ForwardSolution, q_cmd: &Vector8, m: &Vector3) {
    assert!(s.converged, "{:?}", s.status);
    let mg = robot.mass * robot.gravity;
    let f = forward_residual(robot, &s.pose, &s.phi, &s.tensions, q_cmd, m).unwrap();
    for i in 0..N_CABLES {
        if s.slack[i] {
            assert_eq!(s.tensions[i], 0.0, "slack cable {i} carries tension");
            assert!(f[i] <= 1e-10, "slack cable {i} stretched by {:e} m", f[i]);
        } else {
            assert!(f[i].abs() <= 1e-10, "cable {i}: length residual {:e} m", f[i]);
            assert!(s.tensions[i] > 0.0, "taut cable {i} pushes: {}", s.tensions[i]);
        }
    }
    let eq = f.fixed_rows::<9>(8).amax();
    assert!(eq <= 1e-9 * mg, "equilibrium residual {eq:e} N");
    assert!((s.pose.r.transpose() * s.pose.r - crate::Matrix3::identity()).amax() < 1e-14);
}

#[test]
fn forward_solution_satisfies_the_17_equations() {
    let robot = fixture();
    let m0 = Vector3::zeros();
    let opts = ForwardOptions::default();
    for f in [[0.5, 0.5, 0.5], [0.3, 0.6, 0.4], [0.7, 0.4, 0.6], [0.5, 0.3, 0.2]] {
        // Motor coordinates of an equilibrium, and the naive ones computed at R = I.
        let inv = equilibrium_at(&robot, f);
        let q_id = robot
            .motor_coordinates(&Pose::at(inv.pose.p), &Vector3::zeros())
            .unwrap();
        for q in [inv.q, q_id] {
            let s = forward_cold(&robot, &q, &m0, &opts);
            assert_solves(&robot, &s, &q, &m0);
            assert_eq!(s.n_slack(), 0, "{f:?}: {:?}", s.slack);
            // All cables taut: the 17 equations hold as such.
            let r = forward_residual(&robot, &s.pose, &s.phi, &s.tensions, &q, &m0).unwrap();
            assert!(r.fixed_rows::<8>(0).amax() < 1e-10 && r.fixed_rows::<9>(8).amax() < 1e-8);
            assert!((s.length_residual - r.fixed_rows::<8>(0).norm()).abs() < 1e-12);
            assert!((s.force_residual - r.fixed_rows::<9>(8).norm()).abs() < 1e-9);
        }
    }
}

#[test]
fn warm_and_cold_starts_agree() {
    let robot = fixture();
    let m0 = Vector3::zeros();
    let opts = ForwardOptions::default();
    for f in [[0.5, 0.5, 0.5], [0.3, 0.6, 0.4], [0.7, 0.4, 0.6], [0.6, 0.6, 0.3]] {
        let inv = equilibrium_at(&robot, f);
        // Warm start a few mm and a degree off, the tensions 10 % off.
        let mut g = guess_of(&inv);
        g.pose.p += Vector3::new(0.004, -0.003, 0.002);
        g.pose.r = exp_so3(&Vector3::new(0.01, 0.015, -0.01)) * g.pose.r;
        g.tensions *= 1.1;
        let warm = forward(
            &robot,
            &inv.q,
            &m0,
            &g,
            &ForwardOptions {
                cold_fallback: false,
                ..opts
            },
        );
        let cold = forward_cold(&robot, &inv.q, &m0, &opts);
        assert!(warm.converged && cold.converged && !warm.relaxed && cold.relaxed);
        assert!((warm.pose.p - cold.pose.p).norm() < 1e-9, "{f:?}");
        assert!((warm.pose.r - cold.pose.r).amax() < 1e-9);
        assert!((warm.phi - cold.phi).amax() < 1e-8);
        assert!((warm.tensions - cold.tensions).amax() < 1e-6);
        assert!(
            warm.iterations < 10,
            "warm start took {} iterations",
            warm.iterations
        );
    }
}

#[test]
fn paying_out_a_cable_makes_it_slack_and_says_so() {
    let robot = fixture();
    let m0 = Vector3::zeros();
    let inv = equilibrium_at(&robot, [0.5, 0.5, 0.5]);
    let opts = ForwardOptions::default();
    // Single cable 7 (index 6) paid out 5 cm beyond the equilibrium: the plate cannot take
    // it up, the cable hangs slack.
    let mut q = inv.q;
    q[6] += 0.05;
    for s in [
        forward(&robot, &q, &m0, &guess_of(&inv), &opts),
        forward_cold(&robot, &q, &m0, &opts),
    ] {
        assert_solves(&robot, &s, &q, &m0);
        assert_eq!(s.slack, [false, false, false, false, false, false, true, false]);
        let l = robot.motor_coordinates(&s.pose, &s.phi).unwrap();
        assert!(
            l[6] < q[6] - 1e-3,
            "the slack cable is geometrically shorter than paid out"
        );
        assert!(s.tensions.iter().all(|&t| t >= 0.0));
        assert!(s.stability.stable);
        // With one equation fewer the plate has one more free motion.
        assert_eq!(s.stability.free_motions, 2);
    }
    // A small pay-out is taken up by the plate moving along its free motion: no slack.
    let mut q = inv.q;
    q[6] += 0.005;
    let s = forward(&robot, &q, &m0, &guess_of(&inv), &opts);
    assert_solves(&robot, &s, &q, &m0);
    assert_eq!(s.n_slack(), 0);
}

#[test]
fn reeling_in_too_far_is_overstretched_not_hidden() {
    // Reeling in a cable raises every tension as the plate runs out of room along its free
    // motion; past the fold no pose meets the eight lengths: rigid cables would stretch.
    // (Where the least tilt needs tensions near t_max, as at the workspace centre, the fold
    // is a fraction of a millimetre away; here the tensions are moderate.)
    let robot = fixture();
    let m0 = Vector3::zeros();
    let inv = equilibrium_at(&robot, [0.32, 0.61, 0.25]);
    let mut q = inv.q;
    q[6] -= 0.005;
    let s = forward(&robot, &q, &m0, &guess_of(&inv), &ForwardOptions::default());
    assert_solves(&robot, &s, &q, &m0);
    assert!(s.tensions[6] > inv.tensions[6]);
    q[6] -= 0.05;
    for s in [
        forward(&robot, &q, &m0, &guess_of(&inv), &ForwardOptions::default()),
        forward_cold(&robot, &q, &m0, &ForwardOptions::default()),
    ] {
        assert_eq!(s.status, ForwardStatus::Overstretched);
        assert!(!s.converged);
        let l = robot.motor_coordinates(&s.pose, &s.phi).unwrap();
        assert!(l[6] - q[6] > 1e-6, "the elastic diagnosis shows the stretch");
    }
}

#[test]
fn a_loop_strand_paid_out_goes_through_the_drum() {
    // Paying out one strand of loop 1: the drum turns, the loop stays taut (its two strands
    // pull equally: the sphere is free), and it is the single cables that go slack.
    let robot = fixture();
    let m0 = Vector3::zeros();
    let inv = equilibrium_at(&robot, [0.5, 0.5, 0.5]);
    let mut q = inv.q;
    q[0] += 0.1;
    let s = forward(&robot, &q, &m0, &guess_of(&inv), &ForwardOptions::default());
    assert_solves(&robot, &s, &q, &m0);
    assert!(!s.slack[0] && !s.slack[1]);
    assert!((s.tensions[0] - s.tensions[1]).abs() < 1e-9 * s.tensions[0]);
    assert!(s.slack[6] && s.slack[7], "{:?}", s.slack);
    assert!((s.phi[0] - inv.phi[0]).abs() > 0.1, "the wheel turned");
}

#[test]
fn fully_slack_loop_spins_free_and_cannot_hold_a_sphere_moment() {
    // Both strands of loop 2 (cables 3 and 4) paid out 1 m: the plate hangs on the other
    // cables, the loop goes slack as a whole (a free sphere lets its drum turn), and its
    // wheel angle, now arbitrary, is reported with the slack split evenly.
    let robot = fixture();
    let inv = equilibrium_at(&robot, [0.5, 0.5, 0.5]);
    let mut q = inv.q;
    q[2] += 1.0;
    q[3] += 1.0;
    let s = forward(
        &robot,
        &q,
        &Vector3::zeros(),
        &guess_of(&inv),
        &ForwardOptions::default(),
    );
    assert_solves(&robot, &s, &q, &Vector3::zeros());
    assert!(s.slack[2] && s.slack[3], "{:?}", s.slack);
    let l = robot.motor_coordinates(&s.pose, &s.phi).unwrap();
    assert!(((q[2] - l[2]) - (q[3] - l[3])).abs() < 1e-9);
    assert!(s.stability.stable);
    // A moment on the sphere that only loop 2's torque could balance (J_w^T R^T m along
    // loop 2): no equilibrium, and the solver says so rather than hide it.
    let m_f1 = robot.wrist.j_w.transpose().try_inverse().unwrap() * Vector3::new(0.0, 0.05, 0.0);
    let m = s.pose.r * m_f1;
    let s2 = forward(&robot, &q, &m, &s.guess(), &ForwardOptions::default());
    assert!(!s2.converged);
    assert_eq!(s2.status, ForwardStatus::NoEquilibrium);
    assert!(s2.force_residual > 1e-3);
}

/// Potential energy of the weight.
fn potential(robot: &Robot, pose: &Pose) -> f64 {
    robot.mass * robot.gravity * (pose.p + pose.r * robot.center_of_mass).z
}

/// Second derivative of the potential along the motion that keeps every cable's `q`, by
/// moving along the null vector of the constraint Jacobian and projecting back onto
/// `q(x) = q_cmd`: an independent check of the stability Hessian. Coordinates scaled as
/// in `stability.rs`, so the result is comparable with `min_eigenvalue` (J).
fn potential_curvature(robot: &Robot, s: &ForwardSolution, q_cmd: &Vector8) -> f64 {
    let sc = Scales::of(robot);
    let cs = col_scales(&sc);
    let c_of = |pose: &Pose| {
        let j = forward_jacobian(robot, pose, &s.tensions, &Vector3::zeros()).unwrap();
        SMatrix::<f64, 8, 9>::from_fn(|r, c| j[(r, c)] * cs[c] / sc.len)
    };
    let c = c_of(&s.pose);
    let eig = SymmetricEigen::new(c.transpose() * c);
    let z = eig.eigenvectors.column(eig.eigenvalues.imin()).into_owned();
    let at = |eps: f64| {
        let mut y = Vector17::zeros();
        y.fixed_rows_mut::<9>(0).copy_from(&(z * eps));
        let st = State {
            pose: s.pose,
            phi: s.phi,
            t: s.tensions,
        };
        let mut x = system::retract(&st, &y, &cs);
        for _ in 0..8 {
            let r = (robot.motor_coordinates(&x.pose, &x.phi).unwrap() - q_cmd) / sc.len;
            let c = c_of(&x.pose);
            let d = c.transpose() * (c * c.transpose()).try_inverse().unwrap() * (-r);
            let mut y = Vector17::zeros();
            y.fixed_rows_mut::<9>(0).copy_from(&d);
            x = system::retract(&x, &y, &cs);
        }
        potential(robot, &x.pose)
    };
    let e = 1e-4;
    (at(e) + at(-e) - 2.0 * at(0.0)) / (e * e)
}

#[test]
fn stable_equilibrium_is_a_minimum_of_the_potential() {
    let robot = fixture();
    let inv = equilibrium_at(&robot, [0.5, 0.5, 0.5]);
    let s = forward_cold(&robot, &inv.q, &Vector3::zeros(), &ForwardOptions::default());
    assert!(s.stability.stable && s.stability.free_motions == 1);
    let v2 = potential_curvature(&robot, &s, &inv.q);
    let h = s.stability.min_eigenvalue;
    assert!(
        v2 > 0.0 && (v2 - h).abs() < 1e-3 * h,
        "V'' = {v2}, reduced Hessian {h}"
    );
}

#[test]
fn centre_of_mass_high_above_the_plate_is_flagged_unstable() {
    // The mass 1 m above the plate: an inverted pendulum on its cables.
    let mut robot = fixture();
    robot.center_of_mass = Vector3::new(0.0, 0.0, 1.0);
    let p = point(&robot, [0.5, 0.5, 0.5]);
    let o = InverseOptions {
        prefer_stable: false,
        ..Default::default()
    };
    let inv = inverse(&robot, &p, &Vector3::zeros(), &Vector3::zeros(), None, &o);
    assert!(inv.feasible && inv.status == InverseStatus::Optimal);
    assert!(!inv.stability.stable, "{:?}", inv.stability);
    // Newton from the equilibrium itself stays on it (it is a solution) and flags it.
    let fo = ForwardOptions {
        cold_fallback: false,
        ..Default::default()
    };
    let s = forward(&robot, &inv.q, &Vector3::zeros(), &guess_of(&inv), &fo);
    assert_solves(&robot, &s, &inv.q, &Vector3::zeros());
    assert!((s.pose.p - inv.pose.p).norm() < 1e-9);
    assert!(!s.stability.stable && s.stability.min_eigenvalue < 0.0);
    // Physics: along the motion the cables allow, the potential has a maximum there ...
    let v2 = potential_curvature(&robot, &s, &inv.q);
    let h = s.stability.min_eigenvalue;
    assert!(
        v2 < 0.0 && (v2 - h).abs() < 1e-3 * h.abs(),
        "V'' = {v2}, reduced Hessian {h}"
    );
    // ... so the plate, left to itself (the relaxation follows the potential down), settles
    // elsewhere, lower.
    let fell = forward_cold(&robot, &inv.q, &Vector3::zeros(), &ForwardOptions::default());
    assert!(fell.converged && fell.stability.stable);
    assert!(potential(&robot, &fell.pose) < potential(&robot, &s.pose) - 1e-6);
}

#[test]
fn invalid_input_is_reported() {
    let robot = fixture();
    let mut q = Vector8::repeat(2.0);
    q[3] = f64::NAN;
    let s = forward_cold(&robot, &q, &Vector3::zeros(), &ForwardOptions::default());
    assert_eq!(s.status, ForwardStatus::InvalidInput);
    assert!(!s.converged);
}
