//! `cdpr play`: recorded telemetry and events back onto the iceoryx2 services.
//!
//! Only telemetry and events are published (never setpoints, feedback or commands: a
//! recording must not move a robot). Every telemetry sample gets `Telemetry::PLAYBACK`
//! set, so a TUI or bridge can tell it from a live core; events have no flag field and go
//! out as recorded. Timing follows the recorder's log times (its wall clock at receipt),
//! divided by `rate`; `rate == 0` publishes as fast as possible (subscribers with 4-sample
//! buffers then see only the newest few). Payload timestamps and sequences are left as
//! recorded; with `looped`, each pass starts the sequences again (a subscriber sees a
//! restart).

use std::time::{Duration, Instant};

use cdpr_msgs::{Stream, Telemetry};
use cdpr_rt::ipc::{wait, IpcNode};
use mcap::read::Options;

use crate::ports::{PlayerPorts, Sample};
use crate::topics::{decode, stream_of_topic};
use crate::RecordError;

/// How to play.
#[derive(Debug, Clone)]
pub struct PlayOptions {
    /// Speed factor; 0: as fast as possible.
    pub rate: f64,
    pub looped: bool,
    /// Skip the first seconds of the recording.
    pub start_offset_s: f64,
    /// Streams to publish (telemetry and/or event).
    pub streams: Vec<Stream>,
}

/// What was published.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlayStats {
    pub telemetry: u64,
    pub events: u64,
    pub passes: u64,
    pub interrupted: bool,
    pub undecodable: u64,
}

/// The playable samples of a file (telemetry, events), with their log times, in file order.
pub fn load(buf: &[u8], streams: &[Stream]) -> Result<(Vec<(u64, Sample)>, u64), RecordError> {
    let mut out = Vec::new();
    let mut bad = 0;
    for m in mcap::MessageStream::new_with_options(buf, Options::IgnoreEndMagic.into())? {
        let Ok(m) = m else { break };
        if !m.channel.topic.starts_with("/cdpr/") {
            continue;
        }
        let Some(s) = stream_of_topic(&m.channel.topic) else {
            continue;
        };
        if !matches!(s, Stream::Telemetry | Stream::Event) || !streams.contains(&s) {
            continue;
        }
        match decode(s, &m.data) {
            Ok(x) => out.push((m.log_time, x)),
            Err(_) => bad += 1,
        }
    }
    Ok((out, bad))
}

/// Plays `items` on `ports` until done (or forever with `looped`) or SIGINT/SIGTERM.
pub fn play(
    node: &IpcNode,
    ports: &PlayerPorts,
    items: &[(u64, Sample)],
    opts: &PlayOptions,
) -> Result<PlayStats, RecordError> {
    let mut st = PlayStats::default();
    let Some(&(first, _)) = items.first() else {
        return Ok(st);
    };
    let base = first + (opts.start_offset_s.max(0.0) * 1e9) as u64;
    let start_at = items.partition_point(|(t, _)| *t < base);
    loop {
        st.passes += 1;
        let t0 = Instant::now();
        for (i, (log, s)) in items[start_at..].iter().enumerate() {
            if opts.rate > 0.0 {
                let due = Duration::from_secs_f64(log.saturating_sub(base) as f64 * 1e-9 / opts.rate);
                loop {
                    let now = t0.elapsed();
                    if now >= due {
                        break;
                    }
                    if !wait(node, (due - now).min(Duration::from_millis(100))) {
                        st.interrupted = true;
                        return Ok(st);
                    }
                }
            } else if i % 256 == 0 && !wait(node, Duration::ZERO) {
                st.interrupted = true;
                return Ok(st);
            }
            match s {
                Sample::Telemetry(t) => {
                    let mut t: Telemetry = *t;
                    t.set(Telemetry::PLAYBACK, true);
                    ports.publish_telemetry(&t)?;
                    st.telemetry += 1;
                }
                Sample::Event(e) => {
                    ports.publish_event(e)?;
                    st.events += 1;
                }
                _ => {}
            }
        }
        if !opts.looped {
            return Ok(st);
        }
        if !wait(node, Duration::ZERO) {
            st.interrupted = true;
            return Ok(st);
        }
    }
}
