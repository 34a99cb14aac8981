//! The UI's Zenoh side (`cdpr tui --remote`, and the console of `cdpr up`): a [`DataSource`] over the bridge's `state`/`events` keys and
//! liveliness, and a [`CommandSink`] that puts the console's commands and holds control.
//!
//! Nothing here blocks the UI thread: puts are non-blocking, and everything that waits on
//! a reply (acquire, release, the status poll that says who holds control) runs on a
//! helper thread and reports back through a channel the source drains.

use crate::action::Outgoing;
use crate::source::{CommandSink, DataSource, SourceError, Update};
use crate::state::ControlInfo;
use cdpr_msgs::{Event, Telemetry, Truth};
use cdpr_zenoh::client::Stream;
use cdpr_zenoh::{Client, ControlGuard};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use zenoh::Wait;

/// Lease the console asks for.
const LEASE_S: f64 = 2.0;

/// Control reports for the UI, from the status poll and from acquire/release.
pub struct ControlFeed {
    rx: Receiver<Update>,
    stop: Arc<AtomicBool>,
}

impl ControlFeed {
    /// Polls `status` every 500 ms on a helper thread.
    fn start(client: Arc<Client>, tx: Sender<Update>, rx: Receiver<Update>, me: Option<String>) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        std::thread::spawn(move || {
            while !s.load(Ordering::Relaxed) {
                let update = match client.status() {
                    Ok(st) => Update::Control(ControlInfo {
                        holder: st.holder,
                        me: me.clone(),
                    }),
                    Err(_) => Update::Connection(false),
                };
                if tx.send(update).is_err() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(500));
            }
        });
        Self { rx, stop }
    }

    pub fn drain(&self, out: &mut Vec<Update>) {
        while let Ok(u) = self.rx.try_recv() {
            out.push(u);
        }
    }
}

impl Drop for ControlFeed {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// Telemetry and events over Zenoh (what `cdpr tui --remote` reads).
pub struct ZenohSource {
    client: Arc<Client>,
    state: Stream<cdpr_json::TelemetryJson>,
    /// A simulated robot's ground truth (nothing arrives from a real drive).
    truth: Stream<cdpr_json::TruthJson>,
    events: Stream<cdpr_json::EventJson>,
    feed: ControlFeed,
    alive: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
}

/// The sink of the console: commands to the bridge, control through its arbitration.
pub struct ZenohSink {
    client: Arc<Client>,
    guard: Arc<Mutex<Option<ControlGuard>>>,
    tx: Sender<Update>,
}

/// A control feed (and its sender, for the sink) for a UI whose data comes from elsewhere.
pub struct Link {
    pub source: Option<ZenohSource>,
    pub sink: ZenohSink,
    /// Control reports, when `source` is `None` (the data comes from iceoryx2).
    pub feed: Option<ControlFeed>,
}

impl Link {
    /// Source and sink over one client. `with_data`: also read telemetry/events over Zenoh.
    pub fn new(client: Client, with_data: bool) -> Result<Self, cdpr_zenoh::ClientError> {
        let client = Arc::new(client);
        let (tx, rx) = channel();
        let me = (!client.operator().is_empty()).then(|| client.operator().to_string());
        let feed = ControlFeed::start(client.clone(), tx.clone(), rx, me);
        let sink = ZenohSink {
            client: client.clone(),
            guard: Arc::new(Mutex::new(None)),
            tx,
        };
        if !with_data {
            return Ok(Self {
                source: None,
                sink,
                feed: Some(feed),
            });
        }
        let alive_key = client.keys().alive();
        let alive = client
            .session()
            .liveliness()
            .declare_subscriber(&alive_key)
            .history(true)
            .wait()
            .map_err(|e| cdpr_zenoh::ClientError::Zenoh {
                key: alive_key,
                message: e.to_string(),
            })?;
        let source = ZenohSource {
            state: client.state()?,
            truth: client.truth()?,
            events: client.events()?,
            client,
            feed,
            alive,
        };
        Ok(Self {
            source: Some(source),
            sink,
            feed: None,
        })
    }
}

impl DataSource for ZenohSource {
    fn poll(&mut self, out: &mut Vec<Update>) -> Result<(), SourceError> {
        while let Ok(Some(s)) = self.alive.try_recv() {
            out.push(Update::Connection(s.kind() == zenoh::sample::SampleKind::Put));
        }
        // Only the newest telemetry matters to a display.
        if let Some(t) = self.state.drain().pop() {
            match Telemetry::try_from(&t) {
                Ok(t) => out.push(Update::Telemetry(t)),
                Err(e) => tracing::warn!(error = %e, "undecodable telemetry skipped"),
            }
        }
        // The truth before the telemetry, as from the local source.
        if let Some(t) = self.truth.drain().pop() {
            match Truth::try_from(&t) {
                Ok(t) => out.push(Update::Truth(t)),
                Err(e) => tracing::warn!(error = %e, "undecodable truth skipped"),
            }
        }
        for e in self.events.drain() {
            out.extend(update_of_event(&e));
        }
        self.feed.drain(out);
        Ok(())
    }

    fn describe(&self) -> String {
        format!("zenoh cdpr/{}", self.client.keys().robot())
    }
}

/// An event from the bridge's `events` key as an update: the bridge's own announcements
/// (the only ones with a sentence) apart from the core's events it forwards, since each
/// sender numbers and stamps its events itself. `None` (logged) when undecodable.
pub fn update_of_event(e: &cdpr_json::EventJson) -> Option<Update> {
    match Event::try_from(e) {
        Ok(event) => Some(match &e.message {
            Some(m) => Update::Announced {
                event,
                message: m.clone(),
            },
            None => Update::Event(event),
        }),
        Err(err) => {
            tracing::warn!(error = %err, "undecodable event skipped");
            None
        }
    }
}

fn zerr(e: cdpr_zenoh::ClientError) -> SourceError {
    SourceError::Other(e.to_string())
}

impl CommandSink for ZenohSink {
    fn send(&mut self, o: &Outgoing) -> Result<(), SourceError> {
        let c = &self.client;
        match o {
            Outgoing::Velocity { linear, sphere } => c.velocity(*linear, *sphere).map_err(zerr),
            Outgoing::Hold => c.hold().map_err(zerr),
            Outgoing::Estop => c.estop().map_err(zerr),
            Outgoing::Reset => c.reset().map_err(zerr),
            Outgoing::Acquire => {
                let (c, g, tx) = (c.clone(), self.guard.clone(), self.tx.clone());
                std::thread::spawn(move || {
                    let me = Some(c.operator().to_string());
                    match c.keep_control(LEASE_S) {
                        Ok(guard) => {
                            *g.lock().unwrap_or_else(|p| p.into_inner()) = Some(guard);
                            let _ = tx.send(Update::Control(ControlInfo {
                                holder: me.clone(),
                                me,
                            }));
                        }
                        Err(e) => {
                            tracing::warn!(error = %e, "acquiring control failed");
                            let _ = tx.send(Update::ControlRefused(e.to_string()));
                        }
                    }
                });
                Ok(())
            }
            Outgoing::Release => {
                let (c, g, tx) = (c.clone(), self.guard.clone(), self.tx.clone());
                std::thread::spawn(move || {
                    // Dropping the guard releases control.
                    drop(g.lock().unwrap_or_else(|p| p.into_inner()).take());
                    let _ = tx.send(Update::Control(ControlInfo {
                        holder: None,
                        me: Some(c.operator().to_string()),
                    }));
                });
                Ok(())
            }
            Outgoing::Player(_) => Err(SourceError::Other("this UI is not playing a recording".into())),
        }
    }
}

impl Drop for ZenohSink {
    fn drop(&mut self) {
        // Release control (blocking, bounded by the query timeout) before the session goes.
        drop(self.guard.lock().unwrap_or_else(|p| p.into_inner()).take());
    }
}
