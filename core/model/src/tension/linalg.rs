//! Small dense linear algebra on fixed-size matrices: Householder QR with the reflectors
//! kept, triangular solves and a cheap rank certificate.
//!
//! Why hand-written: nalgebra's fixed-size SVD of a 6×8 matrix costs more than the whole
//! budget of a min-norm solve (`BENCHMARKS.md`). A Householder QR of `W_TPᵀ` (8×6) gives
//! the same null space and minimum-norm particular solution for a fraction of it; the SVD is
//! kept as the fallback for the (rare) case where the QR cannot certify full rank.
//! Everything lives on the stack and is generic over const sizes, so the same code
//! serves the 8×6 and 9×8 decompositions and the sub-problems of BVLS and NNLS.

use nalgebra::{SMatrix, SVector};

/// Householder QR `A = Q [R; 0]` of an M×N matrix, with the reflectors kept so that `Q`
/// and `Qᵀ` can be applied to vectors without ever forming `Q`.
///
/// Columns are reflected in order without pivoting; `K = min(M, N)` reflectors are used.
/// Stored as plain column arrays so the inner loops are slice operations the compiler
/// vectorises without bounds checks.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Householder<const M: usize, const N: usize> {
    /// Column j of the reduced matrix: `R` in rows `0..=j`, zero below.
    cols: [[f64; M]; N],
    /// Reflector k: `H_k = I - beta_k v_k v_kᵀ` with `v_k[i] = 0` for `i < k`.
    v: [[f64; M]; N],
    beta: [f64; N],
}

/// Dot product with four independent accumulators: a plain `sum()` is one serial chain
/// of dependent additions (latency bound, and the compiler may not reassociate floats);
/// four chains let the adds overlap. The order is fixed, so results are deterministic.
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        acc[0] += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

#[inline(always)]
fn axpy(f: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi -= f * xi;
    }
}

impl<const M: usize, const N: usize> Householder<M, N> {
    /// Number of reflectors.
    const K: usize = if M < N { M } else { N };

    /// Factorises `a`. Inlined so the result is built in the caller's frame rather than
    /// copied out (the struct is ~800 bytes and the copy showed up in profiles).
    #[inline(always)]
    pub fn new(a: &SMatrix<f64, M, N>) -> Self {
        let mut cols = [[0.0; M]; N];
        for (j, c) in cols.iter_mut().enumerate() {
            c.copy_from_slice(a.column(j).as_slice());
        }
        let mut v = [[0.0; M]; N];
        let mut beta = [0.0; N];
        for k in 0..Self::K {
            let (head, tail) = cols.split_at_mut(k + 1);
            let ck = &mut head[k];
            let s = dot(&ck[k..], &ck[k..]);
            if s == 0.0 {
                continue; // zero column below the diagonal: H_k = I (beta 0)
            }
            let norm = s.sqrt();
            // Reflect onto -sign(a_kk) |x| e_k so that v_k never cancels.
            let alpha = if ck[k] > 0.0 { -norm } else { norm };
            let vk = &mut v[k];
            vk[k..].copy_from_slice(&ck[k..]);
            vk[k] -= alpha;
            let b = 2.0 / (s - ck[k] * ck[k] + vk[k] * vk[k]);
            beta[k] = b;
            // Full-length loops: v_k is zero above row k, so rows < k are untouched, and
            // fixed-length loops vectorise where `k..` slices would not.
            for cj in tail.iter_mut() {
                let f = b * dot(vk, cj);
                axpy(f, vk, cj);
            }
            ck[k] = alpha;
            ck[k + 1..].fill(0.0);
        }
        Self { cols, v, beta }
    }

    /// `R[i, j]`.
    #[inline(always)]
    pub fn r(&self, i: usize, j: usize) -> f64 {
        self.cols[j][i]
    }

    #[inline(always)]
    fn reflect(&self, k: usize, x: &mut [f64; M]) {
        let f = self.beta[k] * dot(&self.v[k], x);
        axpy(f, &self.v[k], x);
    }

    /// `x ← Qᵀ x`.
    pub fn apply_qt(&self, x: &mut SVector<f64, M>) {
        let mut a: [f64; M] = (*x).into();
        for k in 0..Self::K {
            self.reflect(k, &mut a);
        }
        *x = a.into();
    }

    /// `x ← Q x`.
    #[cfg(test)]
    pub fn apply_q(&self, x: &mut SVector<f64, M>) {
        let mut a: [f64; M] = (*x).into();
        for k in (0..Self::K).rev() {
            self.reflect(k, &mut a);
        }
        *x = a.into();
    }

    /// `x_p ← Q x_p` for several vectors in one pass over the reflectors: the independent
    /// dot products overlap, which is most of the cost for such short vectors.
    #[inline(always)]
    pub fn apply_q_many<const P: usize>(&self, xs: &mut [[f64; M]; P]) {
        for k in (0..Self::K).rev() {
            let v = &self.v[k];
            let mut f = [0.0; P];
            for (fp, x) in f.iter_mut().zip(xs.iter()) {
                *fp = self.beta[k] * dot(v, x);
            }
            for (fp, x) in f.iter().zip(xs.iter_mut()) {
                axpy(*fp, v, x);
            }
        }
    }

    /// Solves `R[..n, ..n] z = c[..n]` (back substitution) into `z[..n]`; `None` when a
    /// diagonal entry is zero or the result is not finite.
    pub fn solve_r(&self, n: usize, c: &SVector<f64, M>, z: &mut SVector<f64, N>) -> Option<()> {
        for i in (0..n).rev() {
            let mut s = c[i];
            for j in i + 1..n {
                s -= self.cols[j][i] * z[j];
            }
            z[i] = s / self.cols[i][i];
            if !z[i].is_finite() {
                return None;
            }
        }
        Some(())
    }

    /// Solves `R[..n, ..n]ᵀ y = c[..n]` (forward substitution) into `y[..n]`.
    #[cfg(test)]
    pub fn solve_rt(&self, n: usize, c: &SVector<f64, N>, y: &mut SVector<f64, M>) -> Option<()> {
        for i in 0..n {
            let s = c[i] - dot(&self.cols[i][..i], &y.as_slice()[..i]);
            y[i] = s / self.cols[i][i];
            if !y[i].is_finite() {
                return None;
            }
        }
        Some(())
    }

    /// The inverse of the leading `n×n` block of `R`, if that block certifiably has
    /// `sigma_min > tol * sigma_max`; column-major, `inv[j][i] = (R^-1)_ij` (upper
    /// triangular, so column j has entries `0..=j`).
    ///
    /// Uses `sigma_max <= |R|_F` and `sigma_min >= 1 / |R^-1|_F`, so a `Some` answer
    /// guarantees the SVD with relative tolerance `tol` would report full rank: the
    /// fast path never disagrees with the SVD in that direction. `None` only means "not
    /// certified" (the bound is loose by at most a factor `n`), and callers then fall back
    /// to the SVD. The inverse is returned because callers need `R^-1` or `R^-T` applied
    /// to a vector anyway, and a matrix-vector product is cheaper than a substitution.
    pub fn certified_inverse(&self, n: usize, tol: f64) -> Option<[[f64; N]; N]> {
        let mut r_f2 = 0.0;
        let mut d = [0.0f64; N];
        for (j, c) in self.cols.iter().enumerate().take(n) {
            r_f2 += dot(&c[..=j], &c[..=j]);
            d[j] = 1.0 / c[j];
        }
        // Column j of R^-1 solves R x = e_j: x_j = 1 / r_jj, then upwards.
        let mut inv = [[0.0f64; N]; N];
        let mut inv_f2 = 0.0;
        for j in 0..n {
            let x = &mut inv[j];
            x[j] = d[j];
            for i in (0..j).rev() {
                let mut s = 0.0;
                for (c, xl) in self.cols[i + 1..=j].iter().zip(&x[i + 1..=j]) {
                    s += c[i] * xl;
                }
                x[i] = -s * d[i];
            }
            inv_f2 += dot(&x[..=j], &x[..=j]);
        }
        // Written so that NaN / infinity (a zero pivot) fails the test.
        ((r_f2 * inv_f2) * tol * tol < 1.0).then_some(inv)
    }

    /// Whether [`Self::certified_inverse`] succeeds.
    #[cfg(test)]
    pub fn certify_full_rank(&self, n: usize, tol: f64) -> bool {
        self.certified_inverse(n, tol).is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample<const M: usize, const N: usize>(seed: u64) -> SMatrix<f64, M, N> {
        let mut s = seed;
        SMatrix::from_fn(|_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
    }

    #[test]
    fn qr_reconstructs_and_q_is_orthogonal() {
        let a = sample::<8, 6>(7);
        let h = Householder::new(&a);
        // Q R == A, column by column: Q [r_j] must give a_j.
        for j in 0..6 {
            let mut x = SVector::<f64, 8>::zeros();
            for i in 0..8 {
                x[i] = h.r(i, j);
            }
            h.apply_q(&mut x);
            assert!((x - a.column(j)).norm() < 1e-13);
        }
        // Qᵀ Q x == x.
        let mut x = SVector::<f64, 8>::from_fn(|i, _| i as f64 - 3.0);
        let x0 = x;
        h.apply_q(&mut x);
        assert!((x.norm() - x0.norm()).abs() < 1e-13);
        h.apply_qt(&mut x);
        assert!((x - x0).norm() < 1e-13);
    }

    #[test]
    fn certificate_matches_svd_direction() {
        let a = sample::<9, 8>(3);
        assert!(Householder::new(&a).certify_full_rank(8, 1e-10));
        // Make column 7 a combination of columns 0 and 1: rank 7, never certified.
        let mut b = a;
        let c = a.column(0) * 0.3 - a.column(1) * 1.7;
        b.set_column(7, &c);
        assert!(!Householder::new(&b).certify_full_rank(8, 1e-10));
    }

    #[test]
    fn triangular_solves() {
        let a = sample::<6, 6>(11);
        let h = Householder::new(&a);
        let c = SVector::<f64, 6>::from_fn(|i, _| 1.0 + i as f64);
        let mut z = SVector::<f64, 6>::zeros();
        h.solve_r(6, &c, &mut z).unwrap();
        let r = SMatrix::<f64, 6, 6>::from_fn(|i, j| h.r(i, j));
        assert!((r * z - c).norm() < 1e-10);
        let mut y = SVector::<f64, 6>::zeros();
        h.solve_rt(6, &c, &mut y).unwrap();
        assert!((r.transpose() * y - c).norm() < 1e-10);
    }
}
