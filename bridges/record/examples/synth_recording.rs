//! Synthesises a long recording through the real writer (`SessionWriter`), without waiting
//! for it: the benchmark file for `cdpr info` on a 1-hour, 1 kHz session.
//!
//! ```sh
//! cargo run --release -p cdpr-record --example synth_recording -- /tmp/hour.mcap 3600
//! ```
//!
//! Every stream at a live session's rates: telemetry, setpoints and feedback at 1 kHz,
//! operator commands at 50 Hz, an event every 10 s; Foxglove frames at the writer's 50 Hz;
//! a chunk closed every second of log time, as the recorder does. The values move like a
//! session (the plate on a slow Lissajous path, tensions, wheel and motor rates following,
//! measurement noise), so the JSON and its compression are those of a real file.

use std::io::BufWriter;

use cdpr_model::Robot;
use cdpr_msgs::{
    CommandMode, DriveFeedback, DriveSetpoint, Event, EventKind, OperatorCommand, Reason, SafetyState,
    Telemetry,
};
use cdpr_record::{Sample, SessionInfo, SessionWriter, WriterOptions};

/// A small deterministic noise source (xorshift), so runs are reproducible.
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = args
        .next()
        .ok_or("usage: synth_recording OUT.mcap [SECONDS] [RATE_HZ]")?;
    let seconds: f64 = args.next().map_or(Ok(3600.0), |s| s.parse())?;
    let rate: f64 = args.next().map_or(Ok(1000.0), |s| s.parse())?;
    let robot = Robot::default_robot();
    let start = 1_700_000_000_000_000_000u64;
    let session = SessionInfo {
        software_version: env!("CARGO_PKG_VERSION").to_string(),
        robot: robot.name.clone(),
        config_path: "(embedded default)".into(),
        config_toml: cdpr_model::geometry::config::DEFAULT_CONFIG_TOML.into(),
        start_time_ns: start,
    };
    let f = BufWriter::new(std::fs::File::create(&out)?);
    let mut w = SessionWriter::new(f, &session, &robot, WriterOptions::default())?;
    let ticks = (seconds * rate) as u64;
    let period = (1e9 / rate) as u64;
    let per_s = rate as u64;
    let mut n = Noise(0x9e37_79b9_7f4a_7c15);
    let t_wall = std::time::Instant::now();
    let mut cmd_seq = 0u32;
    for k in 0..ticks {
        let now = k * period;
        let log = start + now + 20_000;
        let t = now as f64 * 1e-9;
        let (sx, cy) = ((0.05 * t).sin(), (0.031 * t).cos());
        let p = [2.0 + 0.8 * sx, 1.75 + 0.6 * cy, 1.6 + 0.2 * (0.017 * t).sin()];
        let v = [0.04 * (0.05 * t).cos(), -0.0186 * (0.031 * t).sin(), 0.0];
        let half = 0.5 * 0.02 * (0.2 * t).sin();
        let q = [half.cos(), 0.0, 0.0, half.sin()];
        let mut motors = [0.0; 8];
        let mut rates = [0.0; 8];
        let mut tens = [0.0; 8];
        for i in 0..8 {
            let phase = i as f64 * 0.785;
            motors[i] = 3.0 + 0.5 * (0.05 * t + phase).sin();
            rates[i] = 0.025 * (0.05 * t + phase).cos();
            tens[i] = 120.0 + 60.0 * (0.05 * t + phase).sin() + 2.0 * n.next();
        }
        let mut tel = Telemetry {
            timestamp_ns: now,
            sequence: k as u32,
            mode: CommandMode::Velocity.code(),
            safety_state: SafetyState::Ok.code(),
            reason: Reason::None.code(),
            flags: Telemetry::FEASIBLE
                | Telemetry::COMPENSATION_ACTIVE
                | Telemetry::ESTIMATE_VALID
                | Telemetry::TENSIONS_MEASURED_VALID
                | Telemetry::SPHERE_RATE_MEASURED_VALID
                | Telemetry::TILT_MEASURED_VALID,
            command_sequence: cmd_seq,
            feedback_sequence: k.saturating_sub(1) as u32,
            commanded_position: p,
            commanded_orientation: q,
            estimated_position: [
                p[0] + 1e-4 * n.next(),
                p[1] + 1e-4 * n.next(),
                p[2] + 1e-4 * n.next(),
            ],
            estimated_orientation: q,
            theta_e: 0.05 + 0.01 * sx,
            tilt_predicted: 0.05 + 0.01 * sx,
            tilt_measured: 0.05 + 0.01 * sx + 1e-3 * n.next(),
            tensions: tens,
            tensions_measured: tens.map(|x| x + n.next()),
            tension_margin: 20.0 + 5.0 * cy,
            sphere_rate_desired: [0.0, 0.0, 0.5],
            sphere_rate_measured: [0.01 * n.next(), 0.01 * n.next(), 0.5 + 0.01 * n.next()],
            wheel_rates: [3.1 + 0.1 * sx, -3.1 + 0.1 * cy, 0.2 * sx],
            motor_positions_commanded: motors,
            motor_rates_commanded: rates,
            motor_positions_measured: motors.map(|x| x + 1e-5 * n.next()),
            period_ns: period,
            jitter_ns: (20_000.0 * (n.next() + 0.5)) as u64,
            compute_ns: (150_000.0 + 50_000.0 * n.next()) as u64,
            ..Telemetry::default()
        };
        tel.source_id = OperatorCommand::new("operator", 0, 0)?.source_id;
        let sp = DriveSetpoint {
            timestamp_ns: now,
            sequence: k as u32,
            feedback_sequence: tel.feedback_sequence,
            flags: DriveSetpoint::ENABLE,
            motor_positions: motors,
            motor_rates: rates,
            ..DriveSetpoint::default()
        };
        let fb = DriveFeedback {
            timestamp_ns: now + 300_000,
            sequence: k as u32,
            setpoint_sequence: k as u32,
            valid: DriveFeedback::TENSIONS
                | DriveFeedback::IMU_GYRO
                | DriveFeedback::IMU_ACCEL
                | DriveFeedback::IMU_ORIENTATION,
            motor_positions: tel.motor_positions_measured,
            motor_rates: rates.map(|x| x + 1e-4 * n.next()),
            tensions: tel.tensions_measured,
            imu_gyro: tel.sphere_rate_measured,
            imu_accel: [0.01 * n.next(), 0.01 * n.next(), 9.81 + 0.01 * n.next()],
            imu_orientation: q,
            ..DriveFeedback::default()
        };
        w.write(log, &Sample::Feedback(fb))?;
        if k % (per_s / 50).max(1) == 0 {
            cmd_seq += 1;
            let c = OperatorCommand::new("operator", cmd_seq, now)?.velocity(v, [0.0; 3], [0.0, 0.0, 0.5]);
            w.write(log, &Sample::Command(c))?;
        }
        w.write(log + 150_000, &Sample::Setpoint(sp))?;
        w.write(log + 160_000, &Sample::Telemetry(tel))?;
        if k % (10 * per_s) == 0 {
            let e = Event::new(
                EventKind::ControlChanged,
                Reason::OperatorRequest,
                (k / (10 * per_s)) as u32,
                now,
            );
            w.write(log + 170_000, &Sample::Event(e))?;
        }
        if k % per_s == per_s - 1 {
            w.flush()?;
            if k % (60 * per_s) == 60 * per_s - 1 {
                eprintln!(
                    "{} s of {seconds:.0} written in {:.1} s",
                    (k + 1) / per_s,
                    t_wall.elapsed().as_secs_f64()
                );
            }
        }
    }
    let (stats, bw) = w.finish()?;
    let file = bw.into_inner().map_err(|e| e.into_error())?;
    file.sync_all()?;
    let bytes = file.metadata()?.len();
    let count: u64 = stats.streams.values().map(|s| s.count).sum();
    eprintln!(
        "{out}: {bytes} bytes, {count} cdpr messages + {} foxglove, in {:.1} s",
        stats.foxglove_messages,
        t_wall.elapsed().as_secs_f64()
    );
    Ok(())
}
