//! The operator side of the remote API, for `cdpr teleop`, the TUI and tests: one Zenoh
//! session, an optional operator identity (its liveliness token), typed queries and
//! commands. Python operators do the same with `eclipse-zenoh` (`examples/python/`).
//!
//! Control is bound to the session by a token (`docs/security.md`): the client keeps the
//! token a granted acquire returns and attaches it to every command and control query it
//! sends, so callers never see it; releasing or losing control forgets it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use cdpr_json::{
    encode, CommandKind, ConfigReply, ControlAction, ControlReply, ControlRequest, DecodeError, ErrorReply,
    EventJson, PoseCheckReply, PoseCheckRequest, StatusReply, TelemetryJson, TensionsJson, TruthJson,
};
use serde::de::DeserializeOwned;
use serde::Serialize;
use zenoh::bytes::Encoding;
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

use crate::keys::Keys;
use crate::token::ControlToken;

/// How long a query waits for the bridge by default.
pub const QUERY_TIMEOUT: Duration = Duration::from_secs(3);

/// How long [`Client::acquire`] retries a refusal that names no holder.
pub const ACQUIRE_PATIENCE: Duration = Duration::from_secs(2);

/// What can go wrong talking to a robot.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    #[error("cannot open the Zenoh session: {0}")]
    Open(String),
    #[error("Zenoh `{key}`: {message}")]
    Zenoh { key: String, message: String },
    #[error("no reply from `{0}` (is `cdpr bridge` / `cdpr up` running, and reachable?)")]
    NoReply(String),
    #[error("`{key}` replied with an error: {message}")]
    Refused { key: String, message: String },
    #[error("`{key}` replied with something unreadable: {source}")]
    Decode { key: String, source: DecodeError },
    #[error("operator id `{0}`: 1-16 characters of A-Z a-z 0-9 _ -")]
    BadId(String),
}

/// A connection to one robot's bridge.
pub struct Client {
    session: Session,
    keys: Keys,
    operator: Option<String>,
    _token: Option<LivelinessToken>,
    /// The control token of the control this session holds, if any.
    control: Mutex<Option<ControlToken>>,
}

impl Client {
    /// Opens a session and, with `operator`, declares that operator's liveliness token
    /// (the bridge stops the robot if it vanishes while that operator holds control).
    pub fn connect(config: zenoh::Config, robot: &str, operator: Option<&str>) -> Result<Self, ClientError> {
        if let Some(id) = operator {
            if crate::source::SourceId::parse(id).is_err() {
                return Err(ClientError::BadId(id.to_string()));
            }
        }
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| ClientError::Open(e.to_string()))?;
        let keys = Keys::new(robot);
        let token = match operator {
            Some(id) => Some(
                session
                    .liveliness()
                    .declare_token(keys.operator(id))
                    .wait()
                    .map_err(|e| zerr(&keys.operator(id), e))?,
            ),
            None => None,
        };
        Ok(Self {
            session,
            keys,
            operator: operator.map(str::to_string),
            _token: token,
            control: Mutex::new(None),
        })
    }

    pub fn keys(&self) -> &Keys {
        &self.keys
    }

    pub fn session(&self) -> &Session {
        &self.session
    }

    /// The operator id this client speaks for (empty for an observer).
    pub fn operator(&self) -> &str {
        self.operator.as_deref().unwrap_or("")
    }

    /// The control token this client holds (`None` without control). Exposed for tests
    /// and tools that speak the wire protocol themselves.
    pub fn control_token(&self) -> Option<ControlToken> {
        self.control.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// The attachment that proves this session holds control: the token's hex text.
    fn attachment(&self) -> Option<Vec<u8>> {
        self.control_token().map(|t| t.to_hex().into_bytes())
    }

    fn query<Req: Serialize, Resp: DeserializeOwned>(
        &self,
        key: &str,
        req: Option<&Req>,
    ) -> Result<Resp, ClientError> {
        let mut get = self.session.get(key).timeout(QUERY_TIMEOUT);
        if let Some(r) = req {
            get = get.payload(encode(r)).encoding(Encoding::APPLICATION_JSON);
        }
        if let Some(a) = self.attachment().filter(|_| key == self.keys.control()) {
            get = get.attachment(a);
        }
        let replies = get.wait().map_err(|e| zerr(key, e))?;
        let reply = replies
            .recv()
            .map_err(|_| ClientError::NoReply(key.to_string()))?;
        let sample = match reply.into_result() {
            Ok(s) => s,
            Err(e) => {
                return Err(ClientError::Refused {
                    key: key.to_string(),
                    message: e
                        .payload()
                        .try_to_string()
                        .map(|s| s.into_owned())
                        .unwrap_or_default(),
                })
            }
        };
        let bytes = sample.payload().to_bytes();
        match cdpr_json::decode::<Resp>(&bytes) {
            Ok(r) => Ok(r),
            Err(decode_err) => match cdpr_json::decode::<ErrorReply>(&bytes) {
                Ok(e) => Err(ClientError::Refused {
                    key: key.to_string(),
                    message: e.message,
                }),
                Err(_) => Err(ClientError::Decode {
                    key: key.to_string(),
                    source: decode_err,
                }),
            },
        }
    }

    /// Acquire, renew or release control for this client's operator. A granted acquire's
    /// token is kept (and sent with every later command and control query); a granted
    /// release or a refused renew forgets it.
    pub fn control(&self, action: ControlAction, lease_s: Option<f64>) -> Result<ControlReply, ClientError> {
        let req = ControlRequest {
            operator: self.operator().to_string(),
            action,
            lease_s,
        };
        let reply: ControlReply = self.query(&self.keys.control(), Some(&req))?;
        let mut held = self.control.lock().unwrap_or_else(|p| p.into_inner());
        match (action, reply.granted) {
            (ControlAction::Acquire, true) => {
                if let Some(t) = reply
                    .token
                    .as_deref()
                    .and_then(|t| ControlToken::parse(t.as_bytes()))
                {
                    *held = Some(t);
                }
            }
            (ControlAction::Release, true) => *held = None,
            // Refused while still the holder (the core was lost for a moment): keep it.
            (ControlAction::Renew, false) if reply.holder.as_deref() != Some(self.operator()) => *held = None,
            _ => {}
        }
        Ok(reply)
    }

    pub fn status(&self) -> Result<StatusReply, ClientError> {
        self.query::<(), _>(&self.keys.status(), None)
    }

    pub fn config(&self) -> Result<ConfigReply, ClientError> {
        self.query::<(), _>(&self.keys.config(), None)
    }

    pub fn check(&self, req: &PoseCheckRequest) -> Result<PoseCheckReply, ClientError> {
        self.query(&self.keys.check(), Some(req))
    }

    /// Puts `payload` (a command of `kind`, JSON) on its key. Whether it was accepted is
    /// announced on the events key (a put has no reply).
    pub fn put_command<T: Serialize>(&self, kind: CommandKind, payload: &T) -> Result<(), ClientError> {
        self.put_raw(kind, encode(payload))
    }

    /// Puts raw bytes on a command key (tests use it to send garbage), with this
    /// session's control token attached when it holds control.
    pub fn put_raw(&self, kind: CommandKind, bytes: Vec<u8>) -> Result<(), ClientError> {
        let key = self.keys.command(kind);
        let mut put = self.session.put(&key, bytes).encoding(Encoding::APPLICATION_JSON);
        if let Some(a) = self.attachment() {
            put = put.attachment(a);
        }
        put.wait().map_err(|e| zerr(&key, e))
    }

    /// Velocity teleop: plate linear velocity and sphere angular velocity (F0).
    pub fn velocity(&self, linear: [f64; 3], sphere: [f64; 3]) -> Result<(), ClientError> {
        self.put_command(
            CommandKind::Velocity,
            &cdpr_json::VelocityCommand {
                operator: self.operator().to_string(),
                seq: None,
                plate_linear_velocity: linear,
                plate_angular_velocity: [0.0; 3],
                sphere_angular_velocity: sphere,
            },
        )
    }

    pub fn hold(&self) -> Result<(), ClientError> {
        let c = cdpr_json::HoldCommand {
            operator: self.operator().to_string(),
            seq: None,
        };
        self.put_command(CommandKind::Hold, &c)
    }

    pub fn estop(&self) -> Result<(), ClientError> {
        let c = cdpr_json::EstopCommand {
            operator: self.operator().to_string(),
            seq: None,
        };
        self.put_command(CommandKind::Estop, &c)
    }

    pub fn reset(&self) -> Result<(), ClientError> {
        let c = cdpr_json::ResetCommand {
            operator: self.operator().to_string(),
            seq: None,
        };
        self.put_command(CommandKind::Reset, &c)
    }

    fn subscribe(&self, key: String) -> Result<Subscriber<FifoChannelHandler<Sample>>, ClientError> {
        self.session
            .declare_subscriber(&key)
            .wait()
            .map_err(|e| zerr(&key, e))
    }

    /// Decimated telemetry, decoded; undecodable samples are skipped (and logged).
    pub fn state(&self) -> Result<Stream<TelemetryJson>, ClientError> {
        Ok(Stream::new(self.subscribe(self.keys.state())?))
    }

    pub fn tensions(&self) -> Result<Stream<TensionsJson>, ClientError> {
        Ok(Stream::new(self.subscribe(self.keys.tensions())?))
    }

    /// A simulated robot's ground truth, decimated like `state` (none from a real drive).
    pub fn truth(&self) -> Result<Stream<TruthJson>, ClientError> {
        Ok(Stream::new(self.subscribe(self.keys.truth())?))
    }

    pub fn events(&self) -> Result<Stream<EventJson>, ClientError> {
        Ok(Stream::new(self.subscribe(self.keys.events())?))
    }

    /// Acquires control, retrying for up to [`ACQUIRE_PATIENCE`] while the refusal names no
    /// holder: right after [`Self::connect`] the bridge may not have seen this session's
    /// liveliness token yet, or (right after the robot started) any telemetry. A refusal
    /// because someone else holds control is returned at once.
    pub fn acquire(&self, lease_s: f64) -> Result<ControlReply, ClientError> {
        let end = std::time::Instant::now() + ACQUIRE_PATIENCE;
        loop {
            let r = self.control(ControlAction::Acquire, Some(lease_s))?;
            if r.granted || r.holder.is_some() || std::time::Instant::now() >= end {
                return Ok(r);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Keeps control: renews the lease every third of it from a background thread until
    /// the returned guard is dropped (which releases control). Stops renewing, and says
    /// so in the log, once a renewal is refused because this session no longer holds
    /// control; a refusal while it still does (the bridge lost the core for a moment) is
    /// retried at the next period.
    pub fn keep_control(self: &Arc<Self>, lease_s: f64) -> Result<ControlGuard, ClientError> {
        let r = self.acquire(lease_s)?;
        if !r.granted {
            return Err(ClientError::Refused {
                key: self.keys.control(),
                message: r.reason.unwrap_or_else(|| "refused".into()),
            });
        }
        let lease = r.lease_s.unwrap_or(lease_s);
        let stop = Arc::new(AtomicBool::new(false));
        let (c, s) = (self.clone(), stop.clone());
        let thread = std::thread::spawn(move || {
            let period = Duration::from_secs_f64(lease / 3.0);
            while !s.load(Ordering::Relaxed) {
                std::thread::park_timeout(period);
                if s.load(Ordering::Relaxed) {
                    break;
                }
                match c.control(ControlAction::Renew, Some(lease)) {
                    Ok(r) if r.granted => {}
                    Ok(r) if c.control_token().is_some() => {
                        tracing::warn!(reason = ?r.reason, "control renewal refused; still the holder, retrying");
                    }
                    Ok(r) => {
                        tracing::warn!(reason = ?r.reason, "control renewal refused");
                        break;
                    }
                    Err(e) => tracing::warn!(error = %e, "control renewal failed"),
                }
            }
        });
        Ok(ControlGuard {
            client: self.clone(),
            stop,
            thread: Some(thread),
        })
    }
}

/// Holds control while alive (see [`Client::keep_control`]).
pub struct ControlGuard {
    client: Arc<Client>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Drop for ControlGuard {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            t.thread().unpark();
            let _ = t.join();
        }
        if let Err(e) = self.client.control(ControlAction::Release, None) {
            tracing::warn!(error = %e, "releasing control failed");
        }
    }
}

/// A typed subscription.
pub struct Stream<T> {
    sub: Subscriber<FifoChannelHandler<Sample>>,
    _t: std::marker::PhantomData<T>,
}

impl<T: DeserializeOwned> Stream<T> {
    fn new(sub: Subscriber<FifoChannelHandler<Sample>>) -> Self {
        Self {
            sub,
            _t: std::marker::PhantomData,
        }
    }

    fn decode(s: &Sample) -> Option<T> {
        match cdpr_json::decode::<T>(&s.payload().to_bytes()) {
            Ok(v) => Some(v),
            Err(e) => {
                tracing::warn!(key = %s.key_expr(), error = %e, "undecodable sample skipped");
                None
            }
        }
    }

    /// The next message, waiting at most `timeout`.
    pub fn recv_timeout(&self, timeout: Duration) -> Option<T> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            match self.sub.recv_timeout(left) {
                Ok(Some(s)) => {
                    if let Some(v) = Self::decode(&s) {
                        return Some(v);
                    }
                }
                _ => return None,
            }
        }
    }

    /// Every message already received, without waiting.
    pub fn drain(&self) -> Vec<T> {
        let mut v = Vec::new();
        while let Ok(Some(s)) = self.sub.try_recv() {
            v.extend(Self::decode(&s));
        }
        v
    }
}

fn zerr(key: &str, e: zenoh::Error) -> ClientError {
    ClientError::Zenoh {
        key: key.to_string(),
        message: e.to_string(),
    }
}
