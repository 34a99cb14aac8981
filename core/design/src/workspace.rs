//! Static workspace on a grid (paper, section 4): which plate positions, at a given plate
//! orientation, admit tensions within bounds that balance the weight.
//!
//! `R_S = N_S / ((n_x+1)(n_y+1)(n_z+1))`. Points are visited x fastest, then y, then z, so
//! point `i` has indices `(i % (n_x+1), (i / (n_x+1)) % (n_y+1), i / ((n_x+1)(n_y+1)))`.

use cdpr_model::geometry::kinematics::Pose;
use cdpr_model::geometry::robot::Robot;
use cdpr_model::tension::{Method, Mode, TensionResult, TensionSolver};
use cdpr_model::{Matrix3, Vector3};

/// A regular grid of plate positions over a box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Intervals per axis `[n_x, n_y, n_z]` (each at least 1).
    pub n: [usize; 3],
    pub min: Vector3,
    pub max: Vector3,
}

impl Grid {
    /// The robot's workspace box with `n` intervals per axis.
    pub fn of(robot: &Robot, n: [usize; 3]) -> Self {
        Self {
            n: n.map(|k| k.max(1)),
            min: robot.workspace_min,
            max: robot.workspace_max,
        }
    }

    /// Number of grid points, `(n_x+1)(n_y+1)(n_z+1)`.
    pub fn len(&self) -> usize {
        (self.n[0] + 1) * (self.n[1] + 1) * (self.n[2] + 1)
    }

    /// Always false: a grid has at least 8 points.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Integer indices of point `i`.
    pub fn indices(&self, i: usize) -> [usize; 3] {
        let (nx, ny) = (self.n[0] + 1, self.n[1] + 1);
        [i % nx, (i / nx) % ny, i / (nx * ny)]
    }

    /// Position of point `i`.
    pub fn point(&self, i: usize) -> Vector3 {
        let idx = self.indices(i);
        let mut p = Vector3::zeros();
        for k in 0..3 {
            p[k] = self.min[k] + (self.max[k] - self.min[k]) * idx[k] as f64 / self.n[k] as f64;
        }
        p
    }
}

/// What the workspace evaluation found at one grid point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointResult {
    pub index: usize,
    pub position: Vector3,
    /// The tension result; `None` when the model is undefined there (a zero-length cable).
    pub tension: Option<TensionResult>,
    /// The capacity margin (N): the best distance to the bounds any equilibrium keeps here.
    pub capacity: Option<f64>,
}

impl PointResult {
    pub fn feasible(&self) -> bool {
        self.tension.is_some_and(|t| t.feasible)
    }
}

/// Counts of a workspace evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    pub points: usize,
    /// `N_S`.
    pub feasible: usize,
    /// `R_S = N_S / points`.
    pub ratio: f64,
    /// Smallest and largest capacity margin over the feasible points (N); NaN when none.
    pub margin_min: f64,
    pub margin_max: f64,
}

/// Solves every grid point (with the chosen method) and hands each result to `each`.
/// Returns the summary. The closure sees points in grid order.
pub fn evaluate(
    robot: &Robot,
    grid: &Grid,
    orientation: &Matrix3,
    mode: Mode,
    method: Method,
    m_ext: &Vector3,
    mut each: impl FnMut(&PointResult),
) -> Summary {
    let mut solver = TensionSolver::new(robot);
    let mut s = Summary {
        points: grid.len(),
        feasible: 0,
        ratio: 0.0,
        margin_min: f64::NAN,
        margin_max: f64::NAN,
    };
    for i in 0..grid.len() {
        let r = point(robot, &mut solver, grid, i, orientation, mode, method, m_ext);
        if r.feasible() {
            s.feasible += 1;
            let m = r.capacity.unwrap_or(f64::NAN);
            s.margin_min = if s.margin_min.is_nan() {
                m
            } else {
                s.margin_min.min(m)
            };
            s.margin_max = if s.margin_max.is_nan() {
                m
            } else {
                s.margin_max.max(m)
            };
        }
        each(&r);
    }
    s.ratio = s.feasible as f64 / s.points as f64;
    s
}

/// Solves one grid point.
#[allow(clippy::too_many_arguments)]
pub fn point(
    robot: &Robot,
    solver: &mut TensionSolver,
    grid: &Grid,
    i: usize,
    orientation: &Matrix3,
    mode: Mode,
    method: Method,
    m_ext: &Vector3,
) -> PointResult {
    let position = grid.point(i);
    let pose = Pose {
        p: position,
        r: *orientation,
    };
    let Ok(e) = robot.eval(&pose, m_ext) else {
        return PointResult {
            index: i,
            position,
            tension: None,
            capacity: None,
        };
    };
    let tension = Some(solver.solve(robot, &e, mode, method));
    let capacity = solver.capacity_margin(robot, &e, mode);
    PointResult {
        index: i,
        position,
        tension,
        capacity,
    }
}

/// `N_S` only, with the cheaper feasibility test (what the arrangement search needs).
pub fn count_feasible(
    robot: &Robot,
    grid: &Grid,
    orientation: &Matrix3,
    mode: Mode,
    m_ext: &Vector3,
) -> usize {
    let mut solver = TensionSolver::new(robot);
    (0..grid.len())
        .filter(|&i| {
            let pose = Pose {
                p: grid.point(i),
                r: *orientation,
            };
            robot
                .eval(&pose, m_ext)
                .is_ok_and(|e| solver.is_feasible(robot, &e, mode))
        })
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_counts_and_corners() {
        let r = Robot::default_robot();
        let g = Grid::of(&r, [2, 3, 4]);
        assert_eq!(g.len(), 3 * 4 * 5);
        assert_eq!(g.point(0), r.workspace_min);
        assert!((g.point(g.len() - 1) - r.workspace_max).norm() < 1e-12);
        assert_eq!(g.indices(3), [0, 1, 0]);
        assert_eq!(g.indices(12), [0, 0, 1]);
    }

    #[test]
    fn summary_matches_the_points_and_the_cheap_count() {
        let r = Robot::default_robot();
        let g = Grid::of(&r, [4, 4, 4]);
        let mut n = 0;
        let mut seen = 0;
        let s = evaluate(
            &r,
            &g,
            &Matrix3::identity(),
            Mode::Plate,
            Method::MinNorm,
            &Vector3::zeros(),
            |p| {
                seen += 1;
                n += usize::from(p.feasible());
            },
        );
        assert_eq!(seen, g.len());
        assert_eq!(s.feasible, n);
        assert_eq!(
            count_feasible(&r, &g, &Matrix3::identity(), Mode::Plate, &Vector3::zeros()),
            n
        );
        assert!((s.ratio - n as f64 / g.len() as f64).abs() < 1e-15);
    }
}
