//! Physics tests of the components: servo limits and convergence, encoder quantisation,
//! the sphere with and without slip, the IMU, and the `[sim]` config section.

use super::*;
use crate::geometry::rotation::{exp_so3, rot_rpy};
use crate::{Matrix3, Robot, Vector3, Vector8};

fn robot() -> Robot {
    Robot::default_robot()
}

// ---------------------------------------------------------------- servo and encoder

fn servo_params(order: ServoOrder) -> ServoParams {
    ServoParams {
        order,
        ..SimParams::default().servo
    }
}

#[test]
fn servo_respects_limits_and_converges_to_a_step() {
    for order in [ServoOrder::First, ServoOrder::Second] {
        let p = servo_params(order);
        let mut s = WinchServos::new(p, Vector8::repeat(1.0));
        // A large step on every axis, both directions: the limits must bind.
        let target = Vector8::from_fn(|i, _| if i % 2 == 0 { 3.0 } else { -1.0 });
        let dt = 1e-3;
        let mut v_prev = s.state.q_dot;
        let (mut saw_vmax, mut saw_amax) = (false, false);
        for _ in 0..10_000 {
            let st = *s.step(&target, dt);
            for i in 0..8 {
                let a = (st.q_dot[i] - v_prev[i]) / dt;
                assert!(st.q_dot[i].abs() <= p.max_velocity * (1.0 + 1e-12), "{order:?}");
                assert!(a.abs() <= p.max_acceleration * (1.0 + 1e-9), "{order:?} a = {a}");
                saw_vmax |= st.q_dot[i].abs() > 0.999 * p.max_velocity;
                saw_amax |= a.abs() > 0.999 * p.max_acceleration;
            }
            v_prev = st.q_dot;
        }
        assert!(
            saw_vmax && saw_amax,
            "{order:?}: the test must exercise both limits"
        );
        assert!(
            (s.state.q - target).amax() < 1e-9,
            "{order:?}: {}",
            s.state.q - target
        );
        assert!(s.state.q_dot.amax() < 1e-9);
    }
}

#[test]
fn servo_small_step_tracks_with_its_bandwidth() {
    // Inside the limits a second-order servo is linear: after one natural period the error
    // of a critically damped loop has dropped to (1 + 2π) e^-2π ≈ 1.3 %.
    let p = ServoParams {
        damping: 1.0,
        ..servo_params(ServoOrder::Second)
    };
    let mut s = WinchServos::new(p, Vector8::zeros());
    let target = Vector8::repeat(1e-3);
    let period = 1.0 / p.bandwidth_hz;
    let n = 1000;
    for _ in 0..n {
        s.step(&target, period / n as f64);
    }
    let tau = std::f64::consts::TAU;
    let want = (1.0 + tau) * (-tau).exp();
    let err = (1e-3 - s.state.q[0]) / 1e-3;
    assert!(
        (err - want).abs() < 2e-3,
        "error fraction {err}, linear theory {want}"
    );
}

#[test]
fn servo_feedforward_removes_ramp_lag_and_bad_dt_is_a_no_op() {
    let p = servo_params(ServoOrder::Second);
    let (mut a, mut b) = (
        WinchServos::new(p, Vector8::zeros()),
        WinchServos::new(p, Vector8::zeros()),
    );
    let (v, dt) = (0.2, 1e-3);
    for k in 1..=3000 {
        let q = Vector8::repeat(v * k as f64 * dt);
        a.step(&q, dt);
        b.step_with_feedforward(&q, &Vector8::repeat(v), dt);
    }
    let q_end = v * 3.0;
    let kp = std::f64::consts::TAU * p.bandwidth_hz / (2.0 * p.damping);
    // The reference is interpolated across each step, so without feedforward the lag is
    // the continuous ramp's v/Kp (to within the one step the first setpoint is held).
    let lag = q_end - a.state.q[0];
    assert!((lag - v / kp).abs() < v * dt, "ramp lag {lag}, v/Kp = {}", v / kp);
    let lag_ff = q_end - b.state.q[0];
    assert!(lag_ff.abs() < 0.05 * lag, "feedforward leaves a lag of {lag_ff}");
    // With feedforward the winch is on the ramp at every tick, not half a tick ahead of it
    // (as a setpoint held for the whole step would make it: v·dt/2 = 0.1 mm here).
    assert!(
        lag_ff.abs() < 0.01 * v * dt,
        "feedforward lag {lag_ff} m, a held setpoint's v·dt/2 = {} m",
        v * dt / 2.0
    );
    let before = b.state;
    b.step(&Vector8::repeat(9.0), 0.0);
    b.step(&Vector8::repeat(9.0), f64::NAN);
    assert_eq!(before, b.state);
}

#[test]
fn servo_acceleration_feedforward_removes_the_acceleration_lag() {
    // A constant-acceleration reference with its exact velocity: without acceleration
    // feedforward a second-order loop trails it by a/ωn² (32 µm at 0.5 m/s² and 20 Hz);
    // with it (the change of v_ff, low-passed) the winch is on the parabola.
    let p = ServoParams {
        bandwidth_hz: 20.0,
        ..servo_params(ServoOrder::Second)
    };
    let mut s = WinchServos::new(p, Vector8::zeros());
    let (acc, dt) = (0.5, 1e-3);
    let mut q = 0.0;
    for k in 1..=2000 {
        let t = k as f64 * dt;
        q = 0.5 * acc * t * t;
        s.step_with_feedforward(&Vector8::repeat(q), &Vector8::repeat(acc * t), dt);
    }
    let wn = std::f64::consts::TAU * p.bandwidth_hz;
    let lag = q - s.state.q[0];
    assert!(
        lag.abs() < 0.05 * acc / (wn * wn),
        "lag {lag} m beside a/ωn² = {} m",
        acc / (wn * wn)
    );
}

#[test]
fn encoder_quantisation_error_is_at_most_half_a_count() {
    let r = robot();
    for res in [
        EncoderResolution::CountsPerRev(16384),
        EncoderResolution::Metres(1e-5),
    ] {
        let e = Encoder::new(&res, r.winch_drum_radius);
        if let EncoderResolution::CountsPerRev(n) = res {
            assert!((e.resolution - std::f64::consts::TAU * r.winch_drum_radius / n as f64).abs() < 1e-18);
        }
        let mut rng = Rng::new(9);
        for _ in 0..20_000 {
            let q = Vector8::from_fn(|_, _| (rng.uniform() - 0.3) * 8.0);
            let m = e.measure(&q);
            let c = e.counts(&q);
            for i in 0..8 {
                assert!((m[i] - q[i]).abs() <= e.resolution * 0.5 * (1.0 + 1e-9));
                assert_eq!(m[i], c[i] as f64 * e.resolution);
            }
        }
    }
}

// ---------------------------------------------------------------- sphere

fn tilted_input(phi_dot: Vector3) -> WristInput {
    WristInput {
        plate_r: rot_rpy(0.1, -0.15, 0.7),
        plate_omega: Vector3::new(0.02, -0.01, 0.05),
        phi_dot,
    }
}

#[test]
fn without_slip_the_sphere_follows_the_wheel_kinematics_exactly() {
    let r = robot();
    let p = SimParams::default().with_perfect_grip().without_noise();
    let mut ws = WristSim::new(&r.wrist, &p, &Vector3::zeros(), &Matrix3::identity());
    let mut rng = Rng::new(11);
    for k in 0..2000 {
        // Wheel rates that jump every step: the hardest case for the contacts.
        let input = tilted_input(rng.gaussian3() * 10.0);
        let out = ws.step(&input, 1e-3);
        let s = ws.state;
        assert_eq!(s.omega_rel, r.wrist.j_w * input.phi_dot, "step {k}");
        assert_eq!(
            s.omega,
            input.plate_omega + input.plate_r * s.omega_rel,
            "step {k}"
        );
        assert_eq!(s.slipping, [false; 3]);
        assert_eq!(out.slip_velocity, Vector3::zeros());
        // Momentum balance: I dω/dt = contact moment + caster moment.
        let lhs = s.omega_dot * ws.inertia;
        let rhs = out.contact_moment + out.caster_moment;
        assert!((lhs - rhs).norm() < 1e-9 * (1.0 + lhs.norm()), "step {k}");
    }
}

#[test]
fn commanded_sphere_rates_are_reproduced_without_slip() {
    // The controller's inverse: φ̇ = J_w⁻¹ Rᵀ (ω_cmd − ω_p); the sphere must then turn at ω_cmd.
    let r = robot();
    let p = SimParams::default().with_perfect_grip();
    let mut ws = WristSim::new(&r.wrist, &p, &Vector3::zeros(), &Matrix3::identity());
    for k in 0..1000 {
        let t = k as f64 * 1e-3;
        let cmd = Vector3::new((3.0 * t).sin(), 0.5 * t, -(2.0 * t).cos());
        let base = tilted_input(Vector3::zeros());
        let phi_dot = r.wheel_rates(&base.plate_r, &(cmd - base.plate_omega));
        ws.step(&WristInput { phi_dot, ..base }, 1e-3);
        assert!((ws.state.omega - cmd).norm() < 1e-12, "step {k}");
    }
}

/// Wheel rates ramping at `accel` (rad/s²) for `ramp` s, then held, with slippery contacts.
fn ramp_run(mu: f64, accel: f64, ramp: f64, hold: f64) -> (f64, bool, WristSim) {
    let r = robot();
    let mut p = SimParams::default();
    p.contact.mu_static = mu;
    p.contact.mu_kinetic = mu * 0.8;
    p.contact.normal_force = [5.0; 3];
    p.caster.coulomb = 0.0;
    p.caster.viscous = 0.0;
    let mut ws = WristSim::new(&r.wrist, &p, &Vector3::zeros(), &Matrix3::identity());
    let dir = Vector3::new(1.0, -0.5, 0.25);
    let dt = 1e-3;
    let (mut max_lag, mut slipped) = (0.0f64, false);
    let steps = ((ramp + hold) / dt).round() as usize;
    for k in 1..=steps {
        let t = k as f64 * dt;
        let phi_dot = dir * (accel * t.min(ramp));
        let input = WristInput {
            plate_r: Matrix3::identity(),
            plate_omega: Vector3::zeros(),
            phi_dot,
        };
        let prev_slipping = ws.state.slipping;
        let out = ws.step(&input, dt);
        let want = r.wrist.j_w * phi_dot;
        max_lag = max_lag.max((want - ws.state.omega_rel).norm());
        #[allow(clippy::needless_range_loop)] // i indexes five per-contact arrays alike
        for i in 0..3 {
            // The transmitted torque never exceeds the Coulomb limit...
            let limit_s = mu * 5.0 * r.wrist.params.omniwheel_radius;
            assert!(out.wheel_torque[i].abs() <= limit_s * (1.0 + 1e-12), "step {k}");
            assert!(out.wheel_torque[i].abs() <= out.torque_limit[i] * (1.0 + 1e-12));
            if ws.state.slipping[i] {
                slipped = true;
                // ...a slipping contact transmits kinetic friction, and it slips because the
                // torque needed to follow the wheel was above the limit it had (the default
                // wrist is isotropic, so the contacts are decoupled).
                assert!((out.wheel_torque[i].abs() - 0.8 * limit_s).abs() < 1e-12 * limit_s);
                let had = if prev_slipping[i] { 0.8 * limit_s } else { limit_s };
                assert!(out.required_torque[i].abs() > had * (1.0 - 1e-12), "step {k}");
            } else {
                assert!(out.required_torque[i].abs() <= out.torque_limit[i] * (1.0 + 1e-12));
            }
        }
    }
    (max_lag, slipped, ws)
}

#[test]
fn slippery_wheels_lose_rate_when_accelerating_hard_and_catch_up_later() {
    let r = robot();
    // Hard: 400 rad/s² of wheel acceleration needs ~1 N of contact force; μN = 0.5 N.
    let (lag, slipped, ws) = ramp_run(0.1, 400.0, 0.05, 3.0);
    assert!(slipped);
    assert!(lag > 0.5, "the sphere fell behind by only {lag} rad/s");
    // Once the wheels hold their rate, friction brings the sphere back onto the kinematics.
    assert_eq!(ws.state.slipping, [false; 3]);
    let want = r.wrist.j_w * (Vector3::new(1.0, -0.5, 0.25) * 20.0);
    assert!((ws.state.omega_rel - want).norm() < 1e-12);
    // Gentle: the same wheels and friction follow a slow ramp exactly.
    let (lag, slipped, _) = ramp_run(0.1, 4.0, 1.0, 0.1);
    assert!(!slipped && lag < 1e-12, "lag {lag}");
}

#[test]
fn orientation_integrates_a_constant_rate_exactly() {
    let r = robot();
    let p = SimParams::default().with_perfect_grip().without_noise();
    let r0 = rot_rpy(0.3, 0.2, -0.4);
    let mut ws = WristSim::new(&r.wrist, &p, &Vector3::zeros(), &r0);
    let input = tilted_input(Vector3::new(4.0, -1.0, 2.5));
    let dt = 2e-3;
    ws.step(&input, dt); // spin up: from here on the rate is constant
    let r1 = ws.state.orientation;
    let w = ws.state.omega;
    let mut imu = Imu::new(&ImuParams::ideal(), r.gravity_vector(), 5);
    for n in 1..=5000 {
        ws.step(&input, dt);
        let truth = ImuTruth {
            omega: ws.state.omega,
            orientation: ws.state.orientation,
            acceleration: Vector3::zeros(),
        };
        let s = imu.sample(&truth, dt);
        assert_eq!(ws.state.omega, w);
        let exact = exp_so3(&(w * (n as f64 * dt))) * r1;
        assert!((ws.state.orientation - exact).norm() < 1e-11, "step {n}");
        assert_eq!(s.orientation, ws.state.orientation);
    }
}

// ---------------------------------------------------------------- IMU

#[test]
fn zero_noise_imu_reads_the_truth_in_the_sphere_frame() {
    let r = robot();
    let mut imu = Imu::new(&ImuParams::ideal(), r.gravity_vector(), 3);
    let r2 = rot_rpy(0.5, -0.3, 1.2);
    let truth = ImuTruth {
        omega: Vector3::new(0.3, -1.0, 0.7),
        orientation: r2,
        acceleration: Vector3::new(0.5, 0.0, -1.0),
    };
    for _ in 0..100 {
        let s = imu.sample(&truth, 1e-3);
        assert_eq!(s.gyro, r2.transpose() * truth.omega);
        assert_eq!(
            s.accel,
            r2.transpose() * (truth.acceleration - r.gravity_vector())
        );
        assert_eq!(s.orientation, r2);
    }
    // At rest and level the accelerometer reads +g up.
    let rest = ImuTruth {
        omega: Vector3::zeros(),
        orientation: Matrix3::identity(),
        acceleration: Vector3::zeros(),
    };
    assert_eq!(imu.sample(&rest, 1e-3).accel, Vector3::new(0.0, 0.0, r.gravity));
}

#[test]
fn imu_noise_has_the_stated_size_and_the_bias_walks() {
    let r = robot();
    let mut p = ImuParams::ideal();
    p.gyro_noise_density = 1e-3;
    p.accel_bias_random_walk = 1e-2;
    let mut imu = Imu::new(&p, r.gravity_vector(), 8);
    let truth = ImuTruth {
        omega: Vector3::zeros(),
        orientation: Matrix3::identity(),
        acceleration: Vector3::zeros(),
    };
    let (dt, n) = (1e-3, 100_000);
    let mut sq = 0.0;
    for _ in 0..n {
        sq += imu.sample(&truth, dt).gyro.norm_squared();
    }
    // Per-axis σ = density / √dt.
    let sigma = (sq / (3 * n) as f64).sqrt();
    assert!((sigma / (1e-3 / dt.sqrt()) - 1.0).abs() < 0.02, "σ = {sigma}");
    // Bias random walk over 100 s: σ = 1e-2 · √100 = 0.1 per axis; it moved, boundedly.
    let b = imu.state.accel_bias.norm();
    assert!(b > 1e-3 && b < 1.0, "bias {b}");
}

#[test]
fn same_seed_same_bits_different_seed_different_output() {
    let r = robot();
    let run = |seed: u64| {
        let p = SimParams {
            seed,
            ..SimParams::default()
        };
        let mut imu = Imu::new(&p.imu, r.gravity_vector(), p.seed);
        let mut ws = WristSim::new(&r.wrist, &p, &Vector3::zeros(), &Matrix3::identity());
        let mut out = Vec::new();
        for k in 0..500 {
            let phi_dot = Vector3::new(1.0, 2.0, -1.0) * (k as f64 * 0.01).sin() * 30.0;
            ws.step(&tilted_input(phi_dot), 1e-3);
            let s = imu.sample(
                &ImuTruth {
                    omega: ws.state.omega,
                    orientation: ws.state.orientation,
                    acceleration: Vector3::zeros(),
                },
                1e-3,
            );
            out.extend(
                s.gyro
                    .iter()
                    .chain(s.accel.iter())
                    .chain(s.orientation.iter())
                    .map(|x| x.to_bits()),
            );
        }
        out
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}

// ---------------------------------------------------------------- config section

fn parse(text: &str) -> Result<SimParams, crate::ConfigError> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct F {
        #[serde(default)]
        sim: SimSection,
    }
    let f: F = toml::from_str(text).map_err(|e| crate::ConfigError::Parse {
        origin: "t.toml".into(),
        reason: e.to_string(),
    })?;
    f.sim.validate("t.toml")
}

#[test]
fn sim_section_defaults_and_overrides() {
    assert_eq!(parse("").unwrap(), SimParams::default());
    let p = parse(
        "[sim]\nseed = 7\n[sim.servo]\norder = 1\n[sim.encoder]\nresolution = 1e-6\n\
         [sim.sphere]\nshell = \"solid\"\nradius = 0.2\n[sim.contact]\nnormal_force = [1.0, 2.0, 3.0]\n",
    )
    .unwrap();
    assert_eq!(p.seed, 7);
    assert_eq!(p.servo.order, ServoOrder::First);
    assert_eq!(p.encoder, EncoderResolution::Metres(1e-6));
    assert!((p.sphere.inertia(0.1) - 0.4 * 0.6 * 0.04).abs() < 1e-15);
    assert_eq!(p.contact.normal_force, [1.0, 2.0, 3.0]);
    assert_eq!(p.imu, SimParams::default().imu);
    let d = SimParams::default();
    assert_eq!(d.encoder, EncoderResolution::CountsPerRev(DEFAULT_COUNTS_PER_REV));
    assert!((d.sphere.inertia(0.1) - 2.0 / 3.0 * 0.6 * 0.01).abs() < 1e-15);
}

#[test]
fn sim_section_errors_name_the_field() {
    let cases = [
        (
            "[sim.servo]\norder = 3",
            "t.toml: sim.servo.order: must be 1 or 2",
        ),
        (
            "[sim.servo]\nbandwidth_hz = -1.0",
            "sim.servo.bandwidth_hz: must be a positive number",
        ),
        (
            "[sim.servo]\nmax_velocity = nan",
            "sim.servo.max_velocity: must be a positive number",
        ),
        (
            "[sim.encoder]\nresolution = 1e-6\ncounts_per_rev = 4096",
            "sim.encoder: give either",
        ),
        (
            "[sim.encoder]\ncounts_per_rev = 0",
            "sim.encoder.counts_per_rev: must be at least 1",
        ),
        (
            "[sim.sphere]\nmass = 0.0",
            "sim.sphere.mass: must be a positive number",
        ),
        (
            "[sim.contact]\nmu_kinetic = 0.9",
            "sim.contact.mu_kinetic: (0.9) must not exceed",
        ),
        (
            "[sim.contact]\nnormal_force = [1.0, -1.0, 1.0]",
            "sim.contact.normal_force[1]",
        ),
        (
            "[sim.caster]\nsmoothing = 0.0",
            "sim.caster.smoothing: must be a positive number",
        ),
        (
            "[sim.imu]\ngyro_noise_density = -1e-3",
            "sim.imu.gyro_noise_density: must be a finite",
        ),
        ("[sim.imu]\ngyro_noise = 1e-3", "unknown field `gyro_noise`"),
        ("[sim.sphere]\nshell = \"cube\"", "unknown variant `cube`"),
    ];
    for (text, want) in cases {
        let msg = parse(text).unwrap_err().to_string();
        assert!(msg.contains(want), "{text}\n  expected: {want}\n  got: {msg}");
    }
}
