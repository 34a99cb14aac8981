//! Tick compute time of `CoreTick::step`: every tick does the command, safety,
//! shaping, workspace check, inverse kinetostatics, forward estimate and telemetry, while a
//! velocity command (one per tick, like a 1 kHz teleop stream) moves the plate back and forth
//! on configs/lifting-loops.toml. Each tick is timed on its own; a perfect drive reports the
//! last setpoint as its position. `cargo bench -p cdpr-rt --bench tick`
//! (env `CDPR_TICKS`, default 50,000).

mod common;

use std::hint::black_box;
use std::time::Instant;

use cdpr_rt::msgs::{DriveFeedback, OperatorCommand, SafetyState, IDENTITY_QUATERNION};
use cdpr_rt::{CoreTick, TickConfig, TickInputs, TickOutputs};
use common::{header, row, Stats};

const MS: u64 = 1_000_000;

struct Rig {
    tick: CoreTick,
    out: TickOutputs,
    feedback: DriveFeedback,
    now: u64,
    seq: u32,
}

impl Rig {
    fn new() -> Self {
        let robot = common::robot();
        let mut cfg = TickConfig::for_robot(&robot, 1000.0);
        cfg.home = cdpr_model::Vector3::new(2.0, 1.75, 1.6);
        let tick = CoreTick::new(&robot, cfg);
        let mut feedback = DriveFeedback {
            valid: DriveFeedback::IMU_GYRO | DriveFeedback::IMU_ORIENTATION,
            imu_orientation: IDENTITY_QUATERNION,
            ..DriveFeedback::default()
        };
        feedback.motor_positions = tick.home_motor_positions();
        Self {
            tick,
            out: TickOutputs::default(),
            feedback,
            now: 0,
            seq: 0,
        }
    }

    /// One tick (timed) with an optional velocity command; the drive then follows.
    fn step(&mut self, v: Option<[f64; 3]>) -> u64 {
        self.now += MS;
        self.feedback.sequence = self.feedback.sequence.wrapping_add(1);
        self.feedback.timestamp_ns = self.now;
        let cmd;
        let commands: &[OperatorCommand] = match v {
            Some(v) => {
                self.seq += 1;
                cmd = OperatorCommand::new("bench", self.seq, self.now)
                    .unwrap()
                    .velocity(v, [0.0; 3], [0.0, 0.0, 0.5]);
                std::slice::from_ref(&cmd)
            }
            None => &[],
        };
        let inputs = TickInputs {
            commands,
            feedback: Some(&self.feedback),
            last_compute_ns: 0,
        };
        let t = Instant::now();
        self.tick.step(self.now, black_box(&inputs), &mut self.out);
        let dt = t.elapsed().as_nanos() as u64;
        black_box(&self.out);
        if self.out.publish_setpoint && self.out.setpoint.enabled() {
            self.feedback.motor_positions = self.out.setpoint.motor_positions;
            self.feedback.motor_rates = self.out.setpoint.motor_rates;
            self.feedback.setpoint_sequence = self.out.setpoint.sequence;
        }
        dt
    }
}

/// The moving command at tick `k`: 0.2 m/s peak in x, 0.1 m/s in y, 4 s and 6 s periods.
fn velocity(k: usize) -> [f64; 3] {
    let t = k as f64 * 1e-3;
    let w = core::f64::consts::TAU;
    [0.2 * (w * t / 4.0).sin(), 0.1 * (w * t / 6.0).sin(), 0.0]
}

fn main() {
    let n: usize = std::env::var("CDPR_TICKS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(50_000);

    // Baseline: the timer alone.
    let mut timer: Vec<u64> = (0..n)
        .map(|_| {
            let t = Instant::now();
            black_box(());
            t.elapsed().as_nanos() as u64
        })
        .collect();

    // Holding: no command, the plate at rest (stopped).
    let mut rig = Rig::new();
    for _ in 0..1000 {
        rig.step(None);
    }
    let mut hold: Vec<u64> = (0..n).map(|_| rig.step(None)).collect();

    // Moving: a velocity command every tick.
    let mut rig = Rig::new();
    for k in 0..1000 {
        rig.step(Some(velocity(k)));
    }
    let mut moving = Vec::with_capacity(n);
    let mut ok = 0usize;
    let mut feasible = 0usize;
    let (mut xmin, mut xmax) = (f64::MAX, f64::MIN);
    for k in 0..n {
        moving.push(rig.step(Some(velocity(1000 + k))));
        let t = &rig.out.telemetry;
        ok += usize::from(t.safety_state() == Ok(SafetyState::Ok));
        feasible += usize::from(t.has(cdpr_rt::msgs::Telemetry::FEASIBLE));
        xmin = xmin.min(t.commanded_position[0]);
        xmax = xmax.max(t.commanded_position[0]);
    }

    let (t, h, m) = (
        Stats::of(&mut timer),
        Stats::of(&mut hold),
        Stats::of(&mut moving),
    );
    println!("CoreTick::step, per tick, configs/lifting-loops.toml, {n} ticks each");
    header("per tick");
    row("baseline: timer alone (`Instant::now` + `elapsed`)", &t);
    row("`step`, holding (no command, plate at rest)", &h);
    row("`step`, moving (velocity command every tick)", &m);
    println!(
        "moving: state Ok in {ok}/{n} ticks, feasible in {feasible}/{n}, x swept {:.3}..{:.3} m; mean {:.2} µs",
        xmin,
        xmax,
        m.mean / 1e3
    );
    println!(
        "targets: median <= 20 µs: {}; p99 <= 50 µs: {}",
        if m.median <= 20_000 { "met" } else { "MISSED" },
        if m.p99 <= 50_000 { "met" } else { "MISSED" }
    );
}
