//! The assembled plant on the paper's Trajectory 1 (plate on its support): commands from the
//! trajectory through servos, loops, wheels and contacts to the IMU.

use super::*;
use crate::control::trajectory::Trajectory;
use crate::geometry::rotation::log_so3;
use crate::{Matrix3, Pose, Robot, Vector3, Vector8};
use std::path::Path;

fn trajectory1() -> Trajectory {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/trajectories/trajectory1.toml");
    Trajectory::load(&p).unwrap()
}

/// Result of a run: max and RMS sphere rate error (rad/s), max slip flag, final orientation error.
struct Run {
    max_err: f64,
    rms_err: f64,
    slipped: bool,
    orientation_err: f64,
    gyro_bits: Vec<u64>,
}

/// Runs Trajectory 1 open loop: the controller integrates the wheel angles the target rate
/// needs, `φ̇ = J_w⁻¹ Rᵀ ω_cmd`, and commands the loop strands `q = l ∓ r_d φ` with their
/// rates as feedforward.
fn run_trajectory1(params: &SimParams) -> Run {
    let robot = Robot::default_robot();
    let tr = trajectory1();
    let s0 = tr.sample(0.0);
    let pose = Pose {
        p: s0.plate_position,
        r: s0.plate_orientation,
    };
    let plate = FixedPlate::new(&robot, pose).unwrap();
    let lengths = plate.lengths;
    let q0 = robot.motor_coordinates_from_lengths(&lengths, &Vector3::zeros());
    let mut plant = Plant::new(&robot, params, plate, q0, &s0.sphere_orientation_target).unwrap();
    let dt = 1e-3;
    let n = (tr.duration() / dt).round() as usize + 500;
    let mut phi = Vector3::zeros();
    let mut phi_dot_prev = Vector3::zeros();
    let (mut max_err, mut sq, mut slipped) = (0.0f64, 0.0, false);
    let mut gyro_bits = Vec::with_capacity(3 * n);
    for k in 1..=n {
        let sp = tr.sample(k as f64 * dt);
        assert!(sp.on_support);
        let phi_dot = robot.wheel_rates(&pose.r, &sp.sphere_omega);
        phi += (phi_dot + phi_dot_prev) * (0.5 * dt);
        phi_dot_prev = phi_dot;
        let q_cmd = robot.motor_coordinates_from_lengths(&lengths, &phi);
        let mut v_ff = Vector8::zeros();
        for (l, &[i, j]) in robot.loops.iter().enumerate() {
            v_ff[i] = -robot.drum_radius * phi_dot[l];
            v_ff[j] = robot.drum_radius * phi_dot[l];
        }
        let out = plant.step(&q_cmd, &v_ff, dt).unwrap();
        let err = (out.sphere.omega - sp.sphere_omega).norm();
        max_err = max_err.max(err);
        sq += err * err;
        slipped |= out.sphere.slipping.iter().any(|&s| s);
        // The plate never moves, so the gyro sees the sphere's own rate in F2.
        assert_eq!(out.plate_omega, Vector3::zeros());
        assert_eq!(out.sphere_center_acceleration, Vector3::zeros());
        gyro_bits.extend(out.imu.gyro.iter().map(|x| x.to_bits()));
    }
    let end = plant.wrist.state.orientation;
    Run {
        max_err,
        rms_err: (sq / n as f64).sqrt(),
        slipped,
        orientation_err: crate::geometry::rotation::theta_e(&(end.transpose() * tr.sphere_end())),
        gyro_bits,
    }
}

#[test]
fn fixed_plate_recovers_the_wheel_angles_from_the_loops() {
    let robot = Robot::default_robot();
    let pose = Pose::from_rpy(Vector3::new(2.0, 1.75, 1.2), 0.05, -0.02, 0.3);
    let phi = Vector3::new(0.7, -2.0, 12.0);
    let q = robot.motor_coordinates(&pose, &phi).unwrap();
    let mut plate = FixedPlate::new(&robot, pose).unwrap();
    let sol = plate.solve(&q, &Vector3::zeros()).unwrap();
    assert!((sol.phi - phi).norm() < 1e-12);
    assert_eq!(sol.pose, pose);
    let lengths = robot.cables(&pose).unwrap().lengths;
    assert!((wheel_angles_from_loops(&robot, &q, &lengths) - phi).norm() < 1e-12);
}

#[test]
fn log_inverts_exp() {
    let mut rng = Rng::new(4);
    for _ in 0..2000 {
        let w = rng.gaussian3();
        let w = w * (rng.uniform() * 3.1 / w.norm().max(1e-9));
        let back = log_so3(&crate::geometry::rotation::exp_so3(&w));
        assert!((back - w).norm() < 1e-7, "{w} vs {back}");
    }
    let tiny = Vector3::new(1e-9, -2e-9, 3e-10);
    assert!((log_so3(&crate::geometry::rotation::exp_so3(&tiny)) - tiny).norm() < 1e-20);
    assert_eq!(log_so3(&Matrix3::identity()), Vector3::zeros());
}

#[test]
fn trajectory1_with_grip_tracks_the_sphere_rate() {
    let params = SimParams::default().with_perfect_grip().without_noise();
    let run = run_trajectory1(&params);
    assert!(!run.slipped);
    // Only the servos' tracking error is left: well under a degree per second.
    assert!(
        run.max_err < 1f64.to_radians(),
        "max error {} deg/s",
        run.max_err.to_degrees()
    );
    assert!(
        run.orientation_err < 0.1f64.to_radians(),
        "{} deg",
        run.orientation_err.to_degrees()
    );
}

#[test]
fn trajectory1_with_weak_contacts_slips_like_the_prototype() {
    // The paper saw up to ~30 deg/s of error from omni-wheel slip. Weak contacts (0.3 N of
    // preload: 0.18 N of grip per wheel against 0.02 N·m of caster friction on a 0.1 m
    // sphere) give errors of that order (~18 deg/s); the default 10 N preload never slips.
    let mut params = SimParams::default().without_noise();
    params.contact.normal_force = [0.3; 3];
    let weak = run_trajectory1(&params);
    let good = run_trajectory1(&SimParams::default().without_noise());
    assert!(weak.slipped && !good.slipped);
    assert!(weak.max_err > 5f64.to_radians() && good.max_err < 0.1f64.to_radians());
    assert!(weak.rms_err > good.rms_err);
    assert!(weak.orientation_err > good.orientation_err);
}

#[test]
fn plant_is_deterministic_in_its_seed() {
    let a = SimParams {
        seed: 21,
        ..SimParams::default()
    };
    let b = SimParams { seed: 22, ..a };
    let (ra, ra2, rb) = (run_trajectory1(&a), run_trajectory1(&a), run_trajectory1(&b));
    assert_eq!(ra.gyro_bits, ra2.gyro_bits);
    assert_ne!(ra.gyro_bits, rb.gyro_bits);
}
