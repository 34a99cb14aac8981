//! `cdpr play --to zenoh`: a recording played onto the keys a robot's bridge publishes
//! (`state`, `tensions`, `events`), so remote tools (`cdpr tui --remote`, `cdpr teleop
//! watch`, Python) see it as if live, plus the player's own queryable
//! `cdpr/<robot>/player/control` ([`PlayerRequest`] → [`PlayerReply`], or an
//! [`ErrorReply`] naming the field at fault) and, for those tools, `config` (the recorded
//! robot.toml) and `status` (`playback: true`, nobody in control), and the `alive`
//! liveliness token a bridge declares.
//!
//! Nothing is ever put on `cmd/*` and no iceoryx2 port is opened: playback cannot reach a
//! drive. Every telemetry sample has `playback: true` (set by [`crate::play`]).
//!
//! The queryable runs on Zenoh's threads; it hands each request to the play loop as a
//! [`Control`] with a reply channel and waits (at most [`REPLY_TIMEOUT`]) for the state
//! after the loop applied it, so the one [`crate::play::PlayClock`] of the loop is the only
//! clock, exactly as with the TUI's keys.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Sender};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use cdpr_json::{
    encode, BridgeCounters, ConfigReply, ErrorReply, EventJson, PlayerOp, PlayerReply, PlayerRequest,
    StatusReply, TelemetryJson, TensionsJson,
};
use cdpr_model::Robot;
use cdpr_msgs::{Event, Telemetry};
use cdpr_zenoh::Keys;
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh::query::{Query, Queryable};
use zenoh::{Session, Wait};

use crate::play::{Control, PlaySink, PlayerCommand, PlayerState};
use crate::RecordError;

/// How long a query waits for the play loop (which polls every ≤ 20 ms).
pub const REPLY_TIMEOUT: Duration = Duration::from_secs(2);

/// The Zenoh side of a player.
pub struct ZenohSink {
    session: Session,
    keys: Keys,
    stop: Arc<AtomicBool>,
    latest: Arc<Mutex<Option<Telemetry>>>,
    _queryables: Vec<Queryable<()>>,
    /// `alive`, as a bridge declares it: remote UIs show the player as connected.
    _alive: zenoh::liveliness::LivelinessToken,
}

fn zerr(key: &str, e: impl std::fmt::Display) -> RecordError {
    RecordError::Other(format!("Zenoh `{key}`: {e}"))
}

fn reply(q: &Query, bytes: Vec<u8>) {
    if let Err(e) = q
        .reply(q.key_expr().clone(), bytes)
        .encoding(Encoding::APPLICATION_JSON)
        .wait()
    {
        tracing::warn!(key = %q.key_expr(), error = %e, "Zenoh reply failed");
    }
}

fn error_reply(q: &Query, error: &str, field: Option<&str>, reason: &str, message: String) {
    let e = ErrorReply {
        error: error.into(),
        field: field.map(str::to_string),
        reason: reason.into(),
        message,
    };
    reply(q, encode(&e));
}

/// The player command of a valid request.
pub fn command_of(op: PlayerOp) -> PlayerCommand {
    match op {
        PlayerOp::Pause => PlayerCommand::Pause,
        PlayerOp::Resume => PlayerCommand::Resume,
        PlayerOp::SeekTo(s) => PlayerCommand::SeekTo(s),
        PlayerOp::Rate(r) => PlayerCommand::SetRate(r),
        PlayerOp::Status => PlayerCommand::Status,
    }
}

/// The reply for `robot` in state `s`.
pub fn reply_of(robot: &str, s: &PlayerState) -> PlayerReply {
    PlayerReply {
        robot: robot.to_string(),
        position_s: s.position_s,
        duration_s: s.duration_s,
        rate: s.rate,
        paused: s.paused,
        looped: s.looped,
        passes: s.passes,
        telemetry_published: s.telemetry,
        events_published: s.events,
    }
}

/// One player-control query: decode, validate, hand to the loop, answer.
fn on_player_query(q: &Query, robot: &str, control: &Mutex<Sender<Control>>) {
    let bytes = q.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default();
    let req = cdpr_json::decode::<PlayerRequest>(&bytes).and_then(|r| r.validate());
    let op = match req {
        Ok(op) => op,
        Err(e) => return reply(q, encode(&ErrorReply::from(&e))),
    };
    let (tx, rx) = mpsc::channel();
    let sent = control.lock().unwrap_or_else(|p| p.into_inner()).send(Control {
        command: command_of(op),
        reply: Some(tx),
    });
    match sent.ok().and_then(|_| rx.recv_timeout(REPLY_TIMEOUT).ok()) {
        Some(s) => reply(q, encode(&reply_of(robot, &s))),
        None => error_reply(
            q,
            "player_gone",
            None,
            "unavailable",
            "the player did not answer (it has finished or is stopping)".into(),
        ),
    }
}

impl ZenohSink {
    /// Opens the session and declares the queryables; `control` receives the player
    /// requests; `stop` (set by a signal handler) ends the play.
    pub fn open(
        config: zenoh::Config,
        robot_name: &str,
        robot: &Robot,
        robot_toml: &str,
        control: Sender<Control>,
        stop: Arc<AtomicBool>,
    ) -> Result<Self, RecordError> {
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| RecordError::Other(format!("cannot open the Zenoh session: {e}")))?;
        let keys = Keys::new(robot_name);
        let latest: Arc<Mutex<Option<Telemetry>>> = Arc::new(Mutex::new(None));
        let mut queryables = Vec::new();

        let (name, control) = (robot_name.to_string(), Mutex::new(control));
        let key = keys.player_control();
        queryables.push(
            session
                .declare_queryable(&key)
                .callback(move |q| on_player_query(&q, &name, &control))
                .wait()
                .map_err(|e| zerr(&key, e))?,
        );

        let config_reply = ConfigReply {
            robot: robot_name.to_string(),
            toml: robot_toml.to_string(),
            t_min: robot.t_min,
            t_max: robot.t_max,
            workspace_min: robot.workspace_min.into(),
            workspace_max: robot.workspace_max.into(),
            exit_points: robot.exit_points.map(|p| p.into()),
            // A recording plays back; it cannot run a trajectory.
            trajectories: Vec::new(),
        };
        let key = keys.config();
        queryables.push(
            session
                .declare_queryable(&key)
                .callback(move |q| reply(&q, encode(&config_reply)))
                .wait()
                .map_err(|e| zerr(&key, e))?,
        );

        let (name, l) = (robot_name.to_string(), latest.clone());
        let key = keys.status();
        queryables.push(
            session
                .declare_queryable(&key)
                .callback(move |q| {
                    let t = *l.lock().unwrap_or_else(|p| p.into_inner());
                    let s = StatusReply {
                        robot: name.clone(),
                        bridge_version: format!("cdpr play {}", env!("CARGO_PKG_VERSION")),
                        // The player is its own "core": its samples are the recording's.
                        core: if t.is_some() {
                            cdpr_json::CoreLink::Live
                        } else {
                            cdpr_json::CoreLink::Waiting
                        },
                        safety_state: t
                            .and_then(|t| t.safety_state().ok())
                            .map(|x| x.as_str().to_string()),
                        reason: t.and_then(|t| t.reason().ok()).map(|x| x.as_str().to_string()),
                        holder: None,
                        lease_remaining_s: None,
                        telemetry_age_s: None,
                        playback: true,
                        counters: BridgeCounters::default(),
                    };
                    reply(&q, encode(&s));
                })
                .wait()
                .map_err(|e| zerr(&key, e))?,
        );
        let key = keys.alive();
        let alive = session
            .liveliness()
            .declare_token(&key)
            .wait()
            .map_err(|e| zerr(&key, e))?;
        Ok(Self {
            session,
            keys,
            stop,
            latest,
            _queryables: queryables,
            _alive: alive,
        })
    }

    fn put(&self, key: &str, bytes: Vec<u8>) -> Result<(), RecordError> {
        self.session
            .put(key, bytes)
            .encoding(Encoding::APPLICATION_JSON)
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(|e| zerr(key, e))
    }

    /// Closes the session (the queryables go with it).
    pub fn close(self) {
        let _ = self.session.close().wait();
    }
}

impl PlaySink for ZenohSink {
    fn publish_telemetry(&mut self, t: &Telemetry) -> Result<(), RecordError> {
        *self.latest.lock().unwrap_or_else(|p| p.into_inner()) = Some(*t);
        self.put(&self.keys.state(), encode(&TelemetryJson::from(t)))?;
        self.put(&self.keys.tensions(), encode(&TensionsJson::from(t)))
    }

    fn publish_event(&mut self, e: &Event) -> Result<(), RecordError> {
        self.put(&self.keys.events(), encode(&EventJson::from(e)))
    }

    fn wait(&mut self, d: Duration) -> bool {
        if !d.is_zero() {
            std::thread::sleep(d);
        }
        !self.stop.load(Ordering::Relaxed)
    }
}

/// What a player query can come back with.
#[derive(Debug, thiserror::Error)]
pub enum PlayerQueryError {
    #[error("Zenoh `{key}`: {message}")]
    Zenoh { key: String, message: String },
    #[error("no reply from `{0}` (is `cdpr play --to zenoh` running, and reachable?)")]
    NoReply(String),
    #[error("`{key}` refused the request: {}", .reply.message)]
    Refused { key: String, reply: ErrorReply },
    #[error("`{key}` replied with something unreadable: {source}")]
    Decode {
        key: String,
        source: cdpr_json::DecodeError,
    },
}

/// Sends `req` to the player of `robot` on `session` and decodes its reply.
pub fn player_query(
    session: &Session,
    robot: &str,
    req: &PlayerRequest,
    timeout: Duration,
) -> Result<PlayerReply, PlayerQueryError> {
    player_query_raw(session, robot, encode(req), timeout)
}

/// [`player_query`] with any payload (tests send malformed ones).
pub fn player_query_raw(
    session: &Session,
    robot: &str,
    payload: Vec<u8>,
    timeout: Duration,
) -> Result<PlayerReply, PlayerQueryError> {
    let key = Keys::new(robot).player_control();
    let replies = session
        .get(&key)
        .payload(payload)
        .encoding(Encoding::APPLICATION_JSON)
        .timeout(timeout)
        .wait()
        .map_err(|e| PlayerQueryError::Zenoh {
            key: key.clone(),
            message: e.to_string(),
        })?;
    let r = replies
        .recv()
        .map_err(|_| PlayerQueryError::NoReply(key.clone()))?;
    let sample = r.into_result().map_err(|e| PlayerQueryError::Zenoh {
        key: key.clone(),
        message: e
            .payload()
            .try_to_string()
            .map(|s| s.into_owned())
            .unwrap_or_default(),
    })?;
    let bytes = sample.payload().to_bytes();
    match cdpr_json::decode::<PlayerReply>(&bytes) {
        Ok(r) => Ok(r),
        Err(source) => match cdpr_json::decode::<ErrorReply>(&bytes) {
            Ok(reply) => Err(PlayerQueryError::Refused { key, reply }),
            Err(_) => Err(PlayerQueryError::Decode { key, source }),
        },
    }
}
