//! Pott's closed-form tension distributions.
//!
//! - Closed form (Pott, Bruckmann & Mikelsons, 2009): `t = t_m - pinv(A)(w + A t_m)` with
//!   the mid-range tension `t_m = (t_min + t_max) / 2`: the solution of the equations
//!   closest to `t_m`. In terms of the decomposition it is `t_p + N Nᵀ t_m`.
//! - Improved closed form (Pott, 2014): while some tension is out of bounds and redundancy
//!   remains, fix the one with the largest violation at the bound it violates, move its
//!   column to the right-hand side, and recompute the closed form on the remaining cables.
//!   Fast and usually successful, but neither complete nor optimal, which is why the
//!   exact minimum-norm method is the default.
//!
//! Both only report a solution that satisfies the original equations and the bounds.

use super::system::{decompose, Decomp, Limits, System};
use crate::Vector8;

/// Pott's closed form on a decomposed system; `None` unless it satisfies equations and bounds.
pub(crate) fn closed_form(sys: &System, dec: &Decomp, lim: &Limits) -> Option<Vector8> {
    if dec.residual > lim.tol_eq(sys) {
        return None;
    }
    let t = dec.point(&dec.coords(&Vector8::repeat(lim.mid)));
    lim.accept(sys, &t)
}

/// Pott's improved closed form; returns the tensions and the number of cables it fixed
/// at a bound. `None` when it runs out of redundancy, loses rank, or the equations are
/// inconsistent.
pub(crate) fn improved_closed_form(sys: &System, dec: &Decomp, lim: &Limits) -> Option<(Vector8, u32)> {
    let tol_eq = lim.tol_eq(sys);
    if dec.residual > tol_eq {
        return None;
    }
    let t_m = Vector8::repeat(lim.mid);
    let (mut a, mut w) = sys.padded();
    let mut d = *dec;
    let mut fixed = [false; 8];
    let mut n_fixed = 0usize;
    let mut t_fixed = Vector8::zeros();
    loop {
        // Fixed columns are zero in `reduced`, so e_i lies in its null space and the
        // closed form returns t_m,i there; the fixed value replaces it.
        let mut t = d.point(&d.coords(&t_m));
        let mut worst = None;
        let mut worst_v = lim.tol_b;
        for i in 0..8 {
            if fixed[i] {
                t[i] = t_fixed[i];
                continue;
            }
            let v = (lim.lo - t[i]).max(t[i] - lim.hi);
            if v > worst_v {
                worst_v = v;
                worst = Some(i);
            }
        }
        let Some(i) = worst else {
            return lim.accept(sys, &t).map(|t| (t, n_fixed as u32));
        };
        // The null space of the remaining cables is `d.dim - n_fixed` wide; with none
        // left the tensions are determined and the violation cannot be repaired.
        if d.dim <= n_fixed {
            return None;
        }
        let bound = if t[i] < lim.lo { lim.lo } else { lim.hi };
        let col = a.column(i).into_owned();
        w += col * bound;
        a.column_mut(i).fill(0.0);
        fixed[i] = true;
        t_fixed[i] = bound;
        n_fixed += 1;
        d = decompose(&System {
            a: &a,
            w: &w,
            rows: sys.rows,
        });
        if d.rank < dec.rank || d.residual > tol_eq {
            return None;
        }
    }
}
