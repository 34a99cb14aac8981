//! Tests of the end-effector (sphere-centre) inverse: the chain rule through the moving
//! plate origin against finite differences, round trips through forward kinetostatics, and
//! optimality of the least tilt on the family of equilibria that hold the sphere centre.

use super::sqp::{row_scales, Problem};
use super::tests::{fixture, point};
use super::tests_inverse::{assert_no_lower_tilt_nearby, assert_round_trip};
use super::*;
use crate::geometry::robot::Robot;
use crate::{Vector3, Vector8, Vector9};

fn problem_at_center<'a>(robot: &'a Robot, x: &Vector3) -> Problem<'a> {
    let sc = Scales::of(robot);
    Problem {
        robot,
        sc,
        rs: row_scales(&sc),
        p: *x,
        point: Some(robot.wrist.params.center),
        m_ext: Vector3::zeros(),
        lo: robot.t_min / sc.force,
        hi: robot.t_max / sc.force,
    }
}

fn solve_center(robot: &Robot, f: [f64; 3]) -> InverseSolution {
    let x = point(robot, f) + robot.wrist.params.center;
    inverse_sphere_center(
        robot,
        &x,
        &Vector3::zeros(),
        &Vector3::zeros(),
        None,
        &InverseOptions::default(),
    )
}

#[test]
fn rotation_jacobian_includes_the_moving_origin() {
    let robot = fixture();
    let x = point(&robot, [0.4, 0.6, 0.5]) + robot.wrist.params.center;
    let pb = problem_at_center(&robot, &x);
    let th = Vector3::new(0.05, -0.08, 0.03);
    let s = Vector8::from_fn(|i, _| 0.2 + 0.05 * i as f64);
    let lin = pb.lin(&th, &s).unwrap();
    let h = 1e-6;
    for j in 0..3 {
        let (mut tp, mut tm) = (th, th);
        tp[j] += h;
        tm[j] -= h;
        let d = (pb.lin(&tp, &s).unwrap().g - pb.lin(&tm, &s).unwrap().g) / (2.0 * h);
        let err = (d - lin.gth.column(j)).amax();
        assert!(err < 1e-7, "column {j}: {err:e}");
    }
    // Without the origin term the derivative is wrong by far more than that: the test bites.
    let fixed = Problem {
        point: None,
        p: pb.pose(&th).p,
        ..problem_at_center(&robot, &x)
    };
    let wrong = fixed.lin(&th, &s).unwrap();
    assert!((wrong.gth - lin.gth).amax() > 1e-3);
    // The curvature's theta-s block (analytic) against differences of G_t^T lambda.
    let lam = Vector9::from_fn(|k, _| 0.3 - 0.07 * k as f64);
    let curv = pb.curvature(&th, &s, &lin, &lam).unwrap();
    for j in 0..3 {
        let (mut tp, mut tm) = (th, th);
        tp[j] += h;
        tm[j] -= h;
        let gp = pb.lin(&tp, &s).unwrap().gt.transpose() * lam;
        let gm = pb.lin(&tm, &s).unwrap().gt.transpose() * lam;
        let d = (gp - gm) / (2.0 * h);
        for i in 0..8 {
            let err = (d[i] - curv[(j, 3 + i)]).abs();
            assert!(err < 1e-6, "cross ({j}, {i}): {err:e}");
        }
    }
}

#[test]
fn sphere_center_lands_on_target_and_round_trips_through_forward() {
    let robot = fixture();
    let c_s = robot.wrist.params.center;
    let mut feasible = 0;
    for f in [
        [0.5, 0.5, 0.5],
        [0.3, 0.6, 0.4],
        [0.7, 0.4, 0.6],
        [0.2, 0.5, 0.5],
        [0.6, 0.7, 0.3],
    ] {
        let x = point(&robot, f) + c_s;
        let inv = solve_center(&robot, f);
        if !inv.feasible {
            continue;
        }
        feasible += 1;
        assert_eq!(inv.status, InverseStatus::Optimal);
        let o2 = inv.pose.p + inv.pose.r * c_s;
        assert!(
            (o2 - x).norm() < 1e-12,
            "{f:?}: sphere centre off by {:e}",
            (o2 - x).norm()
        );
        assert!(inv.tensions.iter().all(|&t| t >= robot.t_min && t <= robot.t_max));
        assert_round_trip(&robot, &inv, &Vector3::zeros());
        // The plate origin moved with the tilt: it is not the level plate's origin.
        if inv.theta_e > 1e-3 {
            assert!((inv.pose.p - (x - c_s)).norm() > 1e-5);
        }
    }
    assert!(feasible >= 3, "only {feasible} points balance");
}

#[test]
fn least_tilt_holding_the_sphere_center_is_a_local_minimum() {
    let robot = fixture();
    for f in [[0.5, 0.5, 0.5], [0.3, 0.6, 0.4], [0.7, 0.4, 0.6]] {
        let inv = solve_center(&robot, f);
        assert!(inv.feasible, "{f:?}");
        let x = point(&robot, f) + robot.wrist.params.center;
        let pb = problem_at_center(&robot, &x);
        let s_star = inv.tensions / pb.sc.force;
        let th_star = inv.rotation;
        let lin = pb.lin(&th_star, &s_star).unwrap();
        // First order with the returned multipliers, in the task problem's own Jacobian.
        assert!(
            (th_star + lin.gth.transpose() * inv.multipliers).amax() < 1e-8,
            "{f:?}"
        );
        assert_no_lower_tilt_nearby(&pb, &th_star, &s_star, &format!("{f:?}"));
    }
}

#[test]
fn warm_started_path_matches_cold_solves() {
    let robot = fixture();
    let c_s = robot.wrist.params.center;
    let mut last: Option<InverseSolution> = None;
    for k in 0..=20 {
        let f = [0.4 + 0.01 * k as f64, 0.5, 0.45 + 0.005 * k as f64];
        let x = point(&robot, f) + c_s;
        let opts = InverseOptions::default();
        let warm = inverse_sphere_center(
            &robot,
            &x,
            &Vector3::zeros(),
            &Vector3::zeros(),
            last.as_ref(),
            &opts,
        );
        let cold = solve_center(&robot, f);
        assert!(warm.feasible && cold.feasible, "{f:?}");
        assert!((warm.rotation - cold.rotation).amax() < 1e-7, "{f:?}");
        if last.is_some() {
            assert!(warm.iterations <= 6, "{f:?}: {} iterations warm", warm.iterations);
        }
        last = Some(warm);
    }
}
