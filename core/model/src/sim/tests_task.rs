//! The task (end-effector) controller on the simulator, beside the other two laws.

use super::*;
use crate::control::trajectory::Trajectory;
use crate::control::ControllerKind;
use crate::Robot;
use std::path::Path;

fn trajectory(name: &str) -> Trajectory {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/trajectories")
        .join(name);
    Trajectory::load(&p).unwrap()
}

fn lifting_loops() -> Robot {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/lifting-loops.toml");
    Robot::load(&p).unwrap()
}

fn summary(robot: &Robot, tr: &Trajectory, c: ControllerKind, rate: f64) -> SimSummary {
    let o = SimOptions {
        controller: c,
        rate_hz: rate,
        noise: false,
        slip: false,
        ..SimOptions::default()
    };
    let mut sim = Simulation::new(robot, tr, &o).unwrap();
    sim.run(|_| {});
    sim.summary()
}

/// The targets: sphere-centre error at most 1 mm and sphere orientation error at
/// most 0.1 deg, in simulation without noise or slip, wherever a stable in-bounds
/// equilibrium exists (configs/lifting-loops.toml has one all along Trajectories 2 and 3
/// and the workspace tour).
#[test]
fn task_law_reproduces_the_sphere_path_while_the_plate_tilts() {
    let robot = lifting_loops();
    for name in ["trajectory2.toml", "trajectory3.toml", "workspace-tour.toml"] {
        let tr = trajectory(name);
        let task = summary(&robot, &tr, ControllerKind::Task, 1000.0);
        let kin = summary(&robot, &tr, ControllerKind::Kinetostatic, 1000.0);
        assert_eq!(task.held_commands + task.invalid_commands, 0, "{name}");
        assert_eq!(task.unstable_command_ticks + task.unstable_ticks, 0, "{name}");
        assert_eq!(task.slack_events + task.forward_failures, 0, "{name}");
        // The plate does tilt: the sphere is exact in spite of it, not for lack of it.
        assert!(task.theta_e_max > 5f64.to_radians(), "{name}");
        assert!(
            task.center_error_max <= 1e-3,
            "{name}: {} mm",
            task.center_error_max * 1e3
        );
        assert!(
            task.orientation_error_max <= 0.1f64.to_radians(),
            "{name}: {} deg",
            task.orientation_error_max.to_degrees()
        );
        // Commanding the plate origin instead leaves the sphere centre off by (R − I) c_s.
        assert!(
            kin.center_error_max > 5e-3,
            "{name}: {} mm",
            kin.center_error_max * 1e3
        );
    }
}

/// Trajectory 1 keeps the plate on its support: the task law turns the sphere as the others
/// do, and its orientation loop removes the servo lag the feedforward laws keep.
#[test]
fn on_the_support_the_orientation_loop_removes_the_lag() {
    let robot = lifting_loops();
    let tr = trajectory("trajectory1.toml");
    let task = summary(&robot, &tr, ControllerKind::Task, 1000.0);
    let kin = summary(&robot, &tr, ControllerKind::Kinetostatic, 1000.0);
    assert_eq!(task.center_error_max, 0.0);
    assert!(task.orientation_error_max < 0.01f64.to_radians());
    assert!(task.orientation_error_max * 2.0 < kin.orientation_error_max);
}

/// With the orientation loop off, the wheel increments alone land on target only up to what
/// the plant adds (the winch servos' tracking error while the plate moves turns the sphere,
/// and that turn stays). The drives' feedforward keeps that error small (0.007 deg here);
/// the loop still takes more than half of it away.
#[test]
fn without_the_orientation_loop_the_lag_stays() {
    let robot = lifting_loops();
    let tr = trajectory("trajectory2.toml");
    let o = SimOptions {
        controller: ControllerKind::Task,
        rate_hz: 1000.0,
        noise: false,
        slip: false,
        ..SimOptions::default()
    };
    let mut sim = Simulation::new(&robot, &tr, &o).unwrap();
    if let crate::control::AnyController::Task(c) = sim.controller_mut() {
        c.orientation_bandwidth = 0.0;
    }
    sim.run(|_| {});
    let open = sim.summary();
    let closed = summary(&robot, &tr, ControllerKind::Task, 1000.0);
    assert!(open.orientation_error_max > 2.0 * closed.orientation_error_max);
}

/// The default robot as `cdpr simulate` runs it (noise and slip as configured): on the
/// paper's trajectories and the workspace tour no tension leaves `[t_min, t_max]` under any
/// law, and the laws that command equilibria keep most of the tension margin. This failed
/// while the simulated drives held each setpoint for a whole step and had no acceleration
/// feedforward: on the tour the winches' 0.2 mm of tracking error took cable 7 to 153 N
/// (margin −2.9 N) at ~100 N/mm, where the commanded equilibrium kept 140 N.
#[test]
fn no_tension_leaves_its_bounds_on_the_trajectories_and_the_tour() {
    let robot = Robot::default_robot();
    let names = [
        "trajectory1.toml",
        "trajectory2.toml",
        "trajectory3.toml",
        "workspace-tour.toml",
    ];
    for name in names {
        let tr = trajectory(name);
        for c in [
            ControllerKind::Plain,
            ControllerKind::Kinetostatic,
            ControllerKind::Task,
        ] {
            let o = SimOptions {
                controller: c,
                ..SimOptions::default()
            };
            let mut sim = Simulation::new(&robot, &tr, &o).unwrap();
            sim.run(|_| {});
            let s = sim.summary();
            assert_eq!(s.slack_ticks, 0, "{name} {c:?}");
            // None: the plate never left its support (Trajectory 1).
            let Some(margin) = s.tension_margin_min else {
                continue;
            };
            assert!(
                margin >= 0.0,
                "{name} {c:?}: a tension {margin} N outside the bounds"
            );
            if c != ControllerKind::Plain {
                assert!(
                    margin >= 0.5 * robot.t_margin,
                    "{name} {c:?}: margin {margin} N of the commanded {} N",
                    robot.t_margin
                );
            }
        }
    }
}
