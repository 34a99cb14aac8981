//! Brute-force checks of the equilibrium workspace: every accepted point really
//! has a stable equilibrium in bounds (forward kinetostatics from its motor coordinates,
//! re-run here), and every rejected point has none within the tilt bound, found by scanning
//! the plate orientations exhaustively instead of by the family search of the workspace.
//!
//! The scan. With the sphere free (`m_ext = 0`) the three wrist rows of `W t + w_e = 0`
//! read `W_c t = 0` (`R J_w^-T` is invertible): each loop's two strands carry one tension.
//! At an orientation `R` the equilibrium is then `M(R) τ + w(R) = 0`, with `τ` the five
//! independent tensions (three loops, two single cables), `M` the 6×5 plate columns summed
//! per loop and `w` the weight's plate wrench: six equations, five unknowns. It has a
//! solution iff the 6×6 matrix `[M | w]` is singular, so the balancing orientations are the
//! zero set of `d(R) = det [M(R) | w(R)]`, a surface in the ball of rotation vectors (the
//! two-parameter family of equilibria). The scan lays a cubic lattice of spacing `h` over
//! the ball `|θ| <= B + h`, finds every lattice edge along which `d` changes sign, locates
//! the zero on it by bisection and solves `τ` there: every balancing orientation that the
//! lattice's edges cross, not a sample of orientations that happen to balance.
//!
//! Why this is a fair check:
//! 1. Resolution: an in-bounds patch of the surface is found as soon as it crosses a lattice
//!    edge; a flat patch wider than the cube diagonal `√3 h` always does (a plane through a
//!    cube's interior separates its vertices), so only patches narrower than about `√3 h`
//!    (3.5 deg with `h = 2` deg) can be missed.
//! 2. Margins: a crossing counts as "balances in bounds" only with every `τ` at least
//!    `DELTA` inside `[t_min, t_max]` and tilt at least `DELTA_TILT` under the bound, and
//!    as "does not" with some `τ` more than `DELTA` outside; anything between is a border
//!    case, counted and left undecided: the workspace's own bound test is exact, the scan's
//!    root carries bisection error, and neither may flip a verdict.
//! 3. Stability: the workspace asks for a *stable* equilibrium, so every in-bounds or border
//!    crossing is handed to forward kinetostatics (Newton only, from that pose and its
//!    tensions, with the motor coordinates of that pose). A rejected point is a miss — the
//!    test fails — if the plate stays at an in-bounds crossing: converged back to the same
//!    pose, all cables taut, stable.
//! 4. The scan is itself checked: at every accepted point it must find a stable crossing in
//!    or at the border of the bounds (least-tilt equilibria usually have a tension at a
//!    bound, so those often lie within `DELTA` of it).

use super::*;
use crate::equilibrium::scan::{crossings, groups, tensions_at};
use crate::workspace::Grid;
use cdpr_model::geometry::kinematics::Pose;
use cdpr_model::geometry::rotation::{exp_so3, theta_e};
use cdpr_model::kinetostatics::{forward, ForwardOptions, Guess};

/// Tension margin (N) a crossing needs to count as in or out of bounds.
const DELTA: f64 = 0.5;
/// Tilt margin (rad) under the bound for an in-bounds crossing to count as within it.
const DELTA_TILT: f64 = 0.5 * std::f64::consts::PI / 180.0;

fn lifting() -> Robot {
    Robot::from_toml_str(
        include_str!("../../../../../configs/lifting-loops.toml"),
        "lifting-loops",
    )
    .unwrap()
}

/// What the scan found at one position.
#[derive(Debug, Default, Clone, Copy)]
struct Scan {
    /// Zero crossings of `d` with tilt within the bound.
    crossings: usize,
    /// ... where `M` is rank deficient (no unique tension): skipped.
    degenerate: usize,
    /// ... clearly in bounds (margin `DELTA`, tilt `DELTA_TILT` under the bound).
    inside: usize,
    /// ... within the margins of a bound: undecided.
    border: usize,
    /// In-bounds crossings where the plate stays (forward: converged, same pose, taut, stable).
    stable: usize,
    /// Tilt (rad) of the first stable in-bounds crossing found.
    stable_tilt: f64,
    /// Border crossings where the plate stays.
    stable_border: usize,
    /// In-bounds or border crossings where forward Newton did not come back to the crossing.
    unconfirmed: usize,
}

/// Scans the rotation-vector ball `|θ| <= bound` at position `p` with lattice spacing `h`,
/// then rescans the lattice cells around every crossing that is near the bounds but not
/// clearly inside them (violation below `REFINE`) at spacing `h / 4`: in-bounds patches of
/// the surface can be thin slivers where a tension bound is only just met, and the tension
/// varies continuously along the surface, so a sliver lies near such crossings.
fn scan(robot: &Robot, p: &Vector3, bound: f64, h: f64) -> Scan {
    let mut s = Scan::default();
    let mut near = Vec::new();
    lattice(
        robot,
        p,
        bound,
        &Vector3::zeros(),
        bound + h,
        h,
        &mut s,
        Some(&mut near),
    );
    if s.stable > 0 {
        return s;
    }
    // The cells nearest to the bounds first, at most REFINE_CELLS of them.
    near.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut seen = std::collections::HashSet::new();
    for (c, _) in near {
        let key = (c / h).map(|v| v.floor() as i64);
        if seen.len() < REFINE_CELLS && seen.insert((key.x, key.y, key.z)) {
            lattice(robot, p, bound, &c, h, h / 4.0, &mut s, None);
        }
    }
    s
}

/// How many cells are rescanned finer, at most.
const REFINE_CELLS: usize = 24;

/// Tension violation (N) below which a crossing's neighbourhood is rescanned finer.
const REFINE: f64 = 30.0;

/// The crossings of the lattice of spacing `h` over the cube of half-width `half` about
/// `centre` ([`crossings`]), each classified and (`near`) reported when close to the bounds.
#[allow(clippy::too_many_arguments)]
fn lattice(
    robot: &Robot,
    p: &Vector3,
    bound: f64,
    centre: &Vector3,
    half: f64,
    h: f64,
    s: &mut Scan,
    mut near: Option<&mut Vec<(Vector3, f64)>>,
) {
    let g = groups(robot);
    for th in crossings(robot, p, bound, centre, half, h) {
        s.crossings += 1;
        let viol = classify(robot, p, &th, bound, &g, s);
        if let Some(n) = near.as_deref_mut() {
            if viol > -DELTA && viol < REFINE {
                n.push((th, viol));
            }
        }
    }
}

/// Classifies one crossing; returns its tension violation (N; negative inside the bounds,
/// NaN when degenerate).
fn classify(
    robot: &Robot,
    p: &Vector3,
    th: &Vector3,
    bound: f64,
    g: &[[Option<usize>; 2]; 5],
    s: &mut Scan,
) -> f64 {
    let Some(tau) = tensions_at(robot, p, th) else {
        s.degenerate += 1;
        return f64::NAN;
    };
    let viol = tau
        .iter()
        .map(|&t| (robot.t_min - t).max(t - robot.t_max))
        .fold(f64::NEG_INFINITY, f64::max);
    if viol > DELTA {
        return viol;
    }
    let border = viol > -DELTA || th.norm() > bound - DELTA_TILT;
    if border {
        s.border += 1;
    } else {
        s.inside += 1;
    }
    // Existence is all that is asked: one stable crossing of each kind is enough.
    if (border && s.stable_border > 0) || (!border && s.stable > 0) {
        return viol;
    }
    // Is the plate held there? Forward Newton from this very pose and these tensions.
    let pose = Pose {
        p: *p,
        r: exp_so3(th),
    };
    let phi = Vector3::zeros();
    let q = robot.motor_coordinates(&pose, &phi).expect("valid pose");
    let mut guess = Guess::from_pose(robot, &pose, &phi, &Vector3::zeros());
    for (c, grp) in g.iter().enumerate() {
        for i in grp.iter().flatten() {
            guess.tensions[*i] = tau[c];
        }
    }
    let opts = ForwardOptions {
        cold_fallback: false,
        ..ForwardOptions::default()
    };
    let f = forward(robot, &q, &Vector3::zeros(), &guess, &opts);
    let back = f.converged
        && (f.pose.p - p).norm() < 1e-4
        && theta_e(&(f.pose.r.transpose() * pose.r)) < 1e-3
        && f.n_slack() == 0;
    if !back {
        s.unconfirmed += 1;
    } else if f.stability.stable && border {
        s.stable_border += 1;
    } else if f.stability.stable {
        s.stable += 1;
        s.stable_tilt = th.norm();
    }
    viol
}

/// Tallies of one robot's check.
#[derive(Debug, Default)]
struct Tally {
    accepted: usize,
    rejected: usize,
    /// Rejected points with a stable in-bounds crossing (misses), as (point, tilt deg).
    misses: Vec<(usize, f64)>,
    /// Rejected points where inverse found no in-bounds equilibrium at all, but the scan
    /// found a crossing clearly inside the bounds.
    unseen_balance: Vec<usize>,
    crossings: usize,
}

/// Runs the check on a 3×3×2-interval grid (48 points) with tilt bound `bound`: every
/// accepted point re-checked by forward kinetostatics here (own tolerances: taut, in
/// bounds, stable, back at the same pose) and seen by the scan; every rejected point
/// scanned.
fn check(robot: &Robot, bound: f64) -> Tally {
    let h = 2f64.to_radians();
    let grid = Grid::of(robot, [3, 3, 2]);
    let mut t = Tally::default();
    for i in 0..grid.len() {
        let p = grid.point(i);
        let e = equilibrium_point(robot, i, &p, bound);
        let s = scan(robot, &p, bound, h);
        t.crossings += s.crossings;
        if e.feasible {
            t.accepted += 1;
            let pose = Pose { p, r: e.orientation };
            let phi = Vector3::zeros();
            let q = robot.motor_coordinates(&pose, &phi).unwrap();
            let guess = Guess::from_pose(robot, &pose, &phi, &Vector3::zeros());
            let f = forward(robot, &q, &Vector3::zeros(), &guess, &ForwardOptions::default());
            let name = &robot.name;
            assert!(
                f.converged && f.n_slack() == 0 && f.stability.stable,
                "{name}: point {i}"
            );
            assert!((f.pose.p - p).norm() < 1e-6 && (f.pose.r - e.orientation).norm() < 1e-6);
            assert!(f
                .tensions
                .iter()
                .all(|&t| t >= robot.t_min - 1e-6 && t <= robot.t_max + 1e-6));
            assert!(theta_e(&f.pose.r) <= bound + 1e-9);
            // The scan and its stability oracle see it too.
            assert!(
                s.stable + s.stable_border > 0,
                "{name}: accepted point {i}: the scan finds no stable crossing ({s:?})"
            );
            continue;
        }
        t.rejected += 1;
        if s.stable > 0 {
            t.misses.push((i, s.stable_tilt.to_degrees()));
        }
        if !e.balanced && s.inside > 0 {
            t.unseen_balance.push(i);
        }
    }
    t
}

/// Points rejected have no equilibrium the scan can find: on the lifting-loops robot (whose
/// equilibria are mostly stable) none has a stable in-bounds equilibrium within 20 deg; on
/// both it and the default robot (mostly unstable equilibria), wherever the workspace
/// found no equilibrium in bounds at all, the scan finds none either.
#[test]
fn rejected_points_have_no_equilibrium_the_scan_can_find() {
    let bound = 20f64.to_radians();
    let l = check(&lifting(), bound);
    assert!(l.accepted > 0 && l.rejected > 0, "{l:?}");
    assert!(l.misses.is_empty(), "lifting-loops: {l:?}");
    assert!(l.unseen_balance.is_empty(), "lifting-loops: {l:?}");
    let c = check(&Robot::default_robot(), bound);
    assert!(c.rejected > 0 && c.crossings > 0, "{c:?}");
    assert!(c.unseen_balance.is_empty(), "creator: {c:?}");
}

/// The same claim for the stability part on the default robot, whose least-tilt equilibria
/// are mostly unstable. At point 26 ((2.57, 2.23, 1.95) m) the least-tilt in-bounds
/// equilibrium is unstable while a stable one exists at about 18 deg: inverse kinetostatics
/// alone rejected it (the least-tilt *stable* equilibrium is not an optimum of its
/// problem), and so do the family's samples; the workspace's fallback scan
/// (`equilibrium_scan`, coarser than this one) finds it.
#[test]
fn default_robot_rejections_have_no_stable_equilibrium() {
    let c = check(&Robot::default_robot(), 20f64.to_radians());
    assert!(c.misses.is_empty(), "creator: {c:?}");
}
