//! The capacity-margin linear programme, `max_lambda min_k (g_k · lambda + c_k)` over a
//! null space of dimension `D` (1 or 2), solved exactly by the revised simplex method on
//! its dual.
//!
//! Primal (`D + 1` variables, 16 constraints): `maximise s` s.t. `g_k · lambda + c_k >= s`.
//! Dual (16 variables, `D + 1` equality rows), already in standard form:
//! `minimise sum c_k y_k` s.t. `sum y_k = 1`, `sum y_k g_k = 0`, `y >= 0`.
//! Both have the same optimum because the primal is always feasible (take `s` low enough)
//! and bounded (the `g_k` span `R^D`, see [`start`]).
//!
//! Why the dual simplex rather than vertex enumeration, Seidel's algorithm or a
//! lower-envelope sweep: a basis is only `D + 1` bound distances, so an iteration is one
//! `3×3` inverse (closed form) and 16 dot products (tens of ns), and a handful of iterations reaches the
//! optimum where enumeration evaluates all 560 triples; a starting basis that is dual
//! feasible comes for free from the structure of the bounds (no phase 1); every quantity
//! is a fixed-size array; and it is deterministic, unlike Seidel's randomised order.
//!
//! In primal terms: the simplex multipliers of a basis `B` are `(s, -lambda)` of the
//! vertex where the `D + 1` bound distances of `B` are equal (to `s`), the reduced cost of
//! bound `k` is `f_k(lambda) - s`, and dual feasibility (`y_B >= 0`) says the bounds of `B`
//! alone already cap `s` at that vertex. Each pivot brings in a violated bound and the
//! vertex value `s` never increases; at the optimum no bound is violated, so `s` is both
//! attained (by `lambda`) and an upper bound (weak duality). The most violated bound enters
//! first (Dantzig: about 3-6 pivots on the robots' poses); after `DANTZIG` pivots Bland's
//! rule (smallest index enters, smallest index leaves among ties) takes over, which
//! guarantees termination under degeneracy, common here: symmetric geometry puts many
//! bounds through one vertex. Leaving ties are always broken by smallest index.

/// Number of bound distances: a lower and an upper bound for each of the 8 cables.
pub(super) const N: usize = 16;

/// Pivot tolerance on the entries of `B^-1 a_e`, and singularity threshold of a basis.
/// Columns are `(1, g_k)` with `|g_k| <= 1` (rows of an orthonormal basis) and `y_B` sums
/// to 1, so everything the simplex touches is of order one.
const PIVOT: f64 = 1e-12;

/// A safety net far above what any test needs (they check it is never reached): Bland's
/// rule terminates in exact arithmetic, this bounds the loop in floating point too.
pub(super) const MAX_ITER: u32 = 100;

/// Pivots chosen by Dantzig's rule before Bland's takes over (see [`solve`]).
const DANTZIG: u32 = 24;

/// The optimum of `max_lambda min_k f_k(lambda)`, `f_k(lambda) = a_k[1..] · lambda + c_k`,
/// for `M - 1 = D` null-space coordinates: `(min_k f_k(lambda), lambda, iterations)`, with
/// `lambda` padded to two entries.
///
/// `a_k = (1, g_k)` are the dual columns. `tol` (tension units) is how far a bound may be
/// violated at the final vertex: the returned value is attained at the returned `lambda`
/// (it is evaluated there) and is within `tol`, plus round-off, of the exact optimum.
/// `None` when the `g_k` do not span `R^D` (unbounded or really of lower dimension: never
/// the null space of a `Decomp`).
pub(super) fn solve<const M: usize>(
    a: &[[f64; M]; N],
    c: &[f64; N],
    tol: f64,
) -> Option<(f64, [f64; 2], u32)> {
    const { assert!(M == 2 || M == 3) };
    let mut basis = start(a);
    let mut lambda = [0.0; 2];
    let mut it = 0;
    loop {
        // B[r][j] = a_{B_j}[r]; inv = B^-1. A singular start means the rows do not span
        // R^D; a pivot can only make the basis singular through round-off (the new
        // determinant is the old one times a pivot above `PIVOT`): stop at the last
        // vertex then, which is attained.
        let b: [[f64; M]; M] = std::array::from_fn(|r| std::array::from_fn(|j| a[basis[j]][r]));
        let Some(inv) = inverse(&b) else {
            if it == 0 {
                return None;
            }
            break;
        };
        // Simplex multipliers pi = B^-T c_B = (s, -lambda): the vertex of the basis.
        let pi: [f64; M] = std::array::from_fn(|r| (0..M).map(|j| inv[j][r] * c[basis[j]]).sum());
        for r in 1..M {
            lambda[r - 1] = -pi[r];
        }
        if it == MAX_ITER {
            break;
        }
        // Reduced cost c_k - a_k · pi = f_k(lambda) - s (basic bounds have zero reduced
        // cost up to round-off: skip them). The most violated bound enters (Dantzig: few
        // pivots), switching to the first violated one (Bland) after `DANTZIG` pivots so
        // that termination is guaranteed under degeneracy.
        let mut enter = None;
        let mut most = -tol;
        for k in 0..N {
            if basis.contains(&k) {
                continue;
            }
            let r = c[k] - (0..M).map(|i| a[k][i] * pi[i]).sum::<f64>();
            if r < most {
                (most, enter) = (r, Some(k));
                if it >= DANTZIG {
                    break;
                }
            }
        }
        let Some(e) = enter else { break };
        // Ratio test on y_B = B^-1 b (b = e_0) along d = B^-1 a_e.
        let mut leave: Option<(f64, usize)> = None;
        for j in 0..M {
            let d: f64 = (0..M).map(|r| inv[j][r] * a[e][r]).sum();
            if d <= PIVOT {
                continue;
            }
            let ratio = inv[j][0].max(0.0) / d;
            // Bland: among minimal ratios, the smallest variable index leaves.
            let better = match leave {
                None => true,
                Some((q, jb)) => ratio < q || (ratio == q && basis[j] < basis[jb]),
            };
            if better {
                leave = Some((ratio, j));
            }
        }
        // No leaving variable would mean an unbounded dual, i.e. an infeasible primal,
        // which it never is; only round-off in a near-singular basis gets here. The vertex
        // is still attained, so it is reported (a lower bound); no test gets here.
        let Some((_, j)) = leave else { break };
        basis[j] = e;
        it += 1;
    }
    let g = |k: usize| std::array::from_fn::<f64, 2, _>(|r| if r + 1 < M { a[k][r + 1] } else { 0.0 });
    let value = (0..N)
        .map(|k| c[k] + g(k)[0] * lambda[0] + g(k)[1] * lambda[1])
        .fold(f64::INFINITY, f64::min);
    Some((value, lambda, it))
}

/// A dual-feasible starting basis, so no phase 1 is needed: both bounds of cable `i` (and,
/// for `D = 2`, the lower bound of cable `j`), for the cable (pair) whose null-space rows
/// span `R^D` best. `y = (1/2, 1/2, 0)` solves the equality rows because `g_2i = -g_2i+1`;
/// the basis is non-singular iff the rows span `R^D` (for an orthonormal basis some pair
/// has `|det| >= 1/sqrt(32)`, far from `PIVOT`: `inverse` checks it anyway).
fn start<const M: usize>(a: &[[f64; M]; N]) -> [usize; M] {
    let mut basis = [0; M];
    let mut best = f64::NEG_INFINITY;
    for i in 0..8 {
        if M == 2 {
            let v = a[2 * i][1].abs();
            if v > best {
                (best, basis[0], basis[1]) = (v, 2 * i, 2 * i + 1);
            }
            continue;
        }
        for j in 0..8 {
            let (p, q) = (&a[2 * i], &a[2 * j]);
            let v = (p[1] * q[M - 1] - p[M - 1] * q[1]).abs();
            if v > best {
                best = v;
                basis[0] = 2 * i;
                basis[1] = 2 * i + 1;
                basis[M - 1] = 2 * j;
            }
        }
    }
    basis
}

/// `B^-1` from the adjugate of `B` padded to `3×3` (identity in the unused corner); `None`
/// when `|det B| < PIVOT` (the entries are of order one, so that is near-singular).
/// Closed form rather than elimination: no pivoting branches on the hot loop.
fn inverse<const M: usize>(b: &[[f64; M]; M]) -> Option<[[f64; M]; M]> {
    let mut m = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for r in 0..M {
        m[r][..M].copy_from_slice(&b[r]);
    }
    let cof = |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    // adj[i][j] = cofactor of m[j][i].
    let adj = [
        [cof(1, 2, 1, 2), -cof(0, 2, 1, 2), cof(0, 1, 1, 2)],
        [-cof(1, 2, 0, 2), cof(0, 2, 0, 2), -cof(0, 1, 0, 2)],
        [cof(1, 2, 0, 1), -cof(0, 2, 0, 1), cof(0, 1, 0, 1)],
    ];
    let det = m[0][0] * adj[0][0] + m[0][1] * adj[1][0] + m[0][2] * adj[2][0];
    if det.is_nan() || det.abs() < PIVOT {
        return None;
    }
    let d = 1.0 / det;
    Some(std::array::from_fn(|r| std::array::from_fn(|j| adj[r][j] * d)))
}
