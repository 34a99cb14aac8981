//! The physical static workspace: the plate positions at which a *stable*
//! equilibrium with tensions in bounds exists, the plate orientation left free, and the
//! least tilt `theta_e` it needs there.
//!
//! The paper's workspace fixes the orientation (`R = I`) and leaves the sphere moment free
//! (plate mode): a position counts even when the plate could never hang level there. This
//! one asks what the under-actuated robot can really do. The family of equilibria at the
//! position is searched ([`crate::equilibrium::family`]), and every equilibrium accepted is
//! re-checked by forward kinetostatics from the motor coordinates it implies: the plate
//! must come back to the same pose, with every cable taut and within bounds, and stable.

use crate::equilibrium::family::search_family;
use crate::workspace::Grid;
use cdpr_model::geometry::robot::Robot;
use cdpr_model::{Matrix3, Vector3, Vector8};

/// What the equilibrium workspace found at one grid point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquilibriumPoint {
    pub index: usize,
    pub position: Vector3,
    /// A stable equilibrium in bounds exists, with tilt within the limit, confirmed by
    /// forward kinetostatics.
    pub feasible: bool,
    /// Least tilt found (rad): of the stable equilibrium when `feasible`, else of the least
    /// tilted in-bounds one found; NaN when none was found.
    pub tilt: f64,
    /// The plate orientation of that equilibrium (meaningful when `balanced`).
    pub orientation: Matrix3,
    /// An equilibrium in bounds was found (stable or not; with a tilt bound, on the sheets
    /// of the family that come near it).
    pub balanced: bool,
    /// ... and it is stable.
    pub stable: bool,
    /// Forward kinetostatics from its motor coordinates returned the same pose and tensions.
    pub confirmed: bool,
    pub tensions: Vector8,
    /// Smallest distance of the equilibrium's tensions to the bounds (N).
    pub margin: f64,
}

/// Evaluates one position. `max_tilt` in radians. The least tilt found is reported (the
/// family search generates every candidate, and the one that holds is then lowered by the
/// least-tilt solver where it can be).
pub fn equilibrium_point(robot: &Robot, index: usize, p: &Vector3, max_tilt: f64) -> EquilibriumPoint {
    let f = search_family(robot, p, max_tilt, true);
    let mut out = EquilibriumPoint {
        index,
        position: *p,
        feasible: false,
        tilt: f64::NAN,
        orientation: Matrix3::identity(),
        balanced: f.least_balanced.is_some(),
        stable: false,
        confirmed: false,
        tensions: Vector8::from_element(f64::NAN),
        margin: f64::NAN,
    };
    if let Some((tilt, r, t)) = f.least_balanced {
        out.tilt = tilt;
        out.orientation = r;
        out.tensions = t;
        out.margin = robot.tension_margin(&t);
    }
    if let Some(s) = f.stable {
        out.balanced = true;
        out.stable = true;
        out.confirmed = true;
        out.feasible = true;
        out.tilt = s.tilt;
        out.orientation = s.pose.r;
        out.tensions = s.tensions;
        out.margin = robot.tension_margin(&s.tensions);
    }
    out
}

/// Whether position `p` belongs to the equilibrium workspace: the verdict of
/// [`equilibrium_point`], sooner (the first candidate that holds ends the search).
pub fn feasible(robot: &Robot, p: &Vector3, max_tilt: f64) -> bool {
    search_family(robot, p, max_tilt, false).stable.is_some()
}

/// Evaluates the grid in order, handing each point to `each`; returns `N_S`.
pub fn evaluate(robot: &Robot, grid: &Grid, max_tilt: f64, mut each: impl FnMut(&EquilibriumPoint)) -> usize {
    let mut n = 0;
    for i in 0..grid.len() {
        let r = equilibrium_point(robot, i, &grid.point(i), max_tilt);
        n += usize::from(r.feasible);
        each(&r);
    }
    n
}

#[cfg(test)]
mod tests_brute;

#[cfg(test)]
mod tests {
    use super::*;
    use cdpr_model::geometry::kinematics::Pose;
    use cdpr_model::kinetostatics::{
        forward, inverse, ForwardOptions, ForwardSolution, Guess, InverseOptions, InverseSolution,
    };

    /// Cold least-tilt inverse kinetostatics at `p`, sphere free, wheels at zero.
    fn least_tilt(robot: &Robot, p: &Vector3, opts: InverseOptions) -> InverseSolution {
        let z = Vector3::zeros();
        inverse(robot, p, &z, &z, None, &opts)
    }

    /// Where the plate settles under the motor coordinates of pose `(p, r)`.
    fn settle(robot: &Robot, p: &Vector3, r: &Matrix3) -> ForwardSolution {
        let z = Vector3::zeros();
        let pose = Pose { p: *p, r: *r };
        let q = robot.motor_coordinates(&pose, &z).unwrap();
        let guess = Guess::from_pose(robot, &pose, &z, &z);
        forward(robot, &q, &z, &guess, &ForwardOptions::default())
    }

    fn paper_criterion() -> Robot {
        Robot::from_toml_str(
            include_str!("../../../../configs/paper-criterion.toml"),
            "paper-criterion",
        )
        .unwrap()
    }

    fn lifting() -> Robot {
        Robot::from_toml_str(
            include_str!("../../../../configs/lifting-loops.toml"),
            "lifting-loops",
        )
        .unwrap()
    }

    /// Accepted points have stable in-bound equilibria that forward kinetostatics confirms;
    /// the tilt bound only removes points.
    #[test]
    fn accepted_points_are_confirmed_and_the_tilt_bound_only_removes() {
        let robot = lifting();
        let grid = Grid::of(&robot, [3, 3, 3]);
        let mut any = 0;
        for i in 0..grid.len() {
            let free = equilibrium_point(&robot, i, &grid.point(i), std::f64::consts::PI);
            let tight = equilibrium_point(&robot, i, &grid.point(i), 5f64.to_radians());
            if free.feasible {
                any += 1;
                assert!(free.stable && free.confirmed && free.balanced);
                assert!(free.margin >= -1e-9, "tensions in bounds");
            }
            assert!(!tight.feasible || free.feasible);
            if tight.feasible {
                assert!(tight.tilt <= 5f64.to_radians());
            }
        }
        assert!(any > 0, "the lifting-loops robot has an equilibrium workspace");
    }

    /// Where the least-tilt equilibrium is unstable, the workspace finds stable ones at a
    /// larger tilt on the default robot (whose least-tilt equilibria are mostly unstable),
    /// and the plate stays there: forward kinetostatics from their own motor coordinates
    /// returns them.
    #[test]
    fn stable_equilibria_are_found_beyond_an_unstable_least_tilt() {
        let robot = paper_criterion();
        let grid = Grid::of(&robot, [3, 3, 2]);
        let bound = 20f64.to_radians();
        let mut rescued = 0;
        for i in 0..grid.len() {
            let p = grid.point(i);
            let inv = least_tilt(
                &robot,
                &p,
                InverseOptions {
                    stop_stalled: true,
                    ..InverseOptions::default()
                },
            );
            if !(inv.feasible && !inv.stability.stable && inv.theta_e <= bound) {
                continue;
            }
            let e = equilibrium_point(&robot, i, &p, bound);
            if !e.feasible {
                continue;
            }
            rescued += 1;
            assert!(e.tilt <= bound && e.tilt >= inv.theta_e - 1e-9, "point {i}");
            let f = settle(&robot, &p, &e.orientation);
            assert!(f.converged && f.stability.stable && f.n_slack() == 0, "point {i}");
            assert!((f.pose.r - e.orientation).norm() < 1e-6, "point {i}");
        }
        assert!(rescued > 0, "no point had an unstable least tilt");
    }

    /// The family search reaches equilibria that least-tilt inverse kinetostatics with all
    /// its restarts (cold starts within 52° of level) does not: the plate stays at each of
    /// them (forward kinetostatics from its own motor coordinates), and the fast verdict of
    /// [`feasible`] is the reported one.
    #[test]
    fn the_family_reaches_equilibria_the_restarts_miss_and_the_fast_verdict_agrees() {
        let robot = paper_criterion();
        let grid = Grid::of(&robot, [3, 3, 3]);
        let free = std::f64::consts::PI;
        let mut beyond = 0;
        for i in 0..grid.len() {
            let p = grid.point(i);
            let e = equilibrium_point(&robot, i, &p, free);
            assert_eq!(e.feasible, feasible(&robot, &p, free), "point {i}");
            let inv = least_tilt(&robot, &p, InverseOptions::default());
            if !e.feasible || inv.feasible {
                continue;
            }
            beyond += 1;
            let f = settle(&robot, &p, &e.orientation);
            assert!(f.converged && f.stability.stable && f.n_slack() == 0, "point {i}");
            assert!((f.pose.r - e.orientation).norm() < 1e-6, "point {i}");
            assert!(e.margin >= -1e-9, "point {i}: tensions in bounds");
        }
        assert!(beyond > 0, "no point beyond the restarts' reach");
    }

    /// A position where the weight cannot be balanced at any orientation within bounds is
    /// rejected: with t_max below what the weight needs, nothing balances.
    #[test]
    fn too_weak_cables_have_no_equilibrium_workspace() {
        let mut robot = lifting();
        robot.t_max = robot.t_min + 0.5;
        let p = (robot.workspace_min + robot.workspace_max) / 2.0;
        let r = equilibrium_point(&robot, 0, &p, std::f64::consts::PI);
        assert!(!r.balanced && !r.feasible);
    }
}
