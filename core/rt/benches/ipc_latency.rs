//! IPC latency, all on an isolated iceoryx2 prefix (`cdpr_testing::isolated_config`),
//! two threads busy-polling (this VM has 2 vCPUs, so each thread has a core):
//!
//! - (a) raw iceoryx2: `OperatorCommand` (240 B) ping, `DriveSetpoint` (152 B) pong, default
//!   service settings, `send_copy`; and (a') the same pong followed by a `Telemetry` sample, as
//!   `CorePorts::publish` sends;
//! - (b) the same exchange through our ports: `ClientPorts::send_command` →
//!   `CorePorts::receive_commands` → `CorePorts::publish` (setpoint + telemetry) →
//!   `DrivePorts::receive_setpoint`, every service opened with `PORT_SETTINGS`;
//! - (c) command published → setpoint published through a real `CoreTick` loop at 1 kHz
//!   (the `run_core` loop: receive, step, publish, `node.wait` to the next period), a
//!   client sending a velocity command every 1.37 ms (so at every phase of the tick) and
//!   acting as a perfect drive (feedback = last setpoint).
//!
//! `cargo bench -p cdpr-rt --bench ipc_latency` (env `CDPR_RT_ITERS`, default 100,000
//! round trips; `CDPR_LAT_SECS`, default 10 s for (c)).

mod common;

use std::hint::spin_loop;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Barrier};
use std::time::{Duration, Instant};

use cdpr_rt::ipc::{node, wait, ClientPorts, Config, CorePorts, DrivePorts, PORT_SETTINGS};
use cdpr_rt::msgs::{
    DriveFeedback, DriveSetpoint, OperatorCommand, ServiceNames, Telemetry, IDENTITY_QUATERNION,
};
use cdpr_rt::{CoreCycle, CoreTick, TickConfig, TickOutputs};
use cdpr_testing::isolated_config;
use common::{header, row, Stats};
use iceoryx2::prelude::*;

const WARMUP: usize = 2_000;

/// Raw iceoryx2 ping-pong; `with_telemetry`: the echo also sends a telemetry sample.
fn raw(config: &Config, iters: usize, with_telemetry: bool, tag: &str) -> Vec<u64> {
    let ping_name = format!("bench/{tag}/ping");
    let pong_name = format!("bench/{tag}/pong");
    let tel_name = format!("bench/{tag}/telemetry");
    let barrier = Arc::new(Barrier::new(2));
    let echo = {
        let (config, barrier) = (config.clone(), barrier.clone());
        let (ping_name, pong_name, tel_name) = (ping_name.clone(), pong_name.clone(), tel_name.clone());
        std::thread::spawn(move || {
            let node = NodeBuilder::new()
                .config(&config)
                .create::<ipc::Service>()
                .unwrap();
            let ping = node
                .service_builder(&ServiceName::new(&ping_name).unwrap())
                .publish_subscribe::<OperatorCommand>()
                .open_or_create()
                .unwrap();
            let pong = node
                .service_builder(&ServiceName::new(&pong_name).unwrap())
                .publish_subscribe::<DriveSetpoint>()
                .open_or_create()
                .unwrap();
            let tel = node
                .service_builder(&ServiceName::new(&tel_name).unwrap())
                .publish_subscribe::<Telemetry>()
                .open_or_create()
                .unwrap();
            let sub = ping.subscriber_builder().create().unwrap();
            let publ = pong.publisher_builder().create().unwrap();
            let tpub = tel.publisher_builder().create().unwrap();
            barrier.wait();
            barrier.wait();
            let mut sp = DriveSetpoint::default();
            let t = Telemetry::default();
            for _ in 0..iters + WARMUP {
                let c = loop {
                    if let Some(s) = sub.receive().unwrap() {
                        break *s.payload();
                    }
                    spin_loop();
                };
                sp.sequence = c.sequence;
                publ.send_copy(sp).unwrap();
                if with_telemetry {
                    tpub.send_copy(t).unwrap();
                }
            }
        })
    };
    let node = NodeBuilder::new()
        .config(config)
        .create::<ipc::Service>()
        .unwrap();
    let ping = node
        .service_builder(&ServiceName::new(&ping_name).unwrap())
        .publish_subscribe::<OperatorCommand>()
        .open_or_create()
        .unwrap();
    let pong = node
        .service_builder(&ServiceName::new(&pong_name).unwrap())
        .publish_subscribe::<DriveSetpoint>()
        .open_or_create()
        .unwrap();
    let publ = ping.publisher_builder().create().unwrap();
    let sub = pong.subscriber_builder().create().unwrap();
    barrier.wait();
    barrier.wait();
    let mut cmd = OperatorCommand::new("bench", 0, 0).unwrap();
    let mut rt = Vec::with_capacity(iters);
    for i in 0..iters + WARMUP {
        cmd.sequence = i as u32;
        let t = Instant::now();
        publ.send_copy(cmd).unwrap();
        loop {
            if let Some(s) = sub.receive().unwrap() {
                assert_eq!(s.payload().sequence, i as u32);
                break;
            }
            spin_loop();
        }
        if i >= WARMUP {
            rt.push(t.elapsed().as_nanos() as u64);
        }
    }
    echo.join().unwrap();
    rt
}

/// The same exchange through `ClientPorts` / `CorePorts` / `DrivePorts`.
fn ports(config: &Config, iters: usize) -> Vec<u64> {
    let names = ServiceNames::new("benchports").unwrap();
    let barrier = Arc::new(Barrier::new(2));
    let echo = {
        let (config, barrier, names) = (config.clone(), barrier.clone(), names.clone());
        std::thread::spawn(move || {
            let node = node("bench-core", &config).unwrap();
            let core = CorePorts::open(&node, &names).unwrap();
            barrier.wait();
            barrier.wait();
            let mut out = TickOutputs::default();
            out.publish_setpoint = true;
            let mut buf = [OperatorCommand::default(); PORT_SETTINGS.command_buffer];
            let mut done = 0;
            while done < iters + WARMUP {
                let n = core.receive_commands(&mut buf).unwrap();
                if n == 0 {
                    spin_loop();
                    continue;
                }
                out.setpoint.sequence = buf[n - 1].sequence;
                core.publish(&out).unwrap();
                done += n;
            }
        })
    };
    let cnode = node("bench-client", config).unwrap();
    let client = ClientPorts::open(&cnode, &names).unwrap();
    let dnode = node("bench-drive", config).unwrap();
    let drive = DrivePorts::open(&dnode, &names, false).unwrap();
    barrier.wait();
    barrier.wait();
    let mut cmd = OperatorCommand::new("bench", 0, 0).unwrap();
    let mut slot: Option<DriveSetpoint> = None;
    let mut tel: Option<Telemetry> = None;
    let mut rt = Vec::with_capacity(iters);
    for i in 0..iters + WARMUP {
        cmd.sequence = i as u32;
        let t = Instant::now();
        client.send_command(&cmd).unwrap();
        while !drive.receive_setpoint(&mut slot).unwrap() {
            spin_loop();
        }
        let dt = t.elapsed().as_nanos() as u64;
        assert_eq!(slot.unwrap().sequence, i as u32);
        client.receive_telemetry(&mut tel).unwrap();
        if i >= WARMUP {
            rt.push(dt);
        }
    }
    echo.join().unwrap();
    rt
}

/// Command published → setpoint published (received), through the 1 kHz core loop.
fn through_loop(config: &Config, secs: f64) -> (Vec<u64>, Vec<u64>, u64) {
    let robot = common::robot();
    let cfg = TickConfig::for_robot(&robot, 1000.0);
    let tick = CoreTick::new(&robot, cfg);
    let home_q = tick.home_motor_positions();
    let names = ServiceNames::new("benchloop").unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let t0 = Instant::now();
    let core = {
        let (config, names, stop) = (config.clone(), names.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut tick = tick;
            let node = node("bench-core", &config).unwrap();
            let ports = CorePorts::open(&node, &names).unwrap();
            let period = Duration::from_nanos(cfg.period_ns);
            let mut next = Instant::now();
            let mut cycle = CoreCycle::new(t0);
            let mut overruns = 0;
            while !stop.load(Ordering::Relaxed) {
                overruns = cycle.run(&mut tick, &ports).unwrap().0.telemetry.overruns;
                next += period;
                let now = Instant::now();
                if next < now {
                    next = now;
                }
                if !wait(&node, next - now) {
                    break;
                }
            }
            overruns
        })
    };
    let cnode = node("bench-client", config).unwrap();
    let client = ClientPorts::open(&cnode, &names).unwrap();
    let dnode = node("bench-drive", config).unwrap();
    let drive = DrivePorts::open(&dnode, &names, false).unwrap();
    let mut fb = DriveFeedback {
        valid: DriveFeedback::IMU_GYRO | DriveFeedback::IMU_ORIENTATION,
        imu_orientation: IDENTITY_QUATERNION,
        motor_positions: home_q,
        ..DriveFeedback::default()
    };
    let mut sp: Option<DriveSetpoint> = None;
    let mut tel: Option<Telemetry> = None;
    let interval = Duration::from_micros(1370);
    let start = Instant::now();
    let end = start + Duration::from_secs_f64(secs);
    let mut next_send = start + Duration::from_millis(200);
    let mut seq = 0u32;
    let mut sent_at: Option<(u32, Instant)> = None;
    let mut last_sp_rx = start;
    let (mut to_setpoint, mut to_telemetry) = (Vec::new(), Vec::new());
    let mut k = 0u64;
    while Instant::now() < end {
        let now = Instant::now();
        if drive.receive_setpoint(&mut sp).unwrap() {
            last_sp_rx = Instant::now();
            let s = sp.unwrap();
            if s.enabled() {
                fb.motor_positions = s.motor_positions;
                fb.motor_rates = s.motor_rates;
            }
            fb.setpoint_sequence = s.sequence;
        }
        // A perfect drive at 1 kHz: feedback every period (the core ignores repeats).
        if now >= start + Duration::from_millis(k) {
            k += 1;
            fb.sequence = fb.sequence.wrapping_add(1);
            fb.timestamp_ns = (now - t0).as_nanos() as u64;
            drive.publish_feedback(&fb).unwrap();
        }
        if client.receive_telemetry(&mut tel).unwrap() {
            let rx = Instant::now();
            if let Some((s, t)) = sent_at {
                if tel.unwrap().command_sequence == s {
                    if last_sp_rx > t {
                        to_setpoint.push((last_sp_rx - t).as_nanos() as u64);
                    }
                    to_telemetry.push((rx - t).as_nanos() as u64);
                    sent_at = None;
                }
            }
        }
        if now >= next_send && sent_at.is_none() {
            seq += 1;
            let x = (now - start).as_secs_f64();
            let v = 0.1 * (core::f64::consts::TAU * x / 4.0).sin();
            let c = OperatorCommand::new("bench", seq, (now - t0).as_nanos() as u64)
                .unwrap()
                .velocity([v, 0.0, 0.0], [0.0; 3], [0.0; 3]);
            let t = Instant::now();
            client.send_command(&c).unwrap();
            sent_at = Some((seq, t));
            next_send += interval;
            if next_send < now {
                next_send = now + interval;
            }
        }
        spin_loop();
    }
    stop.store(true, Ordering::Relaxed);
    let overruns = core.join().unwrap();
    println!("(c): {seq} commands sent, {} matched", to_telemetry.len());
    (to_setpoint, to_telemetry, u64::from(overruns))
}

fn main() {
    let iters: usize = std::env::var("CDPR_RT_ITERS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000);
    let secs = common::env_secs("CDPR_LAT_SECS", 10.0);
    let config = isolated_config("bench_ipc").unwrap();
    println!(
        "sizes: OperatorCommand {} B, DriveSetpoint {} B, Telemetry {} B",
        size_of::<OperatorCommand>(),
        size_of::<DriveSetpoint>(),
        size_of::<Telemetry>()
    );
    let mut a = raw(&config, iters, false, "raw");
    let mut a2 = raw(&config, iters, true, "rawtel");
    let mut b = ports(&config, iters);
    let (a, a2, b) = (Stats::of(&mut a), Stats::of(&mut a2), Stats::of(&mut b));
    println!("round trip, two threads busy-polling, {iters} iterations each");
    header("round trip");
    row("(a) raw iceoryx2: command 240 B → setpoint 152 B", &a);
    row("(a') raw, echo also sends telemetry", &a2);
    row("(b) our ports (PORT_SETTINGS): send_command → publish", &b);
    println!(
        "(b)/(a): median {:.2}×, p99 {:.2}×; (b)/(a'): median {:.2}×, p99 {:.2}×",
        b.median as f64 / a.median as f64,
        b.p99 as f64 / a.p99 as f64,
        b.median as f64 / a2.median as f64,
        b.p99 as f64 / a2.p99 as f64
    );
    let (mut c, mut ct, overruns) = through_loop(&config, secs);
    let (c, ct) = (Stats::of(&mut c), Stats::of(&mut ct));
    println!("command → output through the 1 kHz core loop, {secs} s, tick period 1000 µs");
    header("latency");
    row("(c) command published → setpoint received", &c);
    row("(c) command published → telemetry received", &ct);
    println!(
        "p50 within one tick: {}; core overruns {overruns}",
        if c.median <= 1_000_000 { "yes" } else { "NO" }
    );
}
