//! `cdpr record`: every iceoryx2 stream of one robot into an MCAP file (see `cdpr-record`).
//!
//! Stops on SIGINT/SIGTERM or after `--duration`, then prints what it recorded: counts,
//! rates, largest gaps and sequence drops per stream (to stderr; `--json` prints the
//! statistics as JSON on stdout).
//!
//! `--remote [EP]` records from a robot's bridge over Zenoh instead (see
//! `cdpr_record::remote` for what is and is not available there).

use crate::args::{ConfigArg, ZenohArgs};
use anyhow::{Context, Result};
use cdpr_msgs::{ServiceNames, Stream};
use cdpr_record::remote::{record_remote, RemoteOptions};
use cdpr_record::{record, RecordOptions, SessionInfo, WriterOptions};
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
    /// Streams to record, comma-separated: command,setpoint,feedback,telemetry,event,truth
    /// (`truth`: a simulated drive's ground truth; a real drive publishes none).
    #[arg(
        long,
        value_name = "LIST",
        default_value = "command,setpoint,feedback,telemetry,event,truth"
    )]
    pub topics: String,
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
    /// decimated `state`; setpoints and feedback are not available remotely.
    #[arg(long, value_name = "ENDPOINT", num_args = 0..=1, default_missing_value = cdpr_zenoh::DEFAULT_ENDPOINT)]
    pub remote: Option<String>,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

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
    let writer = WriterOptions {
        foxglove_hz: a.foxglove_hz,
        ..WriterOptions::default()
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
        let streams = parse_topics(&a.topics)?;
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
            chunk_period: Duration::from_secs_f64(a.chunk_period),
            stop,
        };
        record_remote(&opts, |streams| {
            let names: Vec<&str> = streams.iter().map(|s| s.suffix()).collect();
            eprintln!(
                "cdpr record: recording {name} from {endpoint} (zenoh: {}; setpoint, feedback and truth are not available remotely) into {}",
                names.join(","),
                out.display()
            );
        })
        .with_context(|| format!("recording into {}", out.display()))?
    } else {
        record_local(&a, names, ipc, robot, session, writer, &out, &name)?
    };
    report(&summary, &out, a.json)
}

#[allow(clippy::too_many_arguments)]
fn record_local(
    a: &RecordArgs,
    names: ServiceNames,
    ipc: cdpr_rt::ipc::Config,
    robot: cdpr_model::Robot,
    session: SessionInfo,
    writer: WriterOptions,
    out: &std::path::Path,
    name: &str,
) -> Result<cdpr_record::RecordSummary> {
    let opts = RecordOptions {
        out: out.to_path_buf(),
        names,
        ipc,
        robot,
        session,
        streams: parse_topics(&a.topics)?,
        duration: a.duration.map(Duration::from_secs_f64),
        writer,
        chunk_period: Duration::from_secs_f64(a.chunk_period),
        cycle: Duration::from_micros(250),
        rt: a.rt.then_some(cdpr_rt::rt::RtRequest {
            priority: a.priority,
            cpu: None,
        }),
    };
    record(&opts, || {
        eprintln!("cdpr record: recording {name} into {}", out.display());
    })
    .with_context(|| format!("recording into {}", out.display()))
}

fn report(summary: &cdpr_record::RecordSummary, out: &std::path::Path, json: bool) -> Result<()> {
    let st = &summary.stats;
    eprintln!(
        "cdpr record: stopped ({}) after {:.1} s: {} bytes written to {}",
        if summary.interrupted { "signal" } else { "duration" },
        summary.wall_s,
        summary.bytes,
        out.display()
    );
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
            "  {stream:<10} {:>9} msgs {rate:>8.1} Hz  max gap {:.4} s  drops {}{}",
            s.count,
            s.max_gap_ns as f64 * 1e-9,
            s.sequence_drops,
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
    if json {
        println!("{}", serde_json::to_string_pretty(st)?);
    }
    Ok(())
}
