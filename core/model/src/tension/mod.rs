//! Tension distribution: cable tensions `t` with `W_rows t = -w` and `t_min <= t_i <= t_max`.
//!
//! Two modes ([`Mode`]): the six plate rows with the sphere moment free (`Plate`, 6×8, two
//! degrees of redundancy: the classical wrench-feasibility question), or all nine rows with
//! the given `m_ext` (`Full`, 9×8: generically overdetermined, see `MODEL.md`).
//! Three methods ([`Method`]): the exact minimum-norm solution (default), and Pott's closed
//! form and improved closed form, which are cheaper heuristics kept for comparison.
//!
//! How: each system is decomposed once into a minimum-norm particular solution `t_p` and
//! an orthonormal null-space basis `N` (`system.rs`); a Householder QR certified against
//! the SVD rank criterion does it in a few hundred nanoseconds, the SVD handles
//! anything it cannot certify. Because `t_p ⟂ N`, `|t|^2 = |t_p|^2 + |lambda|^2`, and the
//! minimum-norm problem becomes "the point of the feasible set in null-space coordinates
//! closest to the origin", solved exactly by geometry for `d <= 2` and least-distance
//! programming beyond (`search.rs`). When no method finds tensions, the result carries the
//! bounded least-squares best (BVLS, `bvls.rs`) so callers know how far off the pose is.
//!
//! Nothing here allocates: every matrix is fixed-size and stack-allocated
//! (`tests/tension_alloc.rs` holds us to it), and results are deterministic.

mod bvls;
mod capacity;
mod closed_form;
mod linalg;
mod search;
mod system;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_props;

use crate::geometry::kinematics::Eval;
use crate::geometry::robot::Robot;
use crate::{Vector3, Vector8, Vector9};
use std::fmt;
use std::str::FromStr;
use system::{decompose, Limits, System};

/// Which rows of `W t + w_e = 0` must hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Mode {
    /// The six plate rows (`W_TP`, `w_e[..6]`); the sphere moment is free.
    #[default]
    Plate,
    /// All nine rows, with the sphere moment `m_ext` of the evaluation.
    Full,
}

/// How the tensions are chosen among the feasible ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Method {
    /// The exact minimum 2-norm tensions (complete: finds a solution whenever one exists).
    #[default]
    MinNorm,
    /// Pott's closed form: the solution of the equations nearest the mid-range tension.
    ClosedForm,
    /// Pott's improved closed form: closed form, fixing violated tensions at their bound.
    ImprovedClosedForm,
}

impl Mode {
    pub const ALL: [Mode; 2] = [Mode::Plate, Mode::Full];

    /// The command-line spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            Mode::Plate => "plate",
            Mode::Full => "full",
        }
    }
}

impl Method {
    pub const ALL: [Method; 3] = [Method::MinNorm, Method::ClosedForm, Method::ImprovedClosedForm];

    /// The command-line spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            Method::MinNorm => "min-norm",
            Method::ClosedForm => "closed-form",
            Method::ImprovedClosedForm => "improved-closed-form",
        }
    }
}

/// An unknown spelling of a [`Mode`] or [`Method`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown tension {what} `{value}` (expected one of: {expected})")]
pub struct ParseTensionError {
    what: &'static str,
    value: String,
    expected: &'static str,
}

impl FromStr for Mode {
    type Err = ParseTensionError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Mode::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| ParseTensionError {
                what: "mode",
                value: s.to_string(),
                expected: "plate, full",
            })
    }
}

impl FromStr for Method {
    type Err = ParseTensionError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| ParseTensionError {
                what: "method",
                value: s.to_string(),
                expected: "min-norm, closed-form, improved-closed-form",
            })
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The outcome of one tension distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionResult {
    /// The method found tensions that satisfy the equations (relative tolerance 1e-9 of
    /// `|w| + t_max`) and the bounds (exactly).
    ///
    /// For `MinNorm` this is the exact feasibility of the pose (`false` iff the bounded
    /// least-squares residual below is not ~0). For the closed forms `false` only means
    /// the method failed: a `residual` of ~0 then says the pose was feasible after all.
    pub feasible: bool,
    /// The solution when `feasible`; otherwise the bounded least-squares best
    /// `argmin |W t + w|` within the bounds.
    pub tensions: Vector8,
    /// `|W t + w|` of `tensions` over the mode's rows (N and N·m mixed, as in `W`).
    pub residual: f64,
    /// `min_i min(t_i - t_min, t_max - t_i)`; never negative (tensions are within bounds).
    pub margin: f64,
    /// `W_c t`: the omni-wheel torques these tensions produce.
    pub wheel_torques: Vector3,
    pub mode: Mode,
    pub method: Method,
    /// Active-set iterations of whatever produced `tensions`: BVLS when infeasible, the
    /// least-distance programme for null spaces of dimension >= 3, the number of cables
    /// fixed by the improved closed form; 0 for the closed-form geometry.
    pub iterations: u32,
}

/// Tension distribution for one robot; build once, reuse for every pose.
///
/// Plain `Copy` data (bounds and tolerances, derived once): give each rayon worker its
/// own copy. There is no scratch state; `&mut self` keeps room for some without an API
/// change. A robot whose bounds differ from those given to [`TensionSolver::new`] (a bound
/// sweep, say) is still solved with its own bounds, at the cost of re-deriving them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionSolver {
    lim: Limits,
}

impl TensionSolver {
    pub fn new(robot: &Robot) -> Self {
        Self {
            lim: Limits::new(robot.t_min, robot.t_max),
        }
    }

    pub fn t_min(&self) -> f64 {
        self.lim.lo
    }

    pub fn t_max(&self) -> f64 {
        self.lim.hi
    }

    fn limits(&self, robot: &Robot) -> Limits {
        if robot.t_min == self.lim.lo && robot.t_max == self.lim.hi {
            self.lim
        } else {
            Limits::new(robot.t_min, robot.t_max)
        }
    }

    /// Tensions for the pose of `eval` (its `W` and `w_e`).
    pub fn solve(&mut self, robot: &Robot, eval: &Eval, mode: Mode, method: Method) -> TensionResult {
        let lim = &self.limits(robot);
        let sys = system_of(eval, mode);
        let dec = decompose(&sys);
        let found = match method {
            Method::MinNorm => min_norm(&sys, &dec, lim),
            Method::ClosedForm => closed_form::closed_form(&sys, &dec, lim).map(|t| (t, 0)),
            Method::ImprovedClosedForm => closed_form::improved_closed_form(&sys, &dec, lim),
        };
        let (feasible, tensions, iterations) = match found {
            Some((t, it)) => (true, t, it),
            None => {
                let (t, it) = bounded_least_squares(&sys, lim);
                // Only in a razor-thin band where the search tolerance on the bounds and
                // the equation tolerance disagree can BVLS find a solution the exact
                // search missed; keep `feasible` equal to "residual ~0" for MinNorm.
                let ok = method == Method::MinNorm && sys.residual(&t) <= lim.tol_eq(&sys);
                (ok, t, it)
            }
        };
        TensionResult {
            feasible,
            tensions,
            residual: sys.residual(&tensions),
            margin: lim.margin(&tensions),
            wheel_torques: robot.wheel_torques(&tensions),
            mode,
            method,
            iterations,
        }
    }

    /// Whether tensions in bounds exist (what `solve(.., MinNorm).feasible` says, up to
    /// the razor-thin tolerance band noted there), without computing the optimum: quick
    /// accepts on `t_p` and on Pott's closed form, then the exact search with early exit.
    /// No least-squares fallback is computed when the answer is no.
    pub fn is_feasible(&mut self, robot: &Robot, eval: &Eval, mode: Mode) -> bool {
        let lim = &self.limits(robot);
        let sys = system_of(eval, mode);
        let dec = decompose(&sys);
        if dec.residual > lim.tol_eq(&sys) {
            return false;
        }
        if closed_form::closed_form(&sys, &dec, lim).is_some() {
            return true;
        }
        search::search(&dec, lim, search::Goal::Any)
            .and_then(|(l, _)| lim.accept(&sys, &dec.point(&l)))
            .is_some()
    }
}

/// The rows of one mode, borrowed from the evaluation.
fn system_of(eval: &Eval, mode: Mode) -> System<'_> {
    System {
        a: &eval.w,
        w: &eval.w_e,
        rows: match mode {
            Mode::Plate => 6,
            Mode::Full => 9,
        },
    }
}

/// The exact minimum-norm tensions, or `None` when there are none.
fn min_norm(sys: &System, dec: &system::Decomp, lim: &Limits) -> Option<(Vector8, u32)> {
    if dec.residual > lim.tol_eq(sys) {
        return None;
    }
    let (lambda, it) = search::search(dec, lim, search::Goal::Closest)?;
    lim.accept(sys, &dec.point(&lambda)).map(|t| (t, it))
}

/// `argmin |A t + w|` within the bounds (BVLS).
fn bounded_least_squares(sys: &System, lim: &Limits) -> (Vector8, u32) {
    let (a, w) = sys.padded();
    let b: Vector9 = -w;
    bvls::bvls(&a, &b, &Vector8::repeat(lim.lo), &Vector8::repeat(lim.hi))
}
