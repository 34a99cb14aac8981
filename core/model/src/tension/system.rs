//! The linear system of one mode at one pose, its tolerances, and its decomposition into
//! a minimum-norm particular solution plus an orthonormal null-space basis.
//!
//! Both modes are stored as a 9×8 matrix whose unused rows are zero (Plate: rows 6..9).
//! Zero rows change neither the least-squares solution, nor the null space, nor any
//! residual, so every algorithm below is written once for "up to 9 rows".

use super::linalg::Householder;
use crate::{Matrix9x8, Vector8, Vector9};
use nalgebra::SMatrix;

/// Relative tolerance on singular values: `sigma_i > TOL_RANK * sigma_max` counts as rank.
/// A direction this weak would need tensions ~1e10 times the wrench to use it, so treating
/// it as null space (and then as an inconsistency if the wrench needs it) is the honest
/// answer for cables that can only carry `t_max`.
pub(crate) const TOL_RANK: f64 = 1e-10;
/// Relative tolerance of the equations, `|A t + w| <= TOL_EQ * (|w| + t_max)`.
pub(crate) const TOL_EQ: f64 = 1e-9;
/// Relative tolerance of the bounds during the search, times `max(|t_min|, |t_max|)`: the
/// search may return points up to this far outside (on a relaxed bound), acceptance allows
/// four times as much, and results are clamped into the exact bounds and re-verified. Small
/// enough that the clamp moves the equations by far less than `TOL_EQ`.
pub(crate) const TOL_BOUND: f64 = 1e-11;

/// `A t + w = 0` over the first `rows` rows of a 9×8 `A` (borrowed from the evaluation:
/// no copy on the fast paths). Rows `rows..9` are ignored; code that needs them to be zero
/// (the SVD, BVLS, the improved closed form) takes a [`System::padded`] copy.
#[derive(Debug, Clone, Copy)]
pub(crate) struct System<'a> {
    pub a: &'a Matrix9x8,
    pub w: &'a Vector9,
    /// 6 (Plate) or 9 (Full); other values are only used by tests (generic SVD path).
    pub rows: usize,
}

impl System<'_> {
    /// `|A t + w|` over the live rows.
    pub fn residual(&self, t: &Vector8) -> f64 {
        match self.rows {
            6 => (self.a.fixed_rows::<6>(0) * t + self.w.fixed_rows::<6>(0)).norm(),
            9 => (self.a * t + self.w).norm(),
            r => (self.a * t + self.w).rows(0, r).norm(),
        }
    }

    /// `|w|` over the live rows.
    pub fn w_norm(&self) -> f64 {
        self.w.rows(0, self.rows).norm()
    }

    /// Copies of `A` and `w` with the ignored rows zeroed.
    pub fn padded(&self) -> (Matrix9x8, Vector9) {
        let (mut a, mut w) = (*self.a, *self.w);
        for i in self.rows..9 {
            a.row_mut(i).fill(0.0);
            w[i] = 0.0;
        }
        (a, w)
    }
}

/// Tension bounds with the tolerances derived from them, computed once per robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Limits {
    pub lo: f64,
    pub hi: f64,
    /// Mid-range tension `t_m` of the closed-form methods.
    pub mid: f64,
    /// Absolute bound tolerance used while searching (tension units).
    pub tol_b: f64,
    /// `max(|t_min|, |t_max|)`: feasible `|t| <= sqrt(8) * scale`.
    pub scale: f64,
}

impl Limits {
    pub fn new(lo: f64, hi: f64) -> Self {
        let scale = lo.abs().max(hi.abs());
        Self {
            lo,
            hi,
            mid: 0.5 * (lo + hi),
            tol_b: TOL_BOUND * scale,
            scale,
        }
    }

    /// Equation tolerance for a system: `TOL_EQ * (|w| + t_max)`.
    pub fn tol_eq(&self, sys: &System) -> f64 {
        TOL_EQ * (sys.w_norm() + self.hi)
    }

    /// Every entry within the bounds, up to four times the search tolerance (the search
    /// lands exactly on relaxed bounds, give or take round-off).
    pub fn within(&self, t: &Vector8) -> bool {
        let tol = 4.0 * self.tol_b;
        t.iter().all(|&x| x >= self.lo - tol && x <= self.hi + tol)
    }

    /// Entries clamped into the exact bounds.
    pub fn clamp(&self, t: &Vector8) -> Vector8 {
        t.map(|x| x.clamp(self.lo, self.hi))
    }

    /// `min_i min(t_i - t_min, t_max - t_i)`.
    pub fn margin(&self, t: &Vector8) -> f64 {
        t.iter()
            .map(|&x| (x - self.lo).min(self.hi - x))
            .fold(f64::INFINITY, f64::min)
    }

    /// Clamps a candidate and accepts it only if it still satisfies the equations: the
    /// single place where "feasible" is decided, so a reported solution always verifies.
    pub fn accept(&self, sys: &System, t: &Vector8) -> Option<Vector8> {
        if !self.within(t) {
            return None;
        }
        let t = self.clamp(t);
        (sys.residual(&t) <= self.tol_eq(sys)).then_some(t)
    }
}

/// `t = t_p + N lambda`: `t_p` the minimum-norm least-squares solution of `A t = -w`
/// (orthogonal to the null space), `N` an orthonormal basis of `ker A`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Decomp {
    pub t_p: Vector8,
    /// Columns `0..dim` span `ker A`; the rest are zero.
    pub null: SMatrix<f64, 8, 8>,
    pub dim: usize,
    pub rank: usize,
    /// `|A t_p + w|`: zero (to tolerance) iff the equations are consistent.
    pub residual: f64,
}

impl Decomp {
    /// `t_p + N lambda` for the first `dim` entries of `lambda`.
    pub fn point(&self, lambda: &Vector8) -> Vector8 {
        let mut t = self.t_p;
        for k in 0..self.dim {
            t += self.null.column(k) * lambda[k];
        }
        t
    }

    /// Coordinates of the projection of `x` on the null space: `Nᵀ x`.
    pub fn coords(&self, x: &Vector8) -> Vector8 {
        let mut l = Vector8::zeros();
        for k in 0..self.dim {
            l[k] = self.null.column(k).dot(x);
        }
        l
    }
}

/// Decomposes a system: QR fast paths for the two shapes the solver meets (6 rows of
/// full rank, 9 rows of rank 8), certified against the SVD rank criterion; SVD otherwise.
pub(crate) fn decompose(sys: &System) -> Decomp {
    let fast = match sys.rows {
        6 => plate_qr(sys),
        9 => full_qr(sys),
        _ => None,
    };
    fast.unwrap_or_else(|| svd_decompose(sys))
}

/// `A_6ᵀ = Q [R; 0]` (8×6): `A_6 = [Rᵀ 0] Qᵀ`, so `t_p = Q [R^-T (-w); 0]` and the last
/// two columns of `Q` span the null space. Consistent by construction (full row rank).
fn plate_qr(sys: &System) -> Option<Decomp> {
    let at = SMatrix::<f64, 8, 6>::from_fn(|i, j| sys.a[(j, i)]);
    let h = Householder::new(&at);
    let inv = h.certified_inverse(6, TOL_RANK)?;
    // y = R^-T (-w): (R^-T)_ij = (R^-1)_ji, nonzero for j <= i.
    let mut xs = [[0.0; 8]; 3];
    for (i, col) in inv.iter().enumerate().take(6) {
        xs[0][i] = -dot_prefix(&col[..=i], sys.w.as_slice());
    }
    xs[1][6] = 1.0;
    xs[2][7] = 1.0;
    h.apply_q_many(&mut xs);
    let t_p = Vector8::from(xs[0]);
    if !t_p.iter().all(|x| x.is_finite()) {
        return None;
    }
    let mut null = SMatrix::<f64, 8, 8>::zeros();
    null.set_column(0, &Vector8::from(xs[1]));
    null.set_column(1, &Vector8::from(xs[2]));
    Some(Decomp {
        t_p,
        null,
        dim: 2,
        rank: 6,
        // Full row rank: consistent by construction, up to round-off. Every accepted
        // solution is verified against the equations anyway (`Limits::accept`).
        residual: 0.0,
    })
}

/// `A = Q [R; 0]` (9×8) of full column rank: the least-squares solution is unique
/// (`t = R^-1 (Qᵀ(-w))[..8]`) and the null space is empty.
fn full_qr(sys: &System) -> Option<Decomp> {
    let h = Householder::new(sys.a);
    let inv = h.certified_inverse(8, TOL_RANK)?;
    let mut c = -*sys.w;
    h.apply_qt(&mut c);
    let mut t = Vector8::zeros();
    for (j, col) in inv.iter().enumerate() {
        for i in 0..=j {
            t[i] += col[i] * c[j];
        }
    }
    if !t.iter().all(|x| x.is_finite()) {
        return None;
    }
    Some(Decomp {
        t_p: t,
        null: SMatrix::zeros(),
        dim: 0,
        rank: 8,
        residual: sys.residual(&t),
    })
}

/// `sum_i a_i b_i` over `a`'s length.
fn dot_prefix(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The general path: SVD of the 9×8 matrix (zero rows add zero singular values, so the
/// full 8×8 `V` is available for any row count). Rank: `sigma_i > TOL_RANK * sigma_max`.
fn svd_decompose(sys: &System) -> Decomp {
    let (a, w) = sys.padded();
    let svd = a.svd(true, true);
    let (u, v_t) = match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => (u, v_t),
        // Not reachable for finite input (both were requested); degrade to "no rank".
        _ => return no_rank(sys),
    };
    let s = svd.singular_values;
    let s_max = s.max();
    // Also catches a NaN maximum.
    let has_rank = s_max > 0.0;
    if !has_rank {
        return no_rank(sys);
    }
    let cut = TOL_RANK * s_max;
    let mut t_p = Vector8::zeros();
    let mut null = SMatrix::<f64, 8, 8>::zeros();
    let (mut rank, mut dim) = (0, 0);
    for i in 0..8 {
        let v = v_t.row(i).transpose();
        if s[i] > cut {
            t_p -= v * (u.column(i).dot(&w) / s[i]);
            rank += 1;
        } else {
            null.set_column(dim, &v);
            dim += 1;
        }
    }
    Decomp {
        t_p,
        null,
        dim,
        rank,
        residual: sys.residual(&t_p),
    }
}

/// `A = 0` (or a non-finite matrix): everything is null space.
fn no_rank(sys: &System) -> Decomp {
    let t_p = Vector8::zeros();
    Decomp {
        t_p,
        null: SMatrix::identity(),
        dim: 8,
        rank: 0,
        residual: sys.residual(&t_p),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_system(rows: usize, seed: u64) -> (Matrix9x8, Vector9) {
        let mut s = seed;
        let mut next = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut a = Matrix9x8::zeros();
        let mut w = Vector9::zeros();
        for i in 0..9 {
            for j in 0..8 {
                a[(i, j)] = next();
            }
            w[i] = next();
        }
        // Garbage in the ignored rows: they must not matter.
        for i in rows..9 {
            a.row_mut(i).fill(1e3);
            w[i] = -1e3;
        }
        (a, w)
    }

    /// The QR fast paths and the SVD give the same particular solution and null space.
    #[test]
    fn fast_paths_agree_with_svd() {
        for seed in 0..20 {
            for rows in [6, 9] {
                let (a, w) = random_system(rows, seed);
                let sys = System { a: &a, w: &w, rows };
                let fast = decompose(&sys);
                let slow = svd_decompose(&sys);
                assert_eq!((fast.rank, fast.dim), (slow.rank, slow.dim));
                assert!((fast.t_p - slow.t_p).norm() < 1e-10 * (1.0 + slow.t_p.norm()));
                assert!((fast.residual - slow.residual).abs() < 1e-10);
                // Same null space: the projectors N Nᵀ agree.
                let p = |d: &Decomp| {
                    let n = d.null.columns(0, d.dim).into_owned();
                    &n * n.transpose()
                };
                assert!((p(&fast) - p(&slow)).norm() < 1e-10);
                // Orthonormal, orthogonal to t_p, and really null.
                for k in 0..fast.dim {
                    let n = fast.null.column(k);
                    assert!((n.norm() - 1.0).abs() < 1e-12);
                    assert!(n.dot(&fast.t_p).abs() < 1e-10 * (1.0 + fast.t_p.norm()));
                    assert!((a.fixed_rows::<6>(0) * n).norm() < 1e-12 || rows != 6);
                    assert!((a * n).rows(0, rows).norm() < 1e-12);
                }
            }
        }
    }

    /// A rank-deficient plate system is not certified and goes through the SVD.
    #[test]
    fn rank_deficient_falls_back_to_svd() {
        let (mut a, mut w) = random_system(6, 5);
        let r = a.row(0) * 2.0 - a.row(1);
        a.set_row(5, &r);
        w[5] = 2.0 * w[0] - w[1]; // consistent
        let d = decompose(&System {
            a: &a,
            w: &w,
            rows: 6,
        });
        assert_eq!((d.rank, d.dim), (5, 3));
        assert!(d.residual < 1e-12);
        w[5] += 1.0; // inconsistent now
        assert!(
            decompose(&System {
                a: &a,
                w: &w,
                rows: 6
            })
            .residual
                > 0.1
        );
    }
}
