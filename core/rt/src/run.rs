//! The two processes' loops: `cdpr core` and `cdpr sim`. They only move payloads between
//! the ports and the pure parts ([`CoreTick`], [`Drive`]) on a clock, and stop cleanly on
//! SIGINT/SIGTERM (iceoryx2's `node.wait` reports them). On such a request the core does not
//! just vanish: it brings the setpoint to rest at the deceleration limit and publishes a
//! disabled setpoint (the drive brakes) before it exits, logging "core stopped".
//!
//! Nodes are named `cdpr-core:<robot>` and `cdpr-drive:<robot>`, so that [`live_nodes`] can
//! tell whether a system of that robot already runs on an iceoryx2 prefix (`cdpr up`
//! refuses to start beside one).

use std::time::{Duration, Instant};

use cdpr_model::Robot;
use cdpr_msgs::{DriveFeedback, DriveSetpoint, OperatorCommand, ServiceNames};
use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeListFailure, NodeState, NodeView};
use iceoryx2::prelude::{ipc, CallbackProgression};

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
    tracing::info!(
        robot = names.robot(),
        period_ns = cfg.period_ns,
        feedback_timeout_ns = cfg.safety.feedback_timeout_ns,
        command_timeout_ns = cfg.safety.command_timeout_ns,
        "core running"
    );
    loop {
        cycle.run(&mut tick, &ports)?;
        ticks += 1;
        if !pace(&node, &mut next, period) {
            break;
        }
    }
    // Asked to stop: come to rest within the limits, then brake. `node.wait` keeps
    // reporting the request, so these ticks are paced by plain sleeps; bounded by the
    // longest stop (`v_max / a_max`) and a second.
    tracing::info!(ticks, "core stopping: bringing the setpoint to rest");
    tick.shutdown();
    let stop_by = Instant::now() + Duration::from_secs_f64(cfg.shape.v_max / cfg.shape.a_max + 1.0);
    let mut next = Instant::now();
    loop {
        cycle.run(&mut tick, &ports)?;
        ticks += 1;
        if tick.braked() || Instant::now() >= stop_by {
            break;
        }
        next += period;
        if let Some(d) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    tracing::info!(ticks, braked = tick.braked(), "core stopped");
    Ok(ticks)
}

/// How long a drive asked to stop keeps following the core, waiting for it to come to rest
/// and brake (a disabled setpoint): the core's longest stop at the default limits is 0.5 s.
pub const DRIVE_STOP_GRACE: Duration = Duration::from_millis(1500);

/// A drive asked to stop while no setpoint arrives for this long stops at once.
pub const DRIVE_STOP_QUIET: Duration = Duration::from_millis(100);

/// Runs a drive at `rate_hz` until SIGINT/SIGTERM. Returns the number of cycles run.
///
/// On the request it keeps cycling until the core brakes it (a disabled setpoint), the
/// setpoints stop for [`DRIVE_STOP_QUIET`], or [`DRIVE_STOP_GRACE`] has passed: when the
/// whole system is stopped at once (`cdpr up` died), the core's stop to rest still has a
/// drive to command and feedback to watch.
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
    // One cycle; whether a fresh setpoint arrived, and whether it was a brake (disabled).
    let mut cycle = |cycles: u64| -> Result<(bool, bool), IpcError> {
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
        Ok((fresh, setpoint.is_some_and(|s| !s.enabled())))
    };
    tracing::info!(robot = names.robot(), "drive running");
    loop {
        cycle(cycles)?;
        cycles += 1;
        if !pace(&node, &mut next, period) {
            break;
        }
    }
    tracing::info!(cycles, "drive stopping: following the core until it brakes");
    let start = Instant::now();
    let mut last_fresh = start;
    let mut next = start;
    let braked = loop {
        let (fresh, brake) = cycle(cycles)?;
        cycles += 1;
        let now = Instant::now();
        if fresh {
            last_fresh = now;
            if brake {
                break true;
            }
        }
        if now - last_fresh >= DRIVE_STOP_QUIET || now - start >= DRIVE_STOP_GRACE {
            break false;
        }
        next += period;
        if let Some(d) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    };
    tracing::info!(cycles, braked_by_core = braked, "drive stopped");
    Ok(cycles)
}

/// Node name prefixes of the core and of a drive (`<prefix>:<robot>`).
pub const CORE_NODE: &str = "cdpr-core";
pub const DRIVE_NODE: &str = "cdpr-drive";

fn node_name(role: &str, names: &ServiceNames) -> String {
    format!("{role}:{}", names.robot())
}

/// A live core or drive node of a robot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LiveNode {
    /// The node's name (`cdpr-core:<robot>` or `cdpr-drive:<robot>`).
    pub name: String,
    /// Its process.
    pub pid: i32,
}

/// Listing the nodes of an iceoryx2 prefix failed.
#[derive(Debug, thiserror::Error)]
#[error("cannot list the iceoryx2 nodes: {0:?}")]
pub struct ListError(pub NodeListFailure);

/// The live core and drive nodes of `names`' robot on `config`'s prefix (dead ones, left by a
/// SIGKILL, do not count). Reads the node registry only: no node is created.
pub fn live_nodes(names: &ServiceNames, config: &Config) -> Result<Vec<LiveNode>, ListError> {
    let wanted = [node_name(CORE_NODE, names), node_name(DRIVE_NODE, names)];
    let mut found = Vec::new();
    Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Alive(view) = &state {
            if let Some(d) = view.details() {
                let name = d.name().to_string();
                if wanted.contains(&name) {
                    found.push(LiveNode {
                        name,
                        pid: d.process_id().value(),
                    });
                }
            }
        }
        CallbackProgression::Continue
    })
    .map_err(ListError)?;
    Ok(found)
}
