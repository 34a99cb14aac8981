//! The equilibrium objective of the search against brute force.

use super::*;
use crate::arrange::SingleSet;
use crate::equilibrium::workspace::evaluate;

fn lifting() -> Robot {
    Robot::from_toml_str(
        include_str!("../../../../../configs/lifting-loops.toml"),
        "lifting-loops",
    )
    .unwrap()
}

fn eq_opts(robot: &Robot, n: [usize; 3], k: usize, prune: bool, max_tilt_deg: f64) -> SearchOptions {
    SearchOptions {
        grid: Grid::of(robot, n),
        orientation: Matrix3::identity(),
        mode: Mode::Plate,
        m_ext: Vector3::zeros(),
        objective: Objective::Equilibrium {
            max_tilt: max_tilt_deg.to_radians(),
        },
        top_k: k,
        prune,
    }
}

/// A small arrangement set: the lifting-loops robot's own arrangement, the default
/// robot's, and a spread of the reduced enumeration.
fn small_set(e: &Enumeration) -> Vec<usize> {
    let mut ids = strided_ids(e.len(), 8);
    ids.extend(e.id_of(&lifting().arrangement));
    ids.extend(e.id_of(&Robot::default_robot().arrangement));
    ids.sort_unstable();
    ids.dedup();
    ids
}

/// Brute force: `cdpr workspace --mode equilibrium`'s own count (`equilibrium_ws::evaluate`,
/// every point) for every arrangement, sorted by (count desc, id asc), best `k`.
fn brute(robot: &Robot, e: &Enumeration, ids: &[usize], o: &SearchOptions, k: usize) -> Vec<Ranked> {
    let Objective::Equilibrium { max_tilt } = o.objective else {
        unreachable!()
    };
    let mut all: Vec<Ranked> = ids
        .par_iter()
        .map(|&id| {
            let r = robot.with_arrangement(e.arrangement(id)).unwrap();
            let n = evaluate(&r, &o.grid, max_tilt, |_| {});
            Ranked {
                id,
                feasible: n,
                ratio: n as f64 / o.grid.len() as f64,
            }
        })
        .collect();
    all.sort_by(|a, b| b.feasible.cmp(&a.feasible).then(a.id.cmp(&b.id)));
    all.truncate(k);
    all
}

/// The pruned, adaptively ordered search ranks a small arrangement set exactly as brute
/// force does, on a 2×2×2-interval grid (27 points), with and without a tilt bound; on one
/// thread (deterministic order), pruning demonstrably drops arrangements.
#[test]
fn equilibrium_search_equals_brute_force() {
    let robot = lifting();
    let e = Enumeration::new(&robot, SingleSet::Reduced);
    let ids = small_set(&e);
    let cancel = AtomicBool::new(false);
    for tilt in [180.0, 20.0] {
        let o = eq_opts(&robot, [2, 2, 2], 3, true, tilt);
        let want = brute(&robot, &e, &ids, &o, 3);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let got = one.install(|| search(&robot, &e, &ids, &o, &|_| {}, &cancel));
        assert_eq!(got.top, want, "max tilt {tilt} deg");
        assert_eq!(got.examined, ids.len());
        assert!(!got.cancelled);
        if tilt == 180.0 {
            // Counts 9, 9, 8, 8, 8, 7, 6, 5, 5, 1 of 27: the 7, 6, 5, 5 and 1 are dropped
            // once the third best (8) is known. (With the 20 deg bound the third best is 1
            // and nothing can be dropped: a 0 needs every point checked.)
            assert!(
                got.pruned > 0,
                "the bound should drop some of {} arrangements",
                ids.len()
            );
            assert!((got.point_tests as usize) < ids.len() * o.grid.len());
        }
        // In parallel, and without pruning: the same ranking.
        let par = search(&robot, &e, &ids, &o, &|_| {}, &cancel);
        assert_eq!(par.top, want);
        let full = search(
            &robot,
            &e,
            &ids,
            &eq_opts(&robot, [2, 2, 2], 3, false, tilt),
            &|_| {},
            &cancel,
        );
        assert_eq!(full.top, want);
        assert_eq!(full.pruned, 0);
        assert_eq!(full.point_tests as usize, ids.len() * o.grid.len());
    }
}

/// The tilt bound only removes points: every arrangement's count with a bound is at most
/// its count without.
#[test]
fn equilibrium_counts_fall_with_the_tilt_bound() {
    let robot = lifting();
    let e = Enumeration::new(&robot, SingleSet::Reduced);
    let ids = small_set(&e);
    let cancel = AtomicBool::new(false);
    let k = ids.len();
    let free = search(
        &robot,
        &e,
        &ids,
        &eq_opts(&robot, [1, 1, 2], k, false, 180.0),
        &|_| {},
        &cancel,
    );
    let tight = search(
        &robot,
        &e,
        &ids,
        &eq_opts(&robot, [1, 1, 2], k, false, 10.0),
        &|_| {},
        &cancel,
    );
    assert_eq!(free.top.len(), k);
    for t in &tight.top {
        let f = free.top.iter().find(|f| f.id == t.id).unwrap();
        assert!(t.feasible <= f.feasible, "id {}", t.id);
    }
}

/// A raised cancel flag stops the equilibrium search with what it has.
#[test]
fn equilibrium_cancel_stops_at_once() {
    let robot = lifting();
    let e = Enumeration::new(&robot, SingleSet::Reduced);
    let cancel = AtomicBool::new(true);
    let r = search(
        &robot,
        &e,
        &all_ids(e.len()),
        &eq_opts(&robot, [2, 2, 2], 3, true, 180.0),
        &|_| {},
        &cancel,
    );
    assert!(r.cancelled);
    assert_eq!(r.examined, 0);
    assert!(r.top.is_empty());
}

proptest::proptest! {
    /// `--sample` subsets: sorted, distinct, within the enumeration, as many as asked.
    #[test]
    fn strided_ids_are_a_spread_subset(len in 1usize..2_000_000, n in 1usize..5_000) {
        let ids = strided_ids(len, n);
        proptest::prop_assert_eq!(ids.len(), n.min(len));
        proptest::prop_assert_eq!(ids[0], 0);
        proptest::prop_assert!(ids.windows(2).all(|w| w[0] < w[1]));
        proptest::prop_assert!(*ids.last().unwrap() < len);
    }
}
