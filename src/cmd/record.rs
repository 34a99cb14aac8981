//! `cdpr record`: every iceoryx2 stream of one robot into an MCAP file (see `cdpr-record`).
//!
//! Stops on SIGINT/SIGTERM or after `--duration`, then prints what it recorded: counts,
//! rates, largest gaps and sequence drops per stream (to stderr; `--json` prints the
//! statistics as JSON on stdout).
//!
//! `--remote [EP]` records from a robot's bridge over Zenoh instead (see
//! `cdpr_record::remote` for what is and is not available there; the telemetry's
//! decimation by the bridge is reported apart from real drops, `cdpr_record::decimation`).
//!
//! `--topics`/`--exclude` select topics by regex (`cdpr_record::topics::select_topics`);
//! `--split-size`/`--split-duration` write numbered parts (`cdpr_record::split`), locally
//! and remotely alike.

use crate::args::{ConfigArg, ZenohArgs};
use anyhow::{Context, Result};
use cdpr_msgs::{ServiceNames, Stream};
use cdpr_record::remote::{record_remote, RemoteOptions};
use cdpr_record::split::{parse_split_duration, parse_split_size};
use cdpr_record::topics::{select_topics, TopicSelection};
use cdpr_record::{record, RecordOptions, SessionInfo, SplitPolicy, WriterOptions};
use cdpr_rt::msgs as cdpr_msgs;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use super::core::PREFIX_ENV;

#[derive(clap::Args, Debug)]
pub struct RecordArgs {
    #[command(flatten)]
    pub config: ConfigArg,
    /// Output file. Default: `cdpr-<robot>-<unix seconds>.mcap` in the current directory.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Robot name of the services (`cdpr/<robot>/...`). Default: the config's robot name.
    #[arg(long, value_name = "NAME")]
    pub robot: Option<String>,
    /// iceoryx2 prefix. Default: $CDPR_ICEORYX_PREFIX, else iceoryx2's global config.
    #[arg(long, value_name = "PREFIX")]
    pub iceoryx_prefix: Option<String>,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Record only the topics matching REGEX (repeatable: any of them; default: every
    /// topic). Searched anywhere in the name, so `telemetry|event` works; anchor with ^…$.
    /// The topics: /cdpr/<robot>/{command,setpoint,feedback,telemetry,event,truth} (`truth`:
    /// a simulated drive's ground truth; a real drive publishes none) and the Foxglove
    /// /cdpr/<robot>/tf and /cdpr/<robot>/scene (made from telemetry; both or neither). A
    /// regex matching no topic is an error.
    #[arg(long, value_name = "REGEX")]
    pub topics: Vec<String>,
    /// Leave out the topics matching REGEX (repeatable; wins over --topics).
    #[arg(long, value_name = "REGEX")]
    pub exclude: Vec<String>,
    /// Split the recording into parts of about SIZE: bytes, or with K, M, G, T (powers of
    /// 1024; KB, MB, GB, TB: of 1000), at least 64K. A part ends at the first chunk at or past
    /// SIZE. Parts are named after --out like rosbag2's: `rec.mcap` → rec_0.mcap, rec_1.mcap,
    /// …, each a complete MCAP file (schemas, config, its own summary).
    #[arg(long, value_name = "SIZE", value_parser = size_arg, allow_hyphen_values = true)]
    pub split_size: Option<u64>,
    /// Split the recording into parts of S seconds of log time (part k: [start + k·S,
    /// start + (k+1)·S)), named like --split-size's; with both, whichever comes first.
    #[arg(long, value_name = "S", value_parser = duration_arg, allow_hyphen_values = true)]
    pub split_duration: Option<Duration>,
    /// Rate of the Foxglove frames and cable scene (Hz; 0: none).
    #[arg(long, value_name = "HZ", default_value_t = 50.0)]
    pub foxglove_hz: f64,
    /// Close a chunk at least this often (s).
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub chunk_period: f64,
    /// Request SCHED_FIFO (priority --priority) and mlockall for the receiving thread, so
    /// it drains the 4-sample buffers in time on a loaded machine. Refusals are warnings.
    #[arg(long)]
    pub rt: bool,
    /// SCHED_FIFO priority with --rt (1-99).
    #[arg(long, value_name = "P", default_value_t = 70, value_parser = clap::value_parser!(i32).range(1..=99))]
    pub priority: i32,
    /// Print the recorder's statistics as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Record from a robot's bridge over Zenoh instead of iceoryx2, from ENDPOINT (default
    /// tcp/127.0.0.1:7447), or as `--zenoh-config` / `-e` say. Telemetry is the bridge's
    /// decimated `state` (its decimation is reported apart from real drops, with the
    /// bridge's published count); setpoints and feedback are not available remotely.
    #[arg(long, value_name = "ENDPOINT", num_args = 0..=1, default_missing_value = cdpr_zenoh::DEFAULT_ENDPOINT)]
    pub remote: Option<String>,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

fn size_arg(s: &str) -> Result<u64, String> {
    parse_split_size(s).map_err(|e| e.to_string())
}

fn duration_arg(s: &str) -> Result<Duration, String> {
    parse_split_duration(s).map_err(|e| e.to_string())
}

/// A comma-separated list of stream names (`cdpr play --topics`).
pub fn parse_topics(list: &str) -> Result<Vec<Stream>> {
    let mut out = Vec::new();
    for t in list.split(',').filter(|t| !t.trim().is_empty()) {
        let s = cdpr_record::topics::parse_stream(t).with_context(|| {
            format!("--topics: unknown stream `{t}` (command, setpoint, feedback, telemetry, event, truth)")
        })?;
        if !out.contains(&s) {
            out.push(s);
        }
    }
    anyhow::ensure!(!out.is_empty(), "--topics: no stream given");
    Ok(out)
}

pub fn run(a: RecordArgs) -> Result<()> {
    let (robot, toml) = a.config.load_with_text()?;
    let name = a.robot.clone().unwrap_or_else(|| robot.name.clone());
    let names = ServiceNames::new(&name).with_context(|| format!("robot name `{name}`"))?;
    let prefix = a
        .iceoryx_prefix
        .clone()
        .or_else(|| std::env::var(PREFIX_ENV).ok());
    let ipc = cdpr_rt::ipc::config(prefix.as_deref())?;
    let start = cdpr_record::record::wall_ns();
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("cdpr-{name}-{}.mcap", start / 1_000_000_000)));
    if let Some(d) = a.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be a positive number of seconds"
        );
    }
    anyhow::ensure!(
        a.chunk_period.is_finite() && a.chunk_period > 0.0,
        "--chunk-period must be positive"
    );
    anyhow::ensure!(
        a.foxglove_hz.is_finite() && a.foxglove_hz >= 0.0,
        "--foxglove-hz must be >= 0"
    );
    let session = SessionInfo {
        software_version: env!("CARGO_PKG_VERSION").to_string(),
        robot: name.clone(),
        config_path: a
            .config
            .config
            .as_ref()
            .map_or("(embedded default)".to_string(), |p| p.display().to_string()),
        config_toml: toml,
        start_time_ns: start,
    };
    let TopicSelection {
        streams,
        foxglove,
        foxglove_log,
    } = select_topics(&name, &a.topics, &a.exclude)?;
    let writer = WriterOptions {
        foxglove_hz: if foxglove { a.foxglove_hz } else { 0.0 },
        foxglove_log,
        ..WriterOptions::default()
    };
    let split = SplitPolicy {
        max_bytes: a.split_size,
        max_duration: a.split_duration,
    };
    let remote = a.remote.is_some() || a.zenoh.zenoh_config.is_some() || !a.zenoh.connect.is_empty();
    let summary = if remote {
        let mut z = a.zenoh.clone();
        if let Some(ep) = &a.remote {
            z.connect.push(ep.clone());
        }
        let endpoint = if z.connect.is_empty() {
            z.zenoh_config
                .as_ref()
                .map_or(cdpr_zenoh::DEFAULT_ENDPOINT.to_string(), |p| {
                    p.display().to_string()
                })
        } else {
            z.connect.join(",")
        };
        anyhow::ensure!(
            streams
                .iter()
                .any(|s| cdpr_record::remote::REMOTE_STREAMS.contains(s)),
            "--topics: with --remote only command, telemetry and event are available \
             (setpoints and feedback never leave the robot's host)"
        );
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        ctrlc::set_handler(move || s.store(true, Ordering::Relaxed))
            .context("installing the SIGINT/SIGTERM handler")?;
        let opts = RemoteOptions {
            out: out.clone(),
            zenoh: z.build(cdpr_zenoh::Role::Client)?,
            endpoint: endpoint.clone(),
            robot,
            session,
            streams,
            duration: a.duration.map(Duration::from_secs_f64),
            writer,
            split,
            chunk_period: Duration::from_secs_f64(a.chunk_period),
            stop,
        };
        record_remote(&opts, |streams| {
            let names: Vec<&str> = streams.iter().map(|s| s.suffix()).collect();
            eprintln!(
                "cdpr record: recording {name} from {endpoint} (zenoh: {}; setpoint, feedback and truth are not available remotely) into {}",
                names.join(","),
                first_file(&out, split).display()
            );
        })
        .with_context(|| format!("recording into {}", out.display()))?
    } else {
        let local = Local {
            names,
            ipc,
            robot,
            session,
            streams,
            writer,
            split,
        };
        record_local(&a, local, &out, &name)?
    };
    report(&summary, &out, a.json)
}

/// The file the recording starts in: `out`, or its part 0.
fn first_file(out: &std::path::Path, split: SplitPolicy) -> PathBuf {
    if split.is_split() {
        cdpr_record::split::part_path(out, 0)
    } else {
        out.to_path_buf()
    }
}

/// What a local recording needs besides the arguments.
struct Local {
    names: ServiceNames,
    ipc: cdpr_rt::ipc::Config,
    robot: cdpr_model::Robot,
    session: SessionInfo,
    streams: Vec<Stream>,
    writer: WriterOptions,
    split: SplitPolicy,
}

fn record_local(
    a: &RecordArgs,
    l: Local,
    out: &std::path::Path,
    name: &str,
) -> Result<cdpr_record::RecordSummary> {
    let split = l.split;
    let opts = RecordOptions {
        out: out.to_path_buf(),
        names: l.names,
        ipc: l.ipc,
        robot: l.robot,
        session: l.session,
        streams: l.streams,
        duration: a.duration.map(Duration::from_secs_f64),
        writer: l.writer,
        split,
        chunk_period: Duration::from_secs_f64(a.chunk_period),
        cycle: Duration::from_micros(250),
        rt: a.rt.then_some(cdpr_rt::rt::RtRequest {
            priority: a.priority,
            cpu: None,
        }),
    };
    record(&opts, || {
        eprintln!(
            "cdpr record: recording {name} into {}",
            first_file(out, split).display()
        );
    })
    .with_context(|| format!("recording into {}", out.display()))
}

fn report(summary: &cdpr_record::RecordSummary, out: &std::path::Path, json: bool) -> Result<()> {
    let st = &summary.stats;
    let written = match summary.parts.as_slice() {
        [one] => one.path.display().to_string(),
        parts => format!(
            "{} parts, {} .. {}",
            parts.len(),
            parts.first().map_or(out.display(), |p| p.path.display()),
            parts.last().map_or(out.display(), |p| p.path.display())
        ),
    };
    eprintln!(
        "cdpr record: stopped ({}) after {:.1} s: {} bytes written to {written}",
        if summary.interrupted { "signal" } else { "duration" },
        summary.wall_s,
        summary.bytes,
    );
    if summary.parts.len() > 1 {
        for p in &summary.parts {
            eprintln!("  {}: {} bytes, {} msgs", p.path.display(), p.bytes, p.messages);
        }
    }
    for (stream, s) in &st.streams {
        let dur = match (s.first_log_ns, s.last_log_ns) {
            (Some(f), Some(l)) if l > f => (l - f) as f64 * 1e-9,
            _ => 0.0,
        };
        let rate = if dur > 0.0 {
            (s.count.saturating_sub(1)) as f64 / dur
        } else {
            0.0
        };
        eprintln!(
            "  {stream:<10} {:>9} msgs {rate:>8.1} Hz  max gap {:.4} s  drops {}{}{}",
            s.count,
            s.max_gap_ns as f64 * 1e-9,
            s.sequence_drops,
            if s.decimated > 0 {
                format!(" (decimated by the bridge {})", s.decimated)
            } else {
                String::new()
            },
            if s.sequence_restarts > 0 {
                format!(" (restarts {})", s.sequence_restarts)
            } else {
                String::new()
            }
        );
    }
    eprintln!(
        "  foxglove {} msgs; max backlog {} samples; longest drain interval {:.2} ms",
        st.foxglove_messages,
        st.max_backlog,
        st.max_drain_interval_ns as f64 * 1e-6
    );
    if let Some(rt) = &st.remote_telemetry {
        match (rt.lost, rt.bridge_published) {
            (Some(l), Some(p)) => {
                eprintln!("  telemetry: the bridge published {p} samples while recording, {l} never arrived")
            }
            _ => eprintln!("  telemetry drops include the bridge's decimation: {}", rt.method),
        }
    }
    if json {
        println!("{}", serde_json::to_string_pretty(st)?);
    }
    Ok(())
}
