//! The optimal-arrangement search: the score of every arrangement of an [`Enumeration`],
//! keeping the best K. Two objectives ([`Objective`]):
//! - `Workspace`: the paper's static workspace `N_S` at a fixed orientation (plate or full
//!   mode);
//! - `Equilibrium`: the number of grid points of the *equilibrium* workspace
//!   ([`crate::equilibrium::workspace`]): a stable equilibrium with tensions in bounds and tilt within
//!   the bound, orientation free (see [`crate::arrange::search_eq`]).
//!
//! Exact speed-ups only:
//! - plate columns `[u; (R b) × u]` are cached per (exit point, anchor point, grid point),
//!   since every arrangement reuses the same 8 × 15 pairs (workspace objective);
//! - an arrangement stops being evaluated as soon as its count plus the points left cannot
//!   reach the current K-th best (the bound only rises, and a pruned arrangement is strictly
//!   worse than the final K-th best, so the top K are exactly those of a full search);
//! - points are visited where failure is likeliest first, so pruning bites early: boundary
//!   first (workspace objective), and for the equilibrium objective the points that have
//!   failed most often in the arrangements evaluated so far. The order never changes a count
//!   of a fully evaluated arrangement, only how soon a hopeless one is dropped.
//!
//! Results are sorted by (count descending, id ascending): deterministic whatever the thread
//! timing.

use crate::arrange::search_eq::{count_equilibrium, EqShared};
use crate::arrange::Enumeration;
use crate::workspace::Grid;
use cdpr_model::geometry::kinematics::{Cables, Eval, Pose};
use cdpr_model::geometry::robot::Robot;
use cdpr_model::tension::{Mode, TensionSolver};
use cdpr_model::{Matrix3, Matrix9x8, Vector3, Vector8, N_ANCHORS, N_CABLES};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;

/// What an arrangement is ranked by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Objective {
    /// `N_S` of the static workspace at `SearchOptions::orientation` in `SearchOptions::mode`.
    Workspace,
    /// `N_S` of the equilibrium workspace with least tilt at most `max_tilt` (rad).
    Equilibrium { max_tilt: f64 },
}

/// What to search.
#[derive(Debug, Clone, Copy)]
pub struct SearchOptions {
    pub grid: Grid,
    /// Plate orientation at which the workspace is evaluated (the paper: identity).
    /// Workspace objective only.
    pub orientation: Matrix3,
    /// Workspace objective only.
    pub mode: Mode,
    /// Workspace objective only (the equilibrium objective uses `m_ext = 0`, as
    /// [`crate::equilibrium::workspace`] does).
    pub m_ext: Vector3,
    pub objective: Objective,
    /// How many of the best arrangements to keep.
    pub top_k: usize,
    /// Stop evaluating an arrangement once it cannot enter the top K (exact).
    pub prune: bool,
}

/// One ranked arrangement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ranked {
    pub id: usize,
    /// `N_S` (of the objective's workspace).
    pub feasible: usize,
    /// `R_S`.
    pub ratio: f64,
}

/// Outcome of a search.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    /// Best first.
    pub top: Vec<Ranked>,
    /// Arrangements examined (fully or until pruned).
    pub examined: usize,
    /// Of those, stopped early by the bound.
    pub pruned: usize,
    /// Point tests carried out (tension feasibility, or equilibrium solves).
    pub point_tests: u64,
    /// True when stopped by the cancel flag before the end: `top` is the best so far.
    pub cancelled: bool,
}

/// How the evaluation of one arrangement ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Outcome {
    /// Every point evaluated: the count.
    Counted(usize),
    /// Dropped: it cannot reach the K-th best.
    Pruned,
    /// The cancel flag stopped it half-way: no result.
    Cancelled,
}

/// Grid points ordered boundary first (normalised infinity-norm distance from the box
/// centre, descending; ties by index), where infeasibility is likeliest.
pub(crate) fn boundary_first(grid: &Grid, positions: &[Vector3]) -> Vec<usize> {
    let c = (grid.min + grid.max) / 2.0;
    let half = (grid.max - grid.min) / 2.0;
    let mut order: Vec<usize> = (0..positions.len()).collect();
    order.sort_by_key(|i| {
        let d = (positions[*i] - c).component_div(&half);
        -(d.amax() * 1e6).round() as i64
    });
    order
}

/// Plate columns and weight wrench for every (exit, anchor, point) at one orientation.
struct Cache {
    n_points: usize,
    /// Visit order: boundary points first.
    order: Vec<usize>,
    /// `[u; (R b) × u]`; NaN when the cable would have zero length there.
    cols: Vec<[f64; 6]>,
    positions: Vec<Vector3>,
}

impl Cache {
    fn new(robot: &Robot, grid: &Grid, r: &Matrix3) -> Self {
        let n_points = grid.len();
        let positions: Vec<Vector3> = (0..n_points).map(|i| grid.point(i)).collect();
        let mut cols = vec![[f64::NAN; 6]; N_CABLES * N_ANCHORS * n_points];
        for e in 0..N_CABLES {
            for a in 0..N_ANCHORS {
                let rb = r * robot.anchor_candidates[a];
                for (j, p) in positions.iter().enumerate() {
                    let l = robot.exit_points[e] - p - rb;
                    let n = l.norm();
                    if n > 1e-9 {
                        let u = l / n;
                        let d = rb.cross(&u);
                        cols[(e * N_ANCHORS + a) * n_points + j] = [u.x, u.y, u.z, d.x, d.y, d.z];
                    }
                }
            }
        }
        let order = boundary_first(grid, &positions);
        Self {
            n_points,
            order,
            cols,
            positions,
        }
    }

    fn col(&self, exit: usize, anchor: usize, j: usize) -> &[f64; 6] {
        &self.cols[(exit * N_ANCHORS + anchor) * self.n_points + j]
    }
}

/// Counts the feasible points of one arrangement (workspace objective), giving up once
/// `found + left < need`.
fn count_workspace(
    robot: &Robot,
    cache: &Cache,
    solver: &mut TensionSolver,
    opts: &SearchOptions,
    need: &AtomicUsize,
    tests: &mut u64,
) -> Outcome {
    let pose0 = Pose {
        p: Vector3::zeros(),
        r: opts.orientation,
    };
    let mut eval = Eval {
        pose: pose0,
        cables: Cables {
            vectors: [Vector3::zeros(); N_CABLES],
            lengths: Vector8::zeros(),
            units: [Vector3::zeros(); N_CABLES],
            anchors_f0: [Vector3::zeros(); N_CABLES],
        },
        w: Matrix9x8::zeros(),
        w_e: robot.external_wrench(&pose0, &opts.m_ext),
    };
    let sw = opts.orientation * robot.wrist_block;
    eval.w.fixed_rows_mut::<3>(6).copy_from(&sw);
    let n = cache.n_points;
    let mut found = 0usize;
    for (done, &j) in cache.order.iter().enumerate() {
        if opts.prune && found + (n - done) < need.load(Ordering::Relaxed) {
            return Outcome::Pruned;
        }
        let mut ok = true;
        for i in 0..N_CABLES {
            let c = cache.col(robot.arrangement.exit[i], robot.arrangement.anchor[i], j);
            if c[0].is_nan() {
                ok = false;
                break;
            }
            for (k, v) in c.iter().enumerate() {
                eval.w[(k, i)] = *v;
            }
        }
        if !ok {
            continue;
        }
        eval.pose.p = cache.positions[j];
        *tests += 1;
        if solver.is_feasible(robot, &eval, opts.mode) {
            found += 1;
        }
    }
    Outcome::Counted(found)
}

/// Searches the arrangements `ids` of `enumeration` (any subset, any order). `progress`
/// gets the number of arrangements finished since its last call; `cancel` stops the search
/// (between arrangements, and between points for the equilibrium objective), keeping the
/// best so far.
pub fn search(
    robot: &Robot,
    enumeration: &Enumeration,
    ids: &[usize],
    opts: &SearchOptions,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
) -> SearchResult {
    search_above(robot, enumeration, ids, opts, 0, progress, cancel)
}

/// [`search`] for arrangements that reach at least `floor` points only: the pruning bound
/// starts at `floor` instead of rising from zero, so arrangements that cannot reach it are
/// dropped as early as the points allow and never enter `top`. With `floor = 0` it is
/// [`search`]. The local search ([`crate::arrange::refine`]) asks this of each neighbourhood, with
/// `floor` one above the arrangement it is improving on.
pub fn search_above(
    robot: &Robot,
    enumeration: &Enumeration,
    ids: &[usize],
    opts: &SearchOptions,
    floor: usize,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
) -> SearchResult {
    let cache = match opts.objective {
        Objective::Workspace => Some(Cache::new(robot, &opts.grid, &opts.orientation)),
        Objective::Equilibrium { .. } => None,
    };
    let eq = match opts.objective {
        Objective::Equilibrium { .. } => Some(EqShared::new(&opts.grid)),
        Objective::Workspace => None,
    };
    let k = opts.top_k.max(1);
    let need = AtomicUsize::new(floor);
    let top: Mutex<Vec<Ranked>> = Mutex::new(Vec::with_capacity(k + 1));
    let examined = AtomicUsize::new(0);
    let pruned = AtomicUsize::new(0);
    let tests = AtomicU64::new(0);
    let points = opts.grid.len() as f64;
    // An equilibrium evaluation costs ~1 ms per point: small chunks keep the progress bar
    // and the adaptive point order fresh.
    let chunk = match opts.objective {
        Objective::Workspace => 64,
        Objective::Equilibrium { .. } => 2,
    };
    ids.par_chunks(chunk).for_each_init(
        || TensionSolver::new(robot),
        |solver, chunk_ids| {
            if cancel.load(Ordering::Relaxed) {
                return;
            }
            let order = eq.as_ref().map(EqShared::order);
            let mut my_tests = 0u64;
            let mut finished = 0u64;
            for &id in chunk_ids {
                if cancel.load(Ordering::Relaxed) {
                    break;
                }
                finished += 1;
                let Ok(r) = robot.with_arrangement(enumeration.arrangement(id)) else {
                    examined.fetch_add(1, Ordering::Relaxed);
                    continue;
                };
                let outcome = match (opts.objective, &cache, &eq, &order) {
                    (Objective::Workspace, Some(c), _, _) => {
                        count_workspace(&r, c, solver, opts, &need, &mut my_tests)
                    }
                    (Objective::Equilibrium { max_tilt }, _, Some(s), Some(o)) => count_equilibrium(
                        &r,
                        s,
                        o,
                        max_tilt,
                        opts.prune.then_some(&need),
                        cancel,
                        &mut my_tests,
                    ),
                    _ => unreachable!("the cache matches the objective"),
                };
                match outcome {
                    Outcome::Cancelled => {
                        finished -= 1;
                        break;
                    }
                    Outcome::Pruned => {
                        pruned.fetch_add(1, Ordering::Relaxed);
                    }
                    // The last point can fail after the bound was checked: below the floor
                    // is as good as pruned.
                    Outcome::Counted(found) if found < floor => {
                        pruned.fetch_add(1, Ordering::Relaxed);
                    }
                    Outcome::Counted(found) => {
                        let mut t = top.lock().expect("no panics while holding the lock");
                        t.push(Ranked {
                            id,
                            feasible: found,
                            ratio: found as f64 / points,
                        });
                        t.sort_by(|a, b| b.feasible.cmp(&a.feasible).then(a.id.cmp(&b.id)));
                        t.truncate(k);
                        if t.len() == k {
                            need.store(t[k - 1].feasible.max(floor), Ordering::Relaxed);
                        }
                    }
                }
                examined.fetch_add(1, Ordering::Relaxed);
            }
            tests.fetch_add(my_tests, Ordering::Relaxed);
            progress(finished);
        },
    );
    let top = top.into_inner().expect("no poisoned lock");
    SearchResult {
        top,
        examined: examined.into_inner(),
        pruned: pruned.into_inner(),
        point_tests: tests.into_inner(),
        cancelled: cancel.load(Ordering::Relaxed),
    }
}

/// `0..n` as a list of ids (the whole enumeration).
pub fn all_ids(n: usize) -> Vec<usize> {
    (0..n).collect()
}

/// `n` ids spread evenly over `0..len` (`floor(j len / n)`): a fixed, deterministic subset
/// that samples every single-cable combination and permutation prefix alike.
pub fn strided_ids(len: usize, n: usize) -> Vec<usize> {
    let n = n.min(len);
    (0..n).map(|j| j * len / n).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arrange::SingleSet;
    use crate::workspace::count_feasible;

    fn opts(robot: &Robot, n: usize, k: usize, prune: bool) -> SearchOptions {
        SearchOptions {
            grid: Grid::of(robot, [n, n, n]),
            orientation: Matrix3::identity(),
            mode: Mode::Plate,
            m_ext: Vector3::zeros(),
            objective: Objective::Workspace,
            top_k: k,
            prune,
        }
    }

    /// The search (cache, pruning, parallel) equals brute force — a fresh robot per
    /// arrangement and a plain count of its workspace — over all 120,960 arrangements of
    /// the reduced set on a small grid.
    #[test]
    fn search_equals_brute_force_on_a_small_grid() {
        let robot = Robot::default_robot();
        let e = Enumeration::new(&robot, SingleSet::Reduced);
        let o = opts(&robot, 2, 5, true);
        let cancel = AtomicBool::new(false);
        let mut brute: Vec<Ranked> = (0..e.len())
            .into_par_iter()
            .map(|id| {
                let r = robot.with_arrangement(e.arrangement(id)).unwrap();
                let f = count_feasible(&r, &o.grid, &o.orientation, o.mode, &o.m_ext);
                Ranked {
                    id,
                    feasible: f,
                    ratio: f as f64 / o.grid.len() as f64,
                }
            })
            .collect();
        brute.sort_by(|a, b| b.feasible.cmp(&a.feasible).then(a.id.cmp(&b.id)));
        brute.truncate(5);
        let got = search(&robot, &e, &all_ids(e.len()), &o, &|_| {}, &cancel);
        assert_eq!(got.top, brute);
        assert_eq!(got.examined, e.len());
        assert!(brute[0].feasible > 0, "the small grid should have some workspace");
    }

    #[test]
    fn pruning_changes_nothing() {
        let robot = Robot::default_robot();
        let e = Enumeration::new(&robot, SingleSet::Reduced);
        let cancel = AtomicBool::new(false);
        let range: Vec<usize> = (40_320..40_320 + 3_000).collect();
        let a = search(&robot, &e, &range, &opts(&robot, 3, 4, true), &|_| {}, &cancel);
        let b = search(&robot, &e, &range, &opts(&robot, 3, 4, false), &|_| {}, &cancel);
        assert_eq!(a.top, b.top);
        assert_eq!(a.examined, 3_000);
        assert!(a.point_tests <= b.point_tests);
    }

    #[test]
    fn cancel_keeps_best_so_far() {
        let robot = Robot::default_robot();
        let e = Enumeration::new(&robot, SingleSet::Reduced);
        let cancel = AtomicBool::new(true);
        let r = search(
            &robot,
            &e,
            &all_ids(e.len()),
            &opts(&robot, 2, 3, true),
            &|_| {},
            &cancel,
        );
        assert!(r.cancelled);
        assert!(r.examined < e.len());
    }
}

#[cfg(test)]
mod tests_eq;
