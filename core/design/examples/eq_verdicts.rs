//! The equilibrium-workspace verdict of every point of `N` arrangements spread over the
//! reduced set, one line per arrangement (`id bits`), for comparing two versions of the
//! evaluator: run it on both and hand the first run's output to the second with
//! `--compare FILE`, which prints the points accepted by both, by either only, and neither.
//!
//! `cargo run --release -p cdpr-model --example eq_verdicts -- N MAX_TILT_DEG GRID [--compare FILE]`
//! (the figures in BENCHMARKS.md: `24 20 6` and `24 180 6`, the old side from commit
//! `8851444` with this file copied into it).

use cdpr_design::arrange::search::strided_ids;
use cdpr_design::arrange::{Enumeration, SingleSet};
use cdpr_design::equilibrium::workspace::equilibrium_point;
use cdpr_design::workspace::Grid;
use cdpr_model::Robot;
use std::collections::HashMap;

fn usage() -> ! {
    eprintln!("usage: eq_verdicts N MAX_TILT_DEG GRID [--compare FILE]");
    std::process::exit(2)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize| -> f64 {
        args.get(i)
            .and_then(|s| s.parse().ok())
            .filter(|v: &f64| v.is_finite() && *v >= 0.0)
            .unwrap_or_else(|| usage())
    };
    let (n, tilt, g) = (num(0) as usize, num(1).to_radians(), num(2) as usize);
    let other: Option<HashMap<String, String>> = match args.get(3).map(String::as_str) {
        None => None,
        Some("--compare") => {
            let path = args.get(4).unwrap_or_else(|| usage());
            let text = std::fs::read_to_string(path).unwrap_or_else(|e| {
                eprintln!("eq_verdicts: cannot read {path}: {e}");
                std::process::exit(2)
            });
            Some(
                text.lines()
                    .filter_map(|l| l.split_once(' '))
                    .map(|(a, b)| (a.to_string(), b.to_string()))
                    .collect(),
            )
        }
        Some(_) => usage(),
    };
    let robot = Robot::default_robot();
    let e = Enumeration::new(&robot, SingleSet::Reduced);
    let grid = Grid::of(&robot, [g, g, g]);
    let t0 = std::time::Instant::now();
    let mut tally = [0usize; 4]; // both, other only, this only, neither
    for id in strided_ids(e.len(), n) {
        let r = robot
            .with_arrangement(e.arrangement(id))
            .expect("an enumerated arrangement");
        let bits: String = (0..grid.len())
            .map(|i| {
                if equilibrium_point(&r, i, &grid.point(i), tilt).feasible {
                    '1'
                } else {
                    '0'
                }
            })
            .collect();
        println!("{id} {bits}");
        if let Some(o) = other.as_ref().and_then(|m| m.get(&id.to_string())) {
            for (a, b) in o.chars().zip(bits.chars()) {
                tally[match (a == '1', b == '1') {
                    (true, true) => 0,
                    (true, false) => 1,
                    (false, true) => 2,
                    (false, false) => 3,
                }] += 1;
            }
        }
    }
    eprintln!("{:.2} s", t0.elapsed().as_secs_f64());
    if other.is_some() {
        eprintln!(
            "accepted by both {}, by the other only {}, by this one only {}, by neither {}",
            tally[0], tally[1], tally[2], tally[3]
        );
    }
}
