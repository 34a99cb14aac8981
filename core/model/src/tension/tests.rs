//! Deterministic tests of the tension module: cases with answers derived by hand, the
//! degenerate paths (null spaces of dimension 1 and >= 3), parsing, and determinism.
//! Property tests over random poses are in `tests_props.rs`.

use super::system::{decompose, Limits, System};
use super::*;
use crate::{Matrix3, Matrix9x8, Pose};
use std::sync::OnceLock;

/// The embedded default robot, parsed once per test binary.
pub(super) fn robot() -> &'static Robot {
    static R: OnceLock<Robot> = OnceLock::new();
    R.get_or_init(Robot::default_robot)
}

/// Equation tolerance of the API: `1e-9 (|w| + t_max)` over the mode's rows.
pub(super) fn tol_eq(robot: &Robot, eval: &Eval, mode: Mode) -> f64 {
    let w = match mode {
        Mode::Plate => eval.w_e.fixed_rows::<6>(0).norm(),
        Mode::Full => eval.w_e.norm(),
    };
    1e-9 * (w + robot.t_max)
}

/// A plate hanging from eight vertical cables: four pulling up and four pulling down at
/// the corners `(±s, ±s, 0)` of a square, the centre of mass on the plate's axis.
///
/// At `R = I` every cable direction is `±z`, so `W_TP` has rank 3 (vertical force and
/// the two tilting moments) and the null space has dimension 5: the general (SVD and
/// least-distance) paths. With gravity only, the equations are consistent and, by the
/// symmetry of the square (which acts transitively on each group of four cables) and the
/// uniqueness of the optimum, every upper cable carries `t_u` and every lower `t_l` with
/// `4 t_u - 4 t_l = M g`:
/// - minimum norm: `min 4 t_u^2 + 4 t_l^2` is increasing in `t_l >= t_min > 0`, so
///   `t_l = t_min`, `t_u = t_min + M g / 4`;
/// - closed form: the solution nearest `t_m` splits the difference, `t_u = t_m + M g / 8`,
///   `t_l = t_m - M g / 8`.
fn vertical_robot() -> (Robot, Eval) {
    let mut r = robot().clone();
    let p = Vector3::new(2.0, 1.75, 2.0);
    let s = 0.1;
    let corners = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)];
    for (k, (x, y)) in corners.iter().enumerate() {
        let b = Vector3::new(x * s, y * s, 0.0);
        r.b[k] = b;
        r.a[k] = p + b + Vector3::new(0.0, 0.0, 1.5);
        r.b[k + 4] = b;
        r.a[k + 4] = p + b - Vector3::new(0.0, 0.0, 1.2);
    }
    r.center_of_mass = Vector3::new(0.0, 0.0, -0.08);
    let eval = r.eval(&Pose::at(p), &Vector3::zeros()).unwrap();
    (r, eval)
}

#[test]
fn vertical_cables_by_hand() {
    let (r, eval) = vertical_robot();
    let mut solver = TensionSolver::new(&r);
    let mg = r.mass * r.gravity;
    let tol = 1e-9 * r.t_max;

    let sys = system_of(&eval, Mode::Plate);
    let dec = decompose(&sys);
    assert_eq!((dec.rank, dec.dim), (3, 5), "vertical cables: rank 3");

    let mn = solver.solve(&r, &eval, Mode::Plate, Method::MinNorm);
    assert!(mn.feasible);
    for k in 0..4 {
        assert!((mn.tensions[k] - (r.t_min + mg / 4.0)).abs() < tol, "{mn:?}");
        assert!((mn.tensions[k + 4] - r.t_min).abs() < tol, "{mn:?}");
    }
    assert!(mn.margin.abs() < tol, "lower cables sit on t_min");
    assert!(mn.iterations > 0, "least-distance programme ran");

    let t_m = 0.5 * (r.t_min + r.t_max);
    for method in [Method::ClosedForm, Method::ImprovedClosedForm] {
        let cf = solver.solve(&r, &eval, Mode::Plate, method);
        assert!(cf.feasible);
        for k in 0..4 {
            assert!((cf.tensions[k] - (t_m + mg / 8.0)).abs() < tol, "{cf:?}");
            assert!((cf.tensions[k + 4] - (t_m - mg / 8.0)).abs() < tol, "{cf:?}");
        }
        assert_eq!(cf.iterations, 0);
    }
    assert!(solver.is_feasible(&r, &eval, Mode::Plate));

    // A sideways force cannot be resisted by vertical cables: inconsistent, infeasible,
    // and the bounded least-squares best leaves exactly that force unbalanced (the
    // vertical and tilting rows can still be met).
    let mut pushed = eval;
    pushed.w_e[0] = 3.0;
    let res = solver.solve(&r, &pushed, Mode::Plate, Method::MinNorm);
    assert!(!res.feasible);
    assert!((res.residual - 3.0).abs() < 1e-9, "{res:?}");
    assert!(!solver.is_feasible(&r, &pushed, Mode::Plate));
}

/// With bounds that never bind, the minimum-norm tensions are `-pinv(W_TP) w`.
#[test]
fn unbounded_min_norm_is_pseudo_inverse() {
    let mut r = robot().clone();
    r.t_min = -1e6;
    r.t_max = 1e6;
    let mut solver = TensionSolver::new(&r);
    for (k, p) in [[1.0, 1.0, 1.0], [2.0, 1.7, 2.5], [3.5, 0.5, 3.0]]
        .iter()
        .enumerate()
    {
        let pose = Pose::from_rpy(Vector3::from(*p), 0.02 * k as f64, -0.03, 0.05);
        let eval = r.eval(&pose, &Vector3::zeros()).unwrap();
        let res = solver.solve(&r, &eval, Mode::Plate, Method::MinNorm);
        let pinv = eval.w_tp().pseudo_inverse(1e-14).unwrap();
        let expect = -(pinv * eval.w_e.fixed_rows::<6>(0));
        assert!(res.feasible);
        assert!((res.tensions - expect).norm() < 1e-9 * (1.0 + expect.norm()));
        // The closed form with t_m = 0 is the same point.
        let cf = solver.solve(&r, &eval, Mode::Plate, Method::ClosedForm);
        assert!((cf.tensions - expect).norm() < 1e-9 * (1.0 + expect.norm()));
    }
}

/// Full mode has a unique least-squares solution (rank 8): a wrench made from tensions in
/// bounds gives those tensions back, whichever method.
#[test]
fn full_mode_recovers_generating_tensions() {
    let r = robot();
    let mut solver = TensionSolver::new(r);
    let pose = Pose::from_rpy(Vector3::new(1.5, 2.0, 1.8), 0.05, 0.02, -0.1);
    let mut eval = r.eval(&pose, &Vector3::zeros()).unwrap();
    let t_star = Vector8::from_fn(|i, _| 10.0 + 12.0 * i as f64);
    eval.w_e = -(eval.w * t_star);
    for method in Method::ALL {
        let res = solver.solve(r, &eval, Mode::Full, method);
        assert!(res.feasible, "{method}");
        assert!((res.tensions - t_star).norm() < 1e-8, "{method}: {res:?}");
        assert!((res.wheel_torques - r.w_c * t_star).norm() < 1e-9);
    }
    assert!(solver.is_feasible(r, &eval, Mode::Full));
}

/// With `m_ext = 0` the wrist rows force equal strand tensions in every loop, leaving 5
/// tensions for 6 plate equations: at a generic fixed orientation Full mode is infeasible,
/// while the bounded least-squares best is still reported within bounds.
#[test]
fn full_mode_with_free_sphere_is_infeasible() {
    let r = robot();
    let mut solver = TensionSolver::new(r);
    for p in [[1.0, 1.0, 1.0], [2.0, 1.75, 2.0], [3.0, 2.5, 3.0]] {
        let eval = r.eval(&Pose::at(Vector3::from(p)), &Vector3::zeros()).unwrap();
        let res = solver.solve(r, &eval, Mode::Full, Method::MinNorm);
        assert!(!res.feasible);
        assert!(res.residual > tol_eq(r, &eval, Mode::Full));
        assert!(res.margin >= 0.0);
        assert!(!solver.is_feasible(r, &eval, Mode::Full));
    }
}

/// A null space of dimension 1 (7 independent rows, generic SVD path): the answer is the
/// clamp of 0 into an interval; check it against a dense scan of the line.
#[test]
fn one_dimensional_null_space() {
    let mut s = 17u64;
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let lim = Limits::new(1.0, 10.0);
    let mut checked = 0;
    for _ in 0..40 {
        let mut a = Matrix9x8::zeros();
        for i in 0..7 {
            for j in 0..8 {
                a[(i, j)] = next() * 2.0 - 1.0;
            }
        }
        let t0 = Vector8::from_fn(|_, _| 1.0 + 9.0 * next());
        let w = -(a * t0);
        let sys = System {
            a: &a,
            w: &w,
            rows: 7,
        };
        let dec = decompose(&sys);
        assert_eq!(dec.dim, 1);
        let (t, _) = min_norm(&sys, &dec, &lim).expect("t0 is feasible");
        assert!(t.norm() <= t0.norm() + 1e-12);
        let n = dec.null.column(0);
        for k in -4000..=4000 {
            let c = dec.t_p + n * (k as f64 * 0.01);
            if c.iter().all(|&x| (1.0..=10.0).contains(&x)) {
                assert!(c.norm() >= t.norm() - 1e-9);
                checked += 1;
            }
        }
    }
    assert!(checked > 100);
}

#[test]
fn parse_and_display_round_trip() {
    for m in Mode::ALL {
        assert_eq!(m.to_string().parse::<Mode>(), Ok(m));
    }
    for m in Method::ALL {
        assert_eq!(m.to_string().parse::<Method>(), Ok(m));
    }
    assert_eq!("plate".parse::<Mode>(), Ok(Mode::Plate));
    assert_eq!("min-norm".parse::<Method>(), Ok(Method::MinNorm));
    let e = "Plate".parse::<Mode>().unwrap_err().to_string();
    assert!(e.contains("`Plate`") && e.contains("plate, full"), "{e}");
    assert!("closedform".parse::<Method>().is_err());
    assert_eq!(Method::default(), Method::MinNorm);
}

/// Same input, same bits (no hidden state in the solver).
#[test]
fn deterministic() {
    let r = robot();
    let mut solver = TensionSolver::new(r);
    let r_tilt = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    for pose in [
        Pose::at(Vector3::new(2.0, 1.0, 3.0)),
        Pose {
            p: Vector3::new(1.0, 2.0, 2.0),
            r: r_tilt,
        },
    ] {
        let eval = r.eval(&pose, &Vector3::new(0.1, 0.0, 0.0)).unwrap();
        for mode in Mode::ALL {
            for method in Method::ALL {
                let a = solver.solve(r, &eval, mode, method);
                let b = solver.clone().solve(r, &eval, mode, method);
                assert_eq!(a, b);
            }
        }
    }
}

/// A robot with other bounds than the solver was built for is solved with its own.
#[test]
fn bounds_follow_the_robot() {
    let r = robot();
    let mut solver = TensionSolver::new(r);
    let mut wide = r.clone();
    wide.t_min = 1.0;
    wide.t_max = 400.0;
    let pose = Pose::at(Vector3::new(2.0, 1.75, 2.0));
    let mut eval = wide.eval(&pose, &Vector3::zeros()).unwrap();
    eval.w_e = -(eval.w * Vector8::repeat(300.0));
    let res = solver.solve(&wide, &eval, Mode::Plate, Method::MinNorm);
    assert!(res.feasible && res.tensions.max() <= 400.0 && res.tensions.min() >= 1.0);
    assert!(res.tensions.norm() <= Vector8::repeat(300.0).norm());
    let narrow = solver.solve(r, &eval, Mode::Plate, Method::MinNorm);
    assert!(narrow.tensions.max() <= r.t_max && narrow.tensions.min() >= r.t_min);
    assert_eq!(solver.t_max(), r.t_max);
}
