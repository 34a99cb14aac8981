//! What one telemetry sample costs the ROS 2 node to encode, beside what the JSON API's
//! encoding of the same sample costs (the baseline: the bridge does that for every sample
//! already).
//!
//! - `joint_states + /tf`: the two messages the issue bounds (≤ 5 µs), into a reused
//!   writer;
//! - `every topic of a sample`: `Outbound::on_telemetry` (joint_states, /tf, tensions,
//!   theta_e, sphere rates, and the cables' marker array every sample, the worst case: it
//!   goes out at ≤ 20 Hz);
//! - baseline: `TelemetryJson` + `TensionsJson` encoded with serde_json, what the JSON API
//!   puts per sample.
//!
//! Each figure: per-call time of batches of 100 calls, 2,000 batches; median and p99.
//! `cargo bench -p cdpr-ros2 --bench encode`

use std::hint::black_box;
use std::time::Instant;

use cdpr_json::{encode, TelemetryJson, TensionsJson};
use cdpr_model::geometry::rotation::{quaternion_of, rot_rpy};
use cdpr_model::Robot;
use cdpr_msgs::Telemetry;
use cdpr_ros2::cdr::CdrWriter;
use cdpr_ros2::msgs::{joint_state, tf_message, Stamp, Transform};
use cdpr_ros2::outbound::Outbound;

const BATCH: usize = 100;
const BATCHES: usize = 2_000;

fn measure(label: &str, mut f: impl FnMut(u64)) -> f64 {
    let mut per_call = Vec::with_capacity(BATCHES);
    let mut i = 0u64;
    for _ in 0..BATCHES {
        let t0 = Instant::now();
        for _ in 0..BATCH {
            f(i);
            i += 1;
        }
        per_call.push(t0.elapsed().as_nanos() as f64 / BATCH as f64);
    }
    per_call.sort_by(f64::total_cmp);
    let at = |q: f64| per_call[((per_call.len() - 1) as f64 * q).round() as usize];
    println!("| {label} | {:.2} µs | {:.2} µs |", at(0.5) / 1e3, at(0.99) / 1e3);
    at(0.5)
}

fn main() {
    let robot = Robot::default_robot();
    let t = Telemetry {
        flags: Telemetry::ESTIMATE_VALID | Telemetry::SPHERE_RATE_MEASURED_VALID,
        estimated_position: [2.0, 1.75, 1.95],
        estimated_orientation: quaternion_of(&rot_rpy(0.02, -0.01, 0.1)),
        tensions: [80.0; 8],
        motor_positions_measured: [3.0; 8],
        ..Telemetry::default()
    };
    println!("| per sample | median | p99 |");
    println!("|---|---|---|");
    let names: Vec<String> = cdpr_ros2::outbound::joint_names().to_vec();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut w = CdrWriter::new();
    let two = measure("joint_states + /tf (CDR)", |i| {
        let stamp = Stamp::from_unix_ns(i);
        joint_state(&mut w, stamp, &names, &[1.0; 11], &[0.1; 11], &[80.0; 11]);
        black_box(w.bytes());
        let tf = [
            Transform {
                stamp,
                parent: "world",
                child: "plate",
                translation: t.estimated_position,
                rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
            },
            Transform {
                stamp,
                parent: "plate",
                child: "sphere",
                translation: [0.0, 0.0, -0.15],
                rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
            },
        ];
        tf_message(&mut w, &tf);
        black_box(w.bytes());
    });
    let mut out = Outbound::new(&robot);
    let mut sample = t;
    let all = measure("every topic of a sample, cables included (CDR)", |i| {
        // 50 ms apart: the cables' marker array goes out with every call.
        sample.timestamp_ns = i * 50_000_000;
        out.on_telemetry(&sample, i, &mut |_, b| {
            black_box(b);
        });
    });
    let json = measure("baseline: state + tensions as the JSON API encodes them", |_| {
        black_box(encode(&TelemetryJson::from(&t)));
        black_box(encode(&TensionsJson::from(&t)));
    });
    println!();
    println!(
        "joint_states + /tf: {:.1}× the JSON baseline's time; every topic: {:.1}×",
        two / json,
        all / json
    );
}
