//! The simulator's per-step functions allocate nothing: a counting global allocator watches
//! 10,000 steps of the servos, encoders, wrist (sticking and slipping), IMU, PRNG, trajectory
//! sampling and the assembled plant.

use cdpr_model::control::trajectory::Trajectory;
use cdpr_model::geometry::rotation::log_so3;
use cdpr_model::sim::{
    Encoder, FixedPlate, Imu, ImuTruth, Plant, Rng, SimParams, WinchServos, WristInput, WristSim,
};
use cdpr_model::{Matrix3, Pose, Robot, Vector3, Vector8};
use std::path::Path;

use cdpr_testing::allocs;

#[global_allocator]
static GLOBAL: cdpr_testing::Counting = cdpr_testing::Counting;

#[test]
fn simulator_steps_allocate_nothing() {
    // Everything that may allocate (loading, construction) happens before counting.
    let robot = Robot::default_robot();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/trajectories");
    let tr = Trajectory::load(&dir.join("trajectory3.toml")).unwrap();
    let params = SimParams::default();
    let mut slippery = params;
    slippery.contact.normal_force = [0.05; 3];
    let pose = Pose::at(Vector3::new(2.0, 1.75, 1.2));
    let plate = FixedPlate::new(&robot, pose).unwrap();
    let q0 = robot.motor_coordinates(&pose, &Vector3::zeros()).unwrap();
    let mut plant = Plant::new(&robot, &params, plate, q0, &Matrix3::identity()).unwrap();
    let mut servos = WinchServos::new(params.servo, q0);
    let encoder = Encoder::new(&params.encoder, robot.winch_drum_radius);
    let mut grip = WristSim::new(&robot.wrist, &params, &Vector3::zeros(), &Matrix3::identity());
    let mut slip = WristSim::new(&robot.wrist, &slippery, &Vector3::zeros(), &Matrix3::identity());
    let mut imu = Imu::new(&params.imu, robot.gravity_vector(), params.seed);
    let mut rng = Rng::new(1);
    let dt = 1e-3;
    let mut acc = 0.0;
    let mut slipped = false;

    let before = allocs();
    for k in 0..10_000 {
        let t = k as f64 * dt;
        let sp = tr.sample(t);
        let phi_dot = robot.wheel_rates(&Matrix3::identity(), &sp.sphere_omega) * 3.0;
        let q_cmd = q0 + Vector8::repeat(0.01 * (t * 3.0).sin());
        let st = *servos.step(&q_cmd, dt);
        let qm = encoder.measure(&st.q);
        let input = WristInput {
            plate_r: sp.plate_orientation,
            plate_omega: Vector3::new(0.0, 0.0, 0.01),
            phi_dot,
        };
        let a = grip.step(&input, dt);
        let b = slip.step(&input, dt);
        slipped |= slip.state.slipping.iter().any(|&s| s);
        let s = imu.sample(
            &ImuTruth {
                omega: grip.state.omega,
                orientation: grip.state.orientation,
                acceleration: sp.plate_acceleration,
            },
            dt,
        );
        let mut q_loop = q0;
        q_loop[robot.loops[0][1]] += 0.02 * (t * 2.0).sin();
        let out = plant.step(&q_loop, &Vector8::zeros(), dt).unwrap();
        acc += qm.sum() + a.wheel_torque.sum() + b.wheel_torque.sum() + s.gyro.sum() + rng.gaussian();
        acc += out.imu.accel.sum() + log_so3(&grip.state.orientation).sum();
    }
    let after = allocs();
    assert!(acc.is_finite());
    assert!(
        slipped,
        "the slipping branch of the contact solver must be exercised"
    );
    assert_eq!(
        after - before,
        0,
        "simulator steps allocated {} times",
        after - before
    );
    // The counter works: a Vec allocates.
    let v: Vec<u8> = std::hint::black_box(Vec::with_capacity(16));
    assert!(allocs() > after && v.capacity() >= 16);
}
