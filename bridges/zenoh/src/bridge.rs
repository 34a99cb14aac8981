//! The bridge process: iceoryx2 on one side, its front-ends (the Zenoh JSON API) on the
//! other, the [`Hub`] between them. This file only wires them together.
//!
//! One thread owns the iceoryx2 node (its ports are not `Send`) and runs the loop
//! ([`pump`]): it forwards queued commands to the core, hands telemetry and every event to
//! the egress, and expires the control lease. Zenoh's own threads run the front-end's
//! callbacks, which reach the shared state only through the hub. Nothing here is on the
//! core's real-time path: the core never waits for the bridge (iceoryx2 publishers drop the
//! oldest sample for a slow subscriber), and the sinks never block, so a slow or dead
//! remote subscriber can only lose telemetry, never slow anything down.

use std::sync::atomic::AtomicBool;
use std::sync::mpsc::sync_channel;
use std::sync::Arc;
use std::time::Duration;

use cdpr_json::{BridgeCounters, TrajectoryInfo};
use cdpr_model::Robot;
use cdpr_msgs::ServiceNames;
use cdpr_rt::ipc::{ClientPorts, Config as IceoryxConfig, FeedbackPort, IpcError, TruthPort};
use zenoh::Wait;

use crate::arbiter::LeaseLimits;
use crate::egress::{Egress, Sink};
use crate::frontend::zenoh_json::{self, DeclareError, ZenohJson};
use crate::hub::{Hub, RobotInfo};
use crate::ingress::Ingress;
use crate::keys::Keys;

mod pump;

/// How long the bridge waits for telemetry before it declares the core lost (the core
/// publishes every tick, 1 ms): a dead or hung core is announced, reported by `status` and
/// no command but e-stop is forwarded, within this bound plus one bridge cycle.
pub const CORE_TIMEOUT: Duration = Duration::from_millis(100);

/// How the bridge runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BridgeOptions {
    /// Rate of `state` and `tensions` publications (the core publishes every tick).
    pub state_rate_hz: f64,
    pub lease: LeaseLimits,
    /// The bridge loop's cycle: how long a command waits at most before it is forwarded.
    pub cycle: Duration,
    /// No telemetry for this long: the core is lost (see [`CORE_TIMEOUT`], the default).
    pub core_timeout: Duration,
}

impl Default for BridgeOptions {
    fn default() -> Self {
        Self {
            state_rate_hz: 100.0,
            lease: LeaseLimits::default(),
            cycle: Duration::from_millis(1),
            core_timeout: CORE_TIMEOUT,
        }
    }
}

impl BridgeOptions {
    /// Refuses options the bridge cannot run with.
    pub fn check(&self) -> Result<(), BridgeError> {
        let rate = self.state_rate_hz;
        if !(rate.is_finite() && rate > 0.0) {
            return Err(BridgeError::Options(format!(
                "state rate {rate} Hz must be a positive number"
            )));
        }
        let max = self.lease.max_s;
        if !(max > 0.0 && max <= LeaseLimits::MAX_S) {
            return Err(BridgeError::Options(format!(
                "longest lease {max} s must be in (0, {}] s: a frozen operator keeps control that long",
                LeaseLimits::MAX_S
            )));
        }
        if self.core_timeout.is_zero() {
            return Err(BridgeError::Options("the core timeout must not be zero".into()));
        }
        Ok(())
    }
}

/// Why the bridge could not start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error("bridge options: {0}")]
    Options(String),
    #[error("cannot open the Zenoh session: {0}")]
    Open(String),
    #[error(transparent)]
    Declare(#[from] DeclareError),
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// The first sequence number of forwarded commands: the wall clock in ms, so that a
/// restarted bridge does not start again below what the core last accepted.
fn first_sequence() -> u32 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as u32)
        .unwrap_or(0)
}

/// The front-ends the bridge serves: the Zenoh JSON API on `zenoh` (always), any more
/// outbound [`Sink`]s beside it (the Foxglove live view), which receive the same decimated
/// telemetry and numbered events, and front-ends that speak on the bridge's own Zenoh
/// session ([`SessionFrontEnd`]: the ROS 2 node).
pub struct FrontEnds {
    pub zenoh: zenoh::Config,
    pub sinks: Vec<Arc<dyn Sink>>,
    pub on_session: Vec<Box<dyn SessionFrontEnd>>,
}

impl FrontEnds {
    /// The Zenoh JSON API only.
    pub fn zenoh(config: zenoh::Config) -> Self {
        Self {
            zenoh: config,
            sinks: Vec::new(),
            on_session: Vec::new(),
        }
    }
}

/// A front-end on the bridge's own Zenoh session (one process, one session: a ROS 2 node
/// beside the JSON API, no second bridge). Started in two steps because the egress's sinks
/// are fixed before the hub exists: [`SessionFrontEnd::sink`] first, then
/// [`SessionFrontEnd::declare`] with the hub.
pub trait SessionFrontEnd: Send {
    /// Its outbound half, if any, declared on `session`.
    fn sink(&mut self, session: &zenoh::Session) -> Result<Option<Arc<dyn Sink>>, DeclareError>;

    /// Its inbound half, handing everything to `hub`. What it returns lives as long as the
    /// bridge runs; dropping it undeclares the front-end.
    fn declare(
        self: Box<Self>,
        session: &zenoh::Session,
        hub: &Arc<Hub>,
    ) -> Result<Box<dyn std::any::Any + Send>, DeclareError>;
}

/// The robot the bridge serves.
#[derive(Debug, Clone)]
pub struct Served<'a> {
    pub robot: &'a Robot,
    /// The robot config as loaded, handed to remote displays (`config`).
    pub toml: &'a str,
    /// The trajectories the core was given, listed by `config`.
    pub trajectories: Vec<TrajectoryInfo>,
}

/// Runs the bridge until `stop` is set or the process is asked to terminate.
pub fn run_bridge(
    served: Served<'_>,
    names: &ServiceNames,
    iceoryx: &IceoryxConfig,
    front_ends: FrontEnds,
    options: BridgeOptions,
    stop: Arc<AtomicBool>,
) -> Result<BridgeCounters, BridgeError> {
    options.check()?;
    let node = cdpr_rt::ipc::node("cdpr-bridge", iceoryx)?;
    let ports = ClientPorts::open(&node, names)?;
    // The drive's ground truth, when it is a simulator: forwarded for remote displays.
    let truth = TruthPort::open(&node, names)?;
    // The drive's feedback, for the sphere's IMU orientation (a 3-D view shows it).
    let feedback = FeedbackPort::open(&node, names)?;
    let session = zenoh::open(front_ends.zenoh)
        .wait()
        .map_err(|e| BridgeError::Open(e.to_string()))?;
    let keys = Keys::new(names.robot());
    let tick = cdpr_rt::TickConfig::for_robot(served.robot, 1000.0);
    let info = RobotInfo {
        name: keys.robot().to_string(),
        robot: served.robot.clone(),
        toml: served.toml.to_string(),
        limits: tick.command_limits,
        min_margin: tick.safety.min_margin,
        trajectories: served.trajectories,
    };
    let ingress = Ingress::new(tick.command_limits, options.lease, first_sequence());
    let mut sinks: Vec<Arc<dyn Sink>> = vec![Arc::new(ZenohJson::new(session.clone(), &keys))];
    sinks.extend(front_ends.sinks);
    let mut on_session = front_ends.on_session;
    for f in &mut on_session {
        sinks.extend(f.sink(&session)?);
    }
    let egress = Egress::new(sinks, options.state_rate_hz);
    let (kick, kicked) = sync_channel::<()>(1);
    let hub = Arc::new(Hub::new(info, ingress, egress, kick, options.core_timeout));
    let _api = zenoh_json::declare(&session, &keys, &hub)?;
    let _more = on_session
        .into_iter()
        .map(|f| f.declare(&session, &hub))
        .collect::<Result<Vec<_>, _>>()?;

    tracing::info!(
        robot = keys.robot(),
        state_rate_hz = options.state_rate_hz,
        "bridge running"
    );
    let counters = pump::run(
        &hub,
        &node,
        (&ports, &truth, &feedback),
        &kicked,
        options.cycle,
        &stop,
    )?;
    tracing::info!(?counters, "bridge stopped");
    Ok(counters)
}
