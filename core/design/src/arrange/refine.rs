//! Local search over arrangements: hill-climbing from the best arrangements a (sampled)
//! search found, one cable move at a time.
//!
//! Why: the equilibrium objective costs tens of microseconds per point, so the whole reduced
//! set takes half an hour (BENCHMARKS.md), and a preview evaluates a sample of a few
//! hundred arrangements. The best of a sample is rarely the best nearby: arrangements that
//! differ by one cable move mostly share their good points. Climbing from it finds better
//! designs in a minute or two. It proves nothing about the global optimum (only the exhaustive search does),
//! and the report says so; what it guarantees is that the arrangement it ends on is a *local*
//! optimum — no single move improves it — with a count equal to a full evaluation.
//!
//! Moves ([`neighbours`]): swap the anchor points of two cables (28), or move a single
//! cable to an unused single-cable candidate (2 in the reduced set, 14 in the full one).
//! Each round evaluates the whole neighbourhood with [`search_above`], whose pruning bound
//! starts one above the current count, so a neighbour that cannot beat it is dropped after
//! as few points as possible: steepest ascent (ties: lowest id), exact like the search.

use crate::arrange::search::{search_above, Ranked, SearchOptions};
use crate::arrange::Enumeration;
use cdpr_model::geometry::robot::Robot;
use cdpr_model::N_CABLES;
use std::sync::atomic::AtomicBool;

/// The arrangements one move away from `id`, in a fixed order, each once; all of them belong
/// to `e`.
pub fn neighbours(e: &Enumeration, id: usize) -> Vec<usize> {
    let base = e.arrangement(id);
    let mut out = Vec::new();
    let mut push = |anchor: [usize; N_CABLES]| {
        let mut arr = base;
        arr.anchor = anchor;
        if let Some(n) = e.id_of(&arr) {
            if n != id && !out.contains(&n) {
                out.push(n);
            }
        }
    };
    for i in 0..N_CABLES {
        for j in i + 1..N_CABLES {
            let mut a = base.anchor;
            a.swap(i, j);
            push(a);
        }
    }
    for i in 0..N_CABLES {
        if e.loop_points.contains(&base.anchor[i]) {
            continue;
        }
        for &c in &e.singles {
            if !base.anchor.contains(&c) {
                let mut a = base.anchor;
                a[i] = c;
                push(a);
            }
        }
    }
    out
}

/// One climb.
#[derive(Debug, Clone, PartialEq)]
pub struct Climb {
    pub start: Ranked,
    /// Each accepted move, in order (the last one is `best`).
    pub path: Vec<Ranked>,
    pub best: Ranked,
    /// Rounds run (neighbourhoods evaluated).
    pub rounds: usize,
    /// Neighbours examined over all rounds (fully or until pruned).
    pub examined: usize,
    /// Point tests over all rounds.
    pub point_tests: u64,
    /// No neighbour of `best` is better: the climb ended at a local optimum (false when it
    /// ran out of rounds or was cancelled).
    pub local_optimum: bool,
    pub cancelled: bool,
}

/// Steepest ascent from `start` (whose count must be that of a full evaluation under
/// `opts`), for at most `max_rounds` rounds. `round` is called after each round with the
/// climb so far.
pub fn climb(
    robot: &Robot,
    e: &Enumeration,
    start: Ranked,
    opts: &SearchOptions,
    max_rounds: usize,
    round: &dyn Fn(&Climb),
    cancel: &AtomicBool,
) -> Climb {
    let one = SearchOptions { top_k: 1, ..*opts };
    let mut c = Climb {
        start,
        path: Vec::new(),
        best: start,
        rounds: 0,
        examined: 0,
        point_tests: 0,
        local_optimum: false,
        cancelled: false,
    };
    while c.rounds < max_rounds {
        let nb = neighbours(e, c.best.id);
        let r = search_above(robot, e, &nb, &one, c.best.feasible + 1, &|_| {}, cancel);
        c.rounds += 1;
        c.examined += r.examined;
        c.point_tests += r.point_tests;
        if r.cancelled {
            c.cancelled = true;
            break;
        }
        match r.top.first() {
            Some(b) if b.feasible > c.best.feasible => {
                c.best = *b;
                c.path.push(*b);
            }
            _ => c.local_optimum = true,
        }
        round(&c);
        if c.local_optimum {
            break;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arrange::search::{search, Objective};
    use crate::arrange::SingleSet;
    use crate::workspace::{count_feasible, Grid};
    use cdpr_model::tension::Mode;
    use cdpr_model::{Matrix3, Vector3};

    fn opts(robot: &Robot, n: usize, prune: bool, objective: Objective) -> SearchOptions {
        SearchOptions {
            grid: Grid::of(robot, [n, n, n]),
            orientation: Matrix3::identity(),
            mode: Mode::Plate,
            m_ext: Vector3::zeros(),
            objective,
            top_k: 1,
            prune,
        }
    }

    fn full_count(robot: &Robot, e: &Enumeration, id: usize, o: &SearchOptions) -> usize {
        let r = robot.with_arrangement(e.arrangement(id)).unwrap();
        count_feasible(&r, &o.grid, &o.orientation, o.mode, &o.m_ext)
    }

    /// Every neighbour is one move away: a swap of two anchors or one single cable moved to
    /// an unused candidate; there are 28 + 2 (n_singles − 2) of them, all distinct.
    #[test]
    fn neighbours_are_one_move_away() {
        let robot = Robot::default_robot();
        for set in [SingleSet::Reduced, SingleSet::Full] {
            let e = Enumeration::new(&robot, set);
            for id in [0, 12_345, e.len() - 1, e.len() / 2 + 7] {
                let a = e.arrangement(id).anchor;
                let nb = neighbours(&e, id);
                assert_eq!(nb.len(), 28 + 2 * (e.singles.len() - 2), "{set:?} {id}");
                let mut sorted = nb.clone();
                sorted.sort_unstable();
                sorted.dedup();
                assert_eq!(sorted.len(), nb.len());
                for n in nb {
                    let b = e.arrangement(n).anchor;
                    let diff: Vec<usize> = (0..N_CABLES).filter(|&i| a[i] != b[i]).collect();
                    let swap = diff.len() == 2 && a[diff[0]] == b[diff[1]] && a[diff[1]] == b[diff[0]];
                    let moved = diff.len() == 1
                        && !a.contains(&b[diff[0]])
                        && e.singles.contains(&b[diff[0]])
                        && !e.loop_points.contains(&a[diff[0]]);
                    assert!(swap || moved, "{id} -> {n}: {a:?} -> {b:?}");
                }
            }
        }
    }

    /// The climb ends at a local optimum — brute force over its neighbours finds none
    /// better — its counts are those of full evaluations and rise at every move, and
    /// pruning changes nothing (workspace objective, small grid: cheap enough to check all).
    #[test]
    fn the_climb_ends_at_a_local_optimum_and_pruning_changes_nothing() {
        let robot = Robot::default_robot();
        let e = Enumeration::new(&robot, SingleSet::Reduced);
        let o = opts(&robot, 3, true, Objective::Workspace);
        let cancel = AtomicBool::new(false);
        let start_id = 77_777;
        let start = Ranked {
            id: start_id,
            feasible: full_count(&robot, &e, start_id, &o),
            ratio: 0.0,
        };
        let c = climb(&robot, &e, start, &o, 100, &|_| {}, &cancel);
        assert!(c.local_optimum && !c.cancelled);
        assert!(!c.path.is_empty(), "a random arrangement should be improvable");
        let mut last = start.feasible;
        for step in &c.path {
            assert!(step.feasible > last);
            assert_eq!(step.feasible, full_count(&robot, &e, step.id, &o));
            last = step.feasible;
        }
        let best_nb = neighbours(&e, c.best.id)
            .into_iter()
            .map(|n| full_count(&robot, &e, n, &o))
            .max()
            .unwrap();
        assert!(best_nb <= c.best.feasible);
        let unpruned = climb(
            &robot,
            &e,
            start,
            &opts(&robot, 3, false, Objective::Workspace),
            100,
            &|_| {},
            &cancel,
        );
        assert_eq!(unpruned.path, c.path);
        assert!(c.point_tests < unpruned.point_tests);
    }

    /// With the equilibrium objective the climb's counts are those of the equilibrium
    /// workspace, and it never ends below its start.
    #[test]
    fn the_equilibrium_climb_counts_like_the_search() {
        let robot = Robot::default_robot();
        let e = Enumeration::new(&robot, SingleSet::Reduced);
        let o = opts(
            &robot,
            1,
            true,
            Objective::Equilibrium {
                max_tilt: std::f64::consts::PI,
            },
        );
        let cancel = AtomicBool::new(false);
        let id = e.id_of(&robot.arrangement).unwrap();
        let start = search(&robot, &e, &[id], &o, &|_| {}, &cancel).top[0];
        let c = climb(&robot, &e, start, &o, 1, &|_| {}, &cancel);
        assert_eq!(c.rounds, 1);
        assert!(c.best.feasible >= start.feasible);
        let check = search(
            &robot,
            &e,
            &[c.best.id],
            &SearchOptions { prune: false, ..o },
            &|_| {},
            &cancel,
        );
        assert_eq!(check.top[0].feasible, c.best.feasible);
    }
}
