//! Stable equilibria that are not least-tilt optima: the equilibrium workspace's fallback.
//!
//! Inverse kinetostatics minimises the tilt over every in-bounds equilibrium and only then
//! looks at stability. Where the least-tilt equilibrium is unstable, a stable one at a larger
//! tilt can still exist, and it is generally *not* a local optimum of that problem (it lies
//! where stability begins), so no restart of the solver reaches it. This scan finds it.
//!
//! With the sphere free (`m_ext = 0`) the wrist rows force each loop's two strands to carry
//! one tension, so at an orientation `R` the equilibrium is `M(R) τ + w(R) = 0`: the 6×5
//! plate columns summed per loop (three loops, two single cables) and the weight's plate
//! wrench. It has a solution iff `d(R) = det [M | w]` vanishes: the two-parameter family of
//! equilibria is the zero surface of `d` in the ball of rotation vectors. The scan lays a
//! cubic lattice over the ball `|θ| <= B`, locates every zero on a lattice edge (regula falsi),
//! solves `τ` there, and tries the in-bounds zeros in order of tilt: the first one the plate
//! stays at (forward kinetostatics from its own motor coordinates comes back to it, all
//! cables taut, stable) is the answer.
//!
//! Resolution: a patch of the surface is found when it crosses a lattice edge, so stable
//! in-bounds patches narrower than about `√3 h` can be missed, and the tilt reported is that
//! of the crossing found, at most `h` above the least stable tilt. The lattice spacing is
//! `h = max(2°, B/10)` and the scan covers tilts up to [`SCAN_MAX_TILT`] (a plate hanging
//! more than 45° off level is no use to an operator), so its cost stays ~10–30 ms a point.

use crate::kinematics::Pose;
use crate::kinetostatics::{forward, ForwardOptions, Guess};
use crate::robot::Robot;
use crate::rotation::{exp_so3, theta_e};
use crate::{Vector3, Vector6, Vector8, N_CABLES};
use nalgebra::{SMatrix, SVD};

type Matrix6 = SMatrix<f64, 6, 6>;
pub(crate) type Matrix6x5 = SMatrix<f64, 6, 5>;
type Vector5 = SMatrix<f64, 5, 1>;

/// Largest tilt (rad) the scan looks at.
pub const SCAN_MAX_TILT: f64 = 45.0 * std::f64::consts::PI / 180.0;

/// A stable in-bounds equilibrium found by the scan, as forward kinetostatics confirmed it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StableFound {
    pub pose: Pose,
    pub tensions: Vector8,
    pub tilt: f64,
}

/// Cable indices of the five independent tensions: loops k = 0..3 (both strands), then the
/// two single cables.
pub(crate) fn groups(robot: &Robot) -> [[Option<usize>; 2]; 5] {
    let mut g = [[None; 2]; 5];
    for (gk, l) in g.iter_mut().zip(robot.loops.iter()) {
        *gk = [Some(l[0]), Some(l[1])];
    }
    let mut singles = (0..N_CABLES).filter(|i| !robot.loops.iter().flatten().any(|c| c == i));
    g[3] = [singles.next(), None];
    g[4] = [singles.next(), None];
    g
}

/// `M(R)` and `w(R)` at rotation vector `th`, the plate origin at `p`.
pub(crate) fn reduced(robot: &Robot, p: &Vector3, th: &Vector3) -> Option<(Matrix6x5, Vector6)> {
    let pose = Pose {
        p: *p,
        r: exp_so3(th),
    };
    let ev = robot.eval(&pose, &Vector3::zeros()).ok()?;
    let mut m = Matrix6x5::zeros();
    for (c, g) in groups(robot).iter().enumerate() {
        for i in g.iter().flatten() {
            for r in 0..6 {
                m[(r, c)] += ev.w[(r, *i)];
            }
        }
    }
    Some((m, ev.w_e.fixed_rows::<6>(0).into_owned()))
}

/// `det [M | w]` at `th` (NaN where the pose cannot be evaluated).
pub(crate) fn det(robot: &Robot, p: &Vector3, th: &Vector3) -> f64 {
    reduced(robot, p, th).map_or(f64::NAN, |(m, w)| {
        let mut a = Matrix6::zeros();
        a.fixed_columns_mut::<5>(0).copy_from(&m);
        a.set_column(5, &w);
        a.determinant()
    })
}

/// The five independent tensions at `th` when `M` has full rank and they balance exactly.
pub(crate) fn tensions_at(robot: &Robot, p: &Vector3, th: &Vector3) -> Option<[f64; 5]> {
    let (m, w) = reduced(robot, p, th)?;
    let svd = SVD::new(m, true, true);
    if svd.singular_values.min() < 1e-9 * svd.singular_values.max() {
        return None;
    }
    let tau: Vector5 = svd.solve(&(-w), 0.0).ok()?;
    let res = (m * tau + w).norm();
    (res <= 1e-6 * (w.norm() + robot.t_max * m.norm())).then(|| std::array::from_fn(|k| tau[k]))
}

/// Zeros of `d` on the edges of the lattice of spacing `h` over the cube of half-width
/// `half` about `centre`, within the ball `|θ| <= bound` (nodes are evaluated out to
/// `bound + 1.8 h`, so edges leaving the ball are seen), each located by [`root_on_edge`].
pub(crate) fn crossings(
    robot: &Robot,
    p: &Vector3,
    bound: f64,
    centre: &Vector3,
    half: f64,
    h: f64,
) -> Vec<Vector3> {
    let m = (half / h).ceil() as i64;
    let side = (2 * m + 1) as usize;
    let at = |i: i64, j: i64, k: i64| centre + Vector3::new(i as f64, j as f64, k as f64) * h;
    let idx =
        |i: i64, j: i64, k: i64| (((i + m) as usize * side) + (j + m) as usize) * side + (k + m) as usize;
    let mut d = vec![f64::NAN; side * side * side];
    for i in -m..=m {
        for j in -m..=m {
            for k in -m..=m {
                let th = at(i, j, k);
                if th.norm() <= bound + 1.8 * h {
                    d[idx(i, j, k)] = det(robot, p, &th);
                }
            }
        }
    }
    let mut out = Vec::new();
    for i in -m..=m {
        for j in -m..=m {
            for k in -m..=m {
                let da = d[idx(i, j, k)];
                for (di, dj, dk) in [(1, 0, 0), (0, 1, 0), (0, 0, 1)] {
                    let (i2, j2, k2) = (i + di, j + dj, k + dk);
                    if i2 > m || j2 > m || k2 > m {
                        continue;
                    }
                    let db = d[idx(i2, j2, k2)];
                    if !(da.is_finite() && db.is_finite()) || da.signum() == db.signum() {
                        continue;
                    }
                    let th = root_on_edge(robot, p, at(i, j, k), at(i2, j2, k2), da, db, h);
                    if th.norm() <= bound {
                        out.push(th);
                    }
                }
            }
        }
    }
    out
}

/// The zero of `d` between lattice nodes `a` and `b` (`d(a) = fa` and `d(b) = fb` of
/// opposite signs), to a bracket of `1e-13 h`.
///
/// Regula falsi with the Illinois modification: superlinear (about eight evaluations where
/// bisection needed forty for the same bracket), and locating these crossings was two
/// thirds of the scan's cost. Where `d` cannot be evaluated, or the secant gives nothing
/// usable, the step is a bisection, so the bracket always shrinks.
fn root_on_edge(
    robot: &Robot,
    p: &Vector3,
    mut a: Vector3,
    mut b: Vector3,
    mut fa: f64,
    mut fb: f64,
    h: f64,
) -> Vector3 {
    let tol = 1e-13 * h;
    // Which end was kept last (-1: a, 1: b), for the Illinois halving.
    let mut kept = 0i8;
    for _ in 0..80 {
        if (b - a).amax() <= tol {
            break;
        }
        let t = fa / (fa - fb);
        let t = if t.is_finite() && t > 0.0 && t < 1.0 {
            t
        } else {
            0.5
        };
        let mut c = a + (b - a) * t;
        let mut fc = det(robot, p, &c);
        if !fc.is_finite() {
            c = (a + b) / 2.0;
            fc = det(robot, p, &c);
        }
        if fc == 0.0 {
            return c;
        }
        if fc.signum() == fa.signum() {
            a = c;
            fa = fc;
            if kept == 1 {
                fb /= 2.0;
            }
            kept = 1;
        } else {
            b = c;
            fb = fc;
            if kept == -1 {
                fa /= 2.0;
            }
            kept = -1;
        }
    }
    (a + b) / 2.0
}

/// The least-tilt stable in-bounds equilibrium the scan finds at plate position `p` with
/// tilt at most `bound` (capped at [`SCAN_MAX_TILT`]), confirmed by forward kinetostatics.
pub fn stable_scan(robot: &Robot, p: &Vector3, bound: f64) -> Option<StableFound> {
    let radius = bound.min(SCAN_MAX_TILT);
    if radius.is_nan() || radius <= 0.0 {
        return None;
    }
    let h = (radius / 10.0).max(2f64.to_radians());
    let mut found = crossings(robot, p, radius, &Vector3::zeros(), radius + h, h);
    found.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let g = groups(robot);
    let phi = Vector3::zeros();
    let opts = ForwardOptions {
        cold_fallback: false,
        ..ForwardOptions::default()
    };
    for th in found {
        let Some(tau) = tensions_at(robot, p, &th) else {
            continue;
        };
        if tau.iter().any(|&t| t < robot.t_min || t > robot.t_max) {
            continue;
        }
        let pose = Pose {
            p: *p,
            r: exp_so3(&th),
        };
        let Ok(q) = robot.motor_coordinates(&pose, &phi) else {
            continue;
        };
        let mut guess = Guess::from_pose(robot, &pose, &phi, &Vector3::zeros());
        for (c, grp) in g.iter().enumerate() {
            for i in grp.iter().flatten() {
                guess.tensions[*i] = tau[c];
            }
        }
        let f = forward(robot, &q, &Vector3::zeros(), &guess, &opts);
        let tilt = theta_e(&f.pose.r);
        let held = f.converged
            && f.n_slack() == 0
            && f.stability.stable
            && (f.pose.p - p).norm() < 1e-6
            && theta_e(&(f.pose.r.transpose() * pose.r)) < 1e-6
            && f.tensions
                .iter()
                .all(|&t| t >= robot.t_min - 1e-9 && t <= robot.t_max + 1e-9)
            && tilt <= bound;
        if held {
            return Some(StableFound {
                pose: f.pose,
                tensions: f.tensions,
                tilt,
            });
        }
    }
    None
}
