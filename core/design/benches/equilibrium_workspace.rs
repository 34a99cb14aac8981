//! The equilibrium workspace of the two shipped configs, timed once per case (one run is a
//! second or so, and the count is the point as much as the time): points, median tilt of
//! the points found, and the time on one thread. Environment: `CDPR_GRID` (intervals per
//! axis, default 10 = 11 points).
//!
//! `cargo bench -p cdpr-model --bench equilibrium_workspace`

use cdpr_design::equilibrium::workspace::evaluate;
use cdpr_design::workspace::Grid;
use cdpr_model::Robot;

fn main() {
    // `cargo bench` passes `--bench`; any other argument (a filter) that is not ours skips.
    if std::env::args()
        .skip(1)
        .any(|a| a != "--bench" && !"equilibrium_workspace".contains(&a))
    {
        return;
    }
    let n: usize = std::env::var("CDPR_GRID")
        .ok()
        .map_or(10, |s| s.parse().expect("CDPR_GRID"));
    for (name, text) in [
        ("creator", include_str!("../../../configs/creator.toml")),
        (
            "lifting-loops",
            include_str!("../../../configs/lifting-loops.toml"),
        ),
    ] {
        let robot = Robot::from_toml_str(text, name).expect("a shipped config");
        let grid = Grid::of(&robot, [n, n, n]);
        for bound in [180.0f64, 20.0] {
            let t0 = std::time::Instant::now();
            let mut tilts = Vec::new();
            let n_s = evaluate(&robot, &grid, bound.to_radians(), |p| {
                if p.feasible {
                    tilts.push(p.tilt.to_degrees());
                }
            });
            let secs = t0.elapsed().as_secs_f64();
            tilts.sort_by(|a, b| a.total_cmp(b));
            let median = tilts.get(tilts.len() / 2).copied().unwrap_or(f64::NAN);
            println!(
                "{name}, max tilt {bound} deg: {n_s} of {} points, median tilt {median:.1} deg, {secs:.2} s",
                grid.len()
            );
        }
    }
}
