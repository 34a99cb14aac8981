//! The two processes' loops: `cdpr core` and `cdpr sim`. They only move payloads between
//! the ports and the pure parts ([`CoreTick`], [`Drive`]) on a clock, and stop cleanly on
//! SIGINT/SIGTERM (iceoryx2's `node.wait` reports them).

use std::time::{Duration, Instant};

use cdpr_model::Robot;
use cdpr_msgs::{DriveFeedback, DriveSetpoint, OperatorCommand, ServiceNames};
use iceoryx2::config::Config;

use crate::drive::Drive;
use crate::ipc::{node, wait, CorePorts, DrivePorts, IpcError, PORT_SETTINGS};
use crate::rt::RtRequest;
use crate::tick::{CoreTick, TickConfig, TickInputs, TickOutputs};

/// Sleeps until `next` (advanced by `period` each call, reset when late); false on a
/// termination request.
fn pace(
    node: &iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    next: &mut Instant,
    period: Duration,
) -> bool {
    *next += period;
    let now = Instant::now();
    if *next < now {
        *next = now;
    }
    wait(node, *next - now)
}

/// The transport half of one core tick: receive the commands and the newest feedback, run
/// [`CoreTick::step`] on the clock since `t0`, publish what it produced, and time it (the
/// compute time goes into the next tick's telemetry). The buffers are made once, here.
/// `cdpr core` and the benchmarks run exactly this.
pub struct CoreCycle {
    commands: [OperatorCommand; PORT_SETTINGS.command_buffer],
    feedback: Option<DriveFeedback>,
    out: TickOutputs,
    t0: Instant,
    last_compute_ns: u64,
}

impl CoreCycle {
    /// A cycle whose clock starts at `t0`.
    pub fn new(t0: Instant) -> Self {
        Self {
            commands: [OperatorCommand::default(); PORT_SETTINGS.command_buffer],
            feedback: None,
            out: TickOutputs::default(),
            t0,
            last_compute_ns: 0,
        }
    }

    /// The cycle's clock now (ns since `t0`).
    pub fn now_ns(&self) -> u64 {
        self.t0.elapsed().as_nanos() as u64
    }

    /// Publishes the brake of a stopping core ([`CoreTick::brake`]).
    pub fn brake(&mut self, tick: &mut CoreTick, ports: &CorePorts) -> Result<(), IpcError> {
        tick.brake(self.now_ns(), &mut self.out);
        ports.publish(&self.out)
    }

    /// One tick; returns its outputs (as published) and its compute time (ns).
    pub fn run(&mut self, tick: &mut CoreTick, ports: &CorePorts) -> Result<(&TickOutputs, u64), IpcError> {
        let start = Instant::now();
        let now_ns = (start - self.t0).as_nanos() as u64;
        let n = ports.receive_commands(&mut self.commands)?;
        ports.receive_feedback(&mut self.feedback)?;
        let inputs = TickInputs {
            commands: &self.commands[..n],
            feedback: self.feedback.as_ref(),
            last_compute_ns: self.last_compute_ns,
        };
        tick.step(now_ns, &inputs, &mut self.out);
        ports.publish(&self.out)?;
        self.last_compute_ns = start.elapsed().as_nanos() as u64;
        Ok((&self.out, self.last_compute_ns))
    }
}

/// Runs the core until SIGINT/SIGTERM. Returns the number of ticks run.
pub fn run_core(
    robot: &Robot,
    cfg: TickConfig,
    names: &ServiceNames,
    config: &Config,
) -> Result<u64, IpcError> {
    run_core_with(CoreTick::new(robot, cfg), names, config, None)
}

/// Runs `tick` (e.g. made with [`CoreTick::with_trajectories`]) until SIGINT/SIGTERM,
/// first applying the real-time request `rt` to this thread if given (refusals are
/// warnings, see [`crate::rt`]). Returns the number of ticks run.
pub fn run_core_with(
    mut tick: CoreTick,
    names: &ServiceNames,
    config: &Config,
    rt: Option<&RtRequest>,
) -> Result<u64, IpcError> {
    let cfg = *tick.config();
    let node = node(&node_name(CORE_NODE, names), config)?;
    let ports = CorePorts::open(&node, names)?;
    if let Some(req) = rt {
        crate::rt::apply(req);
    }
    let period = Duration::from_nanos(cfg.period_ns);
    let t0 = Instant::now();
    let mut next = t0;
    let mut cycle = CoreCycle::new(t0);
    let mut ticks = 0u64;
    tracing::info!(robot = names.robot(), period_ns = cfg.period_ns, "core running");
    loop {
        cycle.run(&mut tick, &ports)?;
        ticks += 1;
        if !pace(&node, &mut next, period) {
            break;
        }
    }
    // A category 1 stop: decelerate at the limits, then brake. iceoryx2 has reported the
    // signal already, so the remaining ticks are paced by sleeping.
    tracing::info!("stop requested: bringing the robot to rest");
    let t_stop = Instant::now();
    tick.begin_shutdown();
    while !tick.at_rest() && t_stop.elapsed().as_secs_f64() < crate::tick::SHUTDOWN_STOP_MAX_S {
        cycle.run(&mut tick, &ports)?;
        ticks += 1;
        std::thread::sleep(period);
    }
    cycle.brake(&mut tick, &ports)?;
    tracing::info!(
        ticks,
        stop_s = t_stop.elapsed().as_secs_f64(),
        "core stopped: robot at rest, brake applied"
    );
    Ok(ticks)
}

/// The iceoryx2 node name of a process role for a robot (`cdpr-core:<robot>`), so that
/// `cdpr up` can tell whether a system of the same robot already runs on a prefix.
pub fn node_name(role: &str, names: &ServiceNames) -> String {
    format!("{role}:{}", names.robot())
}

/// Node role of `cdpr core`.
pub const CORE_NODE: &str = "cdpr-core";
/// Node role of a drive (`cdpr sim`).
pub const DRIVE_NODE: &str = "cdpr-drive";

/// Runs a drive at `rate_hz` until SIGINT/SIGTERM. Returns the number of cycles run.
pub fn run_drive(
    drive: &mut impl Drive,
    rate_hz: f64,
    names: &ServiceNames,
    config: &Config,
) -> Result<u64, IpcError> {
    let node = node(&node_name(DRIVE_NODE, names), config)?;
    let ports = DrivePorts::open(&node, names, drive.truth().is_some())?;
    let mut setpoint: Option<DriveSetpoint> = None;
    let mut feedback = DriveFeedback::default();
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let t0 = Instant::now();
    let mut next = t0;
    let mut last = t0;
    let mut cycles = 0u64;
    tracing::info!(robot = names.robot(), "drive running");
    loop {
        let now = Instant::now();
        let dt = if cycles == 0 {
            period.as_secs_f64()
        } else {
            (now - last).as_secs_f64()
        };
        last = now;
        let fresh = ports.receive_setpoint(&mut setpoint)?;
        drive.step(
            (now - t0).as_nanos() as u64,
            dt,
            if fresh { setpoint.as_ref() } else { None },
            &mut feedback,
        );
        ports.publish_feedback(&feedback)?;
        if let Some(t) = drive.truth() {
            ports.publish_truth(t)?;
        }
        cycles += 1;
        if !pace(&node, &mut next, period) {
            break;
        }
    }
    tracing::info!(cycles, "drive stopped");
    Ok(cycles)
}
