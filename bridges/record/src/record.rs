//! `cdpr record`: every stream of one robot, over iceoryx2, into an MCAP file.
//!
//! Two threads. The *receiver* owns the iceoryx2 node and subscribers: it drains every
//! subscriber fully, stamps each sample with the wall clock, and hands the copies (the
//! payloads are fixed-size `Copy` types) to the *writer* through an unbounded channel; then
//! it sleeps `cycle` (250 µs by default) in `node.wait`, which also reports SIGINT/SIGTERM.
//! The writer (the calling thread) encodes JSON, writes MCAP and compresses chunks, so a
//! chunk's zstd pass (milliseconds) never delays the draining: the services' buffers hold
//! only 4 samples, i.e. 4 ms at 1 kHz. Chunks are closed every `chunk_period` (1 s) as well
//! as by size, so a killed recorder loses at most about one second. The writer is a
//! [`SplitWriter`]: one file, or numbered parts by size or duration (`crate::split`).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use cdpr_model::Robot;
use cdpr_msgs::{ServiceNames, Stream};
use cdpr_rt::ipc::{node, wait, Config};

use crate::ports::{RecorderPorts, Sample};
use crate::split::{Part, SplitPolicy, SplitWriter};
use crate::writer::{RecorderStats, SessionInfo, WriterOptions};
use crate::RecordError;

/// Wall clock, ns since the Unix epoch.
pub fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// What to record and how.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    pub out: PathBuf,
    pub names: ServiceNames,
    pub ipc: Config,
    pub robot: Robot,
    pub session: SessionInfo,
    pub streams: Vec<Stream>,
    pub duration: Option<Duration>,
    pub writer: WriterOptions,
    /// One file, or parts by size or duration (`crate::split`).
    pub split: SplitPolicy,
    /// Chunks are closed at least this often.
    pub chunk_period: Duration,
    /// Sleep of the receive loop between drains.
    pub cycle: Duration,
    /// Real-time request (SCHED_FIFO, mlockall) for the receiving thread only; refusals
    /// are warnings (`cdpr_rt::rt::apply`).
    pub rt: Option<cdpr_rt::rt::RtRequest>,
}

/// A finished recording.
#[derive(Debug, Clone)]
pub struct RecordSummary {
    /// The whole recording's (every part's, merged).
    pub stats: RecorderStats,
    /// Bytes of every part.
    pub bytes: u64,
    /// The files written, in order: `out` alone, or its parts.
    pub parts: Vec<Part>,
    pub wall_s: f64,
    /// Stopped by a signal (else by `--duration`).
    pub interrupted: bool,
}

struct Loop {
    loops: u64,
    max_interval_ns: u64,
}

/// Records until SIGINT/SIGTERM or `duration`; `ready` is called once the subscribers exist
/// (and the file's header is on disk).
pub fn record(opts: &RecordOptions, ready: impl FnOnce()) -> Result<RecordSummary, RecordError> {
    let mut w = SplitWriter::create(&opts.out, opts.split, &opts.session, &opts.robot, opts.writer)?;
    let (tx, rx) = mpsc::channel::<(u64, Sample)>();
    let backlog = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let interrupted = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = mpsc::channel::<Result<(), RecordError>>();
    let t0 = Instant::now();
    let receiver = {
        let names = opts.names.clone();
        let ipc = opts.ipc.clone();
        let streams = opts.streams.clone();
        let duration = opts.duration;
        let cycle = opts.cycle;
        let backlog = backlog.clone();
        let interrupted = interrupted.clone();
        let rt = opts.rt;
        std::thread::Builder::new()
            .name("cdpr-record-rx".into())
            .spawn(move || -> Result<Loop, RecordError> {
                let setup = (|| {
                    let n = node("cdpr-record", &ipc)?;
                    let ports = RecorderPorts::open(&n, &names, &streams)?;
                    Ok::<_, RecordError>((n, ports))
                })();
                if let Some(req) = &rt {
                    cdpr_rt::rt::apply(req);
                }
                let (n, ports) = match setup {
                    Ok(x) => {
                        let _ = ready_tx.send(Ok(()));
                        x
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return Ok(Loop {
                            loops: 0,
                            max_interval_ns: 0,
                        });
                    }
                };
                let mut l = Loop {
                    loops: 0,
                    max_interval_ns: 0,
                };
                let mut last = Instant::now();
                loop {
                    let now = Instant::now();
                    l.max_interval_ns = l.max_interval_ns.max((now - last).as_nanos() as u64);
                    last = now;
                    let log = wall_ns();
                    ports.drain(|s| {
                        backlog.fetch_add(1, Ordering::Relaxed);
                        let _ = tx.send((log, s));
                    })?;
                    l.loops += 1;
                    if duration.is_some_and(|d| t0.elapsed() >= d) {
                        break;
                    }
                    if !wait(&n, cycle) {
                        interrupted.store(true, Ordering::Relaxed);
                        break;
                    }
                }
                Ok(l)
            })
            .map_err(|e| RecordError::Io("receiver thread".into(), e))?
    };
    match ready_rx.recv() {
        Ok(Ok(())) => ready(),
        Ok(Err(e)) => {
            let _ = receiver.join();
            return Err(e);
        }
        Err(_) => return Err(RecordError::Other("receiver thread died".into())),
    }
    let mut last_flush = Instant::now();
    let mut max_backlog = 0u64;
    let mut received = 0u64;
    loop {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok((log, s)) => {
                received += 1;
                let b = backlog.load(Ordering::Relaxed).saturating_sub(received);
                max_backlog = max_backlog.max(b);
                w.write(log, &s)?;
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        if last_flush.elapsed() >= opts.chunk_period {
            w.flush()?;
            last_flush = Instant::now();
        }
    }
    let l = receiver
        .join()
        .map_err(|_| RecordError::Other("receiver thread panicked".into()))??;
    let st = w.stats_mut();
    st.max_backlog = max_backlog;
    st.drain_loops = l.loops;
    st.max_drain_interval_ns = l.max_interval_ns;
    close(w, t0, interrupted.load(Ordering::Relaxed))
}

/// Ends a recording, local or remote: the last part's summary and index written, every
/// file synced, and the run summed up.
pub(crate) fn close(w: SplitWriter, t0: Instant, interrupted: bool) -> Result<RecordSummary, RecordError> {
    let (stats, parts) = w.finish()?;
    Ok(RecordSummary {
        stats,
        bytes: parts.iter().map(|p| p.bytes).sum(),
        parts,
        wall_s: t0.elapsed().as_secs_f64(),
        interrupted,
    })
}
