//! Whole simulations as `cdpr simulate` runs them: every shipped trajectory with each
//! controller at 1 kHz, on the shipped robot and on `configs/lifting-loops.toml` (whose
//! equilibria are stable), timed end to end (trajectory sampling, controller, plant,
//! recording). Prints the realtime factor (simulated seconds per wall second) of the median
//! of a few repetitions, and the per-tick cost, for the sequential run ([`Simulation::run`])
//! and the two-stage pipeline ([`Simulation::run_pipelined`], what `cdpr simulate` uses);
//! the target is 100× faster than real time. Checks that both give the same ticks.
//!
//! `cargo bench -p cdpr-model --bench simulate`

use cdpr_model::control::trajectory::Trajectory;
use cdpr_model::control::ControllerKind;
use cdpr_model::sim::{SimOptions, Simulation, Tick};
use cdpr_model::Robot;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

const REPEATS: usize = 3;

fn main() {
    // `cargo test --benches` runs bench binaries with `--test`-like flags; a full run is only
    // for `cargo bench`.
    let quick = !std::env::args().any(|a| a == "--bench");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let robots = [
        Robot::default_robot(),
        Robot::load(&root.join("configs/lifting-loops.toml")).expect("lifting-loops config"),
    ];
    println!(
        "{:<15} {:<17} {:<13} {:>7} {:>9} {:>9} {:>9} {:>9}",
        "robot", "trajectory", "controller", "ticks", "seq us/t", "seq rt", "pipe us/t", "pipe rt"
    );
    for robot in &robots {
        for n in 1..=3 {
            let name = format!("trajectory{n}.toml");
            let tr = Trajectory::load(&root.join("configs/trajectories").join(&name)).expect("trajectory");
            for kind in ControllerKind::ALL {
                let opts = SimOptions {
                    controller: kind,
                    rate_hz: if quick { 50.0 } else { 1000.0 },
                    ..SimOptions::default()
                };
                let mut cols = Vec::new();
                let mut checks = Vec::new();
                let mut ticks = 0;
                for pipelined in [false, true] {
                    let mut walls = Vec::with_capacity(REPEATS);
                    for _ in 0..if quick { 1 } else { REPEATS } {
                        let mut sim = Simulation::new(robot, &tr, &opts).expect("simulation starts");
                        let start = Instant::now();
                        let mut acc = 0u64;
                        let mut f = |k: &Tick| {
                            acc = acc.rotate_left(5) ^ k.omega_meas.x.to_bits() ^ k.theta_e.to_bits();
                        };
                        if pipelined {
                            sim.run_pipelined(&mut f);
                        } else {
                            sim.run(&mut f);
                        }
                        walls.push(start.elapsed().as_secs_f64());
                        checks.push(black_box(acc));
                        ticks = sim.len();
                    }
                    walls.sort_by(f64::total_cmp);
                    let wall = walls[walls.len() / 2];
                    cols.push(format!(
                        "{:>9.2} {:>8.0}x",
                        wall / ticks as f64 * 1e6,
                        tr.duration() / wall
                    ));
                }
                assert!(
                    checks.iter().all(|&c| c == checks[0]),
                    "{name} {kind}: the pipelined run differs from the sequential one"
                );
                println!(
                    "{:<15} {:<17} {:<13} {:>7} {} {}",
                    robot.name,
                    name,
                    kind.as_str(),
                    ticks,
                    cols[0],
                    cols[1]
                );
            }
        }
    }
}
