//! `cdpr player ACTION`: steers a running `cdpr play --to zenoh` through its queryable
//! `cdpr/<robot>/player/control` (see `cdpr_record::zplay`), and prints the state it
//! replies with.

use crate::args::ZenohArgs;
use anyhow::{Context, Result};
use cdpr_json::{PlayerAction, PlayerRequest};
use std::time::Duration;
use zenoh::Wait;

#[derive(clap::Args, Debug)]
pub struct PlayerArgs {
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// Robot name the recording is played as.
    #[arg(long, value_name = "NAME", default_value = "creator")]
    pub robot: String,
    /// Print the reply as JSON.
    #[arg(long)]
    pub json: bool,
    #[command(subcommand)]
    pub action: PlayerCmd,
}

#[derive(clap::Subcommand, Debug, Clone, Copy)]
pub enum PlayerCmd {
    /// The player's state.
    Status,
    Pause,
    Resume,
    /// Move to S seconds after the recording's first sample.
    Seek {
        #[arg(value_name = "S")]
        seconds: f64,
    },
    /// Play at X times real time (0: as fast as possible).
    Rate {
        #[arg(value_name = "X")]
        rate: f64,
    },
}

fn request(c: PlayerCmd) -> PlayerRequest {
    match c {
        PlayerCmd::Status => PlayerRequest::new(PlayerAction::Status),
        PlayerCmd::Pause => PlayerRequest::new(PlayerAction::Pause),
        PlayerCmd::Resume => PlayerRequest::new(PlayerAction::Resume),
        PlayerCmd::Seek { seconds } => PlayerRequest::seek(seconds),
        PlayerCmd::Rate { rate } => PlayerRequest::rate(rate),
    }
}

pub fn run(a: PlayerArgs) -> Result<()> {
    let config = a.zenoh.build(cdpr_zenoh::Role::Client)?;
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| anyhow::anyhow!("cannot open the Zenoh session: {e}"))?;
    let req = request(a.action);
    let r = cdpr_record::zplay::player_query(&session, &a.robot, &req, Duration::from_secs(3))
        .with_context(|| format!("player of `{}`", a.robot))?;
    let _ = session.close().wait();
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "{}: {} at {:.3} / {:.3} s, rate {}, pass {}{}; published {} telemetry, {} events",
            r.robot,
            if r.paused { "paused" } else { "playing" },
            r.position_s,
            r.duration_s,
            if r.rate == 0.0 {
                "max".to_string()
            } else {
                r.rate.to_string()
            },
            r.passes,
            if r.looped { " (looping)" } else { "" },
            r.telemetry_published,
            r.events_published
        );
    }
    Ok(())
}
