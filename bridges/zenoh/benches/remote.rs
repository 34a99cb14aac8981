//! Remote latency and fan-out of the Zenoh bridge, everything in this process on
//! loopback and an isolated iceoryx2 prefix: the core loop (`cdpr_rt::run::run_core`, 1 kHz)
//! and the simulated drive in threads, the bridge (`run_bridge`) in a thread, and Zenoh
//! peer sessions for the operators.
//!
//! - (a) raw Zenoh: a 240-byte put ping-pong between two peer sessions; one-way = RTT / 2.
//! - (b) remote command → drive setpoint: an operator puts a velocity command, then a hold,
//!   alternately; the time from the put to the first telemetry sample of the tick whose
//!   setpoint reflects it (the core publishes setpoint and telemetry in the same tick, the
//!   telemetry's `mode` tells which command the tick acted on), read over iceoryx2.
//! - (d) flood: 10,000 velocity puts per second for 5 s: what the bridge forwards and
//!   coalesces, and whether the core misses ticks (its overrun counter, telemetry count).
//! - (c) fan-out: 10 remote subscribers to the 100 Hz `state` key for `CDPR_FANOUT_SECS`
//!   (default 60 s): samples received by each against the bridge's count of publications,
//!   and the core's overrun counter and period jitter before and during.
//!
//! `cargo bench -p cdpr-zenoh --bench remote` (env `CDPR_PING_ITERS`, default 5,000;
//! `CDPR_CMD_ITERS`, default 1,000; `CDPR_FANOUT_SECS`; `CDPR_BENCH_PORT`, default 17801, and
//! 17802 for the bridge; `CDPR_BENCH_PREFIX`, the iceoryx2 prefix, default `bench-remote`).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use cdpr_rt::ipc::{node, ClientPorts};
use cdpr_rt::msgs::{CommandMode, SafetyState, ServiceNames, Telemetry};
use cdpr_rt::{SimDrive, TickConfig};
use cdpr_testing::isolated_config;
use cdpr_zenoh::{BridgeOptions, Client, Role, ZenohOptions};
use zenoh::Wait;

fn env(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The first of the two loopback ports (raw ping, then the bridge): `CDPR_BENCH_PORT`,
/// default 17801, so that a run can stay out of another system's ports.
fn port_base() -> usize {
    env("CDPR_BENCH_PORT", 17801)
}

fn stats(label: &str, v: &mut [u64]) -> (u64, u64) {
    v.sort_unstable();
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    let (p50, p99) = (at(0.5), at(0.99));
    println!(
        "| {label} | {} | {:.1} | {:.1} | {:.1} |",
        v.len(),
        p50 as f64 / 1e3,
        p99 as f64 / 1e3,
        v[v.len() - 1] as f64 / 1e3
    );
    (p50, p99)
}

fn peer(listen: Option<&str>, connect: Option<&str>) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    let list = |e: Option<&str>| e.map(|e| format!("[\"{e}\"]")).unwrap_or_else(|| "[]".into());
    c.insert_json5("listen/endpoints", &list(listen)).unwrap();
    c.insert_json5("connect/endpoints", &list(connect)).unwrap();
    zenoh::open(c).wait().unwrap()
}

/// (a) raw Zenoh ping-pong.
fn raw_zenoh(iters: usize) -> Vec<u64> {
    let ep = format!("tcp/127.0.0.1:{}", port_base());
    let a = peer(Some(&ep), None);
    let b = peer(None, Some(&ep));
    let pong_pub = b.declare_publisher("bench/pong").wait().unwrap();
    let _echo = b
        .declare_subscriber("bench/ping")
        .callback(move |s| {
            pong_pub.put(s.payload().clone()).wait().unwrap();
        })
        .wait()
        .unwrap();
    let pongs = a.declare_subscriber("bench/pong").wait().unwrap();
    let ping = a.declare_publisher("bench/ping").wait().unwrap();
    let payload = vec![7u8; 240];
    // Wait for the route.
    loop {
        ping.put(payload.clone()).wait().unwrap();
        if pongs.recv_timeout(Duration::from_millis(100)).unwrap().is_some() {
            break;
        }
    }
    while pongs.try_recv().unwrap().is_some() {}
    let mut v = Vec::with_capacity(iters);
    for i in 0..iters + 200 {
        let t = Instant::now();
        ping.put(payload.clone()).wait().unwrap();
        pongs.recv().unwrap();
        if i >= 200 {
            v.push(t.elapsed().as_nanos() as u64 / 2);
        }
    }
    v
}

fn main() {
    let ping_iters = env("CDPR_PING_ITERS", 5_000);
    let cmd_iters = env("CDPR_CMD_ITERS", 1_000);
    let fanout_secs = env("CDPR_FANOUT_SECS", 60);
    println!("| case | n | median µs | p99 µs | max µs |\n|---|---|---|---|---|");
    let mut raw = raw_zenoh(ping_iters);
    let (raw_p50, _) = stats("(a) raw Zenoh one-way (RTT/2), 240 B, peer on loopback", &mut raw);

    // The system: core + sim + bridge on an isolated prefix.
    let robot = cdpr_model::Robot::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/lifting-loops.toml"
    )))
    .unwrap();
    let prefix = std::env::var("CDPR_BENCH_PREFIX").unwrap_or_else(|_| "bench-remote".into());
    let ice = isolated_config(&prefix).unwrap();
    let names = ServiceNames::new(&robot.name).unwrap();
    let home = cdpr_model::Vector3::new(2.0, 1.75, 1.6);
    {
        let (robot, ice, names) = (robot.clone(), ice.clone(), names.clone());
        std::thread::spawn(move || {
            let mut drive = SimDrive::new(
                &robot,
                &cdpr_model::sim::SimParams::default(),
                home,
                Default::default(),
            )
            .unwrap();
            cdpr_rt::run::run_drive(&mut drive, 1000.0, &names, &ice).unwrap();
        });
    }
    {
        let (robot, ice, names) = (robot.clone(), ice.clone(), names.clone());
        std::thread::spawn(move || {
            let mut cfg = TickConfig::for_robot(&robot, 1000.0);
            cfg.home = home;
            cdpr_rt::run::run_core(&robot, cfg, &names, &ice).unwrap();
        });
    }
    let ep: &'static str = format!("tcp/127.0.0.1:{}", port_base() + 1).leak();
    let stop = Arc::new(AtomicBool::new(false));
    {
        let (robot, ice, names, stop) = (robot.clone(), ice.clone(), names.clone(), stop.clone());
        std::thread::spawn(move || {
            let z = ZenohOptions::listen_on(ep).build(Role::Bridge).unwrap();
            let served = cdpr_zenoh::Served {
                robot: &robot,
                toml: "",
                trajectories: Vec::new(),
            };
            cdpr_zenoh::run_bridge(
                served,
                &names,
                &ice,
                cdpr_zenoh::FrontEnds::zenoh(z),
                BridgeOptions::default(),
                stop,
            )
            .unwrap();
        });
    }
    let node = node("bench", &ice).unwrap();
    let local = ClientPorts::open(&node, &names).unwrap();
    let op = Arc::new(
        Client::connect(
            ZenohOptions::connect_to(ep).build(Role::Client).unwrap(),
            &robot.name,
            Some("bench"),
        )
        .unwrap(),
    );
    let mut t: Option<Telemetry> = None;
    let _control = loop {
        match op.keep_control(30.0) {
            Ok(g) => break g,
            Err(_) => std::thread::sleep(Duration::from_millis(100)),
        }
    };
    // Wait for the pose estimate (the sim is feeding the core).
    while !t.is_some_and(|t| t.has(Telemetry::ESTIMATE_VALID)) {
        local.receive_telemetry(&mut t).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    // A core started beside a running drive latches `restarted`: reset it, as
    // an operator would, before measuring anything.
    let start = Instant::now();
    while t.is_some_and(|t| t.safety_state() == Ok(SafetyState::Restarted)) {
        op.reset().unwrap();
        std::thread::sleep(Duration::from_millis(50));
        local.receive_telemetry(&mut t).unwrap();
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "the restart latch does not clear"
        );
    }

    // (b) command → setpoint.
    let mut lat = Vec::with_capacity(cmd_iters);
    for i in 0..cmd_iters + 20 {
        let velocity = i % 2 == 0;
        let want = if velocity {
            CommandMode::Velocity
        } else {
            CommandMode::Hold
        };
        // Drain, so only ticks after the put are seen.
        local.receive_telemetry(&mut t).unwrap();
        let start = Instant::now();
        if velocity {
            op.velocity([0.01, 0.0, 0.0], [0.0; 3]).unwrap();
        } else {
            op.hold().unwrap();
        }
        loop {
            if local.receive_telemetry(&mut t).unwrap() && t.is_some_and(|t| t.mode() == Ok(want)) {
                break;
            }
            std::hint::spin_loop();
            if start.elapsed() > Duration::from_secs(2) {
                let state = t.map(|t| (t.safety_state(), t.reason()));
                panic!("no telemetry in mode {want:?} 2 s after the put (safety state, reason: {state:?})");
            }
        }
        if i >= 20 {
            lat.push(start.elapsed().as_nanos() as u64);
        }
        std::thread::sleep(Duration::from_micros(1370));
    }
    let (cmd_p50, _) = stats(
        "(b) remote velocity/hold put → setpoint tick (telemetry over iceoryx2)",
        &mut lat,
    );
    println!(
        "\n(b) median {:.1} µs vs raw one-way {:.1} µs + one tick 1000 µs = {:.1} µs: target {}",
        cmd_p50 as f64 / 1e3,
        raw_p50 as f64 / 1e3,
        (raw_p50 + 1_000_000) as f64 / 1e3,
        if cmd_p50 <= raw_p50 + 1_000_000 {
            "met"
        } else {
            "NOT met"
        }
    );
    op.hold().unwrap();

    // (d) a flood: 10,000 velocity commands per second for 5 s.
    let c0 = op.status().unwrap().counters;
    local.receive_telemetry(&mut t).unwrap();
    let (over0, seq0) = t.map(|t| (t.overruns, t.sequence)).unwrap_or((0, 0));
    let start = Instant::now();
    let mut sent = 0u64;
    while start.elapsed() < Duration::from_secs(5) {
        // Paced by the clock: the put itself is cheaper than 100 µs.
        let due = (start.elapsed().as_secs_f64() * 10_000.0) as u64;
        while sent < due {
            op.velocity([0.01, 0.0, 0.0], [0.0; 3]).unwrap();
            sent += 1;
        }
        std::hint::spin_loop();
    }
    let wall = start.elapsed().as_secs_f64();
    op.hold().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let c1 = op.status().unwrap().counters;
    local.receive_telemetry(&mut t).unwrap();
    let (over1, seq1) = t.map(|t| (t.overruns, t.sequence)).unwrap_or((0, 0));
    println!(
        "\n(d) flood: {sent} velocity puts in {wall:.2} s ({:.0}/s); bridge forwarded {}, coalesced {}, \
         rejected {}; core ticks {} (expected ~{:.0}), overruns during the flood {}",
        sent as f64 / wall,
        c1.commands_forwarded - c0.commands_forwarded,
        c1.commands_coalesced - c0.commands_coalesced,
        c1.commands_rejected - c0.commands_rejected,
        seq1.wrapping_sub(seq0),
        (wall + 0.3) * 1000.0,
        over1 - over0
    );

    // Baseline for (c): the core's jitter with no remote subscriber, as long as (c) runs.
    let sample_jitter = |secs: u64, t: &mut Option<Telemetry>| {
        let mut v = Vec::new();
        let end = Instant::now() + Duration::from_secs(secs);
        while Instant::now() < end {
            if local.receive_telemetry(t).unwrap() {
                if let Some(x) = t {
                    v.push(x.jitter_ns);
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        v
    };
    local.receive_telemetry(&mut t).unwrap();
    let o0 = t.map(|t| t.overruns).unwrap_or(0);
    let mut quiet = sample_jitter(fanout_secs as u64, &mut t);
    let o1 = t.map(|t| t.overruns).unwrap_or(0);
    println!(
        "\n(c0) {fanout_secs} s with no remote subscriber: core overruns {}",
        o1 - o0
    );
    if !quiet.is_empty() {
        stats(
            "(c0) core period jitter, no remote subscriber (baseline)",
            &mut quiet,
        );
    }

    // (c) fan-out to 10 remote subscribers.
    let counts: Vec<Arc<AtomicU64>> = (0..10).map(|_| Arc::new(AtomicU64::new(0))).collect();
    let mut sessions = Vec::new();
    for c in &counts {
        let s = peer(None, Some(ep));
        let c = c.clone();
        let sub = s
            .declare_subscriber(format!("cdpr/{}/state", robot.name))
            .callback(move |_| {
                c.fetch_add(1, Ordering::Relaxed);
            })
            .wait()
            .unwrap();
        sessions.push((s, sub));
    }
    std::thread::sleep(Duration::from_secs(1));
    let before = op.status().unwrap().counters.state_published;
    let base: Vec<u64> = counts.iter().map(|c| c.load(Ordering::Relaxed)).collect();
    local.receive_telemetry(&mut t).unwrap();
    let overruns0 = t.map(|t| t.overruns).unwrap_or(0);
    let mut jitter = Vec::new();
    let end = Instant::now() + Duration::from_secs(fanout_secs as u64);
    while Instant::now() < end {
        if local.receive_telemetry(&mut t).unwrap() {
            if let Some(t) = t {
                jitter.push(t.jitter_ns);
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let after = op.status().unwrap().counters.state_published;
    std::thread::sleep(Duration::from_millis(500));
    let published = after - before;
    let got: Vec<u64> = counts
        .iter()
        .zip(&base)
        .map(|(c, b)| c.load(Ordering::Relaxed) - b)
        .collect();
    let overruns = t.map(|t| t.overruns).unwrap_or(0) - overruns0;
    println!("\n(c) {fanout_secs} s, 10 remote subscribers of `state` at 100 Hz:");
    println!("  bridge published {published}; received per subscriber: {got:?}");
    println!("  (a subscriber may count up to ~50 more: publications in the 0.5 s after the last status)");
    println!("  core overruns during the run: {overruns}");
    if !jitter.is_empty() {
        stats(
            "(c) core period jitter (telemetry `jitter_ns`, sampled every 10 ms)",
            &mut jitter,
        );
    }
    stop.store(true, Ordering::Relaxed);
    std::process::exit(0);
}
