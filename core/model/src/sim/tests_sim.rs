//! Whole runs: trajectory → controller → plant. What is exact is checked exactly (the IMU
//! and wheel kinematics without noise or slip, determinism); physics is checked only where
//! the numbers have been looked at (slip with weak contacts, a stable equilibrium where the
//! kinetostatic law holds the plate, the unstable start of Trajectory 2).

use super::*;
use crate::control::trajectory::Trajectory;
use crate::control::{CommandStatus, ControllerKind};
use crate::kinetostatics::{ForwardOptions, Guess};
use crate::{Pose, Robot, Vector3, Vector8};
use std::path::Path;

fn trajectory(name: &str) -> Trajectory {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/trajectories")
        .join(name);
    Trajectory::load(&p).unwrap()
}

fn opts(controller: ControllerKind, rate_hz: f64, noise: bool, slip: bool) -> SimOptions {
    SimOptions {
        controller,
        rate_hz,
        noise,
        slip,
        ..SimOptions::default()
    }
}

/// Runs to the end; returns the ticks (t = 0 first) and the summary.
fn run(robot: &Robot, tr: &Trajectory, o: &SimOptions) -> (Vec<Tick>, SimSummary) {
    let mut sim = Simulation::new(robot, tr, o).unwrap();
    let mut ticks = vec![*sim.tick()];
    sim.run(|k| ticks.push(*k));
    (ticks, sim.summary())
}

/// FNV-1a over the bits of every value of every tick.
fn hash(ticks: &[Tick]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for k in ticks {
        for v in k.values() {
            for b in v.to_bits().to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    h
}

#[test]
fn ticks_cover_the_trajectory_at_the_rate() {
    let robot = Robot::paper_criterion();
    let tr = trajectory("trajectory1.toml");
    for rate in [200.0, 1000.0] {
        let (ticks, s) = run(&robot, &tr, &opts(ControllerKind::Plain, rate, true, true));
        let n = (tr.duration() * rate).round() as usize + 1;
        assert_eq!(ticks.len(), n);
        assert_eq!(s.ticks, n);
        assert_eq!(ticks[0].t, 0.0);
        assert_eq!(ticks[n - 1].t, tr.duration());
        for (k, t) in ticks.iter().enumerate() {
            assert_eq!(t.t, k as f64 / rate);
            assert_eq!(t.omega_des, tr.sample(t.t).sphere_omega);
        }
    }
    assert!(Simulation::new(&robot, &tr, &opts(ControllerKind::Plain, 0.0, true, true)).is_err());
}

#[test]
fn without_noise_or_slip_the_imu_reads_the_rate_the_wheels_produce() {
    // The exact statement behind "the simulator reproduces the commanded rates": with a
    // perfect IMU and wheels that stick, the measured rate is the plate's rate plus what the
    // wheels turn, ω = ω_p + R J_w φ̇, to rounding; what is left between measured and
    // desired is the winch servos' tracking (and, off the support, the plate's motion).
    let robot = Robot::paper_criterion();
    for (file, kind) in [
        ("trajectory1.toml", ControllerKind::Plain),
        ("trajectory3.toml", ControllerKind::Plain),
        ("trajectory3.toml", ControllerKind::Kinetostatic),
    ] {
        let tr = trajectory(file);
        let mut sim = Simulation::new(&robot, &tr, &opts(kind, 500.0, false, false)).unwrap();
        let mut worst = 0.0f64;
        while sim.step().is_some() {
            let k = *sim.tick();
            let o = *sim.plant_output().unwrap();
            let wheels = o.plate_omega + o.plate.pose.r * robot.wrist.omega_rel(&o.phi_dot);
            worst = worst.max((k.omega_meas - wheels).amax());
            assert!((k.omega_meas - k.omega_true).amax() < 1e-12, "{file}");
            assert_eq!(k.slipping, [false; 3]);
        }
        assert!(worst < 1e-9, "{file} {kind}: {worst:e} rad/s");
    }
}

#[test]
fn on_the_support_the_sphere_follows_the_command_within_the_servo_lag() {
    let robot = Robot::paper_criterion();
    let tr = trajectory("trajectory1.toml");
    let (ticks, s) = run(&robot, &tr, &opts(ControllerKind::Plain, 1000.0, false, false));
    // Plate fixed: the error is only the winches' tracking of the loop strands.
    assert!(
        s.rate_error_max.amax() < 1f64.to_radians(),
        "{}",
        s.rate_error_max
    );
    assert_eq!(s.theta_e_max, 0.0);
    assert_eq!(s.tension_margin_min, None);
    assert_eq!(s.forward_solves, 0);
    assert!(ticks.iter().all(|k| k.plate_status == PlateStatus::OnSupport));
    // At the end of the one-second rests the servos have caught up.
    for t in [7.0, 14.0] {
        let k = &ticks[(t * 1000.0) as usize];
        assert_eq!(k.t, t);
        let e = (k.omega_meas - k.omega_des).amax();
        assert!(e < 1e-3f64.to_radians(), "t {t}: {e:e} rad/s");
    }
}

#[test]
fn weak_contacts_slip_and_lose_rate() {
    // Weak preload (0.3 N per wheel): the torque the sphere needs exceeds the contacts' limit
    // and the wheels slip, as on the prototype; the default preload never slips.
    let robot = Robot::paper_criterion();
    let tr = trajectory("trajectory1.toml");
    let o = opts(ControllerKind::Plain, 1000.0, false, true);
    let mut weak = o;
    weak.plant.contact.normal_force = [0.3; 3];
    let (ticks, s) = run(&robot, &tr, &weak);
    let (_, good) = run(&robot, &tr, &o);
    assert!(s.slip_ticks > 0 && good.slip_ticks == 0);
    assert!(ticks.iter().any(|k| k.slipping.iter().any(|&x| x)));
    assert!(
        s.rate_error_max.amax() > 5f64.to_radians(),
        "{}",
        s.rate_error_max
    );
    assert!(good.rate_error_max.amax() < 1f64.to_radians());
    // Slip loses rate about the axes the sphere turns on (x0 and z0 here) and never gains
    // any about the others.
    for a in 0..3 {
        assert!(s.rate_error_rms[a] >= good.rate_error_rms[a] - 1e-12);
    }
    assert!(s.rate_error_rms[0] > 100.0 * good.rate_error_rms[0]);
    assert!(s.rate_error_rms[2] > 100.0 * good.rate_error_rms[2]);
}

#[test]
fn same_seed_same_run_bit_for_bit() {
    let robot = Robot::paper_criterion();
    let tr = trajectory("trajectory3.toml");
    for kind in ControllerKind::ALL {
        let a = SimOptions {
            seed: Some(7),
            ..opts(kind, 250.0, true, true)
        };
        let b = SimOptions { seed: Some(8), ..a };
        let (ta, sa) = run(&robot, &tr, &a);
        let (ta2, sa2) = run(&robot, &tr, &a);
        let (tb, _) = run(&robot, &tr, &b);
        assert_eq!(hash(&ta), hash(&ta2), "{kind}");
        assert_eq!(sa, sa2);
        assert_ne!(hash(&ta), hash(&tb), "{kind}: the seed must change the noise");
    }
}

#[test]
fn an_unstable_start_falls_to_a_stable_equilibrium() {
    // Trajectory 2 starts where Newton from the level pose finds an unstable equilibrium
    // (about 5 deg of tilt) for the plain command; the plate falls to the stable one near 31 deg.
    let robot = Robot::paper_criterion();
    let tr = trajectory("trajectory2.toml");
    let sim = Simulation::new(&robot, &tr, &opts(ControllerKind::Plain, 1000.0, false, false)).unwrap();
    let k = sim.tick();
    assert_eq!(k.plate_status, PlateStatus::Fell);
    assert_eq!(k.plate_stable, Some(true));
    assert!(k.theta_e > 20f64.to_radians(), "{}", k.theta_e.to_degrees());
    // Without the requirement the plate balances at the unstable one.
    let q0 = sim.command().q_cmd;
    let g = Guess::from_pose(
        &robot,
        &Pose::at(tr.sample(0.0).plate_position),
        &Vector3::zeros(),
        &Vector3::zeros(),
    );
    let mut plate = KinetostaticPlate::new(&robot, ForwardOptions::default(), g);
    plate.require_stable = false;
    let s = plate.solve(&q0, &Vector3::zeros()).unwrap();
    assert_eq!(plate.report().stable, Some(false));
    assert!(crate::geometry::rotation::theta_e(&s.pose.r) < 10f64.to_radians());
}

#[test]
fn where_the_least_tilt_equilibrium_is_stable_the_kinetostatic_law_holds_the_plate() {
    // At (2.0, 1.75, 2.94) m the paper-criterion robot's least-tilt equilibrium (21.4 deg) is stable.
    // The kinetostatic law keeps the plate there and, compensating the tilt, turns the sphere
    // as asked; the plain law's level command makes the plate turn over (~176 deg). Without
    // the tension margin: the claim is about the least-tilt equilibrium itself.
    // Regression: with the measured frame this once gave 50 deg/s, the
    // estimator taking one failed Newton start for a fall (179° away), then 0.6 deg/s, the
    // frame feeding the estimate's encoder jitter forward as a rate.
    let mut robot = Robot::paper_criterion();
    robot.t_margin = 0.0;
    let text = r#"
        [start]
        plate_position = [2.0, 1.75, 2.94]
        [[segments]]
        duration = 3.0
        sphere = { axis = [0.0, 0.0, 1.0], angle_deg = 90.0 }
        [[segments]]
        duration = 3.0
        plate_position = [2.1, 1.75, 2.94]
        sphere = { axis = [1.0, 0.0, 0.0], angle_deg = 90.0 }
    "#;
    let tr = Trajectory::from_toml_str(text, "stable.toml").unwrap();
    let (ticks, k) = run(
        &robot,
        &tr,
        &opts(ControllerKind::Kinetostatic, 500.0, false, false),
    );
    let (_, p) = run(&robot, &tr, &opts(ControllerKind::Plain, 500.0, false, false));
    assert_eq!(k.forward_failures + k.forward_warm_failures, 0);
    assert_eq!(k.unstable_command_ticks, 0);
    assert!((k.theta_e_max - k.theta_e_cmd_max).abs() < 1e-3f64.to_radians());
    assert!(k.theta_e_max > 15f64.to_radians());
    assert!(ticks.iter().all(|t| t.command == CommandStatus::Ok));
    assert!(
        k.rate_error_max.amax() < 0.5f64.to_radians(),
        "{}",
        k.rate_error_max.map(f64::to_degrees)
    );
    assert!(p.theta_e_max > 90f64.to_radians());
    assert!(p.rate_error_max.amax() > 10f64.to_radians());
}

#[test]
fn a_plate_with_no_equilibrium_is_held_and_counted() {
    // Every winch reels in 0.5 m: no pose meets those lengths (the cables would stretch).
    let robot = Robot::paper_criterion();
    let pose = Pose::at(Vector3::new(2.0, 1.75, 1.6));
    let q = robot.motor_coordinates(&pose, &Vector3::zeros()).unwrap();
    let g = Guess::from_pose(&robot, &pose, &Vector3::zeros(), &Vector3::zeros());
    let mut plate = KinetostaticPlate::new(&robot, ForwardOptions::default(), g);
    let first = plate.solve(&q, &Vector3::zeros()).unwrap();
    assert!(first.tensions.is_some());
    let bad = q - Vector8::repeat(0.5);
    let held = plate.solve(&bad, &Vector3::zeros()).unwrap();
    assert!(
        matches!(plate.report().status, PlateStatus::Failed(_)),
        "{:?}",
        plate.report()
    );
    assert_eq!(held.pose, first.pose);
    assert_eq!(held.tensions, None);
    assert_eq!(plate.counters().failures, 1);
    assert_eq!(plate.counters().solves, 2);
    // And it comes back when the command does.
    plate.solve(&q, &Vector3::zeros()).unwrap();
    assert!(matches!(
        plate.report().status,
        PlateStatus::Warm | PlateStatus::Fell
    ));
}

#[test]
fn summary_matches_the_ticks() {
    let robot = Robot::paper_criterion();
    let tr = trajectory("trajectory2.toml");
    let (ticks, s) = run(
        &robot,
        &tr,
        &opts(ControllerKind::Kinetostatic, 100.0, true, true),
    );
    let n = ticks.len() as f64;
    for a in 0..3 {
        let e: Vec<f64> = ticks
            .iter()
            .map(|k| (k.omega_meas[a] - k.omega_des[a]).abs())
            .collect();
        assert_eq!(s.rate_error_max[a], e.iter().copied().fold(0.0, f64::max));
        let rms = (e.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
        assert!((s.rate_error_rms[a] - rms).abs() <= 1e-12 * rms);
    }
    assert_eq!(s.theta_e_max, ticks.iter().map(|k| k.theta_e).fold(0.0, f64::max));
    assert_eq!(
        s.slack_ticks,
        ticks.iter().filter(|k| k.slack_count() > 0).count()
    );
    assert_eq!(
        s.unstable_command_ticks,
        ticks.iter().filter(|k| k.command_stable == Some(false)).count()
    );
    assert!(ticks.iter().all(|k| k.values().len() == Tick::COLUMNS.len()));
}

#[test]
fn on_the_lifting_loops_robot_the_kinetostatic_law_removes_the_tilt_mismatch() {
    // configs/lifting-loops.toml has stable least-tilt equilibria along Trajectories 2 and
    // 3. The plain law's plate tilts by ~10 deg (the paper measured ~10 deg on Trajectory 2)
    // and drags the sphere with it; the kinetostatic law's plate takes exactly the commanded
    // least tilt and the sphere rate error drops to the servo lag.
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/lifting-loops.toml");
    let robot = Robot::load(&p).unwrap();
    for name in ["trajectory2.toml", "trajectory3.toml"] {
        let tr = trajectory(name);
        let (_, k) = run(
            &robot,
            &tr,
            &opts(ControllerKind::Kinetostatic, 500.0, false, false),
        );
        let (_, p) = run(&robot, &tr, &opts(ControllerKind::Plain, 500.0, false, false));
        for s in [&k, &p] {
            assert_eq!(
                s.forward_failures + s.forward_warm_failures + s.unstable_ticks,
                0,
                "{name}"
            );
        }
        assert_eq!(k.unstable_command_ticks + k.held_commands, 0, "{name}");
        assert!(
            (k.theta_e_max - k.theta_e_cmd_max).abs() < 1e-3f64.to_radians(),
            "{name}"
        );
        assert!(
            p.theta_e_max > 8f64.to_radians() && p.theta_e_max > k.theta_e_max,
            "{name}"
        );
        assert!(
            k.rate_error_max.amax() < 1f64.to_radians(),
            "{name}: {}",
            k.rate_error_max.map(f64::to_degrees)
        );
        assert!(p.rate_error_max.amax() > 2.0 * k.rate_error_max.amax(), "{name}");
    }
}

#[test]
fn the_pipelined_run_is_the_sequential_run_bit_for_bit() {
    // Every shipped trajectory, every law, the default robot and the paper-criterion one
    // (whose plate falls): the two-stage pipeline
    // (controller ahead on a second thread) must record exactly the ticks, summary, last
    // command and plant output of the one-thread run.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let robots = [
        Robot::load(&root.join("configs/creator.toml")).unwrap(),
        Robot::load(&root.join("configs/paper-criterion.toml")).unwrap(),
    ];
    let mut files: Vec<_> = std::fs::read_dir(root.join("configs/trajectories"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 3, "{files:?}");
    let mut compared = 0;
    for robot in &robots {
        for file in &files {
            let tr = Trajectory::load(file).unwrap();
            for kind in ControllerKind::ALL {
                let o = opts(kind, 250.0, true, true);
                let what = format!("{} {} {kind}", robot.name, file.display());
                let mut seq = Simulation::new(robot, &tr, &o).unwrap();
                let mut pipe = seq.clone();
                let (mut ts, mut tp) = (vec![*seq.tick()], vec![*pipe.tick()]);
                seq.run(|k| ts.push(*k));
                pipe.run_pipelined(|k| tp.push(*k));
                assert_eq!(ts.len(), seq.len(), "{what}");
                assert_eq!(hash(&ts), hash(&tp), "{what}");
                assert_eq!(format!("{ts:?}"), format!("{tp:?}"), "{what}");
                assert_eq!(
                    format!("{:?}", seq.summary()),
                    format!("{:?}", pipe.summary()),
                    "{what}"
                );
                assert_eq!(
                    format!("{:?}", seq.command()),
                    format!("{:?}", pipe.command()),
                    "{what}"
                );
                assert_eq!(
                    format!("{:?}", seq.plant_output()),
                    format!("{:?}", pipe.plant_output()),
                    "{what}"
                );
                assert!(pipe.finished() && pipe.step().is_none());
                compared += 1;
            }
        }
    }
    assert_eq!(compared, robots.len() * files.len() * ControllerKind::ALL.len());
}

#[test]
fn a_pipelined_run_continues_a_stepped_one_exactly() {
    // Half stepped by hand, the rest pipelined: the same as stepping all the way; a
    // pipelined run of a finished simulation does nothing.
    let robot = Robot::paper_criterion();
    let tr = trajectory("trajectory3.toml");
    let o = opts(ControllerKind::Kinetostatic, 50.0, true, true);
    let mut seq = Simulation::new(&robot, &tr, &o).unwrap();
    let mut pipe = seq.clone();
    let mut ts = Vec::new();
    seq.run(|k| ts.push(*k));
    let mut tp = Vec::new();
    for _ in 0..seq.len() / 2 {
        tp.push(*pipe.step().unwrap());
    }
    pipe.run_pipelined(|k| tp.push(*k));
    assert_eq!(hash(&ts), hash(&tp));
    assert_eq!(format!("{ts:?}"), format!("{tp:?}"));
    let n = tp.len();
    pipe.run_pipelined(|k| tp.push(*k));
    assert_eq!(tp.len(), n);
    assert_eq!(format!("{:?}", seq.summary()), format!("{:?}", pipe.summary()));
}
