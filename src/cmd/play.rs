//! `cdpr play FILE`: recorded telemetry and events back onto the iceoryx2 services, with
//! `Telemetry::PLAYBACK` set (see `cdpr_record::play`). Never setpoints or commands.
//!
//! `--rate X` scales the recorded timing (2: twice as fast); `--rate max` (or 0) publishes
//! as fast as possible. `--loop` repeats until SIGINT/SIGTERM.

use anyhow::{Context, Result};
use cdpr_record::play::{load, play, PlayOptions};
use cdpr_record::ports::PlayerPorts;
use cdpr_rt::msgs::{ServiceNames, Stream};
use std::path::PathBuf;

use super::core::PREFIX_ENV;

#[derive(clap::Args, Debug)]
pub struct PlayArgs {
    /// The MCAP file.
    pub file: PathBuf,
    /// Speed factor, or `max` (also `0`) for as fast as possible.
    #[arg(long, default_value = "1")]
    pub rate: String,
    /// Play again from the start when done, until SIGINT/SIGTERM.
    #[arg(long = "loop")]
    pub looped: bool,
    /// Skip the first S seconds of the recording.
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    pub start_offset: f64,
    /// Streams to publish: telemetry, event (comma-separated).
    #[arg(long, value_name = "LIST", default_value = "telemetry,event")]
    pub topics: String,
    /// Robot name of the services. Default: the robot in the recording's metadata.
    #[arg(long, value_name = "NAME")]
    pub robot: Option<String>,
    /// iceoryx2 prefix. Default: $CDPR_ICEORYX_PREFIX, else iceoryx2's global config.
    #[arg(long, value_name = "PREFIX")]
    pub iceoryx_prefix: Option<String>,
}

pub fn parse_rate(s: &str) -> Result<f64> {
    if s.eq_ignore_ascii_case("max") {
        return Ok(0.0);
    }
    let r: f64 = s
        .parse()
        .with_context(|| format!("--rate `{s}`: a number or `max`"))?;
    anyhow::ensure!(r.is_finite() && r >= 0.0, "--rate must be >= 0 or `max`");
    Ok(r)
}

pub fn run(a: PlayArgs) -> Result<()> {
    let rate = parse_rate(&a.rate)?;
    let streams = super::record::parse_topics(&a.topics)?;
    anyhow::ensure!(
        streams
            .iter()
            .all(|s| matches!(s, Stream::Telemetry | Stream::Event)),
        "--topics: only telemetry and event are played (never setpoints or commands)"
    );
    let buf = std::fs::read(&a.file).with_context(|| format!("reading {}", a.file.display()))?;
    let robot = match &a.robot {
        Some(r) => r.clone(),
        None => {
            let i = cdpr_record::info::scan_metadata(&buf);
            i.get("robot")
                .cloned()
                .context("the recording names no robot: give --robot")?
        }
    };
    let names = ServiceNames::new(&robot).with_context(|| format!("robot name `{robot}`"))?;
    let prefix = a
        .iceoryx_prefix
        .clone()
        .or_else(|| std::env::var(PREFIX_ENV).ok());
    let ipc = cdpr_rt::ipc::config(prefix.as_deref())?;
    let (items, bad) = load(&buf, &streams)?;
    if bad > 0 {
        eprintln!("cdpr play: {bad} messages could not be decoded and are skipped");
    }
    let node = cdpr_rt::ipc::node("cdpr-play", &ipc)?;
    let ports = PlayerPorts::open(&node, &names)?;
    eprintln!(
        "cdpr play: {} samples of {robot} at rate {}{}",
        items.len(),
        if rate == 0.0 {
            "max".to_string()
        } else {
            rate.to_string()
        },
        if a.looped { ", looping" } else { "" }
    );
    let opts = PlayOptions {
        rate,
        looped: a.looped,
        start_offset_s: a.start_offset,
        streams,
    };
    let started = std::time::Instant::now();
    let st = play(&node, &ports, &items, &opts)?;
    let wall = started.elapsed().as_secs_f64();
    let span = match (items.first(), items.last()) {
        (Some(a), Some(b)) => (b.0 - a.0) as f64 * 1e-9,
        _ => 0.0,
    };
    eprintln!(
        "cdpr play: published {} telemetry, {} events in {} pass(es) in {wall:.3} s \
         ({:.1}x the recording's {span:.1} s){}",
        st.telemetry,
        st.events,
        st.passes,
        span * st.passes as f64 / wall.max(1e-9),
        if st.interrupted { " (interrupted)" } else { "" }
    );
    Ok(())
}
