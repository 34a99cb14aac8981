//! A whole simulation step allocates nothing: trajectory sampling, either controller
//! (inverse kinetostatics each tick, held commands), the plate model (warm, fallen, failed
//! and recovered forward solves, the support) and the plant, over complete runs.

use cdpr_model::control::trajectory::Trajectory;
use cdpr_model::control::ControllerKind;
use cdpr_model::sim::{SimOptions, Simulation};
use cdpr_model::Robot;
use std::path::Path;

use cdpr_testing::allocs;

#[global_allocator]
static GLOBAL: cdpr_testing::Counting = cdpr_testing::Counting;

#[test]
fn simulation_steps_allocate_nothing() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let lifting = Robot::load(&root.join("configs/lifting-loops.toml")).unwrap();
    // The arrangement the paper's criterion picks: its unstable equilibria make the plate fall.
    let shipped = Robot::load(&root.join("configs/paper-criterion.toml")).unwrap();
    let tr =
        |n: u32| Trajectory::load(&root.join(format!("configs/trajectories/trajectory{n}.toml"))).unwrap();
    // That robot on Trajectory 2 exercises the falls, slack cables and failed solves.
    let cases = [(&shipped, tr(1)), (&shipped, tr(2)), (&lifting, tr(3))];
    let mut fell_or_failed = 0;
    for (robot, traj) in &cases {
        for kind in ControllerKind::ALL {
            let opts = SimOptions {
                controller: kind,
                rate_hz: 250.0,
                ..SimOptions::default()
            };
            let mut sim = Simulation::new(robot, traj, &opts).unwrap();
            let mut acc = 0.0;
            let before = allocs();
            while let Some(k) = sim.step() {
                acc += k.values()[0] + k.omega_meas.x;
            }
            let s = sim.summary();
            let after = allocs();
            assert_eq!(
                after - before,
                0,
                "{} {kind}: {} allocations",
                traj.origin(),
                after - before
            );
            assert!(acc.is_finite());
            fell_or_failed += s.forward_warm_failures + s.forward_failures;
        }
    }
    assert!(fell_or_failed > 0, "the runs must exercise the fallback paths");
    // The counter works: a Vec allocates.
    let v: Vec<u8> = std::hint::black_box(Vec::with_capacity(16));
    assert!(allocs() > 0 && v.capacity() >= 16);
}
