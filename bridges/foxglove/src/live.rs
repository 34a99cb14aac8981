//! The live view: a Foxglove WebSocket server (the SDK's) fed by the bridge's egress.
//!
//! [`LiveView`] is a [`Sink`]: the bridge loop hands it each decimated telemetry sample,
//! the drive's newest feedback (for the sphere's IMU orientation) and every numbered event.
//! It only puts them on a bounded queue (`try_send`: a full queue drops, counted), so the
//! bridge never waits for a viewer; a worker thread builds the messages
//! ([`crate::scene`], [`crate::log`]) and logs them on the server's channels, and the SDK
//! sends them to each connected viewer (dropping for one that cannot keep up).
//!
//! Channels, under `/cdpr/<robot>/` (the same topics, schemas and encodings a recording
//! has, see [`crate::topics`]):
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `tf` | `foxglove.FrameTransform` | `world → plate`, `plate → sphere` per sample |
//! | `scene` | `foxglove.SceneUpdate` | cables per sample; frame, workspace, plate, wrist, sphere every second |
//! | `log` | `foxglove.Log` | every event |
//! | `telemetry` | `Telemetry` (JSON Schema) | the sample itself: plot tensions, `theta_e`, sphere rates desired vs measured |
//! | `truth` | `Truth` (JSON Schema) | a simulator's ground truth, when there is one |
//!
//! Times: the viewer's clock is the wall clock (Unix ns) when the worker logs a message,
//! so Foxglove's timeline reads as real time; the core's own monotonic stamp stays in the
//! telemetry's `timestamp_ns`.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use cdpr_model::Robot;
use cdpr_msgs::{DriveFeedback, Telemetry, Truth};
use cdpr_zenoh::egress::{Announcement, Sink};
use foxglove::schemas::{FrameTransform, Log, SceneUpdate};
use foxglove::{Channel, Context, PartialMetadata, RawChannel, WebSocketServer, WebSocketServerHandle};

use crate::scene::SceneBuilder;
use crate::topics::{self, Topics};

/// The default address: loopback only (see docs/security.md before exposing it).
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// How often the fixed part of the scene is sent again, for viewers that connect late.
const FIXED_EVERY: Duration = Duration::from_secs(1);

/// Items waiting for the worker: enough for a second of 100 Hz telemetry and its events.
const QUEUE: usize = 256;

/// Why the live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error("Foxglove address {given:?} is not ADDR:PORT with a numeric IP address (e.g. {DEFAULT_ADDR})")]
    Address { given: String },
    #[error("cannot serve Foxglove on {addr}: {reason}")]
    Start { addr: SocketAddr, reason: String },
    #[error("cannot declare the Foxglove channel {topic}: {reason}")]
    Channel { topic: String, reason: String },
    #[error("cannot start the Foxglove worker thread: {0}")]
    Thread(#[from] std::io::Error),
}

/// Parses `ADDR:PORT` (an IP literal: a host name would resolve to who knows what).
pub fn parse_addr(s: &str) -> Result<SocketAddr, LiveError> {
    s.trim()
        .parse()
        .map_err(|_| LiveError::Address { given: s.to_string() })
}

enum Item {
    Telemetry(Box<Telemetry>, Option<Box<Truth>>),
    Imu([f64; 4]),
    Event(Box<Announcement>),
}

/// The running server and its queue (see the module documentation).
pub struct LiveView {
    queue: Option<SyncSender<Item>>,
    dropped: Arc<AtomicU64>,
    addr: SocketAddr,
    server: Option<WebSocketServerHandle>,
    worker: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for LiveView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveView")
            .field("addr", &self.addr)
            .field("dropped", &self.dropped())
            .finish_non_exhaustive()
    }
}

impl LiveView {
    /// Serves `robot` (named `name`, as in `cdpr/<name>/...`) on `addr` (port 0: any free
    /// port, see [`LiveView::addr`]).
    pub fn start(robot: &Robot, name: &str, addr: SocketAddr) -> Result<Self, LiveError> {
        let ctx = Context::new();
        let channels = Channels::declare(&ctx, &Topics::new(name))?;
        let server = WebSocketServer::new()
            .name(format!("cdpr {name}"))
            .context(&ctx)
            .bind(addr.ip().to_string(), addr.port())
            .start_blocking()
            .map_err(|e| LiveError::Start {
                addr,
                reason: e.to_string(),
            })?;
        let bound = SocketAddr::new(addr.ip(), server.port());
        if !addr.ip().is_loopback() {
            tracing::warn!(
                %bound,
                "the Foxglove view is served beyond this machine, unauthenticated and unencrypted: \
                 anyone who reaches it sees the robot (docs/security.md)"
            );
        }
        let (tx, rx) = sync_channel(QUEUE);
        let builder = SceneBuilder::new(robot);
        let worker = std::thread::Builder::new()
            .name("cdpr-foxglove".into())
            .spawn(move || work(&rx, &channels, &builder))?;
        tracing::info!(%bound, url = %server.app_url(), "Foxglove live view");
        Ok(Self {
            queue: Some(tx),
            dropped: Arc::new(AtomicU64::new(0)),
            addr: bound,
            server: Some(server),
            worker: Some(worker),
        })
    }

    /// The address served (with the port the system chose, if 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Items dropped because the worker was behind (never because of a slow viewer: the
    /// SDK drops those per viewer).
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    fn offer(&self, item: Item) {
        if let Some(q) = &self.queue {
            if let Err(TrySendError::Full(_)) = q.try_send(item) {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

impl Sink for LiveView {
    fn telemetry(&self, sample: &Telemetry, truth: Option<&Truth>) {
        self.offer(Item::Telemetry(Box::new(*sample), truth.map(|t| Box::new(*t))));
    }

    fn feedback(&self, newest: &DriveFeedback) {
        if let Some(q) = newest.imu_orientation() {
            self.offer(Item::Imu(*q));
        }
    }

    fn event(&self, announcement: &Announcement) {
        self.offer(Item::Event(Box::new(announcement.clone())));
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        // Closing the queue ends the worker; then the server stops.
        self.queue = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
        if let Some(s) = self.server.take() {
            // Closes the listener and the viewers' connections; nothing waits for them.
            s.stop().detach_all();
        }
    }
}

/// The server's channels, and their context: dropping the context closes them.
struct Channels {
    _ctx: Arc<Context>,
    tf: Channel<FrameTransform>,
    scene: Channel<SceneUpdate>,
    log: Channel<Log>,
    telemetry: Arc<RawChannel>,
    truth: Arc<RawChannel>,
}

impl Channels {
    fn declare(ctx: &Arc<Context>, t: &Topics) -> Result<Self, LiveError> {
        let json = |topic: &str, schema: foxglove::Schema| {
            ctx.channel_builder(topic)
                .message_encoding(topics::JSON)
                .schema(schema)
                .build_raw()
                .map_err(|e| LiveError::Channel {
                    topic: topic.to_string(),
                    reason: e.to_string(),
                })
        };
        Ok(Self {
            _ctx: ctx.clone(),
            tf: ctx.channel_builder(&t.tf).build(),
            scene: ctx.channel_builder(&t.scene).build(),
            log: ctx.channel_builder(&t.log).build(),
            telemetry: json(&t.telemetry, topics::json_schema("Telemetry"))?,
            truth: json(&t.truth, topics::json_schema("Truth"))?,
        })
    }
}

fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

fn work(rx: &Receiver<Item>, ch: &Channels, scene: &SceneBuilder) {
    let mut imu: Option<[f64; 4]> = None;
    let mut fixed_at: Option<Instant> = None;
    // The scene is fixed before any telemetry arrives: a viewer sees the robot's frame at once.
    let send_fixed = |ns: u64, fixed_at: &mut Option<Instant>| {
        if fixed_at.is_none_or(|t| t.elapsed() >= FIXED_EVERY) {
            ch.scene.log_with_time(&scene.fixed(ns), ns);
            *fixed_at = Some(Instant::now());
        }
    };
    send_fixed(unix_ns(), &mut fixed_at);
    loop {
        let item = match rx.recv_timeout(FIXED_EVERY) {
            Ok(item) => item,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                send_fixed(unix_ns(), &mut fixed_at);
                continue;
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return,
        };
        let ns = unix_ns();
        match item {
            Item::Imu(q) => imu = Some(q),
            Item::Telemetry(t, truth) => {
                // Build only what someone is subscribed to.
                if ch.tf.has_sinks() {
                    for tf in scene.transforms(&t, imu.as_ref(), ns) {
                        ch.tf.log_with_time(&tf, ns);
                    }
                }
                if ch.scene.has_sinks() {
                    ch.scene.log_with_time(&scene.cables(&t, ns), ns);
                }
                send_fixed(ns, &mut fixed_at);
                let at = PartialMetadata { log_time: Some(ns) };
                if ch.telemetry.has_sinks() {
                    ch.telemetry.log_with_meta(&topics::telemetry_json(&t), at);
                }
                if let Some(truth) = truth.filter(|_| ch.truth.has_sinks()) {
                    ch.truth.log_with_meta(&topics::truth_json(&truth), at);
                }
            }
            Item::Event(a) => {
                let log = crate::log::log(&a.event, a.origin, a.field.as_deref(), a.message.as_deref(), ns);
                ch.log.log_with_time(&log, ns);
            }
        }
    }
}
