//! The three omni-wheel friction contacts over one time step, solved exactly.
//!
//! Unknowns are the slip velocities `y_k` at the end of the step (sphere surface speed minus
//! wheel rim speed along the drive direction `v_k`, m/s). With the sphere's momentum balance
//! written implicitly, the contact forces are `f = H (y − y*)`, where `y*` is the slip the
//! sphere would have if no contact force acted and `H` is SPD. Coulomb's law says each
//! contact either sticks (`y_k = 0`, `|f_k| ≤ c_k`) or slips (`f_k = −c_k sign(y_k)`), with
//! `c_k = μ N_k`. Those conditions are exactly the optimality conditions of the strictly
//! convex problem
//!
//! `min_y ½ (y − y*)ᵀ H (y − y*) + Σ c_k |y_k|`,
//!
//! so the answer exists and is unique. With three contacts we find it by trying the 27
//! stick / slip+ / slip− patterns in order of likelihood (all stick first): each pattern is a
//! 3×3 linear solve, and the first one that meets its own conditions is the solution.
//! Should rounding reject every pattern (a tie on a boundary), coordinate descent on the
//! same convex problem finishes the job.

use crate::{Matrix3, Vector3};

/// Result of one contact solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactSolution {
    /// End-of-step slip velocities (m/s); exactly 0 for a sticking contact.
    pub slip: Vector3,
    /// Contact forces on the sphere along `v_k` (N).
    pub force: Vector3,
    /// Which contacts slip.
    pub slipping: [bool; 3],
}

/// Relative tolerance on the stick and sign conditions.
const TOL: f64 = 1e-12;

/// Solves `min ½ (y − y*)ᵀ H (y − y*) + Σ c_k |y_k|` (see the module docs). `h` must be SPD
/// and `c ≥ 0`. Allocation-free.
pub fn solve(h: &Matrix3, y_star: &Vector3, c: &Vector3) -> ContactSolution {
    // The force if every contact sticks: the common case, tried first.
    let scale_f = c.amax() + (h * y_star).amax() + f64::MIN_POSITIVE;
    let scale_y = y_star.amax() + f64::MIN_POSITIVE;
    // Patterns: 0 = stick, 1 = slip with y > 0, 2 = slip with y < 0. Ordered by the number
    // of slipping contacts, so the cheapest consistent story wins ties.
    for n_slip in 0..=3 {
        for code in 0..27usize {
            let pat = [code % 3, (code / 3) % 3, code / 9];
            if pat.iter().filter(|&&p| p != 0).count() != n_slip {
                continue;
            }
            if let Some(sol) = try_pattern(h, y_star, c, pat, scale_f, scale_y) {
                return sol;
            }
        }
    }
    coordinate_descent(h, y_star, c)
}

fn try_pattern(
    h: &Matrix3,
    y_star: &Vector3,
    c: &Vector3,
    pat: [usize; 3],
    scale_f: f64,
    scale_y: f64,
) -> Option<ContactSolution> {
    // Unknown d = y − y*. Sticking rows: d_k = −y*_k. Slipping rows: (H d)_k = −c_k σ_k.
    let mut m = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for k in 0..3 {
        if pat[k] == 0 {
            m[(k, k)] = 1.0;
            rhs[k] = -y_star[k];
        } else {
            let sigma = if pat[k] == 1 { 1.0 } else { -1.0 };
            m.set_row(k, &h.row(k));
            rhs[k] = -c[k] * sigma;
        }
    }
    let d = if pat == [0, 0, 0] {
        -y_star
    } else {
        m.lu().solve(&rhs)?
    };
    let mut y = y_star + d;
    let f = h * d;
    let mut slipping = [false; 3];
    let mut force = f;
    for k in 0..3 {
        if pat[k] == 0 {
            if f[k].abs() > c[k] + TOL * scale_f {
                return None;
            }
            y[k] = 0.0;
        } else {
            let sigma = if pat[k] == 1 { 1.0 } else { -1.0 };
            if y[k] * sigma < -TOL * scale_y {
                return None;
            }
            force[k] = -c[k] * sigma;
            slipping[k] = true;
        }
    }
    Some(ContactSolution {
        slip: y,
        force,
        slipping,
    })
}

/// Fallback: cyclic coordinate descent with soft thresholding (converges for SPD `H`;
/// linearly, so slowly when `H` is ill-conditioned, hence the generous sweep limit).
fn coordinate_descent(h: &Matrix3, y_star: &Vector3, c: &Vector3) -> ContactSolution {
    let mut y = Vector3::zeros();
    let scale = y_star.amax() + f64::MIN_POSITIVE;
    for _ in 0..20_000 {
        let before = y;
        for k in 0..3 {
            // Minimise over y_k with the others fixed.
            let mut g = 0.0;
            for j in 0..3 {
                if j != k {
                    g += h[(k, j)] * (y[j] - y_star[j]);
                }
            }
            let z = y_star[k] - g / h[(k, k)];
            let thr = c[k] / h[(k, k)];
            y[k] = z.signum() * (z.abs() - thr).max(0.0);
        }
        if (y - before).amax() <= 1e-16 * scale {
            break;
        }
    }
    let f = h * (y - y_star);
    let mut force = f;
    let mut slipping = [false; 3];
    for k in 0..3 {
        if y[k] != 0.0 {
            slipping[k] = true;
            force[k] = -c[k] * y[k].signum();
        }
    }
    ContactSolution {
        slip: y,
        force,
        slipping,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Rng;

    fn objective(h: &Matrix3, ys: &Vector3, c: &Vector3, y: &Vector3) -> f64 {
        let d = y - ys;
        0.5 * d.dot(&(h * d)) + c.component_mul(&y.abs()).sum()
    }

    #[test]
    fn enumeration_finds_the_convex_minimum() {
        let mut r = Rng::new(3);
        for case in 0..2000 {
            let l = Matrix3::from_fn(|_, _| r.gaussian());
            let h = l * l.transpose() + Matrix3::identity() * 0.1;
            let ys = r.gaussian3() * 2.0;
            let c = Vector3::new(r.uniform(), r.uniform(), r.uniform()) * 3.0;
            let s = solve(&h, &ys, &c);
            let best = objective(&h, &ys, &c, &s.slip);
            // No small move lowers the objective: s.slip is the minimiser.
            for k in 0..3 {
                for e in [1e-6, -1e-6] {
                    let mut y2 = s.slip;
                    y2[k] += e;
                    assert!(objective(&h, &ys, &c, &y2) >= best - 1e-12, "case {case}");
                }
            }
            // Forces obey Coulomb and balance: f = H (y - y*) everywhere.
            let f = h * (s.slip - ys);
            for k in 0..3 {
                assert!(s.force[k].abs() <= c[k] * (1.0 + 1e-9) + 1e-12);
                assert!((f[k] - s.force[k]).abs() < 1e-9 * (1.0 + f.amax()), "case {case}");
                assert_eq!(s.slipping[k], s.slip[k] != 0.0);
            }
            // Coordinate descent agrees.
            let cd = coordinate_descent(&h, &ys, &c);
            assert!(
                (cd.slip - s.slip).norm() < 1e-6 * (1.0 + ys.norm()),
                "case {case}"
            );
        }
    }

    #[test]
    fn decoupled_contacts_soft_threshold() {
        let h = Matrix3::identity() * 2.0;
        let s = solve(&h, &Vector3::new(3.0, -0.5, -4.0), &Vector3::new(2.0, 2.0, 2.0));
        assert_eq!(s.slip, Vector3::new(2.0, 0.0, -3.0));
        assert_eq!(s.slipping, [true, false, true]);
        assert_eq!(s.force, Vector3::new(-2.0, 1.0, 2.0));
    }
}
