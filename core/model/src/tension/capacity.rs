//! Capacity margin: the largest distance to the tension bounds that *any* equilibrium
//! tension vector at this pose can keep, `max_t min_i min(t_i - t_min, t_max - t_i)`.
//!
//! The minimum-norm solution sits on `t_min` whenever a bound is active, so its own margin
//! is usually 0 and says nothing about how robust a pose is. The capacity margin does: it
//! is how much tension error (or unmodelled wrench, through `W`) the pose tolerates before
//! no distribution exists. It is a linear programme in `(lambda, s)` over the null space:
//! `maximise s` subject to `f_k(lambda) >= s` for the 16 affine bound distances `f_k`.
//!
//! The real-time loop asks for it up to twice per 1 kHz tick, so it is solved by a small
//! dual simplex (`capacity_lp.rs`: a handful of `3×3` pivots) instead of enumerating the
//! 560 vertex triples, with the bound distances evaluated from their 16 precomputed
//! affine forms rather than through full tension vectors. It is exact all the same: the
//! simplex stops only when no bound is violated at its vertex (to `1e-13` of the tension
//! scale), and the tests hold it to the enumeration, kept there as the reference.

use super::system::{decompose, Decomp, Limits};
use super::{system_of, Mode, TensionSolver};
use crate::geometry::kinematics::Eval;

mod lp;

/// How far, relative to `max(|t_min|, |t_max|)`, the simplex lets a bound be violated at
/// its final vertex: the margin is exact to this (~1e-11 N for the default robot), far
/// below the feasibility tolerance `4 * TOL_BOUND` and the tests' `1e-9`.
const LP_TOL: f64 = 1e-13;

/// The optimum of the capacity programme for a null space of dimension 0, 1 or 2.
#[derive(Debug, Clone, Copy)]
#[cfg_attr(
    not(test),
    allow(dead_code, reason = "`lambda` and `iterations` are for the tests")
)]
struct Optimum {
    /// `max_lambda min_k f_k(lambda)`: negative when no tensions within bounds exist.
    value: f64,
    /// A maximiser: `dec.point(lambda)` keeps a bound distance of `value` (first `dim`
    /// entries; the rest are zero).
    lambda: [f64; 2],
    /// Simplex iterations (0 for dimension 0).
    iterations: u32,
}

/// The 16 bound distances as affine forms `f_k(lambda) = g_k · lambda + c_k`, stored as
/// dual columns `a_k = (1, g_k)` of `M = dim + 1` entries: cable `k / 2`, lower bound for
/// even `k` (`g = n_i`, `c = t_p,i - t_min`), upper for odd (`g = -n_i`, `c = t_max - t_p,i`).
fn forms<const M: usize>(dec: &Decomp, lim: &Limits) -> ([[f64; M]; lp::N], [f64; lp::N]) {
    let a = std::array::from_fn(|k| {
        let sign = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
        std::array::from_fn(|r| {
            if r == 0 {
                1.0
            } else {
                sign * dec.null[(k / 2, r - 1)]
            }
        })
    });
    let c = std::array::from_fn(|k| {
        let t = dec.t_p[k / 2];
        if k.is_multiple_of(2) {
            t - lim.lo
        } else {
            lim.hi - t
        }
    });
    (a, c)
}

/// The exact optimum for null spaces of dimension 0, 1 and 2; `None` beyond (or when the
/// null-space rows do not span it, which an orthonormal basis rules out).
fn optimum(dec: &Decomp, lim: &Limits) -> Option<Optimum> {
    let tol = LP_TOL * lim.scale;
    let (value, lambda, iterations) = match dec.dim {
        0 => {
            let (_, c) = forms::<1>(dec, lim);
            (c.into_iter().fold(f64::INFINITY, f64::min), [0.0; 2], 0)
        }
        1 => {
            let (a, c) = forms::<2>(dec, lim);
            lp::solve(&a, &c, tol)?
        }
        2 => {
            let (a, c) = forms::<3>(dec, lim);
            lp::solve(&a, &c, tol)?
        }
        _ => return None,
    };
    Some(Optimum {
        value,
        lambda,
        iterations,
    })
}

impl TensionSolver {
    /// The capacity margin (N) at this pose, `None` when no tensions within bounds exist
    /// (an optimum below `-4 * TOL_BOUND * scale` counts as none; above, it is clamped to
    /// 0). Uses `robot`'s own bounds, like [`TensionSolver::solve`].
    ///
    /// Exact for null spaces of dimension 0, 1 and 2 (every plate-mode pose of a generic
    /// robot, and full mode). For larger null spaces (degenerate geometry) it returns the
    /// margin of the minimum-norm solution, a lower bound.
    pub fn capacity_margin(&mut self, robot: &crate::Robot, eval: &Eval, mode: Mode) -> Option<f64> {
        let lim = self.limits(robot);
        let sys = system_of(eval, mode);
        let dec = decompose(&sys);
        if dec.residual > lim.tol_eq(&sys) {
            return None;
        }
        let Some(opt) = optimum(&dec, &lim) else {
            let r = self.solve(robot, eval, mode, super::Method::MinNorm);
            return r.feasible.then_some(r.margin);
        };
        (opt.value >= -lim.tol_b * 4.0).then_some(opt.value.max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Pose, Robot, Vector3, Vector8};
    use nalgebra::SMatrix;
    use proptest::prelude::*;
    use std::sync::OnceLock;

    /// The previous implementation, kept as the reference: `max_lambda min_k f_k(lambda)`
    /// by enumerating every vertex (pairs of lines for dimension 1, triples of planes for
    /// dimension 2, Cramer's rule) and evaluating each through a full tension vector.
    fn reference(dec: &Decomp, lo: f64, hi: f64) -> Option<f64> {
        let affine = |k: usize| -> ([f64; 2], f64) {
            let i = k / 2;
            let g = [dec.null[(i, 0)], dec.null[(i, 1)]];
            if k.is_multiple_of(2) {
                (g, dec.t_p[i] - lo)
            } else {
                ([-g[0], -g[1]], hi - dec.t_p[i])
            }
        };
        let worst = |l: [f64; 2]| {
            let mut lam = Vector8::zeros();
            lam[0] = l[0];
            lam[1] = l[1];
            dec.point(&lam)
                .iter()
                .map(|&x| (x - lo).min(hi - x))
                .fold(f64::INFINITY, f64::min)
        };
        Some(match dec.dim {
            0 => worst([0.0, 0.0]),
            1 => {
                let mut best = worst([0.0, 0.0]);
                for a in 0..16 {
                    let (ga, ca) = affine(a);
                    for b in a + 1..16 {
                        let (gb, cb) = affine(b);
                        let den = ga[0] - gb[0];
                        if den.abs() < 1e-14 {
                            continue;
                        }
                        best = best.max(worst([(cb - ca) / den, 0.0]));
                    }
                }
                best
            }
            2 => {
                let mut best = f64::NEG_INFINITY;
                let f: [([f64; 2], f64); 16] = std::array::from_fn(affine);
                let det = |r: [[f64; 3]; 3]| {
                    r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
                        - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
                        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0])
                };
                for a in 0..16 {
                    for b in a + 1..16 {
                        for c in b + 1..16 {
                            // g_k · lambda - s = -c_k for k in {a, b, c}: Cramer's rule.
                            let m = [f[a], f[b], f[c]];
                            let rows = m.map(|(g, _)| [g[0], g[1], -1.0]);
                            let rhs = m.map(|(_, c)| -c);
                            let d = det(rows);
                            if d.abs() < 1e-14 {
                                continue;
                            }
                            let mut l = [0.0; 2];
                            for (col, out) in l.iter_mut().enumerate() {
                                let mut r = rows;
                                for k in 0..3 {
                                    r[k][col] = rhs[k];
                                }
                                *out = det(r) / d;
                            }
                            best = best.max(worst(l));
                        }
                    }
                }
                best
            }
            _ => return None,
        })
    }

    /// The default robot and `configs/lifting-loops.toml`, loaded once.
    fn robots() -> &'static [Robot; 2] {
        static R: OnceLock<[Robot; 2]> = OnceLock::new();
        R.get_or_init(|| {
            let path =
                std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/lifting-loops.toml");
            [Robot::default_robot(), Robot::load(&path).unwrap()]
        })
    }

    /// The `Some`/`None` decision of `capacity_margin` applied to a raw optimum.
    fn decide(lim: &Limits, value: f64) -> Option<f64> {
        (value >= -lim.tol_b * 4.0).then_some(value.max(0.0))
    }

    /// Checks the simplex against the enumeration on one decomposition: the same optimum
    /// within `1e-9 * scale` (hence the same `Some`/`None`, except when both sit within
    /// round-off of the threshold, where either answer is right), attained by the
    /// returned `lambda` through a full tension vector. Returns the iteration count.
    fn check(dec: &Decomp, lim: &Limits) -> Result<u32, TestCaseError> {
        let want = reference(dec, lim.lo, lim.hi).unwrap();
        let got = optimum(dec, lim).unwrap();
        let eps = 1e-9 * lim.scale;
        prop_assert!(
            (got.value - want).abs() <= eps,
            "simplex {} vs enumeration {want}",
            got.value
        );
        let thr = -lim.tol_b * 4.0;
        let tie = (got.value - thr).abs() <= 1e-12 * lim.scale && (want - thr).abs() <= 1e-12 * lim.scale;
        if !tie {
            prop_assert_eq!(decide(lim, got.value).is_some(), decide(lim, want).is_some());
        }
        let mut lam = Vector8::zeros();
        lam[0] = got.lambda[0];
        lam[1] = got.lambda[1];
        let t = dec.point(&lam);
        prop_assert!(
            (lim.margin(&t) - got.value).abs() <= eps,
            "{} attains {}",
            got.value,
            lim.margin(&t)
        );
        prop_assert!(got.iterations < lp::MAX_ITER, "the simplex hit its iteration cap");
        Ok(got.iterations)
    }

    /// A pose in the robot's workspace box, roll, pitch, yaw up to ±0.15 rad.
    fn pose(robot: &Robot, f: [f64; 3], rpy: [f64; 3]) -> Pose {
        let p = robot.workspace_min
            + (robot.workspace_max - robot.workspace_min).component_mul(&Vector3::from(f));
        Pose::from_rpy(p, rpy[0], rpy[1], rpy[2])
    }

    /// `capacity_margin` is the checked optimum, through the public entry point.
    fn check_public(robot: &Robot, eval: &Eval, mode: Mode) -> Result<Option<f64>, TestCaseError> {
        let lim = Limits::new(robot.t_min, robot.t_max);
        let sys = system_of(eval, mode);
        let dec = decompose(&sys);
        let cap = TensionSolver::new(robot).capacity_margin(robot, eval, mode);
        if dec.residual > lim.tol_eq(&sys) {
            prop_assert!(cap.is_none());
            return Ok(None);
        }
        check(&dec, &lim)?;
        let opt = optimum(&dec, &lim).unwrap();
        prop_assert_eq!(cap, decide(&lim, opt.value));
        Ok(Some(opt.value))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]

        /// Over random poses of both robots, both modes, and three kinds of wrench:
        /// gravity plus a random extra wrench (feasible or not), the wrench of random
        /// in-bound tensions (feasible), and the same moved along a random direction to
        /// within 1e-12 relative of where the capacity crosses zero, then just inside and
        /// just outside (the boundary of the wrench-feasible set).
        #[test]
        fn simplex_equals_enumeration(
            which in 0..2usize,
            f in proptest::array::uniform3(0.0f64..1.0),
            rpy in proptest::array::uniform3(-0.15f64..0.15),
            u in proptest::array::uniform8(0.0f64..1.0),
            extra in proptest::array::uniform6(-1.0f64..1.0),
            m_ext in proptest::array::uniform3(-0.3f64..0.3),
        ) {
            let robot = &robots()[which];
            let Ok(mut eval) = robot.eval(&pose(robot, f, rpy), &Vector3::from(m_ext)) else {
                return Ok(());
            };
            let w0 = eval.w_e;
            for k in 0..3 {
                eval.w_e[k] += 8.0 * extra[k];
                eval.w_e[3 + k] += 0.8 * extra[3 + k];
            }
            for mode in Mode::ALL {
                check_public(robot, &eval, mode)?;
            }
            let t = Vector8::from_fn(|i, _| robot.t_min + (robot.t_max - robot.t_min) * u[i]);
            eval.w_e = -(eval.w * t);
            let inside = eval.w_e;
            for mode in Mode::ALL {
                prop_assert!(check_public(robot, &eval, mode)?.is_some_and(|v| v >= 0.0));
            }
            // w(alpha) = inside + alpha (w0 + 50 extra - inside): the capacity is concave
            // in alpha, non-negative at 0 and eventually negative; bisect its zero.
            let mut dir = w0 - inside;
            for k in 0..6 {
                dir[k] += 50.0 * extra[k];
            }
            let value = |alpha: f64| {
                let mut e = eval;
                e.w_e = inside + dir * alpha;
                let dec = decompose(&system_of(&e, Mode::Plate));
                (optimum(&dec, &Limits::new(robot.t_min, robot.t_max)).unwrap().value, e)
            };
            let (mut a, mut b) = (0.0, 1.0);
            while value(b).0 >= 0.0 && b < 1e6 {
                (a, b) = (b, 2.0 * b);
            }
            while b - a > 1e-12 * b {
                let m = 0.5 * (a + b);
                if value(m).0 >= 0.0 { a = m } else { b = m }
            }
            for s in [1.0 - 1e-6, 1.0 - 1e-9, 1.0, 1.0 + 1e-9, 1.0 + 1e-6] {
                let (_, e) = value(a * s);
                check_public(robot, &e, Mode::Plate)?;
            }
        }
    }

    /// A synthetic decomposition: `t_p` and the null-space rows from `next` (not
    /// orthonormal: the programme does not need it), on a coarse grid when `coarse` so
    /// that many bounds meet at one vertex and many are parallel (degenerate pivots).
    fn synthetic(dim: usize, coarse: bool, next: &mut impl FnMut() -> f64) -> Decomp {
        let mut val = |scale: f64| {
            let x = next() * 2.0 - 1.0;
            if coarse {
                (x * 2.0).round() / 2.0 * scale
            } else {
                x * scale
            }
        };
        let mut null = SMatrix::<f64, 8, 8>::zeros();
        let t_p = Vector8::from_fn(|_, _| 30.0 + val(40.0));
        for i in 0..8 {
            for k in 0..dim {
                null[(i, k)] = val(1.0);
            }
        }
        Decomp {
            t_p,
            null,
            dim,
            rank: 8 - dim,
            residual: 0.0,
        }
    }

    /// Degenerate and random programmes beyond what poses produce: dimension 1, and
    /// dimension 2 with coarse-grid rows (ties, parallel bounds, many bounds through the
    /// optimum; Bland's rule must still terminate at the optimum). Also reports the
    /// largest iteration count.
    #[test]
    fn simplex_equals_enumeration_on_degenerate_programmes() {
        let lim = Limits::new(5.0, 60.0);
        let mut s: u64 = 7;
        let mut next = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut most = 0;
        let mut checked = 0;
        for case in 0..6000 {
            let dim = 1 + case % 2;
            let dec = synthetic(dim, case % 3 != 0, &mut next);
            // Rows that do not span the null space: unbounded, not a `Decomp` the solver
            // produces; the simplex says so.
            let rows_rank = SMatrix::<f64, 8, 2>::from_fn(|i, k| dec.null[(i, k)]).rank(1e-12);
            if rows_rank < dim {
                assert!(optimum(&dec, &lim).is_none());
                continue;
            }
            most = most.max(check(&dec, &lim).unwrap());
            checked += 1;
        }
        eprintln!("degenerate programmes: {checked} checked, at most {most} simplex iterations");
        assert!(checked > 4000);
    }

    /// The capacity margin is attained by some equilibrium tension vector and no sampled
    /// equilibrium vector beats it; it exists exactly where min-norm is feasible.
    #[test]
    fn capacity_margin_is_the_best_margin_of_any_equilibrium() {
        let robot = Robot::default_robot();
        let mut solver = TensionSolver::new(&robot);
        // A 7×7×7 lattice over the workspace box (the static workspace's grid of 6 steps).
        let lattice = (0..343).map(|i| {
            let f = Vector3::new((i % 7) as f64, ((i / 7) % 7) as f64, (i / 49) as f64) / 6.0;
            robot.workspace_min + (robot.workspace_max - robot.workspace_min).component_mul(&f)
        });
        let mut seen = 0;
        for (i, p) in lattice.enumerate() {
            let e = robot.eval(&Pose::at(p), &Vector3::zeros()).unwrap();
            let r = solver.solve(&robot, &e, Mode::Plate, super::super::Method::MinNorm);
            let cap = solver.capacity_margin(&robot, &e, Mode::Plate);
            assert_eq!(cap.is_some(), r.feasible, "point {i}");
            let Some(cap) = cap else { continue };
            seen += 1;
            assert!(cap + 1e-9 >= r.margin);
            let sys = system_of(&e, Mode::Plate);
            let dec = decompose(&sys);
            // Random null-space points: every equilibrium within bounds keeps at most `cap`.
            let mut s: u64 = 12345 + i as u64;
            for _ in 0..200 {
                let mut lam = Vector8::zeros();
                for k in 0..2 {
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    lam[k] = ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * robot.t_max;
                }
                let t = dec.point(&lam);
                let m = t
                    .iter()
                    .map(|&x| (x - robot.t_min).min(robot.t_max - x))
                    .fold(f64::INFINITY, f64::min);
                assert!(m <= cap + 1e-9, "sample margin {m} beats capacity {cap}");
            }
        }
        assert!(seen > 50, "the default robot should have workspace on this grid");
    }
}
