//! Bounded-variable least squares and least-distance programming: the two exact, finite
//! active-set methods the tension module needs beyond its closed-form geometry.
//!
//! - [`bvls`] (Stark & Parker, 1995): `min |A x - b|` with `lo <= x <= hi`. It gives the
//!   "how far off" answer for infeasible poses: the best tensions within bounds.
//! - [`ldp`] (Lawson & Hanson, *Solving Least Squares Problems*, ch. 23): `min |y|` with
//!   `G y >= h`, solved as a non-negative least-squares problem — which is BVLS with
//!   bounds `[0, inf)`. It handles null spaces of dimension three and more (degenerate
//!   wrench matrices), where the polygon geometry of the 2-D case no longer applies.
//!
//! Both are generic over const sizes and use only stack storage. Deterministic: ties go
//! to the lowest index, and iteration counts are capped (the cap is a safety net; the
//! methods terminate in a handful of steps in practice).

use super::linalg::Householder;
use nalgebra::{SMatrix, SVector};

/// A column whose QR pivot is below this times its norm is dependent on the columns
/// already in the free set: the sub-problem is singular and the variable is refused.
const DEPENDENT: f64 = 1e-11;

/// Least squares on the free columns only: `min |A_F z - rhs|`. `None` when the free
/// columns are (numerically) dependent. Entries of non-free variables are zero.
fn ls_free<const M: usize, const N: usize>(
    a: &SMatrix<f64, M, N>,
    rhs: &SVector<f64, M>,
    free: &[bool; N],
) -> Option<SVector<f64, N>> {
    let mut c = SMatrix::<f64, M, N>::zeros();
    let mut idx = [0usize; N];
    let mut nf = 0;
    for (j, _) in free.iter().enumerate().filter(|(_, &f)| f) {
        c.set_column(nf, &a.column(j));
        idx[nf] = j;
        nf += 1;
    }
    if nf > M {
        return None;
    }
    let h = Householder::new(&c);
    for (k, &j) in idx.iter().enumerate().take(nf) {
        // Written so that a NaN pivot counts as dependent.
        let independent = h.r(k, k).abs() > DEPENDENT * a.column(j).norm();
        if !independent {
            return None;
        }
    }
    let mut q = *rhs;
    h.apply_qt(&mut q);
    let mut z = SVector::<f64, N>::zeros();
    h.solve_r(nf, &q, &mut z)?;
    let mut out = SVector::<f64, N>::zeros();
    for k in 0..nf {
        out[idx[k]] = z[k];
    }
    Some(out)
}

/// Stark & Parker's BVLS: `min |A x - b|` subject to `lo <= x <= hi` (`hi` may be
/// infinite, `lo` must be finite). Returns the minimiser and the number of outer
/// (active-set) iterations.
///
/// Starts with every variable at its lower bound. Each outer step frees the bound variable
/// whose gradient most wants to leave its bound; the inner loop solves least squares on the
/// free set and, if that leaves the box, moves to the first bound crossed and fixes the
/// variable there. A freshly freed variable that the sub-problem moves back towards its
/// bound is a round-off artefact (its gradient was ~0); it is excluded until the point moves.
pub(crate) fn bvls<const M: usize, const N: usize>(
    a: &SMatrix<f64, M, N>,
    b: &SVector<f64, M>,
    lo: &SVector<f64, N>,
    hi: &SVector<f64, N>,
) -> (SVector<f64, N>, u32) {
    let mut x = *lo;
    let mut free = [false; N];
    let mut excluded = [false; N];
    let a_norm = a.norm();
    let max_outer = (4 * N + 8) as u32;
    let mut iterations = 0;
    'outer: while iterations < max_outer {
        iterations += 1;
        let g = a.transpose() * (b - a * x);
        let tol_g = 1e-12 * a_norm * (b.norm() + a_norm * x.norm());
        let mut enter = None;
        let mut best = tol_g;
        for j in 0..N {
            if free[j] || excluded[j] {
                continue;
            }
            // Non-free variables always sit on a bound.
            let gain = if x[j] <= lo[j] { g[j] } else { -g[j] };
            if gain > best {
                best = gain;
                enter = Some(j);
            }
        }
        let Some(js) = enter else { break };
        let from_lo = x[js] <= lo[js];
        free[js] = true;
        let mut first = true;
        loop {
            let mut rhs = *b;
            for j in 0..N {
                if !free[j] {
                    rhs -= a.column(j) * x[j];
                }
            }
            let Some(z) = ls_free(a, &rhs, &free) else {
                if first {
                    free[js] = false;
                    excluded[js] = true;
                    continue 'outer;
                }
                break 'outer; // keep the current (in-bounds) point
            };
            // Stark & Parker: a variable that has just entered must move away from its
            // bound; if the sub-problem sends it back, its gradient was round-off.
            if first && ((from_lo && z[js] <= x[js]) || (!from_lo && z[js] >= x[js])) {
                free[js] = false;
                excluded[js] = true;
                continue 'outer;
            }
            // Step length to the first bound crossed on the way from x to z.
            let mut alpha = 1.0;
            let mut hit = None;
            for j in 0..N {
                if !free[j] || (z[j] >= lo[j] && z[j] <= hi[j]) {
                    continue;
                }
                let bound = if z[j] < lo[j] { lo[j] } else { hi[j] };
                let step = ((bound - x[j]) / (z[j] - x[j])).clamp(0.0, 1.0);
                if step < alpha || hit.is_none() {
                    alpha = step;
                    hit = Some(j);
                }
            }
            let Some(jh) = hit else {
                for j in 0..N {
                    if free[j] {
                        x[j] = z[j];
                    }
                }
                excluded = [false; N];
                break;
            };
            for j in 0..N {
                if free[j] {
                    x[j] += alpha * (z[j] - x[j]);
                }
            }
            // Fix the variable that hit, and any other that reached its bound in the same
            // step (ties) or crossed it by round-off.
            for j in 0..N {
                if !free[j] {
                    continue;
                }
                let out_lo = z[j] < lo[j] && (j == jh || x[j] <= lo[j]);
                let out_hi = z[j] > hi[j] && (j == jh || x[j] >= hi[j]);
                if out_lo {
                    x[j] = lo[j];
                    free[j] = false;
                } else if out_hi {
                    x[j] = hi[j];
                    free[j] = false;
                }
            }
            first = false;
        }
    }
    for j in 0..N {
        x[j] = x[j].clamp(lo[j], hi[j]);
    }
    (x, iterations)
}

/// Least-distance programming: `min |y|` subject to `G[..16, ..d] y >= h`, for `d <= 8`.
///
/// Lawson & Hanson: with `E = [Gᵀ; hᵀ]` ((d+1)×16) and `f = e_d`, solve the NNLS problem
/// `min |E u - f|, u >= 0`; the residual `r = E u - f` is zero iff the constraints are
/// incompatible, otherwise `y = -r[..d] / r[d]` (and `r[d] = -|r|^2`). Returns `None` when
/// infeasible. `|r| = 1 / sqrt(1 + |y|^2)`, so callers should scale `h` to keep `|y|` of
/// order one (the solver divides by the tension scale).
pub(crate) fn ldp(g: &SMatrix<f64, 16, 8>, h: &SVector<f64, 16>, d: usize) -> Option<(SVector<f64, 8>, u32)> {
    debug_assert!(d <= 8);
    let mut e = SMatrix::<f64, 9, 16>::zeros();
    for k in 0..16 {
        for i in 0..d {
            e[(i, k)] = g[(k, i)];
        }
        e[(d, k)] = h[k];
    }
    let mut f = SVector::<f64, 9>::zeros();
    f[d] = 1.0;
    let zero = SVector::<f64, 16>::zeros();
    let inf = SVector::<f64, 16>::repeat(f64::INFINITY);
    let (u, iterations) = bvls(&e, &f, &zero, &inf);
    let r = e * u - f;
    // |r| < 1e-8 means |y| > 1e8: incompatible constraints (or unreachable in practice).
    if !(r.norm() > 1e-8 && r[d] < 0.0) {
        return None;
    }
    let mut y = SVector::<f64, 8>::zeros();
    for i in 0..d {
        y[i] = -r[i] / r[d];
    }
    Some((y, iterations))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// KKT conditions of `min |A x - b|` on a box: at the optimum the gradient
    /// `g = Aᵀ(b - A x)` is ~0 on free variables, <= 0 at a lower bound, >= 0 at an upper.
    fn kkt_ok<const M: usize, const N: usize>(
        a: &SMatrix<f64, M, N>,
        b: &SVector<f64, M>,
        lo: &SVector<f64, N>,
        hi: &SVector<f64, N>,
        x: &SVector<f64, N>,
    ) -> bool {
        let g = a.transpose() * (b - a * x);
        let tol = 1e-9 * a.norm() * (b.norm() + a.norm() * x.norm());
        (0..N).all(|j| {
            let at_lo = x[j] <= lo[j];
            let at_hi = x[j] >= hi[j];
            (at_lo && g[j] <= tol) || (at_hi && g[j] >= -tol) || g[j].abs() <= tol
        }) && (0..N).all(|j| x[j] >= lo[j] && x[j] <= hi[j])
    }

    proptest! {
        #[test]
        fn bvls_satisfies_kkt(
            av in proptest::collection::vec(-1.0f64..1.0, 72),
            bv in proptest::collection::vec(-5.0f64..5.0, 9),
            rows in 1usize..=9,
        ) {
            let mut a = SMatrix::<f64, 9, 8>::from_column_slice(&av);
            let mut b = SVector::<f64, 9>::from_column_slice(&bv);
            for i in rows..9 {
                a.row_mut(i).fill(0.0);
                b[i] = 0.0;
            }
            let lo = SVector::<f64, 8>::repeat(0.5);
            let hi = SVector::<f64, 8>::repeat(2.0);
            let (x, it) = bvls(&a, &b, &lo, &hi);
            prop_assert!(it >= 1);
            prop_assert!(kkt_ok(&a, &b, &lo, &hi, &x));
        }

        #[test]
        fn ldp_solution_is_feasible_and_kkt(
            gv in proptest::collection::vec(-1.0f64..1.0, 48),
            hv in proptest::collection::vec(-1.0f64..0.5, 16),
        ) {
            let mut g = SMatrix::<f64, 16, 8>::zeros();
            for k in 0..16 {
                for i in 0..3 {
                    g[(k, i)] = gv[(k * 3 + i) % 48];
                }
            }
            let h = SVector::<f64, 16>::from_column_slice(&hv);
            if let Some((y, _)) = ldp(&g, &h, 3) {
                let gy = g * y;
                for k in 0..16 {
                    prop_assert!(gy[k] >= h[k] - 1e-9);
                }
                // Not beaten by points along random feasible directions: compare with
                // a feasible point on the segment towards the origin (none is closer).
                for s in [0.9, 0.99, 0.999] {
                    let p = y * s;
                    let feasible = (0..16).all(|k| (g * p)[k] >= h[k]);
                    prop_assert!(!feasible || y.norm() < 1e-12);
                }
            } else {
                // Infeasible: the origin in particular must violate something.
                prop_assert!((0..16).any(|k| h[k] > 0.0));
            }
        }
    }

    #[test]
    fn ldp_one_dimensional_by_hand() {
        // y >= 2 and y <= 5  ->  y = 2.
        let mut g = SMatrix::<f64, 16, 8>::zeros();
        let mut h = SVector::<f64, 16>::repeat(-1.0); // 0 >= -1: inactive rows
        g[(0, 0)] = 1.0;
        h[0] = 2.0;
        g[(1, 0)] = -1.0;
        h[1] = -5.0;
        let (y, _) = ldp(&g, &h, 1).unwrap();
        assert!((y[0] - 2.0).abs() < 1e-12);
        // y >= 6 and y <= 5: infeasible.
        h[0] = 6.0;
        assert!(ldp(&g, &h, 1).is_none());
    }

    #[test]
    fn bvls_unconstrained_interior_is_least_squares() {
        let a = SMatrix::<f64, 3, 2>::new(1.0, 0.0, 0.0, 1.0, 1.0, 1.0);
        let b = SVector::<f64, 3>::new(1.0, 2.0, 3.0);
        let lo = SVector::<f64, 2>::repeat(-10.0);
        let hi = SVector::<f64, 2>::repeat(10.0);
        let (x, _) = bvls(&a, &b, &lo, &hi);
        let ls = (a.transpose() * a).try_inverse().unwrap() * a.transpose() * b;
        assert!((x - ls).norm() < 1e-12);
    }
}
