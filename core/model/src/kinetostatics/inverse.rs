//! Inverse kinetostatics: the least-tilt plate orientation that balances at a desired
//! position with tensions in bounds, and the motor coordinates that command it.
//!
//! Unknowns `z = (theta, s)`: the rotation vector of the plate (`R = exp(theta)`, so
//! `theta_e = |theta|`) and the tensions in units of the weight, `s = t / (M g)`.
//! Problem: `min |theta|^2 / 2` subject to the nine equilibrium rows `g(theta, s) = 0`
//! (solver form, `system.rs`) and `s_min <= s <= s_max`: 11 unknowns, 9 equations, a
//! two-parameter family of equilibria. Solved by SQP (`sqp.rs`) with an l1-merit line
//! search; warm-started along a path it takes two or three quadratically convergent steps.
//!
//! The problem is not convex: from a cold start a single local solve can miss a feasible
//! region, so before reporting infeasibility the solver retries from a fixed set of tilted
//! starts and keeps the least tilt found. When no orientation balances within bounds, a
//! bounded Levenberg–Marquardt on `|g|^2` returns the nearest (least residual, tensions
//! within bounds) with `feasible = false`.
//!
//! The least-tilt equilibrium is only useful if the plate stays there under the commanded
//! `q`; its [`Stability`] (same test as forward kinetostatics, all cables taut) is reported,
//! and cold solves prefer the least-tilt *stable* optimum among their starts
//! (`prefer_stable`). Warm solves keep following the branch they are on and only flag it,
//! so that a tick never pays for restarts.

use super::forward::{forward, ForwardOptions, ForwardSolution, Guess};
use super::sqp::{nearest, row_scales, sqp_step, Problem};
use super::stability::{stability, Stability};
use super::system::{Layout, State};
use super::Scales;
use crate::geometry::kinematics::Pose;
use crate::geometry::robot::Robot;
use crate::geometry::rotation::gram_schmidt;
use crate::geometry::rotation::{exp_so3, theta_e};
use crate::{Vector3, Vector8, Vector9, N_CABLES};

/// Equilibrium residual (dimensionless, max norm) below which the plate balances.
const TOL_G: f64 = 1e-11;
/// Largest rotation step (rad): a trust region for iterations far from the solution.
const MAX_DTHETA: f64 = 0.25;
/// Below this rotation step (rad) the exact-Hessian (Newton) model takes over.
const NEWTON_SWITCH: f64 = 2e-2;

/// Options of the inverse solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseOptions {
    /// SQP iterations per local solve.
    pub max_iterations: usize,
    /// When the first local solve finds no optimum, retry from the tilted cold starts.
    pub restarts: bool,
    /// Compute [`Stability`] of the solution (a few µs).
    pub stability: bool,
    /// Cold solves: when the least-tilt optimum found is unstable (the plate would not stay
    /// there under its own `q`), search the restarts for the least-tilt stable one.
    pub prefer_stable: bool,
    /// Where the linearisation has no equilibrium in bounds, give up the search for the
    /// nearest one once it has stalled far from balancing ([`super::sqp::nearest`]). Only a
    /// yes/no is wanted there (the equilibrium workspace and its search): it makes "nothing
    /// balances" ~3× cheaper with the same verdicts on the samples measured. Off for the
    /// controllers, whose solves stay exactly as they were.
    pub stop_stalled: bool,
    /// Keep every tension at least this far (N) inside `[t_min, t_max]`: the solve's bounds
    /// become `[t_min + m, t_max - m]` (when that interval is not empty). 0 for the
    /// design studies; the controllers use the robot's `[tension] margin` and fall back to 0
    /// where nothing balances with it.
    pub tension_margin: f64,
}

impl Default for InverseOptions {
    fn default() -> Self {
        Self {
            max_iterations: 80,
            restarts: true,
            stability: true,
            prefer_stable: true,
            stop_stalled: false,
            tension_margin: 0.0,
        }
    }
}

/// How an inverse solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InverseStatus {
    /// A local minimum of `theta_e` over the equilibria with tensions in bounds: the
    /// equilibrium holds (dimensionless residual below `1e-11`) and the SQP step has
    /// converged, so the first-order (KKT) conditions hold with `multipliers`.
    Optimal,
    /// No orientation balances the weight with tensions in bounds: the result is the nearest
    /// (least equilibrium residual with tensions within bounds).
    Infeasible,
    /// The iteration limit came first; the result is the last iterate.
    MaxIterations,
    /// `p_d`, `m_ext` or `phi` is not finite, or a cable has zero length at `p_d`.
    InvalidInput,
}

/// The solution of inverse kinetostatics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseSolution {
    /// `p = p_d` (or `x_d - R c_s` for [`inverse_sphere_center`]), `R = exp(rotation)`.
    pub pose: Pose,
    /// Rotation vector of `R` (F0, rad): axis times angle.
    pub rotation: Vector3,
    /// Parasitic inclination `theta_e` of `R` (rad).
    pub theta_e: f64,
    /// Wheel angles used for `q` (as given).
    pub phi: Vector3,
    /// Equilibrium tensions (N), within `[t_min, t_max]`.
    pub tensions: Vector8,
    /// Motor coordinates that command this pose: `motor_coordinates(pose, phi)`.
    pub q: Vector8,
    /// Tensions within bounds balance the weight at this pose.
    pub feasible: bool,
    pub status: InverseStatus,
    /// `|W t + w_e|` over the nine rows (N and N·m mixed, as in `W`).
    pub residual: f64,
    pub iterations: usize,
    /// Tensions at their lower / upper bound.
    pub at_min: [bool; N_CABLES],
    pub at_max: [bool; N_CABLES],
    /// Lagrange multipliers of the nine (dimensionless) equilibrium rows: the warm start of
    /// the exact-Hessian model, and the first-order certificate `theta = -G_theta^T lambda`.
    pub multipliers: Vector9,
    /// Whether the plate stays at this equilibrium under `q` (all cables taut); unknown
    /// when infeasible or not asked for.
    pub stability: Stability,
}

/// Where one local solve starts.
struct Start {
    th: Vector3,
    s: Vector8,
    lam: Vector9,
    newton_ok: bool,
}

/// Where a warm solve starts: the previous tick's solution, or an equilibrium found by other
/// means (the equilibrium workspace's family search hands its points to the least-tilt
/// solver this way).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WarmStart {
    /// Rotation vector of the plate (F0, rad).
    pub rotation: Vector3,
    /// Cable tensions (N).
    pub tensions: Vector8,
    /// Multipliers of the equilibrium rows (zero when unknown).
    pub multipliers: Vector9,
    /// The start is a converged optimum (its multipliers are meaningful).
    pub optimal: bool,
}

impl From<&InverseSolution> for WarmStart {
    fn from(g: &InverseSolution) -> Self {
        Self {
            rotation: g.rotation,
            tensions: g.tensions,
            multipliers: g.multipliers,
            optimal: g.status == InverseStatus::Optimal,
        }
    }
}

/// Inverse kinetostatics at plate position `p_d` with sphere moment `m_ext` (F0) and wheel
/// angles `phi` (they enter only `q`). `guess`: the previous tick's solution, if any.
pub fn inverse(
    robot: &Robot,
    p_d: &Vector3,
    m_ext: &Vector3,
    phi: &Vector3,
    guess: Option<&InverseSolution>,
    opts: &InverseOptions,
) -> InverseSolution {
    solve(robot, p_d, None, m_ext, phi, guess.map(WarmStart::from), opts)
}

/// Inverse kinetostatics at `p_d` warm-started from `start` (see [`inverse`]).
pub fn inverse_from(
    robot: &Robot,
    p_d: &Vector3,
    m_ext: &Vector3,
    phi: &Vector3,
    start: WarmStart,
    opts: &InverseOptions,
) -> InverseSolution {
    solve(robot, p_d, None, m_ext, phi, Some(start), opts)
}

/// Inverse kinetostatics for the end-effector: the least-tilt equilibrium that puts the
/// *sphere centre* O2 at `x_d` (F0). The plate origin then depends on the orientation,
/// `O1 = x_d - R c_s` with `c_s` the sphere centre in F1, and is solved together with it
/// (the rotation derivative of every equilibrium row includes the moving origin), so the
/// result is exact rather than a fixed point of plate-origin solves. `pose.p` is O1.
pub fn inverse_sphere_center(
    robot: &Robot,
    x_d: &Vector3,
    m_ext: &Vector3,
    phi: &Vector3,
    guess: Option<&InverseSolution>,
    opts: &InverseOptions,
) -> InverseSolution {
    let c_s = robot.wrist.params.center;
    solve(
        robot,
        x_d,
        Some(c_s),
        m_ext,
        phi,
        guess.map(WarmStart::from),
        opts,
    )
}

/// The shared solve: `point = None` holds the plate origin at `target`, `Some(c)` the plate
/// point `c` (F1).
fn solve(
    robot: &Robot,
    target: &Vector3,
    point: Option<Vector3>,
    m_ext: &Vector3,
    phi: &Vector3,
    guess: Option<WarmStart>,
    opts: &InverseOptions,
) -> InverseSolution {
    let p_d = target;
    let sc = Scales::of(robot);
    let m = opts.tension_margin;
    let margin = if m.is_finite() && m > 0.0 && robot.t_min + m < robot.t_max - m {
        m
    } else {
        0.0
    };
    let pb = Problem {
        robot,
        sc,
        rs: row_scales(&sc),
        p: *p_d,
        point,
        m_ext: *m_ext,
        lo: (robot.t_min + margin) / sc.force,
        hi: (robot.t_max - margin) / sc.force,
    };
    let finite = p_d
        .iter()
        .chain(m_ext.iter())
        .chain(phi.iter())
        .all(|v| v.is_finite());
    if !finite || pb.lin(&Vector3::zeros(), &Vector8::zeros()).is_none() {
        return finish(
            &pb,
            phi,
            Vector3::zeros(),
            Vector8::zeros(),
            Vector9::zeros(),
            InverseStatus::InvalidInput,
            0,
            opts,
        );
    }
    let cold = |th: Vector3| {
        let g = Guess::from_pose(robot, &pb.pose(&th), phi, m_ext);
        Start {
            th,
            s: g.tensions / sc.force,
            lam: Vector9::zeros(),
            newton_ok: false,
        }
    };
    let first = match guess {
        Some(g) if g.rotation.iter().chain(g.tensions.iter()).all(|v| v.is_finite()) => Start {
            th: g.rotation,
            s: g.tensions / sc.force,
            lam: g.multipliers,
            newton_ok: g.optimal,
        },
        _ => cold(Vector3::zeros()),
    };
    let mut best = solve_once(&pb, phi, first, opts);
    let unstable = |b: &InverseSolution| opts.prefer_stable && opts.stability && !b.stability.stable;
    let done = |b: &InverseSolution| b.status == InverseStatus::Optimal && !unstable(b);
    // A warm start that found an optimum is kept as is (stability flagged, not searched):
    // the real-time loop must not pay for restarts every tick.
    if !opts.restarts || (guess.is_some() && best.status == InverseStatus::Optimal) || done(&best) {
        return best;
    }
    let mut iterations = best.iterations;
    if guess.is_some() {
        // A warm start that failed: the plain cold start first.
        let r = solve_once(&pb, phi, cold(Vector3::zeros()), opts);
        iterations += r.iterations;
        best = better(best, r, opts);
    }
    for &(axis, angle) in &RESTARTS {
        // Keep searching while nothing acceptable is found, and while what is found is tilted
        // enough that another start may find a smaller tilt.
        if done(&best) && best.theta_e < 0.15 {
            break;
        }
        let r = solve_once(&pb, phi, cold(Vector3::from(axis).normalize() * angle), opts);
        iterations += r.iterations;
        best = better(best, r, opts);
    }
    best.iterations = iterations;
    best
}

/// Tilted cold starts (axis, angle in rad) tried when the first solve finds no optimum.
const RESTARTS: [([f64; 3], f64); 16] = [
    ([1.0, 0.0, 0.0], 0.4),
    ([-1.0, 0.0, 0.0], 0.4),
    ([0.0, 1.0, 0.0], 0.4),
    ([0.0, -1.0, 0.0], 0.4),
    ([1.0, 1.0, 0.0], 0.4),
    ([-1.0, 1.0, 0.0], 0.4),
    ([1.0, -1.0, 0.0], 0.4),
    ([-1.0, -1.0, 0.0], 0.4),
    ([1.0, 0.0, 0.0], 0.9),
    ([-1.0, 0.0, 0.0], 0.9),
    ([0.0, 1.0, 0.0], 0.9),
    ([0.0, -1.0, 0.0], 0.9),
    ([1.0, 1.0, 0.0], 0.9),
    ([-1.0, 1.0, 0.0], 0.9),
    ([1.0, -1.0, 0.0], 0.9),
    ([-1.0, -1.0, 0.0], 0.9),
];

/// The better of two solves: an optimum beats anything else (a stable one beats an
/// unstable one when `prefer_stable`), then the smaller tilt; among infeasible ones the
/// smaller residual.
fn better(a: InverseSolution, b: InverseSolution, opts: &InverseOptions) -> InverseSolution {
    let rank = |s: &InverseSolution| match (s.status == InverseStatus::Optimal, s.feasible) {
        (true, _) if s.stability.stable || !opts.prefer_stable => 0,
        (true, _) => 1,
        (false, true) => 2,
        _ => 3,
    };
    let (ra, rb) = (rank(&a), rank(&b));
    let pick_b = rb < ra
        || (ra == rb
            && if ra < 3 {
                b.theta_e < a.theta_e
            } else {
                b.residual < a.residual
            });
    if pick_b {
        b
    } else {
        a
    }
}

/// The rotation vector of the same rotation with norm at most pi, so that the objective
/// `|theta|^2` stays `theta_e^2`.
fn wrap(th: &Vector3) -> Vector3 {
    let a = th.norm();
    if a > std::f64::consts::PI {
        th * (1.0 - std::f64::consts::TAU / a)
    } else {
        *th
    }
}

/// One local SQP solve from `st`.
fn solve_once(pb: &Problem, phi: &Vector3, st: Start, opts: &InverseOptions) -> InverseSolution {
    let Start {
        mut th,
        mut s,
        mut lam,
        mut newton_ok,
    } = st;
    th = wrap(&th);
    for i in 0..N_CABLES {
        s[i] = s[i].clamp(pb.lo, pb.hi);
    }
    let mut iterations = 0;
    let mut status = InverseStatus::MaxIterations;
    let mut restored = false;
    let mut step_small = false;
    // l1 merit |theta|^2 / 2 + nu |g|_1; nu grows to dominate the multipliers (exactness).
    let mut nu = 1.0_f64;
    let mut curv = None;
    let mut last_step = f64::INFINITY;
    while iterations < opts.max_iterations {
        let Some(lin) = pb.lin(&th, &s) else {
            break;
        };
        if step_small && lin.g.amax() <= TOL_G {
            status = InverseStatus::Optimal;
            break;
        }
        iterations += 1;
        // The curvature changes with the iterate only at second order near the solution:
        // computed once close to it and reused (it costs three more linearisations).
        if !newton_ok {
            curv = None;
        } else if curv.is_none() || last_step > 1e-4 {
            curv = pb.curvature(&th, &s, &lin, &lam);
        }
        let Some((dz, lam_new, newton)) = sqp_step(pb, &lin, &th, &s, curv.as_ref()) else {
            // The linearisation has no equilibrium in bounds: look for the nearest one; if it
            // balances after all, carry on from there (once), else report infeasibility.
            let res = nearest(pb, &mut th, &mut s, &mut iterations, opts.stop_stalled);
            if res <= TOL_G && !restored {
                restored = true;
                newton_ok = false;
                step_small = false;
                continue;
            }
            status = InverseStatus::Infeasible;
            break;
        };
        nu = nu.max(2.0 * lam_new.amax() + 1e-3);
        let g1 = lin.g.abs().sum();
        let phi0 = 0.5 * th.norm_squared() + nu * g1;
        // Directional derivative of the merit along the step (G dz = -g).
        let slope = th.dot(&dz.fixed_rows::<3>(0)) - nu * g1;
        let dth = dz.fixed_rows::<3>(0).norm();
        let full = dz.fixed_rows::<3>(0).amax().max(
            (0..N_CABLES)
                .map(|i| ((s[i] + dz[3 + i]).clamp(pb.lo, pb.hi) - s[i]).abs())
                .fold(0.0, f64::max),
        );
        // Near convergence a full Newton step is taken as is (the l1 merit can reject
        // superlinear steps: the Maratos effect), and so is a step at rounding level.
        let trust_full = (newton && lin.g.amax() < 1e-6) || full < 1e-10;
        let mut alpha = if dth > MAX_DTHETA { MAX_DTHETA / dth } else { 1.0 };
        let (mut th_new, mut s_new);
        loop {
            th_new = th + dz.fixed_rows::<3>(0) * alpha;
            s_new = Vector8::from_fn(|i, _| (s[i] + alpha * dz[3 + i]).clamp(pb.lo, pb.hi));
            if trust_full || alpha < 1e-3 {
                break;
            }
            if let Some(ln) = pb.lin(&th_new, &s_new) {
                let phi1 = 0.5 * th_new.norm_squared() + nu * ln.g.abs().sum();
                if phi1 <= phi0 + 1e-4 * alpha * slope.min(0.0) {
                    break;
                }
            }
            alpha *= 0.5;
        }
        let actual = (th_new - th).amax().max((s_new - s).amax());
        th = wrap(&th_new);
        s = s_new;
        lam = lam_new;
        // Quadratic convergence makes a small Newton step a certificate (what is left is of
        // the order of its square); a Gauss–Newton (linearly convergent) step must be tiny.
        step_small = alpha == 1.0 && if newton { actual < 1e-5 } else { actual < 1e-12 };
        last_step = actual;
        newton_ok = dth < NEWTON_SWITCH;
    }
    if status == InverseStatus::MaxIterations && pb.lin(&th, &s).is_some_and(|l| l.g.amax() > TOL_G) {
        // Out of iterations away from any equilibrium: report the nearest instead.
        nearest(pb, &mut th, &mut s, &mut iterations, opts.stop_stalled);
        status = InverseStatus::Infeasible;
    }
    finish(pb, phi, th, s, lam, status, iterations, opts)
}

#[allow(clippy::too_many_arguments)]
fn finish(
    pb: &Problem,
    phi: &Vector3,
    th: Vector3,
    s: Vector8,
    lam: Vector9,
    mut status: InverseStatus,
    iterations: usize,
    opts: &InverseOptions,
) -> InverseSolution {
    let r = gram_schmidt(&exp_so3(&th));
    let pose = pb.pose_of(r);
    let t = s * pb.sc.force;
    let (residual, q, g_max) = match pb.robot.eval(&pose, &pb.m_ext) {
        Ok(ev) => {
            let res = ev.w * t + ev.w_e;
            let lin = pb.lin(&th, &s);
            (
                res.norm(),
                pb.robot.motor_coordinates_from_lengths(&ev.cables.lengths, phi),
                lin.map_or(f64::INFINITY, |l| l.g.amax()),
            )
        }
        Err(_) => (f64::INFINITY, Vector8::repeat(f64::NAN), f64::INFINITY),
    };
    if status == InverseStatus::Optimal && g_max > 1e-9 {
        status = InverseStatus::MaxIterations;
    }
    let feasible = g_max <= 1e-9 && status != InverseStatus::InvalidInput;
    let stab = if opts.stability && feasible {
        let x = State { pose, phi: *phi, t };
        stability(pb.robot, &pb.sc, &x, &q, &pb.m_ext, &Layout::all_taut())
    } else {
        Stability::unknown()
    };
    let band = 1e-9;
    InverseSolution {
        pose,
        rotation: th,
        theta_e: theta_e(&r),
        phi: *phi,
        tensions: t,
        q,
        feasible,
        status,
        residual,
        iterations,
        at_min: std::array::from_fn(|i| s[i] <= pb.lo + band),
        at_max: std::array::from_fn(|i| s[i] >= pb.hi - band),
        multipliers: lam,
        stability: stab,
    }
}

/// What `cdpr pose --equilibrium` reports at a plate position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquilibriumReport {
    /// Motor coordinates computed at the position with `R = I` (what a naive command sends).
    pub q_identity: Vector8,
    /// Where the plate settles under those motor coordinates (forward kinetostatics).
    pub settled: ForwardSolution,
    /// Its parasitic inclination (rad).
    pub theta_e: f64,
    /// The alternative: the least-tilt orientation that balances at this very position, and
    /// the motor coordinates that command it (`inverse.q`).
    pub inverse: InverseSolution,
}

/// Forward kinetostatics from `q = motor_coordinates(Pose::at(p), phi)` (started at that
/// pose, and relaxed to a stable minimum of the potential when Newton alone lands on an
/// unstable equilibrium), beside inverse kinetostatics at `p`.
pub fn equilibrium_report(robot: &Robot, p: &Vector3, m_ext: &Vector3, phi: &Vector3) -> EquilibriumReport {
    let pose = Pose::at(*p);
    let q_identity = robot
        .motor_coordinates(&pose, phi)
        .unwrap_or_else(|_| Vector8::repeat(f64::NAN));
    let guess = Guess::from_pose(robot, &pose, phi, m_ext);
    let opts = ForwardOptions::default();
    // Newton from R = I can land on an unstable equilibrium the real plate would fall off;
    // where it *settles* is a minimum of the potential, so descend from the same start.
    let newton = forward(robot, &q_identity, m_ext, &guess, &opts);
    let settled = if newton.converged && newton.stability.stable {
        newton
    } else {
        let r = super::forward::relaxed(robot, &q_identity, m_ext, &guess, &opts);
        if r.converged {
            r
        } else {
            newton
        }
    };
    EquilibriumReport {
        q_identity,
        settled,
        theta_e: theta_e(&settled.pose.r),
        inverse: inverse(robot, p, m_ext, phi, None, &InverseOptions::default()),
    }
}
