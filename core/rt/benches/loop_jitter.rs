//! Loop jitter of the 1 kHz core loop: the `run_core` loop (receive, `CoreTick::step`,
//! publish, `node.wait` to the next period) on an isolated iceoryx2 prefix, with a
//! `SimDrive` thread at 1 kHz (the `run_drive` loop) and a client thread sending a velocity
//! command every 20 ms that moves the plate back and forth. Every tick's start is recorded:
//! period jitter = |period - 1 ms|.
//!
//! Two runs: `sleep` (exactly `run_core`'s pacing: `node.wait` until the next period) and
//! `spin` (`node.wait` until 300 µs before it, then spin; the sleep's cross-core wake-up
//! of ~80 µs on this VM is then hidden).
//!
//! Either may add `-rt` (`sleep-rt`, `spin-rt`): the core's thread asks for what `cdpr core
//! --rt --cpu 1` asks (SCHED_FIFO 80, mlockall, CPU 1) and the drive's for SCHED_FIFO 70 on
//! CPU 0, as a deployment would run them; refusals are printed and the run goes on.
//!
//! `stall` / `stall-rt` is the baseline beside them: a thread that only reads the clock,
//! so every gap it sees is time nobody on that CPU could have run (see [`stall_baseline`]).
//!
//! `cargo bench -p cdpr-rt --bench loop_jitter` (env `CDPR_JITTER_SECS`, default 60 s per
//! run; `CDPR_JITTER_MODES`, default `sleep,spin`; e.g. `stall-rt,sleep-rt,spin-rt`).

mod common;

use std::hint::spin_loop;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use cdpr_rt::ipc::{node, wait, ClientPorts, Config, CorePorts, DrivePorts};
use cdpr_rt::msgs::{DriveFeedback, DriveSetpoint, OperatorCommand, SafetyState, ServiceNames};
use cdpr_rt::rt::RtRequest;
use cdpr_rt::{CoreCycle, CoreTick, Drive, SimDrive, TickConfig};
use common::{header, row, Stats};

const SPIN_TAIL: Duration = Duration::from_micros(300);

struct Run {
    periods: Vec<u64>,
    jitter: Vec<u64>,
    compute: Vec<u64>,
    late: usize,
    tick_overruns: u32,
    ok_ticks: usize,
}

fn run(config: &Config, secs: f64, spin: bool, rt: bool, robot_name: &str) -> Run {
    let robot = common::robot();
    let cfg = TickConfig::for_robot(&robot, 1000.0);
    let names = ServiceNames::new(robot_name).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let ticks = (secs * 1000.0) as usize;

    // The drive (SimDrive) at 1 kHz.
    let drive = {
        let (config, names, stop) = (config.clone(), names.clone(), stop.clone());
        let mut sim = SimDrive::new(
            &robot,
            &cdpr_model::sim::SimParams::default(),
            cfg.home,
            cfg.controller,
        )
        .unwrap();
        std::thread::spawn(move || {
            if rt {
                let g = cdpr_rt::rt::apply(&RtRequest {
                    priority: 70,
                    cpu: Some(0),
                });
                println!("drive thread real-time request: {g:?}");
            }
            let node = node("bench-drive", &config).unwrap();
            let ports = DrivePorts::open(&node, &names, false).unwrap();
            let mut setpoint: Option<DriveSetpoint> = None;
            let mut fb = DriveFeedback::default();
            let period = Duration::from_millis(1);
            let t0 = Instant::now();
            let (mut next, mut last) = (t0, t0);
            let mut first = true;
            while !stop.load(Ordering::Relaxed) {
                let now = Instant::now();
                let dt = if first { 1e-3 } else { (now - last).as_secs_f64() };
                first = false;
                last = now;
                let fresh = ports.receive_setpoint(&mut setpoint).unwrap();
                let sp = if fresh { setpoint.as_ref() } else { None };
                sim.step((now - t0).as_nanos() as u64, dt, sp, &mut fb);
                ports.publish_feedback(&fb).unwrap();
                next += period;
                let now = Instant::now();
                if next < now {
                    next = now;
                }
                if !wait(&node, next - now) {
                    break;
                }
            }
        })
    };

    // The client: a velocity command every 20 ms.
    let client = {
        let (config, names, stop) = (config.clone(), names.clone(), stop.clone());
        std::thread::spawn(move || {
            let node = node("bench-client", &config).unwrap();
            let ports = ClientPorts::open(&node, &names).unwrap();
            let t0 = Instant::now();
            let mut seq = 0;
            let mut tel = None;
            while !stop.load(Ordering::Relaxed) {
                seq += 1;
                let t = t0.elapsed();
                let v = 0.1 * (core::f64::consts::TAU * t.as_secs_f64() / 4.0).sin();
                let c = OperatorCommand::new("bench", seq, t.as_nanos() as u64)
                    .unwrap()
                    .velocity([v, 0.0, 0.0], [0.0; 3], [0.0; 3]);
                ports.send_command(&c).unwrap();
                ports.receive_telemetry(&mut tel).unwrap();
                while ports.receive_event().unwrap().is_some() {}
                std::thread::sleep(Duration::from_millis(20));
            }
        })
    };

    // The core, on this thread.
    if rt {
        let g = cdpr_rt::rt::apply(&RtRequest {
            priority: 80,
            cpu: Some(1),
        });
        println!("core thread real-time request: {g:?}");
    }
    let node = node("bench-core", config).unwrap();
    let ports = CorePorts::open(&node, &names).unwrap();
    let mut tick = CoreTick::new(&robot, cfg);
    let period = Duration::from_nanos(cfg.period_ns);
    let mut starts: Vec<Instant> = Vec::with_capacity(ticks + 1);
    let mut compute: Vec<u64> = Vec::with_capacity(ticks + 1);
    let mut ok_ticks = 0;
    // Let the drive and client come up.
    std::thread::sleep(Duration::from_millis(200));
    let t0 = Instant::now();
    let mut next = t0;
    let mut cycle = CoreCycle::new(t0);
    let mut tick_overruns = 0;
    for _ in 0..=ticks {
        starts.push(Instant::now());
        let (out, last_compute) = cycle.run(&mut tick, &ports).unwrap();
        compute.push(last_compute);
        tick_overruns = out.telemetry.overruns;
        ok_ticks += usize::from(out.telemetry.safety_state() == Ok(SafetyState::Ok));
        next += period;
        let now = Instant::now();
        if next < now {
            next = now;
        }
        if spin {
            let remaining = next - now;
            if remaining > SPIN_TAIL && !wait(&node, remaining - SPIN_TAIL) {
                break;
            }
            while Instant::now() < next {
                spin_loop();
            }
        } else if !wait(&node, next - now) {
            break;
        }
    }
    stop.store(true, Ordering::Relaxed);
    drive.join().unwrap();
    client.join().unwrap();
    let nominal = cfg.period_ns as i64;
    let periods: Vec<u64> = starts
        .windows(2)
        .map(|w| (w[1] - w[0]).as_nanos() as u64)
        .collect();
    let jitter = periods
        .iter()
        .map(|&p| (p as i64 - nominal).unsigned_abs())
        .collect();
    let late = periods.iter().filter(|&&p| p >= 2 * cfg.period_ns).count();
    Run {
        periods,
        jitter,
        compute,
        late,
        tick_overruns,
        ok_ticks,
    }
}

/// The baseline no loop can beat: one thread (SCHED_FIFO 80 on CPU 1 when `rt`) doing
/// nothing but read the clock for `secs`, counting the gaps between consecutive reads. A
/// gap is time the thread did not run at all (preempted, or the vCPU descheduled by the
/// hypervisor): a tick overlapping a gap of 1 ms overruns whatever the loop does. Also
/// the machine's steal time over the same interval (`/proc/stat`, in USER_HZ ticks).
fn stall_baseline(secs: f64, rt: bool) {
    if rt {
        let g = cdpr_rt::rt::apply(&RtRequest {
            priority: 80,
            cpu: Some(1),
        });
        println!("stall baseline thread real-time request: {g:?}");
    }
    let steal0 = steal_ticks();
    let t0 = Instant::now();
    let end = t0 + Duration::from_secs_f64(secs);
    let mut last = t0;
    let (mut over_50us, mut over_200us, mut over_1ms, mut max) = (0u64, 0u64, 0u64, Duration::ZERO);
    loop {
        let now = Instant::now();
        let gap = now - last;
        last = now;
        if gap > Duration::from_micros(50) {
            over_50us += 1;
            if gap > Duration::from_micros(200) {
                over_200us += 1;
            }
            if gap > Duration::from_millis(1) {
                over_1ms += 1;
            }
            max = max.max(gap);
        }
        if now >= end {
            break;
        }
    }
    let steal = steal_ticks().zip(steal0).map(|(a, b)| a.saturating_sub(b));
    println!(
        "\nmode stall{} (baseline: a thread that only reads the clock, {secs} s): gaps > 50 µs: {over_50us}, > 200 µs: {over_200us}, > 1 ms: {over_1ms}, longest {:.0} µs; steal time {}",
        if rt { "-rt" } else { "" },
        max.as_secs_f64() * 1e6,
        steal.map_or("unknown".to_string(), |t| format!("{t} ticks of 10 ms"))
    );
}

/// Total steal time of all CPUs from `/proc/stat` (USER_HZ ticks), if readable.
fn steal_ticks() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/stat").ok()?;
    let cpu = text.lines().next()?;
    cpu.split_whitespace().nth(8)?.parse().ok()
}

fn main() {
    let secs = common::env_secs("CDPR_JITTER_SECS", 60.0);
    let modes = std::env::var("CDPR_JITTER_MODES").unwrap_or_else(|_| "sleep,spin".into());
    let config = cdpr_testing::isolated_config("bench_jitter").unwrap();
    for mode in modes.split(',') {
        let (base, rt) = match mode.strip_suffix("-rt") {
            Some(b) => (b, true),
            None => (mode, false),
        };
        if base == "stall" {
            stall_baseline(secs, rt);
            continue;
        }
        let spin = match base {
            "sleep" => false,
            "spin" => true,
            other => panic!("unknown mode {other} (expected sleep, spin or stall, each optionally -rt)"),
        };
        let mut r = run(
            &config,
            secs,
            spin,
            rt,
            &format!("benchjitter{}", mode.replace('-', "")),
        );
        let n = r.periods.len();
        let mean = r.periods.iter().sum::<u64>() as f64 / n as f64;
        let (p, j, c) = (
            Stats::of(&mut r.periods),
            Stats::of(&mut r.jitter),
            Stats::of(&mut r.compute),
        );
        println!(
            "\nmode {mode}{}: {secs} s at 1 kHz, {n} periods, mean period {:.2} µs",
            if spin {
                " (300 µs spin-wait tail)"
            } else {
                " (node.wait, as run_core)"
            },
            mean / 1e3
        );
        header("per tick");
        row("period", &p);
        row("period jitter, abs(period − 1 ms)", &j);
        row("compute (receive + step + publish)", &c);
        let over = r.jitter.iter().filter(|&&x| x > 200_000).count();
        println!(
            "jitter > 200 µs: {over} ticks; late ticks (period >= 2 ms): {}; tick overruns (compute > period): {}; state Ok in {}/{} ticks",
            r.late,
            r.tick_overruns,
            r.ok_ticks,
            n + 1
        );
    }
}
