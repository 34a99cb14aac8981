//! The core tick on the simulated drive, checked against the drive's ground truth: every
//! commanded degree of freedom moves the real (simulated) robot that way, at that rate.

mod support;

use cdpr_model::control::ControllerKind;
use cdpr_model::geometry::rotation::matrix_of;
use cdpr_model::{Robot, Vector3};
use cdpr_msgs::{DriveFeedback, OperatorCommand};
use cdpr_rt::{CoreTick, Drive, SimDrive, TickConfig, TickInputs, TickOutputs};

struct Run {
    truth_omega: Vector3,
    measured_omega: Vector3,
    plate_velocity: Vector3,
    /// Of the sphere centre: what the task law commands.
    center_velocity: Vector3,
    estimate_error_deg: f64,
}

fn run(robot: &Robot, kind: ControllerKind, v: [f64; 3], w: [f64; 3]) -> Run {
    let mut cfg = TickConfig::for_robot(robot, 1000.0);
    cfg.controller = kind;
    let mut tick = CoreTick::new(robot, cfg);
    let mut sim = SimDrive::new(robot, &cdpr_model::sim::SimParams::default(), cfg.home, kind).unwrap();
    let mut fb = DriveFeedback::default();
    let mut out = TickOutputs::default();
    sim.step(0, 1e-3, None, &mut fb);
    let (ticks, window) = (1500u32, 500u32);
    let mut acc = Run {
        truth_omega: Vector3::zeros(),
        measured_omega: Vector3::zeros(),
        plate_velocity: Vector3::zeros(),
        center_velocity: Vector3::zeros(),
        estimate_error_deg: 0.0,
    };
    let mut p_start = Vector3::zeros();
    let mut c_start = Vector3::zeros();
    for k in 1..=ticks {
        let now = u64::from(k) * support::MS;
        let c = OperatorCommand::new("t", k, now)
            .unwrap()
            .velocity(v, [0.0; 3], w);
        let inputs = TickInputs {
            commands: &[c],
            feedback: Some(&fb),
            last_compute_ns: 0,
        };
        tick.step(now, &inputs, &mut out);
        let sp = out.publish_setpoint.then_some(&out.setpoint);
        sim.step(now, 1e-3, sp, &mut fb);
        let t = sim.truth().unwrap();
        if k == ticks - window {
            p_start = Vector3::from(t.plate_position);
            c_start = Vector3::from(t.sphere_center);
        }
        if k > ticks - window {
            acc.truth_omega += Vector3::from(t.sphere_angular_velocity) / f64::from(window);
            if let Some(m) = out.telemetry.sphere_rate_measured() {
                acc.measured_omega += Vector3::from(*m) / f64::from(window);
            }
            let r_est = matrix_of(&out.telemetry.estimated_orientation);
            let r_true = matrix_of(&t.plate_orientation);
            let e = cdpr_model::geometry::rotation::theta_e(&(r_est * r_true.transpose())).to_degrees();
            acc.estimate_error_deg = acc.estimate_error_deg.max(e);
        }
        if k == ticks {
            let span = f64::from(window) * 1e-3;
            acc.plate_velocity = (Vector3::from(t.plate_position) - p_start) / span;
            acc.center_velocity = (Vector3::from(t.sphere_center) - c_start) / span;
        }
    }
    acc
}

fn paper_criterion() -> Robot {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/paper-criterion.toml");
    Robot::load(std::path::Path::new(path)).unwrap()
}

/// Checks one run against its command: the commanded rate within 5 %, the other axes
/// within `off` (rad/s for the sphere, m/s for the plate). The task law commands the
/// sphere centre, the others the plate origin.
fn check(
    kind: ControllerKind,
    r: &Run,
    v: [f64; 3],
    w: [f64; 3],
    off_sphere: f64,
    off_plate: f64,
) -> Vec<String> {
    let mut bad = Vec::new();
    let what = format!("{kind:?}");
    let velocity = if kind == ControllerKind::Task {
        r.center_velocity
    } else {
        r.plate_velocity
    };
    for i in 0..3 {
        let (got_w, got_v) = (r.truth_omega[i], velocity[i]);
        let ok_w = if w[i] != 0.0 {
            (got_w - w[i]).abs() <= 0.05 * w[i].abs()
        } else {
            got_w.abs() <= off_sphere
        };
        let ok_v = if v[i] != 0.0 {
            (got_v - v[i]).abs() <= 0.05 * v[i].abs()
        } else {
            got_v.abs() <= off_plate
        };
        if !ok_w || !ok_v {
            bad.push(format!(
                "{what} v={v:?} w={w:?}: true sphere rate {:.4?}, velocity {:.4?}",
                r.truth_omega.as_slice(),
                velocity.as_slice()
            ));
            break;
        }
    }
    bad
}

fn axes(scale: f64) -> Vec<[f64; 3]> {
    let mut out = Vec::new();
    for i in 0..3 {
        for sign in [1.0, -1.0] {
            let mut a = [0.0; 3];
            a[i] = scale * sign;
            out.push(a);
        }
    }
    out
}

/// The live sphere-rate defect, at its root: on a robot whose least-tilt equilibria are unstable
/// (the old default arrangement) the simulated plate falls off the commanded equilibrium,
/// and a law that maps sphere rates through the *commanded* orientation turns the sphere
/// about the wrong axes ([+0.24, +0.02, +0.42] rad/s for 0.5 about x, live). The laws now
/// map through the measured plate frame, so the true rate is the commanded one.
#[test]
fn sphere_rates_follow_the_command_on_a_plate_that_fell_off_its_equilibrium() {
    let robot = paper_criterion();
    let mut bad = Vec::new();
    for kind in [ControllerKind::Kinetostatic, ControllerKind::Task] {
        for w in axes(0.5) {
            let r = run(&robot, kind, [0.0; 3], w);
            // The estimate found the plate where it really is.
            assert!(
                r.estimate_error_deg < 1.0,
                "{kind:?}: estimate off by {} deg",
                r.estimate_error_deg
            );
            // Measured (IMU) and true agree: the fault was never in the measurement.
            assert!((r.measured_omega - r.truth_omega).norm() < 0.01);
            bad.extend(check(kind, &r, [0.0; 3], w, 0.02, 0.002));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Every degree of freedom on the default robot, in plain data: each commanded DOF moves the
/// true plant that way at the commanded rate, and the others stay (the cross-process
/// version is `tests/live_dof.rs`). The plain law is the paper's (it maps rates through
/// `R = I` and turns the sphere with the tilted plate), so it is not held to this.
#[test]
fn every_dof_follows_its_command_on_the_default_robot() {
    let robot = Robot::default_robot();
    let mut bad = Vec::new();
    for kind in [ControllerKind::Kinetostatic, ControllerKind::Task] {
        for w in axes(0.5) {
            let r = run(&robot, kind, [0.0; 3], w);
            bad.extend(check(kind, &r, [0.0; 3], w, 0.025, 0.002));
        }
        for v in axes(0.05) {
            let r = run(&robot, kind, v, [0.0; 3]);
            bad.extend(check(kind, &r, v, [0.0; 3], 0.02, 0.002));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
#[ignore = "prints the figures of every law on CDPR_EXPLORE_CONFIG (default: the default robot)"]
fn explore_sphere_rates() {
    let robot = match std::env::var("CDPR_EXPLORE_CONFIG") {
        Ok(p) => Robot::load(std::path::Path::new(&p)).unwrap(),
        Err(_) => Robot::default_robot(),
    };
    for kind in [
        ControllerKind::Kinetostatic,
        ControllerKind::Task,
        ControllerKind::Plain,
    ] {
        for w in [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.5], [0.0; 3]] {
            let v = if w == [0.0; 3] { [0.05, 0.0, 0.0] } else { [0.0; 3] };
            let r = run(&robot, kind, v, w);
            eprintln!(
                "{kind:?} w={w:?} v={v:?}: truth {:.3?} measured {:.3?} plate v {:.3?} est err {:.2} deg",
                r.truth_omega.as_slice(),
                r.measured_omega.as_slice(),
                r.plate_velocity.as_slice(),
                r.estimate_error_deg
            );
        }
    }
}

#[test]
#[ignore = "timing of the tick alone, printed"]
fn tick_timing() {
    let robot = cdpr_model::Robot::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/lifting-loops.toml"
    )))
    .unwrap();
    let cfg = TickConfig::for_robot(&robot, 1000.0);
    let mut tick = CoreTick::new(&robot, cfg);
    let mut sim = SimDrive::new(
        &robot,
        &cdpr_model::sim::SimParams::default(),
        cfg.home,
        cfg.controller,
    )
    .unwrap();
    let mut fb = DriveFeedback::default();
    let mut out = TickOutputs::default();
    sim.step(0, 1e-3, None, &mut fb);
    let mut spent = std::time::Duration::ZERO;
    for k in 1..=3000u32 {
        let now = u64::from(k) * 1_000_000;
        let c =
            OperatorCommand::new("t", k, now)
                .unwrap()
                .velocity([0.05, 0.0, 0.0], [0.0; 3], [0.0, 0.0, 0.5]);
        let inputs = TickInputs {
            commands: &[c],
            feedback: Some(&fb),
            last_compute_ns: 0,
        };
        let t0 = std::time::Instant::now();
        tick.step(now, &inputs, &mut out);
        spent += t0.elapsed();
        let sp = out.publish_setpoint.then_some(&out.setpoint);
        sim.step(now, 1e-3, sp, &mut fb);
    }
    eprintln!("TICK {:.1} us per tick", spent.as_secs_f64() * 1e6 / 3000.0);
}
