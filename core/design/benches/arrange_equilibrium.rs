//! The equilibrium-objective arrangement search, timed once (not a criterion loop: one run
//! takes minutes). Environment:
//! `CDPR_GRID` (intervals per axis, default 10 = 11 points), `CDPR_SAMPLE` (arrangements
//! spread evenly over the reduced set, default 240; `all` for 120,960), `CDPR_MAX_TILT`
//! (degrees, default 180), `CDPR_TOP` (default 10), `CDPR_THREADS` (default: all cores),
//! `CDPR_CONFIG` (a robot config file; default the embedded creator.toml).
//! Prints the time, the arrangements examined and dropped early, the equilibrium solves,
//! and the time the whole reduced set would take at the same rate (an extrapolation: the
//! pruning bound of a full run starts from the same kind of arrangements, so the rate per
//! arrangement is comparable, but the bound of a full run can end higher, so it is an upper
//! estimate: with no tilt bound, 240 arrangements extrapolated to 66 min and the whole set
//! took 29 min, 554 point searches per arrangement against the sample's 751).

use cdpr_design::arrange::search::{all_ids, search, strided_ids, Objective, SearchOptions};
use cdpr_design::arrange::{Enumeration, SingleSet};
use cdpr_design::workspace::Grid;
use cdpr_model::tension::Mode;
use cdpr_model::{Matrix3, Robot, Vector3};
use std::sync::atomic::AtomicBool;

fn env(name: &str) -> Option<String> {
    std::env::var(name).ok().filter(|s| !s.is_empty())
}

fn main() {
    // `cargo bench` passes `--bench`; any other argument (a filter) that is not ours skips.
    if std::env::args()
        .skip(1)
        .any(|a| a != "--bench" && !"arrange_equilibrium".contains(&a))
    {
        return;
    }
    let robot = match env("CDPR_CONFIG") {
        Some(p) => Robot::load(std::path::Path::new(&p)).expect("a valid config"),
        None => Robot::default_robot(),
    };
    let n: usize = env("CDPR_GRID").map_or(10, |s| s.parse().expect("CDPR_GRID"));
    let tilt: f64 = env("CDPR_MAX_TILT").map_or(180.0, |s| s.parse().expect("CDPR_MAX_TILT"));
    let k: usize = env("CDPR_TOP").map_or(10, |s| s.parse().expect("CDPR_TOP"));
    if let Some(t) = env("CDPR_THREADS") {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t.parse().expect("CDPR_THREADS"))
            .build_global()
            .unwrap();
    }
    let e = Enumeration::new(&robot, SingleSet::Reduced);
    let ids = match env("CDPR_SAMPLE").as_deref() {
        Some("all") => all_ids(e.len()),
        s => strided_ids(e.len(), s.map_or(240, |s| s.parse().expect("CDPR_SAMPLE"))),
    };
    let opts = SearchOptions {
        grid: Grid::of(&robot, [n, n, n]),
        orientation: Matrix3::identity(),
        mode: Mode::Plate,
        m_ext: Vector3::zeros(),
        objective: Objective::Equilibrium {
            max_tilt: tilt.to_radians(),
        },
        top_k: k,
        prune: true,
    };
    let cancel = AtomicBool::new(false);
    let t0 = std::time::Instant::now();
    let r = search(&robot, &e, &ids, &opts, &|_| {}, &cancel);
    let secs = t0.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    println!(
        "equilibrium search: {} of {} arrangements, {} points each, max tilt {tilt} deg, top {k}, {threads} threads",
        ids.len(),
        e.len(),
        opts.grid.len()
    );
    println!(
        "  {secs:.1} s; examined {}, stopped early {}, equilibrium solves {} ({:.0} per arrangement, {:.2} ms each per thread)",
        r.examined,
        r.pruned,
        r.point_tests,
        r.point_tests as f64 / r.examined.max(1) as f64,
        1e3 * secs * threads as f64 / r.point_tests.max(1) as f64
    );
    println!(
        "  best: {:?}",
        r.top.iter().map(|t| (t.id, t.feasible)).collect::<Vec<_>>()
    );
    println!(
        "  at this rate the reduced set (120,960) takes {:.0} s = {:.1} min",
        secs / ids.len() as f64 * e.len() as f64,
        secs / ids.len() as f64 * e.len() as f64 / 60.0
    );
}
