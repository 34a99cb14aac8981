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
    encode, BridgeCounters, ConfigReply, ControlRequest, ErrorReply, EventJson, PoseCheckRequest,
    StatusReply, TelemetryJson, TensionsJson,
};
use cdpr_model::tension::TensionSolver;
use cdpr_model::Robot;
use cdpr_msgs::{Event, EventKind, OperatorCommand, Reason, ServiceNames, Telemetry};
use cdpr_rt::ipc::{ClientPorts, Config as IceoryxConfig, IpcError};
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh::query::Query;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use crate::arbiter::LeaseLimits;
use crate::check::check_pose;
use crate::ingress::{lost_message, Ingress, Rejected};
use crate::keys::Keys;

/// How the bridge runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BridgeOptions {
    /// Rate of `state` and `tensions` publications (the core publishes every tick).
    pub state_rate_hz: f64,
    pub lease: LeaseLimits,
    /// The bridge loop's cycle: how long a command waits at most before it is forwarded.
    pub cycle: Duration,
}

impl Default for BridgeOptions {
    fn default() -> Self {
        Self {
            state_rate_hz: 100.0,
            lease: LeaseLimits::default(),
            cycle: Duration::from_millis(1),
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

    fn publish_event(&self, mut e: Event, field: Option<String>, message: Option<String>) {
        e.sequence = self
            .event_sequence
            .fetch_add(1, Ordering::Relaxed)
            .wrapping_add(1);
        e.timestamp_ns = self.now_ns();
        let mut json = EventJson::from(&e);
        if field.is_some() {
            json.field = field;
        }
        json.message = message;
        put(&self.session, &self.keys.events(), encode(&json));
        self.lock().ingress.counters.events_published += 1;
    }

    /// A core event, as the core stamped it.
    fn forward_event(&self, e: &Event) {
        put(&self.session, &self.keys.events(), encode(&EventJson::from(e)));
        self.lock().ingress.counters.events_published += 1;
    }

    fn publish_rejection(&self, r: &Rejected) {
        tracing::debug!(kind = ?r.kind, field = %r.field, reason = %r.reason, "command rejected");
        let mut e = Event::new(EventKind::CommandRejected, r.reason, 0, 0);
        if let Some(op) = r.operator.as_deref() {
            if let Ok(c) = OperatorCommand::new(op, 0, 0) {
                e.source_id = c.source_id;
            }
        }
        e.command_sequence = r.seq.unwrap_or(0);
        self.publish_event(e, Some(r.field.clone()), Some(r.message.clone()));
    }

    fn publish_lost(&self, l: &crate::arbiter::Lost) {
        let e = Event::new(EventKind::ControlChanged, Reason::OperatorRequest, 0, 0);
        self.publish_event(e, None, Some(lost_message(l)));
    }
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
    let node = cdpr_rt::ipc::node("cdpr-bridge", iceoryx)?;
    let ports = ClientPorts::open(&node, names)?;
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
            let now = c.now_ns();
            let r = c.lock().ingress.on_command(kind, &bytes, now);
            match r {
                Ok(()) => {
                    let _ = c.kick.try_send(());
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
            let req: ControlRequest = match cdpr_json::decode(&query_bytes(&q)) {
                Ok(r) => r,
                Err(e) => return reply_error(&q, &e),
            };
            let now = c.now_ns();
            let (reply, lost) = c.lock().ingress.on_control(&req, now);
            reply_json(&q, encode(&reply));
            if let Some(l) = lost {
                c.publish_lost(&l);
            }
            if reply.granted {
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
                check_pose(&c.robot, &mut solver, c.min_margin, &req)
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
            match sample.kind() {
                SampleKind::Put => tracing::info!(operator = id, "operator present"),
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
    let counters = bridge_loop(&ctx, &node, &ports, &kicked, options, &stop)?;
    tracing::info!(?counters, "bridge stopped");
    Ok(counters)
}

impl Context {
    fn status(&self) -> StatusReply {
        let now = self.now_ns();
        let s = self.lock();
        let t = s.latest.as_ref();
        StatusReply {
            robot: self.keys.robot().to_string(),
            bridge_version: env!("CARGO_PKG_VERSION").to_string(),
            safety_state: t
                .and_then(|t| t.safety_state().ok())
                .map(|x| x.as_str().to_string()),
            reason: t.and_then(|t| t.reason().ok()).map(|x| x.as_str().to_string()),
            holder: s.ingress.arbiter.holder().map(str::to_string),
            lease_remaining_s: s.ingress.arbiter.remaining_s(now),
            telemetry_age_s: s.latest_at.map(|at| at.elapsed().as_secs_f64()),
            playback: t.is_some_and(|t| t.has(Telemetry::PLAYBACK)),
            counters: s.ingress.counters.clone(),
        }
    }
}

fn bridge_loop(
    ctx: &Context,
    node: &cdpr_rt::ipc::IpcNode,
    ports: &ClientPorts,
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
    loop {
        let now = ctx.now_ns();
        let fresh = ports.receive_telemetry(&mut latest)?;
        let mut events = Vec::new();
        while let Some(e) = ports.receive_event()? {
            events.push(e);
        }
        let lost = {
            let mut s = ctx.lock();
            if fresh {
                s.latest = latest;
                s.latest_at = Some(Instant::now());
                s.ingress.counters.telemetry_received += 1;
            }
            let lost = s.ingress.tick(now);
            s.ingress.drain(&mut outgoing);
            lost
        };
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
