//! One plate position's view of the family: the reduced equilibrium, its projection, the
//! tension polygon of a freezing of the directions, its samples, and the forward check.

use super::{Vector5, MAX_NEWTON};
use crate::equilibrium::scan::{groups, held, StableFound};
use cdpr_model::geometry::robot::Robot;
use cdpr_model::geometry::rotation::{exp_so3, skew};
use cdpr_model::geometry::wahba::stationary_rotations;
use cdpr_model::{Matrix3, Vector3, Vector8, N_CABLES};
use nalgebra::{SMatrix, SVector};

type Vector6 = SVector<f64, 6>;
type Matrix6 = SMatrix<f64, 6, 6>;
type Matrix6x8 = SMatrix<f64, 6, 8>;

/// One plate position's data: exit points relative to it, anchors, groups, weight.
pub(super) struct Site<'a> {
    pub robot: &'a Robot,
    d: [Vector3; N_CABLES],
    groups: [[Option<usize>; 2]; 5],
    pub weight: Vector3,
    pub tol: f64,
}

impl<'a> Site<'a> {
    pub(super) fn new(robot: &'a Robot, p: &Vector3) -> Self {
        let weight = robot.gravity_vector() * robot.mass;
        Self {
            robot,
            d: std::array::from_fn(|i| robot.a[i] - p),
            groups: groups(robot),
            weight,
            tol: 1e-10 * weight.norm().max(1e-9),
        }
    }

    pub(super) fn cables(&self, g: usize) -> impl Iterator<Item = usize> + '_ {
        self.groups[g].iter().flatten().copied()
    }

    /// `M(R) τ + w(R)` and its Jacobian in `[δ; τ]`, `δ` a rotation `exp(δ) R` in F0.
    /// The same model as `Robot::eval`: `l = a - p - R b`, columns `[u; (R b) × u]`.
    pub(super) fn residual(&self, r: &Matrix3, tau: &Vector5) -> Option<(Vector6, Matrix6x8)> {
        let mut res = Vector6::zeros();
        let mut j = Matrix6x8::zeros();
        for g in 0..5 {
            for i in self.cables(g) {
                let rb = r * self.robot.b[i];
                let l = self.d[i] - rb;
                let n = l.norm();
                if n < 1e-9 {
                    return None;
                }
                let u = l / n;
                let m = rb.cross(&u);
                let (sr, su) = (skew(&rb), skew(&u));
                let pr = (Matrix3::identity() - u * u.transpose()) * sr / n;
                for k in 0..3 {
                    res[k] += tau[g] * u[k];
                    res[3 + k] += tau[g] * m[k];
                    j[(k, 3 + g)] += u[k];
                    j[(3 + k, 3 + g)] += m[k];
                }
                let jf = pr * tau[g];
                let jm = (su * sr + sr * pr) * tau[g];
                let mut top = j.fixed_view_mut::<3, 3>(0, 0);
                top += jf;
                let mut bottom = j.fixed_view_mut::<3, 3>(3, 0);
                bottom += jm;
            }
        }
        let rc = r * self.robot.center_of_mass;
        let wm = rc.cross(&self.weight);
        for k in 0..3 {
            res[k] += self.weight[k];
            res[3 + k] += wm[k];
        }
        let jw = skew(&self.weight) * skew(&rc);
        let mut bottom = j.fixed_view_mut::<3, 3>(3, 0);
        bottom += jw;
        Some((res, j))
    }

    /// Minimum-norm Newton from `(r, tau)` onto the family, the tensions marked `fixed`
    /// held where they are (at a bound: the edges and vertices of the in-bounds region).
    pub(super) fn project(
        &self,
        mut r: Matrix3,
        mut tau: Vector5,
        fixed: [bool; 5],
    ) -> Option<(Matrix3, Vector5)> {
        for _ in 0..MAX_NEWTON {
            let (res, mut j) = self.residual(&r, &tau)?;
            for (g, _) in fixed.iter().enumerate().filter(|(_, f)| **f) {
                j.set_column(3 + g, &Vector6::zeros());
            }
            if !res.iter().all(|v| v.is_finite()) {
                return None;
            }
            if res.norm() <= self.tol {
                return Some((r, tau));
            }
            let jjt: Matrix6 = j * j.transpose();
            let y = jjt.cholesky()?.solve(&res);
            let step = -(j.transpose() * y);
            let rot = step.fixed_rows::<3>(0).into_owned();
            let s = (0.3 / rot.norm().max(1e-300)).min(1.0);
            r = exp_so3(&(rot * s)) * r;
            tau += step.fixed_rows::<5>(3) * s;
        }
        None
    }

    /// Cable directions with the plate at orientation `r` (`R = I` with the anchors shrunk
    /// to the plate origin when `r` is `None`: the dead-load start).
    pub(super) fn directions(&self, r: Option<&Matrix3>) -> Option<[Vector3; N_CABLES]> {
        let mut u = [Vector3::zeros(); N_CABLES];
        for (i, ui) in u.iter_mut().enumerate() {
            let l = match r {
                Some(r) => self.d[i] - r * self.robot.b[i],
                None => self.d[i],
            };
            let n = l.norm();
            if n < 1e-9 {
                return None;
            }
            *ui = l / n;
        }
        Some(u)
    }

    /// The polygon `{τ in bounds : Σ τ_g u_i = -M g}` in the coordinates `(a, b)` of
    /// `τ = t0 + a n1 + b n2`, each vertex with the bound (line) of the edge leaving it.
    #[allow(clippy::type_complexity)]
    pub(super) fn polygon(
        &self,
        u: &[Vector3; N_CABLES],
    ) -> Option<(Vector5, Vector5, Vector5, Vec<(f64, f64, usize)>)> {
        let mut f = SMatrix::<f64, 3, 5>::zeros();
        for g in 0..5 {
            for i in self.cables(g) {
                let c = f.column(g) + u[i];
                f.set_column(g, &c);
            }
        }
        // tau = t0 + a n1 + b n2 with the plane's basis from three pivot columns (the best
        // conditioned triple): n_k = [-A⁻¹ f_k; e_k] for the two others. (An eigen-
        // decomposition of FᵀF did the same at a third of the whole search's cost.)
        let mut best: Option<(f64, [usize; 3], [usize; 2])> = None;
        for skip1 in 0..5 {
            for skip2 in skip1 + 1..5 {
                let mut piv = [0usize; 3];
                for (slot, c) in piv.iter_mut().zip((0..5).filter(|c| *c != skip1 && *c != skip2)) {
                    *slot = c;
                }
                let a = Matrix3::from_columns(&[f.column(piv[0]), f.column(piv[1]), f.column(piv[2])]);
                let d = a.determinant().abs();
                if best.is_none_or(|(bd, _, _)| d > bd) {
                    best = Some((d, piv, [skip1, skip2]));
                }
            }
        }
        let (d, piv, free) = best?;
        let a = Matrix3::from_columns(&[f.column(piv[0]), f.column(piv[1]), f.column(piv[2])]);
        let scale = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let ai = a.try_inverse().filter(|_| d > 1e-9 * scale.powi(3))?;
        let x0 = ai * (-self.weight);
        let mut t0 = Vector5::zeros();
        let mut n1 = Vector5::zeros();
        let mut n2 = Vector5::zeros();
        let y1 = -(ai * f.column(free[0]));
        let y2 = -(ai * f.column(free[1]));
        for k in 0..3 {
            t0[piv[k]] = x0[k];
            n1[piv[k]] = y1[k];
            n2[piv[k]] = y2[k];
        }
        n1[free[0]] = 1.0;
        n2[free[1]] = 1.0;
        let (lo, hi) = (self.robot.t_min, self.robot.t_max);
        // Line m bounds tension m / 2 from above (m even) or below: a·n1 + b·n2 <= c.
        let line = |m: usize| {
            let k = m / 2;
            if m.is_multiple_of(2) {
                (n1[k], n2[k], hi - t0[k])
            } else {
                (-n1[k], -n2[k], t0[k] - lo)
            }
        };
        // (a, b) are the two free tensions themselves, so the polygon starts as the square
        // of their bounds and is clipped by the pivots' six (Sutherland–Hodgman). Each vertex
        // carries the line of the edge leaving it, so the bounds active at vertex i are its
        // own and its predecessor's.
        let mut poly: Vec<(f64, f64, usize)> = vec![
            (lo, lo, 2 * free[1] + 1),
            (hi, lo, 2 * free[0]),
            (hi, hi, 2 * free[1]),
            (lo, hi, 2 * free[0] + 1),
        ];
        let tol = 1e-9 * (hi - lo);
        for m in piv.iter().flat_map(|k| [2 * k, 2 * k + 1]) {
            let (la, lb, lc) = line(m);
            let f = |x: f64, y: f64| la * x + lb * y - lc;
            let mut next = Vec::with_capacity(poly.len() + 1);
            for (i, &(x, y, e)) in poly.iter().enumerate() {
                let (x2, y2, _) = poly[(i + 1) % poly.len()];
                let (fp, fq) = (f(x, y), f(x2, y2));
                let (inp, inq) = (fp <= tol, fq <= tol);
                if inp {
                    next.push((x, y, e));
                }
                if inp != inq {
                    let s = fp / (fp - fq);
                    let (xi, yi) = (x + s * (x2 - x), y + s * (y2 - y));
                    next.push((xi, yi, if inp { m } else { e }));
                }
            }
            // A zero-length edge (a clip through a vertex): keep the vertex, with the label of
            // the edge that really leaves it.
            let mut j = 1;
            while j < next.len() {
                if (next[j].0 - next[j - 1].0).hypot(next[j].1 - next[j - 1].1) < tol {
                    next[j - 1].2 = next[j].2;
                    next.remove(j);
                } else {
                    j += 1;
                }
            }
            while next.len() > 1 && {
                let (f0, l0) = (next[0], next[next.len() - 1]);
                (f0.0 - l0.0).hypot(f0.1 - l0.1) < tol
            } {
                next.pop();
            }
            poly = next;
            if poly.is_empty() {
                return None;
            }
        }
        Some((t0, n1, n2, poly))
    }

    /// A denser sampling of the same polygon (often a thin sliver): a lattice of `n` steps
    /// on every triangle between its centre and an edge.
    pub(super) fn dense_samples(&self, u: &[Vector3; N_CABLES], n: usize) -> Vec<Vector5> {
        let Some((t0, n1, n2, poly)) = self.polygon(u) else {
            return Vec::new();
        };
        let k = poly.len() as f64;
        let (cx, cy) = poly
            .iter()
            .fold((0.0, 0.0), |s, v| (s.0 + v.0 / k, s.1 + v.1 / k));
        let mut out = Vec::with_capacity(poly.len() * n * n);
        for (m, &(x1, y1, _)) in poly.iter().enumerate() {
            let (x2, y2, _) = poly[(m + 1) % poly.len()];
            // Weights (i, j) on the two vertices, the rest on the centre; the centre and the
            // segment from it to the second vertex belong to the neighbouring triangles.
            for i in 1..=n {
                for j in 0..=(n - i) {
                    let (wi, wj) = (i as f64 / n as f64, j as f64 / n as f64);
                    let a = cx + wi * (x1 - cx) + wj * (x2 - cx);
                    let b = cy + wi * (y1 - cy) + wj * (y2 - cy);
                    out.push(t0 + n1 * a + n2 * b);
                }
            }
        }
        out
    }

    /// Tension samples of the polygon `{τ in bounds : Σ τ_g u_i = -M g}`: its centre,
    /// points half-way to its vertices, and its vertices and edge midpoints exactly, with
    /// the tensions at a bound there marked (held by [`Site::project`]).
    pub(super) fn samples(&self, u: &[Vector3; N_CABLES]) -> Vec<(Vector5, [bool; 5])> {
        let Some((t0, n1, n2, poly)) = self.polygon(u) else {
            return Vec::new();
        };
        let (lo, hi) = (self.robot.t_min, self.robot.t_max);
        let k = poly.len() as f64;
        let (cx, cy) = poly
            .iter()
            .fold((0.0, 0.0), |s, v| (s.0 + v.0 / k, s.1 + v.1 / k));
        let bound_of = |line: usize| if line.is_multiple_of(2) { hi } else { lo };
        let at = |x: f64, y: f64, held: &[usize]| {
            let mut t = t0 + n1 * x + n2 * y;
            let mut fixed = [false; 5];
            for &l in held {
                t[l / 2] = bound_of(l);
                fixed[l / 2] = true;
            }
            (t, fixed)
        };
        let mut out = Vec::with_capacity(1 + 3 * poly.len());
        out.push(at(cx, cy, &[]));
        for (i, &(x, y, e)) in poly.iter().enumerate() {
            let before = poly[(i + poly.len() - 1) % poly.len()].2;
            let (x2, y2, _) = poly[(i + 1) % poly.len()];
            if before != e {
                out.push(at(x, y, &[before, e]));
            } else {
                out.push(at(x, y, &[e]));
            }
            out.push(at(cx + 0.5 * (x - cx), cy + 0.5 * (y - cy), &[]));
            out.push(at((x + x2) / 2.0, (y + y2) / 2.0, &[e]));
        }
        out
    }

    /// The four stationary orientations of the moment balance with frozen directions `u`.
    pub(super) fn wahba(&self, u: &[Vector3; N_CABLES], tau: &Vector5) -> Option<[Matrix3; 4]> {
        let mut x = self.robot.center_of_mass * self.weight.transpose();
        for g in 0..5 {
            for i in self.cables(g) {
                x += self.robot.b[i] * (u[i] * tau[g]).transpose();
            }
        }
        stationary_rotations(&x)
    }

    /// The eight cable tensions of the five independent ones.
    pub(super) fn spread(&self, tau: &Vector5) -> Vector8 {
        let mut t = Vector8::zeros();
        for g in 0..5 {
            for i in self.cables(g) {
                t[i] = tau[g];
            }
        }
        t
    }

    /// How far (N) the tensions are outside their bounds (0 inside).
    pub(super) fn violation(&self, tau: &Vector5) -> f64 {
        tau.iter()
            .map(|&t| (self.robot.t_min - t).max(t - self.robot.t_max).max(0.0))
            .fold(0.0, f64::max)
    }

    pub(super) fn in_bounds(&self, tau: &Vector5) -> bool {
        tau.iter()
            .all(|&t| t >= self.robot.t_min && t <= self.robot.t_max)
    }

    /// Forward kinetostatics from the candidate's own motor coordinates.
    pub(super) fn confirm(&self, p: &Vector3, r: &Matrix3, tau: &Vector5, bound: f64) -> Option<StableFound> {
        held(self.robot, p, r, &self.spread(tau), bound)
    }
}
