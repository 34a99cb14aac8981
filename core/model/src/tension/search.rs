//! Exact minimum-norm search in the null space: `min |t|` over `t = t_p + N lambda` with
//! `t_min <= t <= t_max`.
//!
//! Because `t_p` is orthogonal to the orthonormal basis `N`, `|t|^2 = |t_p|^2 + |lambda|^2`:
//! the answer is the point of the feasible set `P = {lambda : lo <= t_p + N lambda <= hi}`
//! closest to the origin. The search is exact (finite, no iteration to convergence):
//!
//! - `d = 0`: `P` is `{0}` or empty;
//! - `d = 1`: `P` is an interval, the answer the clamp of 0 into it;
//! - `d = 2`: `P` is a convex polygon cut by 16 half-planes; see [`polygon`];
//! - `d >= 3`: least-distance programming (an exact active-set method, [`super::bvls::ldp`]).

use super::bvls::ldp;
use super::system::{Decomp, Limits};
use crate::Vector8;
use nalgebra::{SMatrix, SVector};

/// What the caller wants from the search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Goal {
    /// The point closest to the origin.
    Closest,
    /// Any feasible point (early exit): a feasibility test.
    Any,
}

/// Null-space coordinates `lambda` of the answer (first `dim` entries), with the number
/// of active-set iterations (0 for the geometric cases), or `None` when `P` is empty.
pub(crate) fn search(dec: &Decomp, lim: &Limits, goal: Goal) -> Option<(Vector8, u32)> {
    match dec.dim {
        0 => lim.within(&dec.t_p).then(|| (Vector8::zeros(), 0)),
        1 => interval(dec, lim).map(|l| (l, 0)),
        2 => polygon(dec, lim, goal).map(|l| (l, 0)),
        _ => general(dec, lim),
    }
}

/// `d = 1`: intersect the 16 bounds on the single coordinate, clamp 0 into the interval.
fn interval(dec: &Decomp, lim: &Limits) -> Option<Vector8> {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for i in 0..8 {
        let n = dec.null[(i, 0)];
        let below = lim.lo - lim.tol_b - dec.t_p[i]; // n λ >= below
        let above = lim.hi + lim.tol_b - dec.t_p[i]; // n λ <= above
        if n == 0.0 {
            if below > 0.0 || above < 0.0 {
                return None;
            }
        } else if n > 0.0 {
            lo = lo.max(below / n);
            hi = hi.min(above / n);
        } else {
            lo = lo.max(above / n);
            hi = hi.min(below / n);
        }
    }
    let nonempty = lo <= hi; // false for NaN too
    if !nonempty {
        return None;
    }
    let mut l = Vector8::zeros();
    l[0] = 0.0f64.clamp(lo, hi);
    Some(l)
}

/// `d = 2`: the point of the polygon closest to the origin.
///
/// Half-plane `k` is `a_k · lambda <= b_k` (two per cable: `-n_i λ <= t_p,i - lo` and
/// `n_i λ <= hi - t_p,i`, `n_i` row i of `N`). If the origin satisfies all 16 it is the
/// answer. Otherwise the optimum `lambda*` lies on the boundary, and by the KKT conditions
/// (`lambda* = -sum mu_k a_k`, `|lambda*|^2 = -sum mu_k b_k`, `mu >= 0`) at least one of its
/// active constraints has `b_k < 0`, i.e. is violated by the origin. So the optimum is the
/// closest point of the edge of some violated line: clip each violated line against the
/// other cables' bounds (a 1-D interval) and clamp the origin's projection into it — which
/// is either the projection of the origin onto the line or a polygon vertex, the
/// textbook candidate set, but in O(8 k) for k violated lines instead of O(16^3).
/// An empty edge on every violated line means `P` is empty (if `P` were not, its closest
/// point would lie on one), so the same sweep is an exact feasibility test.
///
/// Lines farther from the origin than `sqrt(8) * scale` are unreachable: a feasible `t`
/// has `|lambda| <= |t| <= sqrt(8) max(|t_min|, |t_max|)`. Such a violated line (which
/// includes a cable whose tension the equations fix, `n_i ~ 0`) proves infeasibility.
fn polygon(dec: &Decomp, lim: &Limits, goal: Goal) -> Option<Vector8> {
    // Relaxed bounds of the search (see `TOL_BOUND`).
    let (lo, hi) = (lim.lo - lim.tol_b, lim.hi + lim.tol_b);
    let n: [[f64; 2]; 8] = core::array::from_fn(|i| [dec.null[(i, 0)], dec.null[(i, 1)]]);
    let t_p: [f64; 8] = dec.t_p.into();
    if t_p.iter().all(|&t| t >= lo && t <= hi) {
        return Some(Vector8::zeros());
    }
    let reach = 8f64.sqrt() * (lim.scale + lim.tol_b);
    let mut best: Option<(f64, [f64; 2])> = None;
    for k in 0..8 {
        // The violated bound of cable k, as the line a · λ = b (a · λ <= b feasible side).
        let (a, b) = if t_p[k] < lo {
            ([-n[k][0], -n[k][1]], t_p[k] - lo)
        } else if t_p[k] > hi {
            (n[k], hi - t_p[k])
        } else {
            continue;
        };
        let aa = a[0] * a[0] + a[1] * a[1];
        let norm = aa.sqrt();
        let reachable = -b <= reach * norm; // false for NaN (n_k = 0) too
        if !reachable {
            return None;
        }
        // Foot of the origin p0 and unit direction dir; along the line, tension i is
        // c_i + g_i s and must stay in [lo, hi]: an interval of s per cable. Interval ends
        // are kept as fractions num / den (den >= 0, den = 0 for infinity) and compared by
        // cross-multiplication, so the sweep has no division.
        let p0 = [a[0] * b / aa, a[1] * b / aa];
        let dir = [-a[1] / norm, a[0] / norm];
        let (mut ln, mut ld) = (-1.0f64, 0.0f64); // lower end, -inf
        let (mut un, mut ud) = (1.0f64, 0.0f64); // upper end, +inf
        let mut empty = false;
        for i in 0..8 {
            if i == k {
                continue; // exactly on its bound along this line (g = 0)
            }
            let g = n[i][0] * dir[0] + n[i][1] * dir[1];
            let c = t_p[i] + n[i][0] * p0[0] + n[i][1] * p0[1];
            let (nl, nu, d) = if g >= 0.0 {
                (lo - c, hi - c, g)
            } else {
                (c - hi, c - lo, -g)
            };
            if d == 0.0 {
                empty |= nl > 0.0 || nu < 0.0;
                continue;
            }
            if nl * ld > ln * d {
                (ln, ld) = (nl, d);
            }
            if nu * ud < un * d {
                (un, ud) = (nu, d);
            }
            // Most violated lines of an infeasible pose are cut off after a few cables.
            if ln * ud > un * ld {
                empty = true;
                break;
            }
        }
        if empty || ln * ud > un * ld {
            continue;
        }
        // clamp(0, ln/ld, un/ud); ln > 0 implies ld > 0 and un < 0 implies ud > 0.
        let s = if ln > 0.0 {
            ln / ld
        } else if un < 0.0 {
            un / ud
        } else {
            0.0
        };
        let p = [p0[0] + s * dir[0], p0[1] + s * dir[1]];
        let d2 = p[0] * p[0] + p[1] * p[1];
        if goal == Goal::Any {
            best = Some((d2, p));
            break;
        }
        if best.is_none_or(|(bd, _)| d2 < bd) {
            best = Some((d2, p));
        }
    }
    best.map(|(_, p)| {
        let mut l = Vector8::zeros();
        l[0] = p[0];
        l[1] = p[1];
        l
    })
}

/// `d >= 3`: `min |lambda|` subject to `N lambda >= lo - t_p` and `-N lambda >= t_p - hi`,
/// by least-distance programming. Scaled by the tension scale so that `|y| ~ 1`.
fn general(dec: &Decomp, lim: &Limits) -> Option<(Vector8, u32)> {
    let d = dec.dim;
    let s = lim.scale;
    let mut g = SMatrix::<f64, 16, 8>::zeros();
    let mut h = SVector::<f64, 16>::zeros();
    for i in 0..8 {
        for c in 0..d {
            g[(2 * i, c)] = dec.null[(i, c)];
            g[(2 * i + 1, c)] = -dec.null[(i, c)];
        }
        h[2 * i] = (lim.lo - lim.tol_b - dec.t_p[i]) / s;
        h[2 * i + 1] = (dec.t_p[i] - lim.hi - lim.tol_b) / s;
    }
    ldp(&g, &h, d).map(|(y, it)| (y * s, it))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A random orthonormal 8×d basis and a particular solution orthogonal to it.
    fn random_decomp(seed: &[f64], d: usize, shift: f64) -> Decomp {
        let m = SMatrix::<f64, 8, 8>::from_fn(|i, j| seed[(i * 8 + j) % seed.len()]);
        let q = m.qr().q();
        let mut null = SMatrix::<f64, 8, 8>::zeros();
        for k in 0..d {
            null.set_column(k, &q.column(k));
        }
        let mut t_p = Vector8::zeros();
        for k in d..8 {
            t_p += q.column(k) * (shift + seed[k % seed.len()]);
        }
        Decomp {
            t_p,
            null,
            dim: d,
            rank: 8 - d,
            residual: 0.0,
        }
    }

    proptest! {
        /// The polygon sweep and least-distance programming solve the same problem.
        #[test]
        fn polygon_matches_ldp(
            seed in proptest::collection::vec(-1.0f64..1.0, 64),
            shift in 0.0f64..3.0,
        ) {
            let dec = random_decomp(&seed, 2, shift);
            let lim = Limits::new(0.2, 2.0);
            let p = polygon(&dec, &lim, Goal::Closest);
            let g = general(&dec, &lim);
            prop_assert_eq!(p.is_some(), g.is_some());
            if let (Some(p), Some((g, _))) = (p, g) {
                prop_assert!((p - g).norm() < 1e-7, "{p} vs {g}");
            }
            prop_assert_eq!(polygon(&dec, &lim, Goal::Any).is_some(), p.is_some());
        }

        /// Same for the interval against least-distance programming.
        #[test]
        fn interval_matches_ldp(
            seed in proptest::collection::vec(-1.0f64..1.0, 64),
            shift in 0.0f64..3.0,
        ) {
            let dec = random_decomp(&seed, 1, shift);
            let lim = Limits::new(0.2, 2.0);
            let i = interval(&dec, &lim);
            let g = general(&dec, &lim);
            prop_assert_eq!(i.is_some(), g.is_some());
            if let (Some(i), Some((g, _))) = (i, g) {
                prop_assert!((i - g).norm() < 1e-7);
            }
        }
    }
}
