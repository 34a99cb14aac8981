//! The equilibrium objective of the arrangement search: how many grid points of an
//! arrangement have a stable equilibrium with tensions in bounds and tilt within the bound,
//! the plate orientation free — exactly the verdict of
//! [`crate::equilibrium::workspace::equilibrium_point`], point by point (through
//! [`crate::equilibrium::workspace::feasible`], which stops at the first equilibrium that holds),
//! so the search's count of a fully evaluated arrangement is the `N_S` that
//! `cdpr workspace --mode equilibrium` reports for it.
//!
//! A point costs a search of the family of equilibria ([`crate::equilibrium::family`]): a
//! few dozen small Newton solves and forward checks, 50–70 µs on average per thread in
//! release (measured 2026-12-17 by `cargo bench -p cdpr-model --bench arrange_equilibrium`,
//! which prints it), more where its lattice-scan fallback runs.
//! So the exact pruning of [`crate::arrange::search`] matters most here, and what makes it bite is
//! the *order* of the points: an arrangement is dropped after `n - need + 1` failures, so
//! the points visited first should be those likeliest to fail.
//! Which those are depends on the design, not only on the distance to the box's boundary,
//! so the order adapts: every failure is counted per point (shared by all workers), and
//! each batch of arrangements visits the points by failure count, most first (ties:
//! boundary first). Counts are order-independent; only the work spent on hopeless
//! arrangements changes.
//!
//! No cheaper exact rejection test is used. The obvious provable candidates involve the
//! forces only (the weight must lie within what cables whose directions can swing by at
//! most `asin(|b_i| / |a_i - p|)` can pull with tensions in bounds); by a back-of-envelope
//! count they cannot bind on the default robot, whose 150 N cables hold an 18 N weight from
//! every point of the box (even at its top the upper cables' vertical reach is several times
//! the weight plus the lower cables' minimum pull). What rejects points is the moment
//! balance under the under-actuation (equal strand tensions in every loop), and we know no
//! cheap relaxation of it that holds for every orientation.

use crate::arrange::search::{boundary_first, Outcome};
use crate::equilibrium::workspace::feasible;
use crate::workspace::Grid;
use cdpr_model::geometry::robot::Robot;
use cdpr_model::Vector3;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicUsize, Ordering};

/// What all workers of one search share: the grid's positions, the static boundary-first
/// rank of every point, and how often each point has failed so far.
pub(crate) struct EqShared {
    positions: Vec<Vector3>,
    /// `rank[j]`: position of point j in the boundary-first order.
    rank: Vec<u32>,
    fails: Vec<AtomicU32>,
}

impl EqShared {
    pub fn new(grid: &Grid) -> Self {
        let positions: Vec<Vector3> = (0..grid.len()).map(|i| grid.point(i)).collect();
        let mut rank = vec![0u32; positions.len()];
        for (r, &j) in boundary_first(grid, &positions).iter().enumerate() {
            rank[j] = r as u32;
        }
        let fails = (0..positions.len()).map(|_| AtomicU32::new(0)).collect();
        Self {
            positions,
            rank,
            fails,
        }
    }

    /// The visit order for the next batch: most failures first, then boundary first.
    pub fn order(&self) -> Vec<usize> {
        let mut o: Vec<usize> = (0..self.positions.len()).collect();
        o.sort_by_key(|&j| {
            (
                std::cmp::Reverse(self.fails[j].load(Ordering::Relaxed)),
                self.rank[j],
            )
        });
        o
    }
}

/// Counts the equilibrium-workspace points of one arrangement (`robot` already carries it),
/// visiting `order`; with `need`, gives up once `found + left < need`.
pub(crate) fn count_equilibrium(
    robot: &Robot,
    shared: &EqShared,
    order: &[usize],
    max_tilt: f64,
    need: Option<&AtomicUsize>,
    cancel: &AtomicBool,
    tests: &mut u64,
) -> Outcome {
    let n = order.len();
    let mut found = 0usize;
    for (done, &j) in order.iter().enumerate() {
        if need.is_some_and(|nd| found + (n - done) < nd.load(Ordering::Relaxed)) {
            return Outcome::Pruned;
        }
        if cancel.load(Ordering::Relaxed) {
            return Outcome::Cancelled;
        }
        *tests += 1;
        if feasible(robot, &shared.positions[j], max_tilt) {
            found += 1;
        } else {
            shared.fails[j].fetch_add(1, Ordering::Relaxed);
        }
    }
    Outcome::Counted(found)
}
