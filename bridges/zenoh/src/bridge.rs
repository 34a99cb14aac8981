//! The bridge process: iceoryx2 on one side, Zenoh on the other.
//!
//! One thread owns the iceoryx2 node (its ports are not `Send`) and loops on
//! `node.wait(cycle)`: it forwards queued commands to the core, publishes decimated
//! telemetry and every event to Zenoh, and expires the control lease. Zenoh's own threads
//! run the callbacks (commands, control, status, config, check, operator liveliness); they
//! share [`Shared`] under one mutex. Nothing here is on the core's real-time path: the
//! core never waits for the bridge (iceoryx2 publishers drop the oldest sample for a slow
//! subscriber), and Zenoh publications use `CongestionControl::Drop`, so a slow or dead
//! remote subscriber can only lose telemetry, never slow anything down.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use cdpr_json::{
    encode, BridgeCounters, ConfigReply, ControlAction, ControlReply, ControlRequest, CoreLink, ErrorReply,
    PoseCheckRequest, StatusReply, TelemetryJson, TensionsJson, TruthJson,
};
use cdpr_model::tension::TensionSolver;
use cdpr_model::Robot;
use cdpr_msgs::{CommandLimits, Event, EventKind, OperatorCommand, Reason, ServiceNames, Telemetry};
use cdpr_rt::ipc::{ClientPorts, Config as IceoryxConfig, IpcError};
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh::query::Query;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use crate::arbiter::LeaseLimits;
use crate::check::check_pose;
use crate::ingress::{Accepted, Ingress};
use crate::keys::Keys;
use crate::token::ControlToken;

mod announce;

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

/// Why the bridge could not start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error("bridge options: {0}")]
    Options(String),
    #[error("cannot open the Zenoh session: {0}")]
    Open(String),
    #[error("cannot declare `{key}` on Zenoh: {message}")]
    Declare { key: String, message: String },
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// What the callbacks and the loop share.
#[derive(Debug)]
pub struct Shared {
    pub ingress: Ingress,
    latest: Option<Telemetry>,
    latest_at: Option<Instant>,
}

struct Context {
    keys: Keys,
    shared: Mutex<Shared>,
    /// Wakes the loop as soon as a command is queued, so a command waits for the core's
    /// next tick only, not also for the bridge's next cycle.
    kick: SyncSender<()>,
    session: Session,
    t0: Instant,
    robot: Robot,
    robot_toml: String,
    check: Mutex<TensionSolver>,
    limits: CommandLimits,
    min_margin: f64,
    event_sequence: AtomicU32,
}

impl Context {
    fn now_ns(&self) -> u64 {
        self.t0.elapsed().as_nanos() as u64
    }

    fn lock(&self) -> MutexGuard<'_, Shared> {
        // A panic in another callback must not stop e-stops from being forwarded.
        self.shared.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// The control token in a sample's or query's attachment, if it holds one.
fn attached_token(a: Option<&zenoh::bytes::ZBytes>) -> Option<ControlToken> {
    a.and_then(|b| ControlToken::parse(&b.to_bytes()))
}

fn put(session: &Session, key: &str, bytes: Vec<u8>) {
    if let Err(e) = session
        .put(key, bytes)
        .encoding(Encoding::APPLICATION_JSON)
        .congestion_control(CongestionControl::Drop)
        .wait()
    {
        tracing::warn!(%key, error = %e, "Zenoh put failed");
    }
}

fn reply_json(q: &Query, bytes: Vec<u8>) {
    if let Err(e) = q
        .reply(q.key_expr().clone(), bytes)
        .encoding(Encoding::APPLICATION_JSON)
        .wait()
    {
        tracing::warn!(key = %q.key_expr(), error = %e, "Zenoh reply failed");
    }
}

fn reply_error(q: &Query, err: &cdpr_json::DecodeError) {
    let e = ErrorReply {
        error: "invalid_payload".into(),
        field: (!err.field.is_empty()).then(|| err.field.clone()),
        reason: err.kind.as_str().into(),
        message: err.to_string(),
    };
    reply_json(q, encode(&e));
}

fn query_bytes(q: &Query) -> Vec<u8> {
    q.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default()
}

/// Runs the bridge until `stop` is set or the process is asked to terminate.
#[allow(clippy::too_many_arguments)]
pub fn run_bridge(
    robot: &Robot,
    robot_toml: &str,
    names: &ServiceNames,
    iceoryx: &IceoryxConfig,
    zenoh_config: zenoh::Config,
    options: BridgeOptions,
    stop: Arc<AtomicBool>,
) -> Result<BridgeCounters, BridgeError> {
    let rate = options.state_rate_hz;
    if !(rate.is_finite() && rate > 0.0) {
        return Err(BridgeError::Options(format!(
            "state rate {rate} Hz must be a positive number"
        )));
    }
    let max = options.lease.max_s;
    if !(max > 0.0 && max <= LeaseLimits::MAX_S) {
        return Err(BridgeError::Options(format!(
            "longest lease {max} s must be in (0, {}] s: a frozen operator keeps control that long",
            LeaseLimits::MAX_S
        )));
    }
    if options.core_timeout.is_zero() {
        return Err(BridgeError::Options("the core timeout must not be zero".into()));
    }
    let node = cdpr_rt::ipc::node("cdpr-bridge", iceoryx)?;
    let ports = ClientPorts::open(&node, names)?;
    // The drive's ground truth, when it is a simulator: forwarded for remote displays.
    let truth = cdpr_rt::ipc::TruthPort::open(&node, names)?;
    let session = zenoh::open(zenoh_config)
        .wait()
        .map_err(|e| BridgeError::Open(e.to_string()))?;
    let keys = Keys::new(names.robot());
    let tick = cdpr_rt::TickConfig::for_robot(robot, 1000.0);
    let first_sequence = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as u32)
        .unwrap_or(0);
    // Capacity 1: one pending wake-up is enough, a flood never blocks a callback.
    let (kick, kicked) = sync_channel::<()>(1);
    let ctx = Arc::new(Context {
        keys: keys.clone(),
        shared: Mutex::new(Shared {
            ingress: Ingress::new(tick.command_limits, options.lease, first_sequence),
            latest: None,
            latest_at: None,
        }),
        session: session.clone(),
        t0: Instant::now(),
        robot: robot.clone(),
        robot_toml: robot_toml.to_string(),
        check: Mutex::new(TensionSolver::new(robot)),
        limits: tick.command_limits,
        min_margin: tick.safety.min_margin,
        event_sequence: AtomicU32::new(0),
        kick,
    });
    let declared = |key: String| {
        move |e: zenoh::Error| BridgeError::Declare {
            key,
            message: e.to_string(),
        }
    };

    let c = ctx.clone();
    let _commands = session
        .declare_subscriber(keys.commands())
        .callback(move |sample| {
            let Some(kind) = c.keys.command_kind(sample.key_expr().as_str()) else {
                return;
            };
            let bytes = sample.payload().to_bytes();
            let token = attached_token(sample.attachment());
            let now = c.now_ns();
            let r = c.lock().ingress.on_command(kind, &bytes, token.as_ref(), now);
            match r {
                Ok(accepted) => {
                    let _ = c.kick.try_send(());
                    if let Accepted::EstopDespite(r) = accepted {
                        c.publish_estop_despite(&r);
                    }
                }
                Err(r) => c.publish_rejection(&r),
            }
        })
        .wait()
        .map_err(declared(keys.commands()))?;

    let c = ctx.clone();
    let _control = session
        .declare_queryable(keys.control())
        .callback(move |q| {
            let req = match ControlRequest::decode(&query_bytes(&q)) {
                Ok(r) => r,
                Err(e) => return reply_error(&q, &e),
            };
            let token = attached_token(q.attachment());
            let fresh = match ControlToken::random() {
                Ok(t) => t,
                Err(e) => {
                    tracing::error!(error = %e, "no control token can be drawn: control refused");
                    let refused = ControlReply {
                        granted: false,
                        holder: None,
                        lease_s: None,
                        reason: Some(format!("the bridge cannot draw a control token: {e}")),
                        token: None,
                    };
                    return reply_json(&q, encode(&refused));
                }
            };
            let now = c.now_ns();
            let d = c.lock().ingress.on_control(&req, token.as_ref(), fresh, now);
            let reply = d.reply;
            reply_json(&q, encode(&reply));
            if let Some(l) = d.lost {
                c.publish_lost(&l);
            }
            if d.refused == Some(Reason::NotTheHolderSession) {
                c.publish_control_refusal(&req, &reply, Reason::NotTheHolderSession);
            }
            if reply.granted && req.action != ControlAction::Renew {
                let mut e = Event::new(EventKind::ControlChanged, Reason::OperatorRequest, 0, 0);
                if let Ok(cmd) = OperatorCommand::new(&req.operator, 0, 0) {
                    e.source_id = cmd.source_id;
                }
                let what = format!("`{}`: {:?} granted", req.operator, req.action).to_lowercase();
                c.publish_event(e, None, Some(what));
            }
        })
        .wait()
        .map_err(declared(keys.control()))?;

    let c = ctx.clone();
    let _status = session
        .declare_queryable(keys.status())
        .callback(move |q| {
            let status = c.status();
            reply_json(&q, encode(&status));
        })
        .wait()
        .map_err(declared(keys.status()))?;

    let c = ctx.clone();
    let _config = session
        .declare_queryable(keys.config())
        .callback(move |q| {
            let r = &c.robot;
            let reply = ConfigReply {
                robot: c.keys.robot().to_string(),
                toml: c.robot_toml.clone(),
                t_min: r.t_min,
                t_max: r.t_max,
                workspace_min: r.workspace_min.into(),
                workspace_max: r.workspace_max.into(),
                exit_points: r.exit_points.map(|p| p.into()),
            };
            reply_json(&q, encode(&reply));
        })
        .wait()
        .map_err(declared(keys.config()))?;

    let c = ctx.clone();
    let _check = session
        .declare_queryable(keys.check())
        .callback(move |q| {
            let req: PoseCheckRequest = match cdpr_json::decode(&query_bytes(&q)) {
                Ok(r) => r,
                Err(e) => return reply_error(&q, &e),
            };
            let reply = {
                let mut solver = c.check.lock().unwrap_or_else(|p| p.into_inner());
                check_pose(&c.robot, &mut solver, &c.limits, c.min_margin, &req)
            };
            reply_json(&q, encode(&reply));
        })
        .wait()
        .map_err(declared(keys.check()))?;

    let c = ctx.clone();
    let _operators = session
        .liveliness()
        .declare_subscriber(keys.operators())
        .history(true)
        .callback(move |sample| {
            let key = sample.key_expr().as_str();
            let Some(id) = c.keys.operator_id(key) else { return };
            if OperatorCommand::new(id, 0, 0).is_err() {
                // An id no command could carry: it can never be granted control.
                tracing::warn!(
                    operator = id,
                    "liveliness token with an invalid operator id ignored"
                );
                return;
            }
            match sample.kind() {
                SampleKind::Put => {
                    tracing::info!(operator = id, "operator present");
                    c.lock().ingress.operator_present(id);
                }
                SampleKind::Delete => {
                    tracing::info!(operator = id, "operator gone");
                    let now = c.now_ns();
                    let lost = c.lock().ingress.operator_gone(id, now);
                    if let Some(l) = lost {
                        c.publish_lost(&l);
                    }
                }
            }
        })
        .wait()
        .map_err(declared(keys.operators()))?;

    let _alive = session
        .liveliness()
        .declare_token(keys.alive())
        .wait()
        .map_err(declared(keys.alive()))?;

    tracing::info!(robot = keys.robot(), state_rate_hz = rate, "bridge running");
    let counters = bridge_loop(&ctx, &node, (&ports, &truth), &kicked, options, &stop)?;
    tracing::info!(?counters, "bridge stopped");
    Ok(counters)
}

impl Context {
    fn status(&self) -> StatusReply {
        let now = self.now_ns();
        let s = self.lock();
        let core = s.ingress.core();
        // A lost core's last sample says nothing about the robot now: never report it.
        let t = s.latest.as_ref().filter(|_| core == CoreLink::Live);
        let reason = match core {
            CoreLink::Lost => Some(Reason::CoreLost.as_str().to_string()),
            _ => t.and_then(|t| t.reason().ok()).map(|x| x.as_str().to_string()),
        };
        StatusReply {
            robot: self.keys.robot().to_string(),
            bridge_version: env!("CARGO_PKG_VERSION").to_string(),
            core,
            safety_state: t
                .and_then(|t| t.safety_state().ok())
                .map(|x| x.as_str().to_string()),
            reason,
            holder: s.ingress.arbiter.holder().map(str::to_string),
            lease_remaining_s: s.ingress.arbiter.remaining_s(now),
            telemetry_age_s: s.latest_at.map(|at| at.elapsed().as_secs_f64()),
            playback: s.latest.as_ref().is_some_and(|t| t.has(Telemetry::PLAYBACK)),
            counters: s.ingress.counters.clone(),
        }
    }
}

/// The core timeout in force: `configured`, or three of the core's own tick periods (as its
/// telemetry reports them) when the core runs slower than a third of that, so that a core
/// started with a low `--rate` (tests use 20 Hz) is not declared lost between two ticks. A
/// reported period beyond 1 s is not believed.
fn core_timeout(configured: Duration, latest: Option<&Telemetry>) -> Duration {
    let period_ns = latest.map_or(0, |t| t.period_ns).min(1_000_000_000);
    configured.max(Duration::from_nanos(3 * period_ns))
}

fn bridge_loop(
    ctx: &Context,
    node: &cdpr_rt::ipc::IpcNode,
    (ports, truth): (&ClientPorts, &cdpr_rt::ipc::TruthPort),
    kicked: &Receiver<()>,
    options: BridgeOptions,
    stop: &AtomicBool,
) -> Result<BridgeCounters, BridgeError> {
    let state_period = (1e9 / options.state_rate_hz) as u64;
    let mut next_state = 0u64;
    let mut latest: Option<Telemetry> = None;
    let mut outgoing: Vec<OperatorCommand> = Vec::with_capacity(64);
    let state_key = ctx.keys.state();
    let tensions_key = ctx.keys.tensions();
    let truth_key = ctx.keys.truth();
    let mut newest_truth: Option<cdpr_msgs::Truth> = None;
    loop {
        let now = ctx.now_ns();
        let fresh = ports.receive_telemetry(&mut latest)?;
        while let Some(t) = truth.receive()? {
            newest_truth = Some(t);
        }
        let mut events = Vec::new();
        while let Some(e) = ports.receive_event()? {
            events.push(e);
        }
        let (lost, core_change, must_renew) = {
            let mut s = ctx.lock();
            let mut must_renew = None;
            if fresh {
                s.latest = latest;
                s.latest_at = Some(Instant::now());
                s.ingress.counters.telemetry_received += 1;
                if let Some(t) = latest.as_ref() {
                    if s.ingress.on_telemetry(t.reason().ok(), t.mode().ok()) {
                        must_renew = s.ingress.arbiter.holder().map(str::to_string);
                    }
                }
            }
            let timeout = core_timeout(options.core_timeout, s.latest.as_ref());
            let link = match s.latest_at {
                Some(at) if at.elapsed() <= timeout => CoreLink::Live,
                Some(_) => CoreLink::Lost,
                None => CoreLink::Waiting,
            };
            let core_change = s.ingress.set_core(link).map(|was| (was, link));
            let lost = s.ingress.tick(now);
            s.ingress.drain(&mut outgoing);
            (lost, core_change, must_renew)
        };
        if let Some((was, link)) = core_change {
            ctx.publish_core(was, link, core_timeout(options.core_timeout, latest.as_ref()));
        }
        if let Some(op) = must_renew {
            let msg = format!(
                "`{op}` stopped sending: the command watchdog stopped the robot; renew control before moving again"
            );
            tracing::warn!("{msg}");
            let e = Event::new(EventKind::ControlChanged, Reason::CommandTimeout, 0, 0);
            ctx.publish_event(e, None, Some(msg));
        }
        for c in outgoing.drain(..) {
            ports.send_command(&c)?;
        }
        if let Some(l) = lost {
            ctx.publish_lost(&l);
        }
        for e in &events {
            ctx.forward_event(e);
        }
        if let (true, Some(t)) = (fresh && now >= next_state, latest.as_ref()) {
            put(&ctx.session, &state_key, encode(&TelemetryJson::from(t)));
            put(&ctx.session, &tensions_key, encode(&TensionsJson::from(t)));
            // Sent once: a stopped simulator's last state is not repeated as today's truth.
            if let Some(tr) = newest_truth.take() {
                put(&ctx.session, &truth_key, encode(&TruthJson::from(&tr)));
            }
            ctx.lock().ingress.counters.state_published += 1;
            next_state = next_state.max(now.saturating_sub(state_period)) + state_period;
        }
        // Sleep until the next cycle or the next command, whichever is first; then ask
        // iceoryx2 (without waiting) whether SIGINT/SIGTERM arrived.
        let _ = kicked.recv_timeout(options.cycle);
        if stop.load(Ordering::Relaxed) || !cdpr_rt::ipc::wait(node, Duration::ZERO) {
            break;
        }
    }
    Ok(ctx.lock().ingress.counters.clone())
}
