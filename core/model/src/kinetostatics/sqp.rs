//! The SQP machinery of inverse kinetostatics (see `inverse.rs` for the problem).
//!
//! Each iteration linearises the dimensionless equilibrium rows `g(theta, s)` and
//! parametrises the linearised equilibria exactly: `G_t` (9×8) has full column rank, so
//! with `n` its left null vector the rotation step must satisfy one scalar equation
//! `(G_theta^T n) · dtheta = -n · g` (a plane in R^3) and the tension step then follows
//! uniquely. What is left is a quadratic programme in the two coordinates `w` of that plane
//! with the sixteen tension bounds as half-planes, solved exactly ([`qp2`]: the interior
//! minimum, else the best clipped point of every edge). No active-set guessing, no cycling,
//! and an empty polygon *proves* the linearisation infeasible.
//!
//! The quadratic model is Gauss–Newton (`|theta + dtheta|^2`: a projection onto the tangent
//! plane, robust, linearly convergent) far from the solution and the exact Lagrangian
//! Hessian near it (the curvature of the equilibrium set `sum lambda_j grad^2 g_j`, from
//! three forward differences of the analytic gradient `G_theta^T lambda`; the theta–s block
//! analytically), which converges quadratically. Where the model is not convex on the
//! plane but one bound is active, only the curvature along that edge matters
//! ([`edge_newton`]); otherwise Gauss–Newton is used, so a step never aims at a maximum.
//! At a vertex (two independent bounds active) the step is fixed by the constraints and
//! converges quadratically under either model.

use super::system::{cable_blocks, equilibrium, Matrix9x3};
use super::Scales;
use crate::geometry::kinematics::{Cables, Pose};
use crate::geometry::robot::Robot;
use crate::geometry::rotation::{exp_so3, skew};
use crate::{Matrix3, Vector3, Vector8, Vector9, N_CABLES};
use nalgebra::{Cholesky, SMatrix, SVector};

type Matrix2 = nalgebra::Matrix2<f64>;
type Vector2 = nalgebra::Vector2<f64>;
type Matrix9x8 = SMatrix<f64, 9, 8>;
type Vector11 = SVector<f64, 11>;
pub(super) type Matrix11 = SMatrix<f64, 11, 11>;
type Matrix11x2 = SMatrix<f64, 11, 2>;
type Matrix3x8 = SMatrix<f64, 3, 8>;

/// Linearisation of the dimensionless equilibrium rows at `(theta, s)`.
pub(super) struct Lin {
    pub g: Vector9,
    /// `dg/dtheta` (global rotation vector: spatial derivative times `J_l(theta)`).
    pub gth: Matrix9x3,
    /// `dg/ds`.
    pub gt: Matrix9x8,
    jl: Matrix3,
    cables: Cables,
}

pub(super) fn row_scales(sc: &Scales) -> Vector9 {
    Vector9::from_fn(|k, _| match k {
        0..=2 => sc.force,
        3..=5 => sc.force * sc.len,
        _ => sc.force * sc.drum,
    })
}

/// Left Jacobian of SO(3): `exp(theta + d) = exp(J_l(theta) d) exp(theta)` to first order.
fn left_jacobian(th: &Vector3) -> Matrix3 {
    let a = th.norm();
    let k = skew(th);
    if a < 1e-6 {
        return Matrix3::identity() + k * 0.5 + k * k * (1.0 / 6.0);
    }
    Matrix3::identity() + k * ((1.0 - a.cos()) / (a * a)) + k * k * ((a - a.sin()) / (a * a * a))
}

pub(super) struct Problem<'a> {
    pub robot: &'a Robot,
    pub sc: Scales,
    pub rs: Vector9,
    /// The point held fixed in F0: the plate origin O1, or with `point` the plate point
    /// `point` (F1) itself, e.g. the sphere centre.
    pub p: Vector3,
    /// `Some(c)`: `p` is where the plate point `c` (F1) must be, so the plate origin moves
    /// with the orientation, `O1 = p - R c` (the end-effector task). `None`: `O1 = p`.
    pub point: Option<Vector3>,
    pub m_ext: Vector3,
    pub lo: f64,
    pub hi: f64,
}

impl Problem<'_> {
    /// The plate pose at rotation vector `th`.
    pub fn pose(&self, th: &Vector3) -> Pose {
        let r = exp_so3(th);
        self.pose_of(r)
    }

    pub fn pose_of(&self, r: Matrix3) -> Pose {
        match self.point {
            Some(c) => Pose { p: self.p - r * c, r },
            None => Pose { p: self.p, r },
        }
    }

    /// `d O1 / d theta` (spatial rotation increment): `O1 = p - R c` moves by
    /// `-(dtheta × R c) = [R c]× dtheta`; zero when the origin itself is held.
    fn origin_rate(&self, r: &Matrix3) -> Matrix3 {
        self.point.map_or(Matrix3::zeros(), |c| skew(&(r * c)))
    }

    pub fn lin(&self, th: &Vector3, s: &Vector8) -> Option<Lin> {
        let r = exp_so3(th);
        let c = self.robot.cables(&self.pose_of(r)).ok()?;
        let t = s * self.sc.force;
        let eq = equilibrium(self.robot, &c, &r, &t, &self.m_ext);
        let jl = left_jacobian(th);
        let dp = self.origin_rate(&r);
        // Total rotation derivative: the direct one plus the one through the moving origin.
        let d_rot = eq.d_pose.fixed_view::<9, 3>(0, 3) + eq.d_pose.fixed_view::<9, 3>(0, 0) * dp;
        let mut gth = Matrix9x3::zeros();
        let mut gt = Matrix9x8::zeros();
        let mut g = Vector9::zeros();
        for k in 0..9 {
            g[k] = eq.e[k] / self.rs[k];
            for j in 0..3 {
                gth[(k, j)] = d_rot[(k, j)] / self.rs[k];
            }
        }
        let gth = gth * jl;
        for i in 0..N_CABLES {
            let u = c.units[i];
            let m = c.anchors_f0[i].cross(&u) / self.sc.len;
            for k in 0..3 {
                gt[(k, i)] = u[k];
                gt[(3 + k, i)] = m[k];
                gt[(6 + k, i)] = self.robot.w_c[(k, i)] / self.sc.drum;
            }
        }
        if !(g.iter().all(|v| v.is_finite()) && gth.iter().all(|v| v.is_finite())) {
            return None;
        }
        Some(Lin {
            g,
            gth,
            gt,
            jl,
            cables: c,
        })
    }

    /// Curvature of `lambda · g`: the Lagrangian Hessian minus the objective's identity.
    /// The theta-theta block by forward differences of the analytic `G_theta^T lambda`, the
    /// theta-s block analytically (each cable's column derivative), the s-s block is zero.
    pub fn curvature(&self, th: &Vector3, s: &Vector8, lin: &Lin, lam: &Vector9) -> Option<Matrix11> {
        let mut h = Matrix11::zeros();
        let base = lin.gth.transpose() * lam;
        let step = 1e-7;
        for j in 0..3 {
            let mut tp = *th;
            tp[j] += step;
            let lp = self.lin(&tp, s)?;
            let d = (lp.gth.transpose() * lam - base) / step;
            for i in 0..3 {
                h[(i, j)] = d[i];
            }
        }
        let sym = h.fixed_view::<3, 3>(0, 0).into_owned();
        let sym = (sym + sym.transpose()) * 0.5;
        h.fixed_view_mut::<3, 3>(0, 0).copy_from(&sym);
        let (lf, lm) = (lam.fixed_rows::<3>(0), lam.fixed_rows::<3>(3));
        let dp = self.origin_rate(&exp_so3(th));
        let mut cross = Matrix3x8::zeros();
        for i in 0..N_CABLES {
            let b = cable_blocks(&lin.cables, i);
            let du = b.du_dth + b.du_dp * dp;
            let dm = b.dm_dth + b.dm_dp * dp;
            let col = lin.jl.transpose() * (du.transpose() * lf + dm.transpose() * lm / self.sc.len);
            cross.set_column(i, &col);
        }
        h.fixed_view_mut::<3, 8>(0, 3).copy_from(&cross);
        h.fixed_view_mut::<8, 3>(3, 0).copy_from(&cross.transpose());
        Some(h)
    }
}

/// One SQP step: the exact minimiser of the quadratic model over the linearised equilibria
/// within the tension bounds, the new multipliers, and whether the step converges
/// quadratically (exact Hessian, or a vertex). `None`: the linearisation has no equilibrium
/// within bounds.
pub(super) fn sqp_step(
    pb: &Problem,
    lin: &Lin,
    th: &Vector3,
    s: &Vector8,
    curv: Option<&Matrix11>,
) -> Option<(Vector11, Vector9, bool)> {
    let qr = lin.gt.qr();
    let q = qr.q();
    let r = qr.r();
    let rmax = r.diagonal().amax();
    if r.diagonal().iter().any(|d| d.abs() <= 1e-10 * rmax) {
        return None;
    }
    // n = (I - Q Q^T) e_k, normalised; |(I - Q Q^T) e_k|^2 = 1 - |Q_k|^2, so the row of Q
    // with the least norm gives the best-conditioned projection.
    let best = (0..9)
        .min_by(|&a, &b| q.row(a).norm_squared().total_cmp(&q.row(b).norm_squared()))
        .unwrap_or(0);
    let mut n = -(q * q.row(best).transpose());
    n[best] += 1.0;
    let n: Vector9 = n.normalize();
    let a = lin.gth.transpose() * n;
    let an2 = a.norm_squared();
    if an2 < 1e-20 {
        return None;
    }
    let dth0 = a * (-n.dot(&lin.g) / an2);
    let basis = plane_basis(&a);
    let solve_t = |v: &Vector9| r.solve_upper_triangular(&(q.transpose() * v));
    let sp = solve_t(&(-(lin.g + lin.gth * dth0)))?;
    let gb = -(lin.gth * basis);
    let mut sw = SMatrix::<f64, 8, 2>::zeros();
    for c in 0..2 {
        let col: Vector9 = gb.column(c).into_owned();
        sw.set_column(c, &solve_t(&col)?);
    }
    let mut z = Matrix11x2::zeros();
    z.fixed_view_mut::<3, 2>(0, 0).copy_from(&basis);
    z.fixed_view_mut::<8, 2>(3, 0).copy_from(&sw);
    let mut dz0 = Vector11::zeros();
    dz0.fixed_rows_mut::<3>(0).copy_from(&dth0);
    dz0.fixed_rows_mut::<8>(3).copy_from(&sp);
    let mut grad = Vector11::zeros();
    grad.fixed_rows_mut::<3>(0).copy_from(th);
    // Quadratic model in w: exact Hessian if it is convex on the plane, else Gauss–Newton.
    let mut hess = Matrix11::zeros();
    for k in 0..3 {
        hess[(k, k)] = 1.0;
    }
    let mut half_a = [Vector2::zeros(); 2 * N_CABLES];
    let mut half_b = [0.0; 2 * N_CABLES];
    for i in 0..N_CABLES {
        let row = Vector2::new(sw[(i, 0)], sw[(i, 1)]);
        let base = s[i] + sp[i];
        half_a[2 * i] = row;
        half_b[2 * i] = pb.hi - base;
        half_a[2 * i + 1] = -row;
        half_b[2 * i + 1] = base - pb.lo;
    }
    let model =
        |h: &Matrix11| -> (Matrix2, Vector2) { (z.transpose() * h * z, z.transpose() * (h * dz0 + grad)) };
    let (q_gn, c_gn) = model(&hess);
    let hess_n = curv.map(|c| hess + c);
    let mut newton = false;
    let w = match hess_n.map(|h| (h, model(&h))) {
        Some((h, (q2, c2))) if q2[(0, 0)] > 1e-9 && q2.determinant() > 1e-12 * q2.norm_squared() => {
            hess = h;
            newton = true;
            qp2(&q2, &c2, &half_a, &half_b)?
        }
        other => {
            let w = qp2(&q_gn, &c_gn, &half_a, &half_b)?;
            // The plane model is not convex, but on a single active bound only the curvature
            // along that edge matters: take the Newton step along the edge if it is convex.
            match other.and_then(|(h, (q2, c2))| edge_newton(&q2, &c2, &half_a, &half_b, &w).map(|w| (h, w)))
            {
                Some((h, wn)) => {
                    hess = h;
                    newton = true;
                    wn
                }
                None => w,
            }
        }
    };
    // At a vertex of the polygon (two independent bounds active) the step is fixed by the
    // linearised constraints alone: it converges quadratically whatever the model.
    newton = newton || at_vertex(&half_a, &half_b, &w);
    let dz = dz0 + z * w;
    // Multipliers from the model's stationarity on theta and on the free tensions,
    // hess dz + grad + G^T lambda = 0 on those rows (consistent at the QP solution).
    let rhs = -(hess * dz + grad);
    let free = |i: usize| {
        let si = s[i] + dz[3 + i];
        si > pb.lo + 1e-10 && si < pb.hi - 1e-10
    };
    let lam = if (0..N_CABLES).all(free) {
        // No bound active: G_t^T lambda = rhs_s fixes lambda up to the null vector n
        // (lambda = Q R^-T rhs_s + sigma n), and the theta rows fix sigma.
        let rhs_s: SVector<f64, 8> = rhs.fixed_rows::<8>(3).into_owned();
        let base = r.transpose().solve_lower_triangular(&rhs_s).map(|y| q * y);
        base.map_or_else(Vector9::zeros, |base| {
            let rt = rhs.fixed_rows::<3>(0) - lin.gth.transpose() * base;
            base + n * (a.dot(&rt) / an2)
        })
    } else {
        let mut a_ls = SMatrix::<f64, 11, 9>::zeros();
        let mut b_ls = Vector11::zeros();
        for row in 0..11 {
            if row < 3 || free(row - 3) {
                let g_row = if row < 3 {
                    lin.gth.column(row).transpose()
                } else {
                    lin.gt.column(row - 3).transpose()
                };
                a_ls.set_row(row, &g_row);
                b_ls[row] = rhs[row];
            }
        }
        let mut ata = a_ls.transpose() * a_ls;
        let dmax = ata.diagonal().amax().max(1e-300);
        for k in 0..9 {
            ata[(k, k)] += 1e-14 * dmax;
        }
        Cholesky::new(ata)
            .map(|c| c.solve(&(a_ls.transpose() * b_ls)))
            .unwrap_or_else(Vector9::zeros)
    };
    Some((dz, lam, newton))
}

/// Orthonormal basis (3×2) of the plane orthogonal to `a`.
fn plane_basis(a: &Vector3) -> SMatrix<f64, 3, 2> {
    let an = a.normalize();
    let k = an.iamin();
    let e = Vector3::from_fn(|i, _| if i == k { 1.0 } else { 0.0 });
    let b1 = an.cross(&e).normalize();
    let b2 = an.cross(&b1);
    SMatrix::<f64, 3, 2>::from_columns(&[b1, b2])
}

/// Two half-planes with non-parallel normals are active at `w`.
fn at_vertex(a: &[Vector2; 16], b: &[f64; 16], w: &Vector2) -> bool {
    let on = |j: usize| (a[j].dot(w) - b[j]).abs() <= 1e-10 * (1.0 + b[j].abs()) && a[j].norm() > 1e-14;
    (0..16).filter(|&j| on(j)).any(|j| {
        (0..16).filter(|&k| on(k)).any(|k| {
            let (x, y) = (a[j], a[k]);
            (x.x * y.y - x.y * y.x).abs() > 1e-6 * x.norm() * y.norm()
        })
    })
}

/// With exactly one half-plane active at `w`, the minimiser of the model along that edge,
/// if the model is convex along it (clipped to the other half-planes).
fn edge_newton(qm: &Matrix2, c: &Vector2, a: &[Vector2; 16], b: &[f64; 16], w: &Vector2) -> Option<Vector2> {
    let on = |j: usize| (a[j].dot(w) - b[j]).abs() <= 1e-10 * (1.0 + b[j].abs()) && a[j].norm() > 1e-14;
    // Both strands of a loop with a free sphere carry the same tension, so their bounds are
    // the same line: active half-planes with parallel normals make one edge.
    let parallel = |j: usize, k: usize| {
        let (x, y) = (a[j], a[k]);
        (x.x * y.y - x.y * y.x).abs() <= 1e-9 * x.norm() * y.norm() && x.dot(&y) > 0.0
    };
    let j = (0..16).find(|&j| on(j))?;
    if (0..16).any(|k| on(k) && !parallel(j, k)) {
        return None;
    }
    let d = Vector2::new(-a[j].y, a[j].x) / a[j].norm();
    let dqd = d.dot(&(qm * d));
    if dqd <= 1e-9 * qm.norm() {
        return None;
    }
    let tau = -d.dot(&(qm * w + c)) / dqd;
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in (0..16).filter(|&k| !(on(k) && parallel(j, k))) {
        let ad = a[k].dot(&d);
        let slack = b[k] - a[k].dot(w);
        if ad > 1e-15 {
            hi = hi.min(slack / ad);
        } else if ad < -1e-15 {
            lo = lo.max(slack / ad);
        }
    }
    (lo <= hi).then(|| w + d * tau.clamp(lo.min(0.0), hi.max(0.0)))
}

/// Minimises `w^T Q w / 2 + c^T w` (Q positive definite) over `{w : a_j · w <= b_j}`.
/// The minimum of a convex quadratic over a polygon is the interior minimum or lies on an
/// edge: try the former, then the best clipped point of every edge. `None`: empty polygon.
fn qp2(qm: &Matrix2, c: &Vector2, a: &[Vector2; 16], b: &[f64; 16]) -> Option<Vector2> {
    const TOL: f64 = 1e-12;
    let obj = |w: &Vector2| 0.5 * w.dot(&(qm * w)) + c.dot(w);
    let feasible = |w: &Vector2| (0..16).all(|j| a[j].dot(w) <= b[j] + TOL * (1.0 + b[j].abs()));
    if let Some(w) = qm.try_inverse().map(|qi| -(qi * c)) {
        if feasible(&w) {
            return Some(w);
        }
    }
    let mut best: Option<(f64, Vector2)> = None;
    for j in 0..16 {
        let an = a[j].norm();
        if an < 1e-14 {
            if b[j] < -TOL * (1.0 + b[j].abs()) {
                return None;
            }
            continue;
        }
        let w0 = a[j] * (b[j] / (an * an));
        let d = Vector2::new(-a[j].y, a[j].x) / an;
        let dqd = d.dot(&(qm * d));
        let mut tau = if dqd > 0.0 {
            -d.dot(&(qm * w0 + c)) / dqd
        } else {
            0.0
        };
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        let mut empty = false;
        for k in 0..16 {
            if k == j {
                continue;
            }
            let ad = a[k].dot(&d);
            let slack = b[k] + TOL * (1.0 + b[k].abs()) - a[k].dot(&w0);
            if ad.abs() < 1e-15 {
                if slack < 0.0 {
                    empty = true;
                    break;
                }
            } else if ad > 0.0 {
                hi = hi.min(slack / ad);
            } else {
                lo = lo.max(slack / ad);
            }
        }
        if empty || lo > hi {
            continue;
        }
        tau = tau.clamp(lo, hi);
        let w = w0 + d * tau;
        let v = obj(&w);
        if best.is_none_or(|(bv, _)| v < bv) {
            best = Some((v, w));
        }
    }
    best.map(|(_, w)| w)
}

/// Bounded Levenberg–Marquardt on `|g|^2 + rho |theta|^2` with `s` clamped to its bounds:
/// the nearest equilibrium when none is feasible (a tiny `rho` picks the least tilt among
/// equally good ones). Returns the final max-norm residual.
pub(super) fn nearest(
    pb: &Problem,
    th: &mut Vector3,
    s: &mut Vector8,
    iterations: &mut usize,
    stop_stalled: bool,
) -> f64 {
    const RHO: f64 = 1e-8;
    let sr = RHO.sqrt();
    let merit = |g: &Vector9, th: &Vector3| g.norm_squared() + RHO * th.norm_squared();
    let Some(mut lin) = pb.lin(th, s) else {
        return f64::INFINITY;
    };
    let mut mu = 1e-4;
    // With `stop_stalled`: merits of the last STALL accepted iterates. A run still far
    // from balancing (|g| > STALL_G) that gained less than 5 % over them has stalled at a
    // positive residual. A run heading for a zero residual converges superlinearly and never looks
    // like that; stopping the others early makes "nothing balances here" cheap (it was
    // most of the cost of such a point, 17 local solves: 3.3 → 1.0 ms, with the same
    // verdict on 8,232 points of 24 arrangements, BENCHMARKS.md). The residual reported for
    // an infeasible solve is then that of the stalled iterate, not a fully converged one.
    const STALL: usize = 5;
    const STALL_G: f64 = 1e-6;
    let mut recent = [f64::INFINITY; STALL];
    for k in 0..200 {
        recent[k % STALL] = merit(&lin.g, th);
        if stop_stalled
            && k >= STALL
            && recent[k % STALL] > 0.95 * recent[(k + 1) % STALL]
            && lin.g.amax() > STALL_G
        {
            break;
        }
        *iterations += 1;
        let mut jm = SMatrix::<f64, 12, 11>::zeros();
        jm.fixed_view_mut::<9, 3>(0, 0).copy_from(&lin.gth);
        jm.fixed_view_mut::<9, 8>(0, 3).copy_from(&lin.gt);
        let mut res = SVector::<f64, 12>::zeros();
        res.fixed_rows_mut::<9>(0).copy_from(&lin.g);
        for k in 0..3 {
            jm[(9 + k, k)] = sr;
            res[9 + k] = sr * th[k];
        }
        let grad = jm.transpose() * res;
        let mut a = jm.transpose() * jm;
        let mut rhs = -grad;
        for i in 0..N_CABLES {
            let k = 3 + i;
            let blocked =
                (s[i] <= pb.lo + 1e-14 && grad[k] > 0.0) || (s[i] >= pb.hi - 1e-14 && grad[k] < 0.0);
            if blocked {
                for c in 0..11 {
                    a[(k, c)] = 0.0;
                    a[(c, k)] = 0.0;
                }
                a[(k, k)] = 1.0;
                rhs[k] = 0.0;
            }
        }
        let m0 = merit(&lin.g, th);
        let mut accepted = false;
        while mu < 1e12 {
            let mut ad = a;
            for k in 0..11 {
                ad[(k, k)] += mu * a[(k, k)].max(1e-12);
            }
            let Some(dz) = Cholesky::new(ad).map(|c| c.solve(&rhs)) else {
                mu *= 4.0;
                continue;
            };
            let thn = *th + dz.fixed_rows::<3>(0);
            let sn = Vector8::from_fn(|i, _| (s[i] + dz[3 + i]).clamp(pb.lo, pb.hi));
            if let Some(ln) = pb.lin(&thn, &sn) {
                if merit(&ln.g, &thn) < m0 {
                    let small = (thn - *th).amax() < 1e-14 && (sn - *s).amax() < 1e-14;
                    *th = thn;
                    *s = sn;
                    lin = ln;
                    mu = (mu / 3.0).max(1e-12);
                    accepted = !small;
                    break;
                }
            }
            mu *= 4.0;
        }
        if !accepted {
            break;
        }
    }
    lin.g.amax()
}
