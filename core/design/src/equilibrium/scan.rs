//! Stable equilibria that no sample of the family reaches: the equilibrium workspace's last
//! resort ([`crate::equilibrium::family`], step 6).
//!
//! Where every in-bounds equilibrium found under the tilt bound is unstable, a stable one at
//! a larger tilt can still exist. It is generally *not* a local optimum of the least-tilt
//! problem (it lies where stability begins), so no solver start reaches it, and the family's
//! samples can step over it where the sheet's tilt changes fast. This scan finds it.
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
//! `h = max(2°, B/10)` ([`SCAN_STEP`]; 3° would cost 30 % less of the whole search at 20°,
//! but on the default robot's 11³ grid it finds 25 of the 30 points within 20° that 2°
//! finds: the stable patches near the bound are small) and the scan covers tilts up to [`SCAN_MAX_TILT`] (a plate
//! hanging more than 45° off level is no use to an operator), so it costs a few ms a point.

use cdpr_model::geometry::kinematics::Pose;
use cdpr_model::geometry::robot::Robot;
use cdpr_model::geometry::rotation::{exp_so3, theta_e};
use cdpr_model::kinetostatics::{forward, ForwardOptions, Guess};
use cdpr_model::{Matrix3, Vector3, Vector6, Vector8, N_CABLES};
use nalgebra::{SMatrix, SVD};

pub(crate) type Matrix6x5 = SMatrix<f64, 6, 5>;
type Vector5 = SMatrix<f64, 5, 1>;

/// Least lattice spacing (rad) of the scan.
pub const SCAN_STEP: f64 = 2.0 * std::f64::consts::PI / 180.0;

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

/// `M(R)` and `w(R)` at rotation vector `th`, the plate origin at `p`: the plate rows of
/// `Robot::eval` summed per group, computed directly (the scan evaluates thousands of
/// orientations a point, and the wrist rows and the 9×8 matrix are not needed).
pub(crate) fn reduced(robot: &Robot, p: &Vector3, th: &Vector3) -> Option<(Matrix6x5, Vector6)> {
    if !(p.iter().chain(th.iter()).all(|v| v.is_finite())) {
        return None;
    }
    let r = exp_so3(th);
    let mut m = Matrix6x5::zeros();
    for (c, g) in groups(robot).iter().enumerate() {
        for &i in g.iter().flatten() {
            let rb = r * robot.b[i];
            let l = robot.a[i] - p - rb;
            let n = l.norm();
            if n < 1e-9 {
                return None;
            }
            let u = l / n;
            let mo = rb.cross(&u);
            for k in 0..3 {
                m[(k, c)] += u[k];
                m[(3 + k, c)] += mo[k];
            }
        }
    }
    let f = robot.gravity_vector() * robot.mass;
    let mw = (r * robot.center_of_mass).cross(&f);
    Some((m, Vector6::new(f[0], f[1], f[2], mw[0], mw[1], mw[2])))
}

/// `det [M | w]` at `th` (NaN where the pose cannot be evaluated), by Gaussian elimination
/// with partial pivoting on the stack.
pub(crate) fn det(robot: &Robot, p: &Vector3, th: &Vector3) -> f64 {
    let Some((m, w)) = reduced(robot, p, th) else {
        return f64::NAN;
    };
    let mut a = [[0.0f64; 6]; 6];
    for (r, row) in a.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate().take(5) {
            *v = m[(r, c)];
        }
        row[5] = w[r];
    }
    let mut d = 1.0;
    for col in 0..6 {
        let piv = (col..6)
            .max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))
            .unwrap_or(col);
        if a[piv][col] == 0.0 {
            return 0.0;
        }
        if piv != col {
            a.swap(piv, col);
            d = -d;
        }
        d *= a[col][col];
        let pivot = a[col];
        for row in a.iter_mut().skip(col + 1) {
            let f = row[col] / pivot[col];
            for (v, pv) in row.iter_mut().zip(pivot.iter()).skip(col + 1) {
                *v -= f * pv;
            }
        }
    }
    d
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

/// Whether the plate stays at the equilibrium `(p, r)` with these tensions: forward
/// kinetostatics (Newton only, from that pose and tensions) with the motor coordinates of
/// that pose comes back to it, every cable taut and within bounds, stable, tilt within
/// `bound`. The one acceptance test of every equilibrium the workspace reports.
pub(crate) fn held(
    robot: &Robot,
    p: &Vector3,
    r: &Matrix3,
    tensions: &Vector8,
    bound: f64,
) -> Option<StableFound> {
    let phi = Vector3::zeros();
    let pose = Pose { p: *p, r: *r };
    let q = robot.motor_coordinates(&pose, &phi).ok()?;
    let mut guess = Guess::from_pose(robot, &pose, &phi, &Vector3::zeros());
    guess.tensions = *tensions;
    let opts = ForwardOptions {
        cold_fallback: false,
        ..ForwardOptions::default()
    };
    let f = forward(robot, &q, &Vector3::zeros(), &guess, &opts);
    let tilt = theta_e(&f.pose.r);
    let ok = f.converged
        && f.n_slack() == 0
        && f.stability.stable
        && (f.pose.p - p).norm() < 1e-6
        && theta_e(&(f.pose.r.transpose() * r)) < 1e-6
        && f.tensions
            .iter()
            .all(|&t| t >= robot.t_min - 1e-9 && t <= robot.t_max + 1e-9)
        && tilt <= bound;
    ok.then_some(StableFound {
        pose: f.pose,
        tensions: f.tensions,
        tilt,
    })
}

/// The least-tilt stable in-bounds equilibrium the scan finds at plate position `p` with
/// tilt at most `bound` (capped at [`SCAN_MAX_TILT`]), confirmed by forward kinetostatics.
pub fn stable_scan(robot: &Robot, p: &Vector3, bound: f64) -> Option<StableFound> {
    let radius = bound.min(SCAN_MAX_TILT);
    if radius.is_nan() || radius <= 0.0 {
        return None;
    }
    let h = (radius / 10.0).max(SCAN_STEP);
    let mut found = crossings(robot, p, radius, &Vector3::zeros(), radius + h, h);
    found.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let g = groups(robot);
    for th in found {
        let Some(tau) = tensions_at(robot, p, &th) else {
            continue;
        };
        if tau.iter().any(|&t| t < robot.t_min || t > robot.t_max) {
            continue;
        }
        let mut tensions = Vector8::zeros();
        for (c, grp) in g.iter().enumerate() {
            for i in grp.iter().flatten() {
                tensions[*i] = tau[c];
            }
        }
        if let Some(found) = held(robot, p, &exp_so3(&th), &tensions, bound) {
            return Some(found);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SMatrix;

    /// The direct `M`, `w` are `Robot::eval`'s plate rows summed per group, and `det` is the
    /// determinant nalgebra computes.
    #[test]
    fn reduced_is_the_models_plate_rows_and_det_its_determinant() {
        let robot = Robot::default_robot();
        let p = Vector3::new(1.2, 2.1, 2.4);
        for th in [
            Vector3::zeros(),
            Vector3::new(0.3, -0.2, 0.9),
            Vector3::new(-1.1, 0.4, 2.0),
        ] {
            let (m, w) = reduced(&robot, &p, &th).unwrap();
            let ev = robot
                .eval(&Pose { p, r: exp_so3(&th) }, &Vector3::zeros())
                .unwrap();
            for (c, g) in groups(&robot).iter().enumerate() {
                let mut col = Vector6::zeros();
                for &i in g.iter().flatten() {
                    col += ev.w.fixed_view::<6, 1>(0, i);
                }
                assert!((m.column(c) - col).norm() < 1e-12);
            }
            assert!((w - ev.w_e.fixed_rows::<6>(0)).norm() < 1e-12);
            let mut a = SMatrix::<f64, 6, 6>::zeros();
            a.fixed_columns_mut::<5>(0).copy_from(&m);
            a.set_column(5, &w);
            let d = det(&robot, &p, &th);
            assert!(
                (d - a.determinant()).abs() <= 1e-9 * a.determinant().abs().max(1e-12),
                "{d}"
            );
        }
    }
}
