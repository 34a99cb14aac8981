//! `cdpr record --remote`: the same MCAP layout as [`crate::record`], fed from what a
//! robot's `cdpr bridge` publishes on Zenoh instead of from iceoryx2.
//!
//! What the bridge publishes is less than what the core exchanges on iceoryx2, and the
//! file says so (metadata [`METADATA_REMOTE`], shown by `cdpr info`) rather than pretend:
//!
//! - **telemetry**: `cdpr/<robot>/state`, the bridge's *decimated* telemetry (its
//!   `--state-rate`, 100 Hz by default). The payload's own sequence numbers are kept; the
//!   gaps the decimation makes are told apart from real losses with the bridge's
//!   `state_published` counter, read from its `status` at the start and the stop
//!   ([`crate::decimation`]): `sequence_drops` are the losses, `decimated` the rest;
//! - **events**: `cdpr/<robot>/events`, the core's events and the bridge's own
//!   (`command_rejected`, `control_changed`; their `field`/`message` are not part of the
//!   `Event` message and are not kept). The two senders number their events separately,
//!   so their sequences are counted separately (a `message` marks the bridge's own); the
//!   file's MCAP sequence is the payload's, so `cdpr info --scan` (one count per channel)
//!   sees the interleaving as restarts;
//! - **commands**: the puts on `cdpr/<robot>/cmd/*` as operators sent them, *before* the
//!   bridge's arbitration (a refused command shows as a `command_rejected` event after it).
//!   Their sequence is the operator's `seq`, else a per-operator count kept here, and their
//!   `timestamp_ns` is this recorder's wall clock (the bridge's clock is not published).
//!   They reach the recorder only if Zenoh routes them to it: through a router that the
//!   operators and the recorder both use (as in `configs/zenoh/`), not when each is just a
//!   peer of the bridge (peers do not route for one another);
//! - **setpoints and feedback** never leave the robot's host: their channels exist (same
//!   layout) but stay empty. `cdpr replay` needs them and cannot run on a remote recording.
//!
//! One thread: Zenoh's callbacks stamp each sample with the wall clock and hand it over a
//! channel to the calling thread, which writes it (JSON, MCAP, zstd) and closes a chunk
//! every `chunk_period`.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use cdpr_json::{CommandKind, EventJson, StatusReply, TelemetryJson};
use cdpr_model::Robot;
use cdpr_msgs::{Event, Stream, Telemetry};
use cdpr_zenoh::frontend::json::decode_command;
use cdpr_zenoh::Keys;
use zenoh::Wait;

use crate::decimation::{BridgeCount, RemoteTelemetryStats};
use crate::ports::Sample;
use crate::record::{wall_ns, RecordSummary};
use crate::split::{SplitPolicy, SplitWriter};
use crate::writer::{SessionInfo, WriterOptions};
use crate::RecordError;

/// Name of the metadata record that describes a remote recording (keys `source`,
/// `streams_recorded`, `streams_unavailable`, `telemetry`, `events`, `commands`).
pub const METADATA_REMOTE: &str = "cdpr-remote";

/// The streams a bridge publishes (every other one stays on the robot's host).
pub const REMOTE_STREAMS: [Stream; 3] = [Stream::Command, Stream::Telemetry, Stream::Event];

/// What to record and how.
#[derive(Debug, Clone)]
pub struct RemoteOptions {
    pub out: PathBuf,
    /// The Zenoh session's config (built from the shared `ZenohOptions`).
    pub zenoh: zenoh::Config,
    /// Where the session connects, as text for the metadata.
    pub endpoint: String,
    pub robot: Robot,
    pub session: SessionInfo,
    /// Streams asked for; those not in [`REMOTE_STREAMS`] are reported unavailable.
    pub streams: Vec<Stream>,
    pub duration: Option<Duration>,
    pub writer: WriterOptions,
    /// One file, or parts by size or duration (`crate::split`).
    pub split: SplitPolicy,
    pub chunk_period: Duration,
    /// Set (e.g. by a SIGINT/SIGTERM handler) to stop.
    pub stop: Arc<AtomicBool>,
}

/// The `cdpr-remote` metadata of a recording of `streams` from `endpoint`.
pub fn remote_metadata(endpoint: &str, streams: &[Stream]) -> BTreeMap<String, String> {
    let names = |v: Vec<Stream>| v.iter().map(|s| s.suffix()).collect::<Vec<_>>().join(",");
    let recorded: Vec<Stream> = streams
        .iter()
        .copied()
        .filter(|s| REMOTE_STREAMS.contains(s))
        .collect();
    let unavailable: Vec<Stream> = Stream::ALL
        .into_iter()
        .filter(|s| !REMOTE_STREAMS.contains(s))
        .collect();
    let mut m = BTreeMap::new();
    m.insert("source".into(), format!("zenoh {endpoint}"));
    m.insert("streams_recorded".into(), names(recorded));
    m.insert("streams_unavailable".into(), names(unavailable));
    m.insert(
        "telemetry".into(),
        "cdpr/<robot>/state: decimated by the bridge to its state rate; sequence gaps are \
         split into decimated and lost (sequence_drops) by the bridge's state_published count \
         at start and stop (cdpr-recorder-stats: remote_telemetry)"
            .into(),
    );
    m.insert(
        "events".into(),
        "cdpr/<robot>/events: core and bridge events (numbered separately)".into(),
    );
    m.insert(
        "commands".into(),
        "cdpr/<robot>/cmd/*: as operators put them, before arbitration; timestamp = recorder wall clock"
            .into(),
    );
    m
}

/// Per-operator sequence numbers for commands sent without `seq`.
#[derive(Debug, Default)]
struct CommandSequences(BTreeMap<String, u32>);

impl CommandSequences {
    fn next(&mut self, operator: &str, given: Option<u32>) -> u32 {
        let e = self.0.entry(operator.to_string()).or_insert(0);
        *e = given.unwrap_or(e.wrapping_add(1));
        *e
    }
}

/// A command put on `cmd/<kind>` as the message the bridge would make of it (not
/// validated against limits or arbitration: it is a record of what was sent).
fn command_sample(kind: CommandKind, bytes: &[u8], seqs: &mut CommandSequences, now: u64) -> Option<Sample> {
    // The bridge's own decoder: the recorded command is the one the bridge would forward.
    let cmd = decode_command(kind, bytes).ok()?;
    let seq = seqs.next(cmd.source.as_str(), cmd.seq);
    Some(Sample::Command(cmd.to_operator_command(seq, now)))
}

fn telemetry_sample(bytes: &[u8]) -> Option<Sample> {
    let j: TelemetryJson = cdpr_json::decode(bytes).ok()?;
    Telemetry::try_from(&j).ok().map(Sample::Telemetry)
}

/// The sender of a forwarded event: the bridge's own carry a `message`, the core's none.
pub const SENDER_BRIDGE: &[u8] = b"bridge";
pub const SENDER_CORE: &[u8] = b"core";

fn event_sample(bytes: &[u8]) -> Option<(Sample, &'static [u8])> {
    let j: EventJson = cdpr_json::decode(bytes).ok()?;
    let sender = if j.message.is_some() {
        SENDER_BRIDGE
    } else {
        SENDER_CORE
    };
    Event::try_from(&j).ok().map(|e| (Sample::Event(e), sender))
}

/// Records from Zenoh until `stop` or `duration`; `ready` is called once the subscribers
/// are declared. Payloads that do not decode are counted (`undecodable` in the log) and
/// skipped.
pub fn record_remote(
    opts: &RemoteOptions,
    ready: impl FnOnce(&[Stream]),
) -> Result<RecordSummary, RecordError> {
    let mut w = SplitWriter::create(&opts.out, opts.split, &opts.session, &opts.robot, opts.writer)?;
    w.add_metadata(METADATA_REMOTE, remote_metadata(&opts.endpoint, &opts.streams))?;
    let session = zenoh::open(opts.zenoh.clone())
        .wait()
        .map_err(|e| RecordError::Other(format!("cannot open the Zenoh session: {e}")))?;
    let keys = Keys::new(&opts.session.robot);
    // (log time, sample, sender for the sequence count: events only).
    let (tx, rx) = mpsc::channel::<(u64, Sample, Option<&'static [u8]>)>();
    let undecodable = Arc::new(AtomicU64::new(0));
    let arrived = Arc::new(AtomicU64::new(0));
    type Decoder = Box<dyn Fn(&str, &[u8]) -> Option<(Sample, Option<&'static [u8]>)> + Send + Sync>;
    let declare = |key: String, f: Decoder| {
        let (tx, bad) = (tx.clone(), undecodable.clone());
        session
            .declare_subscriber(&key)
            .callback(move |s| {
                let log = wall_ns();
                let bytes = s.payload().to_bytes();
                match f(s.key_expr().as_str(), &bytes) {
                    Some((x, sender)) => {
                        let _ = tx.send((log, x, sender));
                    }
                    None => {
                        bad.fetch_add(1, Ordering::Relaxed);
                    }
                }
            })
            .wait()
            .map_err(|e| RecordError::Other(format!("cannot subscribe to `{key}`: {e}")))
    };
    let mut subs = Vec::new();
    let recorded: Vec<Stream> = opts
        .streams
        .iter()
        .copied()
        .filter(|s| REMOTE_STREAMS.contains(s))
        .collect();
    for s in &recorded {
        match s {
            Stream::Telemetry => {
                let arrived = arrived.clone();
                subs.push(declare(
                    keys.state(),
                    Box::new(move |_, b| {
                        // What the bridge's count is held against: a sample that does not
                        // decode is not in the file, so it counts as lost.
                        let s = telemetry_sample(b)?;
                        arrived.fetch_add(1, Ordering::SeqCst);
                        Some((s, None))
                    }),
                )?)
            }
            Stream::Event => subs.push(declare(
                keys.events(),
                Box::new(|_, b| event_sample(b).map(|(s, from)| (s, Some(from)))),
            )?),
            Stream::Command => {
                let k = keys.clone();
                let seqs = std::sync::Mutex::new(CommandSequences::default());
                subs.push(declare(
                    keys.commands(),
                    Box::new(move |key, b| {
                        let kind = k.command_kind(key)?;
                        let mut seqs = seqs.lock().unwrap_or_else(|p| p.into_inner());
                        command_sample(kind, b, &mut seqs, wall_ns()).map(|s| (s, None))
                    }),
                )?)
            }
            _ => {}
        }
    }
    drop(tx);
    let telemetry = recorded.contains(&Stream::Telemetry);
    let count = || bridge_count(&session, &keys, &arrived);
    let start = if telemetry { count() } else { Err(String::new()) };
    ready(&recorded);
    let t0 = Instant::now();
    let mut last_flush = Instant::now();
    let mut interrupted = false;
    loop {
        match rx.recv_timeout(Duration::from_millis(20)) {
            Ok((log, s, from)) => w.write_from(log, &s, from)?,
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        if last_flush.elapsed() >= opts.chunk_period {
            w.flush()?;
            last_flush = Instant::now();
        }
        if opts.stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        if opts.duration.is_some_and(|d| t0.elapsed() >= d) {
            break;
        }
    }
    let stop = if telemetry { count() } else { Err(String::new()) };
    // Stop the callbacks, then write what they had already queued.
    for s in subs {
        let _ = s.undeclare().wait();
    }
    while let Ok((log, s, from)) = rx.try_recv() {
        w.write_from(log, &s, from)?;
    }
    let bad = undecodable.load(Ordering::Relaxed);
    if bad > 0 {
        tracing::warn!(undecodable = bad, "payloads that did not decode were skipped");
    }
    if telemetry {
        let gaps = w.total_stats().drops(Stream::Telemetry);
        let rt = RemoteTelemetryStats::account(start, stop, gaps);
        if rt.lost.is_none() {
            tracing::warn!(why = %rt.method, "telemetry drops include the bridge's decimation");
        }
        // The last part's file holds the whole recording's division; its own telemetry
        // statistics take it when it is the whole recording.
        let single = w.parts_closed() == 0;
        let st = w.stats_mut();
        if single {
            if let Some(t) = st.streams.get_mut(Stream::Telemetry.suffix()) {
                rt.apply(t);
            }
        }
        st.remote_telemetry = Some(rt);
    }
    let _ = session.close().wait();
    crate::record::close(w, t0, interrupted)
}

/// How long a `status` query may take at the start and the stop.
const STATUS_TIMEOUT: Duration = Duration::from_secs(2);

/// The bridge's `state_published` and the recorder's arrivals at one `status` reply
/// ([`crate::decimation`] for why they line up); `Err`: why there is none.
fn bridge_count(session: &zenoh::Session, keys: &Keys, arrived: &AtomicU64) -> Result<BridgeCount, String> {
    let key = keys.status();
    let replies = session
        .get(&key)
        .timeout(STATUS_TIMEOUT)
        .wait()
        .map_err(|e| format!("cannot query `{key}`: {e}"))?;
    let reply = replies.recv().map_err(|_| format!("no reply on `{key}`"))?;
    // Read once the reply is in: every sample put before it has been counted.
    let now = arrived.load(Ordering::SeqCst);
    let sample = reply
        .into_result()
        .map_err(|e| format!("`{key}` answered an error: {:?}", e.payload().try_to_string()))?;
    let status: StatusReply =
        cdpr_json::decode(&sample.payload().to_bytes()).map_err(|e| format!("`{key}`: {e}"))?;
    Ok(BridgeCount {
        published: status.counters.state_published,
        arrived: now,
        playback: status.playback,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_become_messages_with_the_operators_or_a_counted_sequence() {
        let mut seqs = CommandSequences::default();
        let v = br#"{"operator":"alice","plate_linear_velocity":[0.1,0,0],"plate_angular_velocity":[0,0,0],"sphere_angular_velocity":[0,0,0]}"#;
        let a = command_sample(CommandKind::Velocity, v, &mut seqs, 5).unwrap();
        let b = command_sample(CommandKind::Velocity, v, &mut seqs, 6).unwrap();
        assert_eq!((a.sequence(), b.sequence()), (1, 2));
        let h = br#"{"operator":"alice","seq":40}"#;
        assert_eq!(
            command_sample(CommandKind::Hold, h, &mut seqs, 7)
                .unwrap()
                .sequence(),
            40
        );
        assert!(command_sample(CommandKind::Hold, b"{", &mut seqs, 8).is_none());
        assert!(telemetry_sample(b"{}").is_none());
        assert!(event_sample(b"[]").is_none());
    }

    #[test]
    fn the_metadata_names_what_is_not_there() {
        let m = remote_metadata("tcp/127.0.0.1:7447", &Stream::ALL);
        assert_eq!(m["streams_recorded"], "command,telemetry,event");
        assert_eq!(m["streams_unavailable"], "setpoint,feedback,truth");
        assert!(m["source"].contains("127.0.0.1:7447"));
    }
}
