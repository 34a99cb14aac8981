//! Property tests over random poses of the default robot (its workspace box, small
//! rotations) and random external wrenches. Every check is a physical or mathematical
//! property of the answer, verified independently of the solver's own machinery where it
//! matters (nalgebra's eigen-decomposition for the null space, a separate BVLS call).

use super::tests::{robot, tol_eq};
use super::*;
use crate::{Matrix6x8, Pose};
use nalgebra::SMatrix;
use proptest::prelude::*;

/// Random plate pose: in the workspace box, roll, pitch, yaw up to ±0.15 rad.
fn pose_strategy() -> impl Strategy<Value = Pose> {
    (
        proptest::array::uniform3(0.0f64..1.0),
        proptest::array::uniform3(-0.15f64..0.15),
    )
        .prop_map(|(f, rpy)| {
            let r = robot();
            let p = r.workspace_min + (r.workspace_max - r.workspace_min).component_mul(&Vector3::from(f));
            Pose::from_rpy(p, rpy[0], rpy[1], rpy[2])
        })
}

/// A random pose with one of two kinds of wrench, half each:
/// - gravity plus an extra force (±8 N) and moment (±0.8 N·m) on the plate and a sphere
///   moment `m_ext` (±0.3 N·m): feasible or not depending on the pose and the
///   arrangement (and always infeasible in Full mode, whose rows are overdetermined);
/// - the wrench that random tensions `t* ∈ [t_min, t_max]` balance, `w_e = -W t*`
///   (all nine rows): feasible by construction in both modes.
///
/// Returns the evaluation and `t*` for the second kind.
fn eval_strategy() -> impl Strategy<Value = (Eval, Option<Vector8>)> {
    (
        pose_strategy(),
        any::<bool>(),
        proptest::array::uniform8(0.0f64..1.0),
        proptest::array::uniform3(-8.0f64..8.0),
        proptest::array::uniform3(-0.8f64..0.8),
        proptest::array::uniform3(-0.3f64..0.3),
    )
        .prop_map(|(pose, generated, u, force, moment, m_ext)| {
            let r = robot();
            let mut eval = r.eval(&pose, &Vector3::from(m_ext)).unwrap();
            if generated {
                let t = Vector8::from_fn(|i, _| r.t_min + (r.t_max - r.t_min) * u[i]);
                eval.w_e = -(eval.w * t);
                return (eval, Some(t));
            }
            for k in 0..3 {
                eval.w_e[k] += force[k];
                eval.w_e[3 + k] += moment[k];
            }
            (eval, None)
        })
}

/// The mode's rows as (matrix, wrench) with zero padding, built from the public `Eval`.
fn rows(eval: &Eval, mode: Mode) -> (SMatrix<f64, 9, 8>, Vector9) {
    let (mut a, mut w) = (eval.w, eval.w_e);
    if mode == Mode::Plate {
        a.fixed_rows_mut::<3>(6).fill(0.0);
        w.fixed_rows_mut::<3>(6).fill(0.0);
    }
    (a, w)
}

fn check_result(eval: &Eval, res: &TensionResult) -> Result<(), TestCaseError> {
    let r = robot();
    let (a, w) = rows(eval, res.mode);
    let t = &res.tensions;
    for i in 0..8 {
        prop_assert!(t[i] >= r.t_min && t[i] <= r.t_max, "bounds: {t}");
    }
    let residual = (a * t + w).norm();
    prop_assert!((residual - res.residual).abs() <= 1e-12 * (1.0 + residual));
    if res.feasible {
        prop_assert!(residual <= tol_eq(r, eval, res.mode), "{res:?}");
        prop_assert!(res.margin >= 0.0);
    }
    let m = t
        .iter()
        .map(|&x| (x - r.t_min).min(r.t_max - x))
        .fold(f64::INFINITY, f64::min);
    prop_assert_eq!(m, res.margin);
    prop_assert!((res.wheel_torques - r.w_c * t).norm() <= 1e-12 * (1.0 + t.norm()));
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Every result respects the bounds exactly; feasible ones satisfy the equations.
    #[test]
    fn results_verify((eval, t_gen) in eval_strategy()) {
        let r = robot();
        let mut solver = TensionSolver::new(r);
        for mode in Mode::ALL {
            for method in Method::ALL {
                let res = solver.solve(r, &eval, mode, method);
                prop_assert_eq!((res.mode, res.method), (mode, method));
                check_result(&eval, &res)?;
                if t_gen.is_some() && method == Method::MinNorm {
                    prop_assert!(res.feasible, "a generated wrench is feasible");
                }
            }
        }
    }

    /// Minimum-norm feasibility is exact: it agrees with an independent bounded
    /// least-squares residual being ~0, and `is_feasible` agrees with `solve`.
    #[test]
    fn feasibility_agrees_with_bounded_least_squares((eval, _) in eval_strategy()) {
        let r = robot();
        let mut solver = TensionSolver::new(r);
        for mode in Mode::ALL {
            let res = solver.solve(r, &eval, mode, Method::MinNorm);
            let (a, w) = rows(&eval, mode);
            let (t, _) = bvls::bvls(
                &a,
                &-w,
                &Vector8::repeat(r.t_min),
                &Vector8::repeat(r.t_max),
            );
            let best = (a * t + w).norm();
            let tol = tol_eq(r, &eval, mode);
            prop_assert_eq!(res.feasible, best <= tol, "{:?} bvls residual {}", res, best);
            prop_assert_eq!(res.feasible, res.residual <= tol);
            if !res.feasible {
                // The reported best is the bounded least-squares optimum.
                prop_assert!((res.residual - best).abs() <= 1e-9 * (1.0 + best));
            }
            prop_assert_eq!(solver.is_feasible(r, &eval, mode), res.feasible);
        }
    }

    /// No feasible point of the plate problem has a smaller norm than the minimum-norm
    /// answer. Feasible points are sampled around it in the null space (computed here from
    /// the eigenvectors of `W_TPᵀ W_TP`), at scales from 1e-3 to 30 N, plus segments
    /// towards the closed-form solution.
    #[test]
    fn min_norm_not_beaten(
        (eval, t_gen) in eval_strategy(),
        steps in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -3.0f64..1.5), 60),
    ) {
        let r = robot();
        let mut solver = TensionSolver::new(r);
        let res = solver.solve(r, &eval, Mode::Plate, Method::MinNorm);
        if !res.feasible {
            return Ok(()); // nothing to compare (not a reject: half the cases are infeasible)
        }
        if let Some(t) = t_gen {
            prop_assert!(res.tensions.norm() <= t.norm() + 1e-9, "beaten by the generator");
        }
        let w_tp: Matrix6x8 = eval.w_tp();
        let eig = (w_tp.transpose() * w_tp).symmetric_eigen();
        let mut order: [usize; 8] = core::array::from_fn(|i| i);
        order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        let n0 = eig.eigenvectors.column(order[0]).into_owned();
        let n1 = eig.eigenvectors.column(order[1]).into_owned();
        let (a, w) = rows(&eval, Mode::Plate);
        let t_star = res.tensions;
        let floor = t_star.norm() - 1e-9;
        let in_bounds = |t: &Vector8| t.iter().all(|&x| x >= r.t_min && x <= r.t_max);
        for (u, v, e) in steps {
            let t = t_star + (n0 * u + n1 * v) * 10f64.powf(e);
            prop_assert!((a * t + w).norm() <= 1e-6, "sampled point solves the equations");
            if in_bounds(&t) {
                prop_assert!(t.norm() >= floor, "{} < {}", t.norm(), t_star.norm());
            }
        }
        let cf = solver.solve(r, &eval, Mode::Plate, Method::ClosedForm);
        if cf.feasible {
            for s in [0.001, 0.01, 0.1, 0.5, 1.0] {
                let t = t_star + (cf.tensions - t_star) * s;
                prop_assert!(t.norm() >= floor);
            }
        }
    }

    /// Closed forms: when they succeed, the minimum-norm method succeeds too with a norm
    /// no larger, and the improved closed form (which starts with the closed form)
    /// succeeds with the same tensions.
    #[test]
    fn closed_forms_are_dominated((eval, _) in eval_strategy()) {
        let r = robot();
        let mut solver = TensionSolver::new(r);
        for mode in Mode::ALL {
            let mn = solver.solve(r, &eval, mode, Method::MinNorm);
            let cf = solver.solve(r, &eval, mode, Method::ClosedForm);
            let icf = solver.solve(r, &eval, mode, Method::ImprovedClosedForm);
            for x in [&cf, &icf] {
                if x.feasible {
                    prop_assert!(mn.feasible);
                    prop_assert!(mn.tensions.norm() <= x.tensions.norm() + 1e-9);
                }
            }
            if cf.feasible {
                prop_assert!(icf.feasible);
                prop_assert!((icf.tensions - cf.tensions).norm() <= 1e-12 * cf.tensions.norm());
                prop_assert_eq!(icf.iterations, 0);
            }
            if !mn.feasible {
                // Infeasible for all: every method reports the same bounded best.
                prop_assert!(!cf.feasible && !icf.feasible);
                prop_assert_eq!(cf.tensions, mn.tensions);
            }
        }
    }
}

/// Complete and ordered: over a fixed set of poses with wrenches balanced by known
/// in-bound tensions `t*`, the minimum-norm method always succeeds with `|t| <= |t*|`,
/// the improved closed form succeeds at least as often as the closed form, and each
/// method's success is counted (printed with `--nocapture`) so the closed forms' cost in
/// completeness is visible.
#[test]
fn generated_wrenches_always_solved() {
    let r = robot();
    let mut solver = TensionSolver::new(r);
    let mut seed = 99u64;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut cf, mut icf, mut n) = (0, 0, 0);
    for _ in 0..500 {
        let f = Vector3::new(next(), next(), next());
        let p = r.workspace_min + (r.workspace_max - r.workspace_min).component_mul(&f);
        let pose = Pose::from_rpy(p, 0.2 * next() - 0.1, 0.2 * next() - 0.1, 0.2 * next() - 0.1);
        let mut eval = r.eval(&pose, &Vector3::zeros()).unwrap();
        let t_star = Vector8::from_fn(|_, _| r.t_min + (r.t_max - r.t_min) * next());
        eval.w_e = -(eval.w * t_star);
        for mode in Mode::ALL {
            let mn = solver.solve(r, &eval, mode, Method::MinNorm);
            assert!(
                mn.feasible && mn.tensions.norm() <= t_star.norm() + 1e-9,
                "{mn:?}"
            );
            assert!(solver.is_feasible(r, &eval, mode));
        }
        n += 1;
        let c = solver.solve(r, &eval, Mode::Plate, Method::ClosedForm).feasible;
        let i = solver
            .solve(r, &eval, Mode::Plate, Method::ImprovedClosedForm)
            .feasible;
        assert!(!c || i);
        cf += c as u32;
        icf += i as u32;
    }
    eprintln!("plate, generated wrenches: closed form {cf}/{n}, improved {icf}/{n}, min-norm {n}/{n}");
}
