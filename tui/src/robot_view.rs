//! What the UI needs to know about the robot: [`RobotView`], plain numbers copied once from
//! the model so that rendering never touches `cdpr_model`, and [`WorkspaceSlice`], the
//! feasible plate positions in the horizontal plane the plate is in.

use std::time::Instant;

use cdpr_model::geometry::kinematics::Pose;
use cdpr_model::tension::{Mode as TensionMode, TensionSolver};
use cdpr_model::{Matrix3, Robot, Vector3, N_CABLES, N_LOOPS};

/// The robot's fixed parameters, as the panels show them.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotView {
    pub name: String,
    /// Lower cable tension bound, N.
    pub t_min: f64,
    /// Upper cable tension bound, N.
    pub t_max: f64,
    /// Exit point of each cable (`Robot::a`, F0, m), indexed by cable: what the top view
    /// draws, labelled with the cable number so that a red bar can be found on the frame.
    pub exit_points: [[f64; 3]; N_CABLES],
    /// Loop k joins cables `[i_k, j_k]` (0-based); the drum torque is
    /// `tau_k = r_d (t_{i_k} - t_{j_k})` (`Robot::loops`, `docs/model.md`).
    pub loops: [[usize; 2]; N_LOOPS],
    /// The loop drum radius `r_d`, m: the lever between a loop's tension difference and
    /// its wheel torque.
    pub drum_radius: f64,
    /// The workspace box, F0, m.
    pub workspace_min: [f64; 3],
    pub workspace_max: [f64; 3],
}

impl RobotView {
    pub fn new(robot: &Robot) -> Self {
        Self {
            name: robot.name.clone(),
            t_min: robot.t_min,
            t_max: robot.t_max,
            exit_points: robot.a.map(|p| [p.x, p.y, p.z]),
            loops: robot.loops,
            drum_radius: robot.drum_radius,
            workspace_min: [
                robot.workspace_min.x,
                robot.workspace_min.y,
                robot.workspace_min.z,
            ],
            workspace_max: [
                robot.workspace_max.x,
                robot.workspace_max.y,
                robot.workspace_max.z,
            ],
        }
    }

    /// The loop cable `c` belongs to and its strand (0: `+r_d`, 1: `-r_d`), if any.
    pub fn loop_of(&self, c: usize) -> Option<(usize, usize)> {
        self.loops
            .iter()
            .enumerate()
            .find_map(|(k, pair)| pair.iter().position(|&x| x == c).map(|s| (k, s)))
    }

    /// Wheel (drum) torques implied by cable tensions: `tau_k = r_d (t_{i_k} - t_{j_k})`,
    /// N·m, the same as `Robot::wheel_torques`.
    pub fn wheel_torques(&self, t: &[f64; N_CABLES]) -> [f64; N_LOOPS] {
        self.loops.map(|[i, j]| self.drum_radius * (t[i] - t[j]))
    }
}

/// Grid points per axis of a [`WorkspaceSlice`] (41: 40 intervals, 7.5 cm on a 3 m box).
pub const SLICE_N: usize = 41;
/// The slice is recomputed when the plate's height moves by more than this, m.
pub const SLICE_DZ: f64 = 0.02;

/// Feasibility of plate positions on a `SLICE_N` × `SLICE_N` grid over the workspace box's
/// x-y extent at one height, the plate level (`R = I`) and the sphere free (tension mode
/// `plate`): the paper's static workspace, the test `cdpr workspace` runs per grid point
/// (`Robot::eval` then `TensionSolver::is_feasible`), cut at the plate's height so the
/// operator sees how far the plate can go from where it is.
///
/// Storage is preallocated; a recompute allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspaceSlice {
    /// Height the slice was requested at, m (computed at it clamped to the box); NaN until
    /// the first compute.
    pub z: f64,
    /// `feasible[iy * SLICE_N + ix]`.
    pub feasible: Vec<bool>,
    pub x_range: [f64; 2],
    pub y_range: [f64; 2],
    /// Feasible points of the last compute.
    pub count: usize,
    /// Wall time of the last compute, s (shown in the top view's title).
    pub compute_s: f64,
    /// Computes so far (a test checks that small z moves do not recompute).
    pub computes: u64,
}

impl WorkspaceSlice {
    /// An empty slice over `robot`'s x-y box.
    pub fn new(robot: &Robot) -> Self {
        Self {
            z: f64::NAN,
            feasible: vec![false; SLICE_N * SLICE_N],
            x_range: [robot.workspace_min.x, robot.workspace_max.x],
            y_range: [robot.workspace_min.y, robot.workspace_max.y],
            count: 0,
            compute_s: 0.0,
            computes: 0,
        }
    }

    /// Whether a plate at height `z` needs a recompute (first time, or moved > `SLICE_DZ`).
    pub fn is_stale(&self, z: f64) -> bool {
        z.is_finite() && (self.z.is_nan() || (z - self.z).abs() > SLICE_DZ)
    }

    /// Position of grid point `(ix, iy)` (x, y), m.
    pub fn point(&self, ix: usize, iy: usize) -> (f64, f64) {
        let f = |i: usize, r: [f64; 2]| r[0] + (r[1] - r[0]) * i as f64 / (SLICE_N - 1) as f64;
        (f(ix, self.x_range), f(iy, self.y_range))
    }

    pub fn is_feasible(&self, ix: usize, iy: usize) -> bool {
        self.feasible[iy * SLICE_N + ix]
    }

    /// A feasible point with an infeasible (or off-grid) 4-neighbour: the slice's boundary.
    pub fn is_boundary(&self, ix: usize, iy: usize) -> bool {
        if !self.is_feasible(ix, iy) {
            return false;
        }
        let n = SLICE_N;
        ix == 0
            || iy == 0
            || ix == n - 1
            || iy == n - 1
            || !self.is_feasible(ix - 1, iy)
            || !self.is_feasible(ix + 1, iy)
            || !self.is_feasible(ix, iy - 1)
            || !self.is_feasible(ix, iy + 1)
    }

    /// Recomputes every point at height `z` (clamped to the workspace box).
    pub fn compute(&mut self, robot: &Robot, z: f64) {
        let start = Instant::now();
        // Remember the requested height (staleness is judged against it), solve at the
        // clamped one: a plate outside the box sees the nearest face's slice.
        self.z = z;
        let z = z.clamp(robot.workspace_min.z, robot.workspace_max.z);
        let mut solver = TensionSolver::new(robot);
        let m_ext = Vector3::zeros();
        let mut count = 0;
        for iy in 0..SLICE_N {
            for ix in 0..SLICE_N {
                let (x, y) = self.point(ix, iy);
                let pose = Pose {
                    p: Vector3::new(x, y, z),
                    r: Matrix3::identity(),
                };
                let ok = robot
                    .eval(&pose, &m_ext)
                    .is_ok_and(|e| solver.is_feasible(robot, &e, TensionMode::Plate));
                self.feasible[iy * SLICE_N + ix] = ok;
                count += usize::from(ok);
            }
        }
        self.count = count;
        self.computes += 1;
        self.compute_s = start.elapsed().as_secs_f64();
    }

    /// Recomputes if `z` is stale; whether it did.
    pub fn update(&mut self, robot: &Robot, z: f64) -> bool {
        let stale = self.is_stale(z);
        if stale {
            self.compute(robot, z);
        }
        stale
    }
}
