//! Capacity margin: the largest distance to the tension bounds that *any* equilibrium
//! tension vector at this pose can keep, `max_t min_i min(t_i - t_min, t_max - t_i)`.
//!
//! The minimum-norm solution sits on `t_min` whenever a bound is active, so its own margin
//! is usually 0 and says nothing about how robust a pose is. The capacity margin does: it
//! is how much tension error (or unmodelled wrench, through `W`) the pose tolerates before
//! no distribution exists. It is a linear programme in `(lambda, s)` over the null space:
//! `maximise s` subject to `f_k(lambda) >= s` for the 16 affine bound distances `f_k`. The
//! feasible set is a bounded polytope, so the optimum is at a vertex; for null spaces of
//! dimension 1 and 2 we enumerate the vertices exactly (pairs resp. triples of the `f_k`).

use super::system::{decompose, Decomp};
use super::{system_of, Mode, TensionSolver};
use crate::kinematics::Eval;
use crate::Vector8;

/// Bound distance `k` (0..16): cable `k / 2`, lower bound for even `k`, upper for odd, as
/// `f(lambda) = g · lambda + c`.
fn affine(dec: &Decomp, lo: f64, hi: f64, k: usize) -> ([f64; 2], f64) {
    let i = k / 2;
    let n = dec.null.row(i);
    let g = [n[0], n[1]];
    if k.is_multiple_of(2) {
        (g, dec.t_p[i] - lo)
    } else {
        ([-g[0], -g[1]], hi - dec.t_p[i])
    }
}

/// `min_k f_k(lambda)` over the first `dim` null-space coordinates.
fn worst(dec: &Decomp, lo: f64, hi: f64, l: [f64; 2]) -> f64 {
    let mut lam = Vector8::zeros();
    lam[0] = l[0];
    lam[1] = l[1];
    let t = dec.point(&lam);
    t.iter()
        .map(|&x| (x - lo).min(hi - x))
        .fold(f64::INFINITY, f64::min)
}

impl TensionSolver {
    /// The capacity margin (N) at this pose, `None` when no tensions within bounds exist.
    ///
    /// Exact for null spaces of dimension 0, 1 and 2 (every plate-mode pose of a generic
    /// robot, and full mode). For larger null spaces (degenerate geometry) it returns the
    /// margin of the minimum-norm solution, a lower bound.
    pub fn capacity_margin(&mut self, robot: &crate::Robot, eval: &Eval, mode: Mode) -> Option<f64> {
        let (lo, hi) = (self.lim.lo, self.lim.hi);
        let sys = system_of(eval, mode);
        let dec = decompose(&sys);
        if dec.residual > self.lim.tol_eq(&sys) {
            return None;
        }
        let tol = self.lim.tol_b * 4.0;
        let best = match dec.dim {
            0 => worst(&dec, lo, hi, [0.0, 0.0]),
            1 => {
                let mut best = worst(&dec, lo, hi, [0.0, 0.0]);
                for a in 0..16 {
                    let (ga, ca) = affine(&dec, lo, hi, a);
                    for b in a + 1..16 {
                        let (gb, cb) = affine(&dec, lo, hi, b);
                        let den = ga[0] - gb[0];
                        if den.abs() < 1e-14 {
                            continue;
                        }
                        let l = (cb - ca) / den;
                        best = best.max(worst(&dec, lo, hi, [l, 0.0]));
                    }
                }
                best
            }
            2 => {
                let mut best = f64::NEG_INFINITY;
                let f: [([f64; 2], f64); 16] = std::array::from_fn(|k| affine(&dec, lo, hi, k));
                for a in 0..16 {
                    for b in a + 1..16 {
                        for c in b + 1..16 {
                            // g_k · lambda - s = -c_k for k in {a, b, c}: Cramer's rule.
                            let m = [f[a], f[b], f[c]];
                            let det = |r: [[f64; 3]; 3]| {
                                r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
                                    - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
                                    + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0])
                            };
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
                            best = best.max(worst(&dec, lo, hi, l));
                        }
                    }
                }
                best
            }
            _ => {
                let r = self.solve(robot, eval, mode, super::Method::MinNorm);
                return r.feasible.then_some(r.margin);
            }
        };
        (best >= -tol).then_some(best.max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Pose, Robot, Vector3};

    /// The capacity margin is attained by some equilibrium tension vector and no sampled
    /// equilibrium vector beats it; it exists exactly where min-norm is feasible.
    #[test]
    fn capacity_margin_is_the_best_margin_of_any_equilibrium() {
        let robot = Robot::default_robot();
        let mut solver = TensionSolver::new(&robot);
        let g = crate::workspace::Grid::of(&robot, [6, 6, 6]);
        let mut seen = 0;
        for i in 0..g.len() {
            let e = robot.eval(&Pose::at(g.point(i)), &Vector3::zeros()).unwrap();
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
