//! Everything the bridge sends out, once, to every front-end: decimated telemetry (with the
//! drive's ground truth when there is new truth) and every event.
//!
//! A front-end that publishes (the Zenoh JSON API; a Foxglove server, a ROS 2 node) is a
//! [`Sink`] registered when the bridge starts. The decimation and the event numbering are
//! done here, before the fan-out, so every front-end sees the same samples and the same
//! event sequence numbers, and none of them knows about iceoryx2.
//!
//! Sinks are called on the thread that produced the item (the bridge loop for telemetry
//! and core events, a front-end's callback for a rejection or a control change) and must
//! not block: a sink that cannot keep up drops, like Zenoh's `CongestionControl::Drop`, so a
//! slow remote subscriber can only lose telemetry, never delay a command.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use cdpr_json::BridgeCounters;
use cdpr_msgs::{DriveFeedback, Event, Telemetry, Truth};

/// One event as the front-ends receive it: the core's message, plus the bridge's field and
/// sentence when the bridge judged something (the core's own events carry neither).
#[derive(Debug, Clone, PartialEq)]
pub struct Announcement {
    pub event: Event,
    /// Who numbered the event: the core and the bridge count separately.
    pub origin: Origin,
    /// Overrides the event's own `field` when set.
    pub field: Option<String>,
    pub message: Option<String>,
}

/// Who numbered an event (each counts its own, from 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    Core,
    Bridge,
}

impl Origin {
    pub fn as_str(self) -> &'static str {
        match self {
            Origin::Core => "core",
            Origin::Bridge => "bridge",
        }
    }
}

/// A front-end's outbound half. Both calls must return quickly and never block (see the
/// module documentation).
pub trait Sink: Send + Sync {
    /// A decimated telemetry sample, and the drive's newest ground truth if any arrived
    /// since the previous call (sent once: a stopped simulator's last truth is not repeated).
    fn telemetry(&self, sample: &Telemetry, truth: Option<&Truth>);

    /// The drive's newest feedback, when some arrived since the previous sample went out;
    /// called right after [`Sink::telemetry`], so at most at the telemetry's rate. A 3-D
    /// view takes the sphere's IMU orientation from it; most front-ends ignore it.
    fn feedback(&self, _newest: &DriveFeedback) {}

    /// One event, already numbered and stamped.
    fn event(&self, announcement: &Announcement);
}

/// One sample per period on average, the first fresh one of each period. After a stall
/// (no sample for several periods) the late sample and at most one more go out, then one
/// per period again: what the stall missed is never sent as a burst.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decimator {
    period_ns: u64,
    next_ns: u64,
}

impl Decimator {
    /// One sample per `1 / rate_hz` (the caller checked `rate_hz` is positive and finite).
    pub fn new(rate_hz: f64) -> Self {
        Self {
            period_ns: (1e9 / rate_hz) as u64,
            next_ns: 0,
        }
    }

    /// Whether a fresh sample at `now_ns` goes out; if so, the next one is due a period
    /// later.
    pub fn due(&mut self, now_ns: u64) -> bool {
        if now_ns < self.next_ns {
            return false;
        }
        self.next_ns = self.next_ns.max(now_ns.saturating_sub(self.period_ns)) + self.period_ns;
        true
    }
}

/// The one fan-out: decimation, event numbering, the sinks, and their counters.
pub struct Egress {
    sinks: Vec<Arc<dyn Sink>>,
    /// Only the bridge loop offers telemetry: never contended.
    decimator: Mutex<Decimator>,
    /// The last number given to a bridge event. Held while the event is fanned out, so
    /// that events announced from two threads reach every sink in the order of their
    /// numbers (announcements are rare: rejections and control changes).
    event_sequence: Mutex<u32>,
    state_published: AtomicU64,
    events_published: AtomicU64,
}

impl std::fmt::Debug for Egress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Egress")
            .field("sinks", &self.sinks.len())
            .field("decimator", &self.decimator)
            .finish_non_exhaustive()
    }
}

impl Egress {
    /// A fan-out to `sinks`, telemetry decimated to `state_rate_hz`.
    pub fn new(sinks: Vec<Arc<dyn Sink>>, state_rate_hz: f64) -> Self {
        Self {
            sinks,
            decimator: Mutex::new(Decimator::new(state_rate_hz)),
            event_sequence: Mutex::new(0),
            state_published: AtomicU64::new(0),
            events_published: AtomicU64::new(0),
        }
    }

    /// A fresh telemetry sample at `now_ns`: fanned out if the decimation lets it through,
    /// with `truth` (taken, so it goes out once). Returns whether it went out.
    pub fn offer_telemetry(&self, now_ns: u64, sample: &Telemetry, truth: &mut Option<Truth>) -> bool {
        let due = self
            .decimator
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .due(now_ns);
        if !due {
            return false;
        }
        let truth = truth.take();
        for s in &self.sinks {
            s.telemetry(sample, truth.as_ref());
        }
        self.state_published.fetch_add(1, Ordering::Relaxed);
        true
    }

    /// The drive's newest feedback (taken, so it goes out once), after a sample went out.
    pub fn offer_feedback(&self, feedback: &mut Option<DriveFeedback>) {
        if let Some(fb) = feedback.take() {
            for s in &self.sinks {
                s.feedback(&fb);
            }
        }
    }

    /// One of the bridge's own events: numbered (per bridge, from 1) and stamped with
    /// `now_ns`, then fanned out.
    pub fn announce(&self, mut event: Event, field: Option<String>, message: Option<String>, now_ns: u64) {
        let mut last = self.event_sequence.lock().unwrap_or_else(|p| p.into_inner());
        *last = last.wrapping_add(1);
        event.sequence = *last;
        event.timestamp_ns = now_ns;
        self.fan_out(&Announcement {
            event,
            origin: Origin::Bridge,
            field,
            message,
        });
        drop(last);
    }

    /// A core event, as the core stamped it.
    pub fn forward(&self, event: &Event) {
        self.fan_out(&Announcement {
            event: *event,
            origin: Origin::Core,
            field: None,
            message: None,
        });
    }

    fn fan_out(&self, a: &Announcement) {
        for s in &self.sinks {
            s.event(a);
        }
        self.events_published.fetch_add(1, Ordering::Relaxed);
    }

    /// Adds the egress's counts (`state_published`, `events_published`) to `c`.
    pub fn count_into(&self, c: &mut BridgeCounters) {
        c.state_published = self.state_published.load(Ordering::Relaxed);
        c.events_published = self.events_published.load(Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cdpr_msgs::{EventKind, Reason};

    #[derive(Default)]
    struct Recorder {
        telemetry: Mutex<Vec<(u64, bool)>>,
        events: Mutex<Vec<Announcement>>,
    }

    impl Recorder {
        fn sequences(&self) -> Vec<u32> {
            self.events
                .lock()
                .unwrap()
                .iter()
                .map(|a| a.event.sequence)
                .collect()
        }
    }

    impl Sink for Recorder {
        fn telemetry(&self, sample: &Telemetry, truth: Option<&Truth>) {
            self.telemetry
                .lock()
                .unwrap()
                .push((sample.timestamp_ns, truth.is_some()));
        }
        fn event(&self, a: &Announcement) {
            self.events.lock().unwrap().push(a.clone());
        }
    }

    const MS: u64 = 1_000_000;

    #[test]
    fn decimation_keeps_one_sample_per_period_without_bursts() {
        let mut d = Decimator::new(100.0);
        // A 1 kHz source: one in ten goes out.
        let out = (0..100).filter(|k| d.due(k * MS)).count();
        assert_eq!(out, 10);
        // A stall of 55 ms, then 1 kHz again: the late sample and one catch-up, then one
        // per period again, never a burst of what the stall missed.
        let mut d = Decimator::new(100.0);
        assert!(d.due(0));
        let after: Vec<u64> = (55..80).filter(|k| d.due(k * MS)).collect();
        assert_eq!(after, [55, 56, 65, 75]);
    }

    #[test]
    fn every_sink_sees_the_same_samples_and_numbered_events() {
        let (a, b) = (Arc::new(Recorder::default()), Arc::new(Recorder::default()));
        let e = Egress::new(vec![a.clone(), b.clone()], 100.0);
        let mut truth = Some(Truth::default());
        for k in 0..30u64 {
            let t = Telemetry {
                timestamp_ns: k,
                ..Telemetry::default()
            };
            e.offer_telemetry(k * MS, &t, &mut truth);
        }
        assert!(truth.is_none(), "the truth was taken");
        e.announce(
            Event::new(EventKind::CoreLost, Reason::CoreLost, 0, 0),
            None,
            Some("x".into()),
            7,
        );
        let mut core = Event::new(EventKind::EstopLatched, Reason::None, 41, 3);
        core.command_sequence = 5;
        e.forward(&core);
        e.announce(Event::new(EventKind::CoreBack, Reason::None, 0, 0), None, None, 9);
        for r in [&a, &b] {
            assert_eq!(
                *r.telemetry.lock().unwrap(),
                [(0, true), (10, false), (20, false)]
            );
            assert_eq!(
                r.sequences(),
                [1, 41, 2],
                "the bridge numbers its own events only"
            );
            assert_eq!(r.events.lock().unwrap()[0].event.timestamp_ns, 7);
        }
        let mut c = BridgeCounters::default();
        e.count_into(&mut c);
        assert_eq!((c.state_published, c.events_published), (3, 3));
    }

    /// Front-end callbacks announce from their own threads: every sink still receives the
    /// bridge's events in the order of their numbers (numbering and fan-out used to be two
    /// steps, so a later number could overtake an earlier one).
    #[test]
    fn events_announced_from_many_threads_arrive_in_number_order() {
        let rec = Arc::new(Recorder::default());
        let e = Arc::new(Egress::new(vec![rec.clone()], 100.0));
        let threads: Vec<_> = (0..4)
            .map(|_| {
                let e = e.clone();
                std::thread::spawn(move || {
                    for _ in 0..2000 {
                        e.announce(Event::new(EventKind::CoreBack, Reason::None, 0, 0), None, None, 1);
                    }
                })
            })
            .collect();
        for t in threads {
            t.join().unwrap();
        }
        assert_eq!(rec.sequences(), (1..=8000).collect::<Vec<u32>>());
    }
}
