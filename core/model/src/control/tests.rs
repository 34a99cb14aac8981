//! The two laws against their definitions: what `q` is computed from, what the wheels are
//! asked to do, the feedforward, the support, and what happens when no equilibrium exists.

use super::*;
use crate::control::trajectory::Trajectory;
use crate::geometry::rotation::log_so3;
use crate::kinetostatics::{forward, ForwardOptions, ForwardStatus, Guess};
use crate::{Pose, Robot, Vector3, Vector8};
use std::path::Path;

fn trajectory(name: &str) -> Trajectory {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/trajectories")
        .join(name);
    Trajectory::load(&p).unwrap()
}

/// Runs `c` over `tr` at `rate` for the first `n` ticks (after the one at t = 0), handing
/// every (setpoint, output) to `f`.
fn drive(
    c: &mut dyn Controller,
    tr: &Trajectory,
    rate: f64,
    n: usize,
    mut f: impl FnMut(&Setpoint, &ControlOutput),
) {
    let mut out = ControlOutput::at_rest(Vector8::zeros());
    for k in 0..=n {
        let sp = tr.sample(k as f64 / rate);
        let input = ControlInput {
            dt: 1.0 / rate,
            setpoint: sp,
            q_measured: out.q_cmd,
            sphere_orientation: None,
            sphere_gyro: None,
            plate_measured: None,
        };
        c.step(&input, &mut out);
        f(&sp, &out);
    }
}

#[test]
fn controller_kinds_parse_and_print() {
    for k in ControllerKind::ALL {
        assert_eq!(k.as_str().parse::<ControllerKind>().unwrap(), k);
        assert_eq!(AnyController::new(k, &Robot::default_robot()).kind(), k);
    }
    let e = "pid".parse::<ControllerKind>().unwrap_err().to_string();
    assert!(e.contains("`pid`") && e.contains("plain, kinetostatic"), "{e}");
}

#[test]
fn plain_commands_the_level_pose_and_open_loop_wheels() {
    let robot = Robot::default_robot();
    let tr = trajectory("trajectory3.toml");
    let mut c = PlainController::new(&robot);
    let rate = 500.0;
    let mut prev: Option<(Setpoint, ControlOutput)> = None;
    drive(&mut c, &tr, rate, 2000, |sp, out| {
        assert_eq!(out.status, CommandStatus::Ok);
        assert_eq!(out.pose, Pose::at(sp.plate_position));
        // q is inverse kinematics at R = I with the integrated wheel angles, exactly.
        let q = robot
            .motor_coordinates(&Pose::at(sp.plate_position), &out.phi)
            .unwrap();
        assert_eq!(out.q_cmd, q);
        // The wheels assume a plate that never turns: J_w φ̇ = ω_des.
        assert!((robot.wrist.omega_rel(&out.phi_dot) - sp.sphere_omega).norm() < 1e-12);
        assert_eq!(out.plate_omega, Vector3::zeros());
        if let Some((sp0, out0)) = &prev {
            // Trapezoidal integration of the wheel rate.
            let dphi = (out0.phi_dot + out.phi_dot) * (0.5 / rate);
            assert!((out.phi - out0.phi - dphi).norm() < 1e-12);
            // The feedforward is the rate of q: the mean of the two ends matches the chord.
            let chord = (out.q_cmd - out0.q_cmd) * rate;
            let mean = (out.q_dot_ff + out0.q_dot_ff) * 0.5;
            let scale = 1e-3 + chord.amax();
            assert!(
                (chord - mean).amax() < 1e-4 * scale,
                "t {}: {chord} vs {mean}",
                sp.t
            );
            assert!(sp.t > sp0.t);
        } else {
            assert_eq!(out.phi, Vector3::zeros(), "the first call sets the start");
        }
        prev = Some((*sp, *out));
    });
}

#[test]
fn on_support_both_laws_command_the_support_pose_and_only_the_wheels_move() {
    let robot = Robot::default_robot();
    let tr = trajectory("trajectory1.toml");
    let mut outs = Vec::new();
    for kind in ControllerKind::ALL {
        let mut c = AnyController::new(kind, &robot);
        let mut v = Vec::new();
        drive(&mut c, &tr, 200.0, 800, |sp, out| {
            assert!(sp.on_support);
            assert_eq!(out.status, CommandStatus::OnSupport);
            assert_eq!(out.pose, support_pose(sp));
            assert_eq!(out.iterations, 0, "no inverse solve on the support");
            let l = robot.cables(&out.pose).unwrap().lengths;
            assert_eq!(out.q_cmd, robot.motor_coordinates_from_lengths(&l, &out.phi));
            v.push(out.q_cmd);
        });
        outs.push(v);
    }
    assert_eq!(outs[0], outs[1]);
}

#[test]
fn kinetostatic_q_round_trips_through_forward_kinetostatics() {
    // Forward kinetostatics from the commanded pose must find that very pose for the
    // commanded q: the position p_d, the orientation R_eq and the wheel angles. This holds
    // whether or not the equilibrium is stable (Newton does not care), so it is checked on
    // Trajectory 3, whose least-tilt equilibria are unstable on the shipped robot.
    let robot = Robot::default_robot();
    let tr = trajectory("trajectory3.toml");
    let mut c = KinetostaticController::new(&robot);
    let opts = ForwardOptions {
        cold_fallback: false,
        ..ForwardOptions::default()
    };
    let rate = 100.0;
    let mut checked = 0;
    drive(&mut c, &tr, rate, 2000, |sp, out| {
        assert_eq!(out.status, CommandStatus::Ok, "t {}", sp.t);
        assert_eq!(out.pose.p, sp.plate_position);
        let g = Guess::from_pose(&robot, &out.pose, &out.phi, &Vector3::zeros());
        let f = forward(&robot, &out.q_cmd, &Vector3::zeros(), &g, &opts);
        assert_eq!(f.status, ForwardStatus::Converged, "t {}", sp.t);
        assert!(
            (f.pose.p - sp.plate_position).norm() < 1e-8,
            "t {}: {}",
            sp.t,
            f.pose.p - sp.plate_position
        );
        // (A matrix difference, not theta_e: arccos near 1 amplifies rounding to ~1e-8.)
        assert!((f.pose.r - out.pose.r).norm() < 1e-9, "t {}", sp.t);
        assert!((f.phi - out.phi).norm() < 1e-7, "t {}", sp.t);
        checked += 1;
    });
    assert_eq!(checked, 2001);
}

#[test]
fn kinetostatic_wheels_compensate_the_plate_rotation() {
    let robot = Robot::default_robot();
    let tr = trajectory("trajectory3.toml");
    let mut c = KinetostaticController::new(&robot);
    let rate = 250.0;
    let mut prev_r: Option<crate::Matrix3> = None;
    let mut turned = 0.0f64;
    drive(&mut c, &tr, rate, 3000, |sp, out| {
        let r = out.pose.r;
        let w_p = prev_r.map_or(Vector3::zeros(), |r0| log_so3(&(r * r0.transpose())) * rate);
        assert!((out.plate_omega - w_p).norm() < 1e-12);
        // ω_rel (F1) = R_eqᵀ (ω_des − ω_plate), through the wheels.
        let want = r.transpose() * (sp.sphere_omega - out.plate_omega);
        assert!((robot.wrist.omega_rel(&out.phi_dot) - want).norm() < 1e-12);
        // q is the motor coordinates of the commanded pose.
        assert_eq!(out.q_cmd, robot.motor_coordinates(&out.pose, &out.phi).unwrap());
        turned = turned.max(out.plate_omega.norm());
        prev_r = Some(r);
    });
    assert!(
        turned > 1e-3,
        "the path must make R_eq turn for this test to mean anything"
    );
}

#[test]
fn kinetostatic_holds_the_last_feasible_pose_where_nothing_balances() {
    // Straight up from a feasible point at 2.9 m to 3.2 m, where no orientation balances
    // the plate within the tension limits on the shipped robot.
    let robot = Robot::default_robot();
    let text = r#"
        [start]
        plate_position = [2.0, 1.75, 2.9]
        [[segments]]
        duration = 1.0
        plate_position = [2.0, 1.75, 3.2]
        sphere = { axis = [0.0, 0.0, 1.0], angle_deg = 30.0 }
    "#;
    let tr = Trajectory::from_toml_str(text, "up.toml").unwrap();
    let mut c = KinetostaticController::new(&robot);
    let mut out = ControlOutput::at_rest(Vector8::zeros());
    let mut step = |t: f64, out: &mut ControlOutput| {
        let input = ControlInput {
            dt: 0.5,
            setpoint: tr.sample(t),
            q_measured: Vector8::zeros(),
            sphere_orientation: None,
            sphere_gyro: None,
            plate_measured: None,
        };
        c.step(&input, out);
    };
    step(0.0, &mut out);
    assert_eq!(out.status, CommandStatus::Ok);
    let feasible_pose = out.pose;
    step(0.25, &mut out);
    assert_eq!(out.status, CommandStatus::Ok, "2.93 m still balances");
    let feasible_pose2 = out.pose;
    assert_ne!(feasible_pose2, feasible_pose);
    step(1.0, &mut out);
    assert_eq!(out.status, CommandStatus::Held);
    assert_eq!(out.pose, feasible_pose2);
    assert_eq!(out.plate_omega, Vector3::zeros(), "a held pose does not turn");
    // The wheels go on: q is the held pose's lengths with the new wheel angles.
    assert_eq!(
        out.q_cmd,
        robot.motor_coordinates(&feasible_pose2, &out.phi).unwrap()
    );
    assert!(out.phi.norm() > 0.0);
}
