//! Tests of inverse kinetostatics: round trips through forward kinetostatics, optimality of
//! the least tilt on the family of equilibria, infeasibility, warm starts, the report.

use super::sqp::{row_scales, Problem};
use super::tests::{assert_solves, equilibrium_at, fixture, guess_of, point};
use super::*;
use crate::geometry::kinematics::Pose;
use crate::geometry::rotation::exp_so3;
use crate::{Vector3, Vector8, N_CABLES};
use nalgebra::{SMatrix, SVector};

fn problem<'a>(robot: &'a Robot, p: &Vector3, m: &Vector3) -> Problem<'a> {
    let sc = Scales::of(robot);
    Problem {
        robot,
        sc,
        rs: row_scales(&sc),
        p: *p,
        point: None,
        m_ext: *m,
        lo: robot.t_min / sc.force,
        hi: robot.t_max / sc.force,
    }
}

/// Forward kinetostatics from the inverse solution's `q` returns the inverse solution:
/// warm-started a little off (no fallback), and from the cold start.
pub(super) fn assert_round_trip(robot: &Robot, inv: &InverseSolution, m: &Vector3) {
    let mg = robot.mass * robot.gravity;
    let mut g = guess_of(inv);
    g.pose.p += Vector3::new(0.003, 0.002, -0.002);
    g.pose.r = exp_so3(&Vector3::new(-0.01, 0.01, 0.005)) * g.pose.r;
    g.tensions *= 0.95;
    let warm = forward(
        robot,
        &inv.q,
        m,
        &g,
        &ForwardOptions {
            cold_fallback: false,
            ..Default::default()
        },
    );
    let mut sols = vec![warm];
    if inv.stability.stable {
        // An unstable equilibrium is not where a plate left to itself goes: only warm.
        sols.push(forward_cold(robot, &inv.q, m, &ForwardOptions::default()));
    }
    for s in sols {
        assert_solves(robot, &s, &inv.q, m);
        let at = inv.pose.p;
        assert!(
            (s.pose.p - inv.pose.p).norm() < 1e-8,
            "{at:?}: dp {:e}",
            (s.pose.p - inv.pose.p).norm()
        );
        assert!(
            (s.pose.r - inv.pose.r).amax() < 1e-8,
            "{at:?}: dR {:e}",
            (s.pose.r - inv.pose.r).amax()
        );
        assert!((s.phi - inv.phi).amax() < 1e-8);
        let dt = (s.tensions - inv.tensions).amax();
        assert!(dt < 1e-8 * mg, "{at:?}: dt {dt:e} N");
        assert_eq!(s.stability.stable, inv.stability.stable);
    }
}

#[test]
fn round_trip_inverse_q_forward_over_the_workspace() {
    let robot = fixture();
    let m0 = Vector3::zeros();
    let n = 4;
    let (mut feasible, mut total) = (0, 0);
    for a in 0..n {
        for b in 0..n {
            for c in 0..n {
                let f = [a, b, c].map(|k| (k as f64 + 0.5) / n as f64);
                let p = point(&robot, f);
                let inv = inverse(
                    &robot,
                    &p,
                    &m0,
                    &Vector3::zeros(),
                    None,
                    &InverseOptions::default(),
                );
                total += 1;
                if !inv.feasible {
                    assert_eq!(inv.status, InverseStatus::Infeasible);
                    continue;
                }
                feasible += 1;
                assert_eq!(inv.status, InverseStatus::Optimal);
                assert_eq!(inv.pose.p, p);
                assert!(inv.tensions.iter().all(|&t| t >= robot.t_min && t <= robot.t_max));
                assert!((inv.q - robot.motor_coordinates(&inv.pose, &inv.phi).unwrap()).amax() < 1e-15);
                assert_round_trip(&robot, &inv, &m0);
            }
        }
    }
    // The fixture balances over most of the inner workspace.
    assert!(feasible * 2 > total, "only {feasible} of {total} points balance");
}

#[test]
fn round_trip_with_a_sphere_moment() {
    let robot = fixture();
    let m = Vector3::new(0.02, -0.01, 0.015);
    for f in [[0.5, 0.5, 0.5], [0.3, 0.6, 0.4]] {
        let inv = inverse(
            &robot,
            &point(&robot, f),
            &m,
            &Vector3::new(0.3, -0.1, 0.2),
            None,
            &InverseOptions::default(),
        );
        assert!(inv.feasible && inv.status == InverseStatus::Optimal);
        // The loops now pull unequally: their torques balance the sphere moment,
        // W_c t = -J_w^T R^T m.
        let tau = robot.w_c * inv.tensions;
        let need = -(robot.wrist.j_w.transpose() * inv.pose.r.transpose() * m);
        assert!((tau - need).amax() < 1e-10, "{tau} vs {need}");
        assert!(tau.amax() > 1e-3);
        assert_round_trip(&robot, &inv, &m);
    }
}

/// Returns the equilibrium nearest `th` along `dir` (solving for the step along `dir` and the
/// tensions, bounds ignored), by Newton on the nine rows: 9 unknowns, 9 equations.
fn project(pb: &Problem, th: &Vector3, s0: &Vector8, dir: &Vector3) -> Option<(Vector3, Vector8)> {
    let (mut sigma, mut s) = (0.0, *s0);
    for _ in 0..30 {
        let t = th + dir * sigma;
        let lin = pb.lin(&t, &s)?;
        if lin.g.amax() < 1e-14 {
            return Some((t, s));
        }
        let mut j = SMatrix::<f64, 9, 9>::zeros();
        j.set_column(0, &(lin.gth * dir));
        j.fixed_view_mut::<9, 8>(0, 1).copy_from(&lin.gt);
        let d = j.lu().solve(&(-lin.g))?;
        sigma += d[0];
        s += d.fixed_rows::<8>(1);
    }
    let lin = pb.lin(&(th + dir * sigma), &s)?;
    (lin.g.amax() < 1e-12).then_some((th + dir * sigma, s))
}

#[test]
fn least_tilt_is_a_local_minimum_on_the_family_of_equilibria() {
    let robot = fixture();
    let m0 = Vector3::zeros();
    for f in [
        [0.5, 0.5, 0.5],
        [0.3, 0.6, 0.4],
        [0.7, 0.4, 0.6],
        [0.2, 0.5, 0.5],
        [0.5, 0.3, 0.2],
    ] {
        let inv = equilibrium_at(&robot, f);
        let pb = problem(&robot, &inv.pose.p, &m0);
        let s_star = inv.tensions / pb.sc.force;
        let th_star = inv.rotation;
        assert!((th_star.norm() - inv.theta_e).abs() < 1e-12);
        let lin = pb.lin(&th_star, &s_star).unwrap();
        // First order (KKT) with the returned multipliers: theta = -G_theta^T lambda, and
        // G_t^T lambda vanishes on the free tensions, has the sign of a bound on the others.
        let lam = inv.multipliers;
        assert!((th_star + lin.gth.transpose() * lam).amax() < 1e-8, "{f:?}");
        let mu = lin.gt.transpose() * lam;
        // Both strands of a loop at the same bound: the two bounds and the loop's torque row
        // are dependent, only the pair's multiplier sum is defined.
        let mut pair_of = [None; N_CABLES];
        for pair in robot.loops {
            if (inv.at_min[pair[0]] && inv.at_min[pair[1]]) || (inv.at_max[pair[0]] && inv.at_max[pair[1]]) {
                pair_of[pair[0]] = Some(pair[1]);
                pair_of[pair[1]] = Some(pair[0]);
            }
        }
        for i in 0..N_CABLES {
            let m = pair_of[i].map_or(mu[i], |j| mu[i] + mu[j]);
            if inv.at_min[i] {
                assert!(m > -1e-8, "{f:?}: lower bound {i} pulls the wrong way ({m:e})");
            } else if inv.at_max[i] {
                assert!(m < 1e-8, "{f:?}: upper bound {i} pulls the wrong way ({m:e})");
            } else {
                assert!(m.abs() < 1e-8, "{f:?}: free tension {i} has multiplier {m:e}");
            }
        }
        assert_no_lower_tilt_nearby(&pb, &th_star, &s_star, &format!("{f:?}"));
    }
}

/// Numerically: every feasible equilibrium near `(th_star, s_star)`, reached by perturbing
/// theta in 24 directions and re-projecting onto the family along its normal in theta
/// space, tilts at least as much (and at least six such neighbours are feasible).
pub(super) fn assert_no_lower_tilt_nearby(pb: &Problem, th_star: &Vector3, s_star: &Vector8, what: &str) {
    let lin = pb.lin(th_star, s_star).unwrap();
    let normal = (lin.gth.transpose() * null_vector(&lin.gt)).normalize();
    let (mut checked, eps) = (0, 1e-3);
    for k in 0..24 {
        let a = k as f64 * std::f64::consts::TAU / 24.0;
        let e = k as f64 * 0.37;
        let d = Vector3::new(a.cos() * e.cos(), a.sin() * e.cos(), e.sin()).normalize();
        let start = th_star + (d - normal * normal.dot(&d)) * eps;
        let Some((th, s)) = project(pb, &start, s_star, &normal) else {
            continue;
        };
        if s.iter().all(|&v| v >= pb.lo - 1e-12 && v <= pb.hi + 1e-12) {
            checked += 1;
            assert!(
                th.norm() >= th_star.norm() - 1e-10,
                "{what}: {} < {}",
                th.norm(),
                th_star.norm()
            );
        }
    }
    assert!(checked >= 6, "{what}: only {checked} feasible neighbours");
}

/// Unit left null vector of a 9×8 matrix of full column rank.
fn null_vector(gt: &SMatrix<f64, 9, 8>) -> SVector<f64, 9> {
    let q = gt.qr().q();
    let p = SMatrix::<f64, 9, 9>::identity() - q * q.transpose();
    let k = (0..9)
        .max_by(|&a, &b| p.column(a).norm().total_cmp(&p.column(b).norm()))
        .unwrap();
    p.column(k).normalize()
}

#[test]
fn identity_orientation_does_not_balance() {
    // With a free sphere the wrist rows force equal tension in both strands of a loop: five
    // tensions for six plate equations, so at R = I the nine rows have no exact solution
    // (least squares leaves a residual) and the least tilt is not zero either.
    let robot = fixture();
    let mg = robot.mass * robot.gravity;
    for f in [[0.5, 0.5, 0.5], [0.3, 0.6, 0.4], [0.7, 0.4, 0.6]] {
        let p = point(&robot, f);
        let g = Guess::from_pose(&robot, &Pose::at(p), &Vector3::zeros(), &Vector3::zeros());
        let ev = robot.eval(&Pose::at(p), &Vector3::zeros()).unwrap();
        let res = (ev.w * g.tensions + ev.w_e).norm();
        assert!(res > 1e-3 * mg, "{f:?}: R = I balances? residual {res:e}");
        let inv = equilibrium_at(&robot, f);
        assert!(inv.theta_e > 1e-2, "{f:?}: theta_e {}", inv.theta_e);
    }
}

#[test]
fn no_balance_within_bounds_is_said_and_the_nearest_returned() {
    // Tensions limited to [5, 6] N cannot carry 18 N against cables pulling down.
    let mut robot = fixture();
    robot.t_max = 6.0;
    let p = point(&robot, [0.5, 0.5, 0.5]);
    let inv = inverse(
        &robot,
        &p,
        &Vector3::zeros(),
        &Vector3::zeros(),
        None,
        &InverseOptions::default(),
    );
    assert!(!inv.feasible);
    assert_eq!(inv.status, InverseStatus::Infeasible);
    assert!(inv.tensions.iter().all(|&t| t >= robot.t_min && t <= robot.t_max));
    assert!(inv.residual > 1e-2);
    // It is nearer (in the solver's dimensionless rows) than the naive answer: R = I with
    // least-squares tensions clamped to the bounds.
    let pb = problem(&robot, &p, &Vector3::zeros());
    let g = Guess::from_pose(&robot, &Pose::at(p), &Vector3::zeros(), &Vector3::zeros());
    let clamped = g.tensions.map(|t| t.clamp(robot.t_min, robot.t_max)) / pb.sc.force;
    let naive = pb.lin(&Vector3::zeros(), &clamped).unwrap().g.norm();
    let found = pb
        .lin(&inv.rotation, &(inv.tensions / pb.sc.force))
        .unwrap()
        .g
        .norm();
    assert!(found < naive, "{found} vs {naive}");
    assert!(!inv.stability.stable && inv.stability.min_eigenvalue.is_nan());
}

#[test]
fn warm_start_follows_a_path_and_matches_cold_solves() {
    let robot = fixture();
    let m0 = Vector3::zeros();
    let (a, b) = (point(&robot, [0.45, 0.5, 0.5]), point(&robot, [0.55, 0.45, 0.55]));
    let steps = 200;
    let mut prev = inverse(
        &robot,
        &a,
        &m0,
        &Vector3::zeros(),
        None,
        &InverseOptions::default(),
    );
    assert!(prev.feasible);
    let opts = InverseOptions::default();
    for k in 1..=steps {
        let p = a + (b - a) * (k as f64 / steps as f64);
        let warm = inverse(&robot, &p, &m0, &Vector3::zeros(), Some(&prev), &opts);
        assert_eq!(warm.status, InverseStatus::Optimal, "step {k}");
        assert!(warm.iterations <= 4, "step {k}: {} iterations", warm.iterations);
        if k % 50 == 0 {
            let cold = inverse(&robot, &p, &m0, &Vector3::zeros(), None, &opts);
            assert!((cold.rotation - warm.rotation).amax() < 1e-9, "step {k}");
            assert!((cold.tensions - warm.tensions).amax() < 1e-7, "step {k}");
        }
        prev = warm;
    }
}

#[test]
fn equilibrium_report_shows_the_parasitic_inclination() {
    let robot = fixture();
    let p = point(&robot, [0.5, 0.5, 0.5]);
    let rep = equilibrium_report(&robot, &p, &Vector3::zeros(), &Vector3::zeros());
    // Commanded with R = I, the plate settles tilted (and not quite where it was sent).
    assert_solves(&robot, &rep.settled, &rep.q_identity, &Vector3::zeros());
    assert!(rep.settled.stability.stable);
    assert!(
        rep.theta_e > 1f64.to_radians(),
        "theta_e = {}",
        rep.theta_e.to_degrees()
    );
    assert!((rep.theta_e - crate::geometry::rotation::theta_e(&rep.settled.pose.r)).abs() < 1e-15);
    // The inverse alternative balances at p itself, with its own motor coordinates.
    assert!(rep.inverse.feasible);
    assert_eq!(rep.inverse.pose.p, p);
    assert!((rep.inverse.q - rep.q_identity).amax() > 1e-4);
    let back = forward(
        &robot,
        &rep.inverse.q,
        &Vector3::zeros(),
        &guess_of(&rep.inverse),
        &ForwardOptions::default(),
    );
    assert!((back.pose.p - p).norm() < 1e-8);
}

#[test]
fn invalid_input_is_reported() {
    let robot = fixture();
    let p = Vector3::new(f64::NAN, 1.0, 1.0);
    let inv = inverse(
        &robot,
        &p,
        &Vector3::zeros(),
        &Vector3::zeros(),
        None,
        &InverseOptions::default(),
    );
    assert_eq!(inv.status, InverseStatus::InvalidInput);
    assert!(!inv.feasible);
}
