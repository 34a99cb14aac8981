//! `cdpr play FILE`: recorded telemetry and events back onto the iceoryx2 services (or,
//! `--to zenoh`, onto the bridge's Zenoh keys, with the player's control queryable), with
//! `Telemetry::PLAYBACK` set (see `cdpr_record::play` and `cdpr_record::zplay`). Never
//! setpoints or commands.
//!
//! `--rate X` scales the recorded timing (2: twice as fast); `--rate max` (or 0) publishes
//! as fast as possible. `--loop` repeats until SIGINT/SIGTERM.
//!
//! `--tui`: the player runs on a thread (with its own node: iceoryx2 ports are not `Send`)
//! and the terminal UI in player mode on this one, reading the played telemetry on the same
//! prefix; its space / arrow keys go to the player over a channel ([`PlayerSink`]), every
//! other command is refused. Quitting the UI stops the player. `--paused` starts paused
//! (with `--tui`, or with `--to zenoh`, resumed by a query: `cdpr player resume`).

use crate::args::ZenohArgs;
use anyhow::{Context, Result};
use cdpr_model::Robot;
use cdpr_record::play::{play, play_controlled, Control, IceoryxSink, PlayOptions, PlayStats, PlayerCommand};
use cdpr_record::ports::PlayerPorts;
use cdpr_record::reader::Recording;
use cdpr_rt::msgs::{ServiceNames, Stream};
use cdpr_tui::{CommandSink, Outgoing, PlayerControl, SourceError};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};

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
    /// Show the terminal UI in player mode: space pauses, left/right seek, up/down rate.
    #[arg(long)]
    pub tui: bool,
    /// Start paused (with --tui, or --to zenoh: resume with `cdpr player resume`).
    #[arg(long)]
    pub paused: bool,
    /// Where to play: the local iceoryx2 services, or the Zenoh keys of a bridge
    /// (`state`, `tensions`, `events`, plus the `player/control` queryable).
    #[arg(long, value_parser = ["iceoryx2", "zenoh"], default_value = "iceoryx2")]
    pub to: String,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// The UI's commands, for a recording: player requests go to the player thread, anything
/// else is refused.
#[derive(Debug)]
pub struct PlayerSink(pub mpsc::Sender<Control>);

/// The played telemetry, plus the player's report of itself five times a second (position,
/// duration, paused, rate) for the UI's player line and header.
struct WithPlayerStatus {
    ice: cdpr_tui::IceoryxSource,
    control: mpsc::Sender<Control>,
    reply_tx: mpsc::Sender<cdpr_record::play::PlayerState>,
    replies: mpsc::Receiver<cdpr_record::play::PlayerState>,
    next: std::time::Instant,
}

impl cdpr_tui::DataSource for WithPlayerStatus {
    fn poll(&mut self, out: &mut Vec<cdpr_tui::Update>) -> Result<(), SourceError> {
        self.ice.poll(out)?;
        while let Ok(s) = self.replies.try_recv() {
            out.push(cdpr_tui::Update::Player(cdpr_tui::PlayerStatus {
                position_s: s.position_s,
                duration_s: s.duration_s,
                rate: s.rate,
                paused: s.paused,
            }));
        }
        let now = std::time::Instant::now();
        if now >= self.next {
            self.next = now + std::time::Duration::from_millis(200);
            let _ = self.control.send(Control {
                command: PlayerCommand::Status,
                reply: Some(self.reply_tx.clone()),
            });
        }
        Ok(())
    }

    fn describe(&self) -> String {
        self.ice.describe()
    }
}

impl CommandSink for PlayerSink {
    fn send(&mut self, o: &Outgoing) -> Result<(), SourceError> {
        let c = match o {
            Outgoing::Player(PlayerControl::TogglePause) => PlayerCommand::TogglePause,
            Outgoing::Player(PlayerControl::SetRate(r)) => PlayerCommand::SetRate(*r),
            Outgoing::Player(PlayerControl::Seek(s)) => PlayerCommand::Seek(*s),
            _ => return Err(SourceError::Other("a recording cannot be commanded".into())),
        };
        self.0
            .send(c.into())
            .map_err(|_| SourceError::Other("the player has stopped".into()))
    }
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
    let zenoh = a.to == "zenoh";
    anyhow::ensure!(
        !(zenoh && a.tui),
        "--tui plays onto iceoryx2: not with --to zenoh"
    );
    anyhow::ensure!(
        !a.paused || a.tui || zenoh,
        "--paused needs a way to resume: --tui, or --to zenoh (then `cdpr player resume`)"
    );
    let rec = Recording::open(&a.file).with_context(|| format!("reading {}", a.file.display()))?;
    if let Some(n) = rec.note() {
        eprintln!("cdpr play: {n}; playing up to there");
    }
    let robot = match &a.robot {
        Some(r) => r.clone(),
        None => rec
            .session()
            .get("robot")
            .cloned()
            .context("the recording names no robot: give --robot")?,
    };
    let names = ServiceNames::new(&robot).with_context(|| format!("robot name `{robot}`"))?;
    let span = match rec.time_range() {
        Some((f, l)) => l.saturating_sub(f) as f64 * 1e-9,
        None => 0.0,
    };
    anyhow::ensure!(
        a.start_offset.is_finite() && a.start_offset >= 0.0,
        "--start-offset {} must be a number of seconds >= 0",
        a.start_offset
    );
    // Starting past the end would publish nothing and look like success.
    anyhow::ensure!(
        a.start_offset == 0.0 || a.start_offset < span,
        "--start-offset {} s is past the end of the recording ({span:.1} s long): nothing to play",
        a.start_offset
    );
    eprintln!(
        "cdpr play: {} ({span:.1} s) as {robot} onto {} at rate {}{}{}",
        a.file.display(),
        a.to,
        if rate == 0.0 {
            "max".to_string()
        } else {
            rate.to_string()
        },
        if a.looped { ", looping" } else { "" },
        if a.paused { ", paused" } else { "" }
    );
    let opts = PlayOptions {
        rate,
        looped: a.looped,
        start_offset_s: a.start_offset,
        streams,
        start_paused: a.paused,
    };
    let model = || -> Result<(Robot, String)> {
        Ok(match rec.config_toml() {
            Some(toml) => (
                Robot::from_toml_str(toml, "the recording's robot.toml")?,
                toml.to_string(),
            ),
            None => (
                Robot::default_robot(),
                cdpr_model::geometry::config::DEFAULT_CONFIG_TOML.to_string(),
            ),
        })
    };
    let started = std::time::Instant::now();
    let st = if zenoh {
        let (m, toml) = model()?;
        run_zenoh(&rec, &a.zenoh, &robot, &m, &toml, &opts)?
    } else if a.tui {
        let prefix = a
            .iceoryx_prefix
            .clone()
            .or_else(|| std::env::var(PREFIX_ENV).ok());
        let ipc = cdpr_rt::ipc::config(prefix.as_deref())?;
        run_with_tui(&model()?.0, &names, &ipc, prefix.as_deref(), &rec, opts, rate)?
    } else {
        let prefix = a
            .iceoryx_prefix
            .clone()
            .or_else(|| std::env::var(PREFIX_ENV).ok());
        let ipc = cdpr_rt::ipc::config(prefix.as_deref())?;
        let node = cdpr_rt::ipc::node("cdpr-play", &ipc)?;
        let ports = PlayerPorts::open(&node, &names)?;
        eprintln!("cdpr play: playing");
        play(
            &rec,
            &mut IceoryxSink {
                node: &node,
                ports: &ports,
            },
            &opts,
        )?
    };
    if st.undecodable > 0 {
        eprintln!(
            "cdpr play: {} messages could not be decoded and were skipped",
            st.undecodable
        );
    }
    let wall = started.elapsed().as_secs_f64();
    eprintln!(
        "cdpr play: published {} telemetry, {} events in {} pass(es) in {wall:.3} s \
         ({:.1}x real time; the recording is {span:.1} s){}",
        st.telemetry,
        st.events,
        st.passes,
        (span - a.start_offset.max(0.0)).max(0.0) * st.passes as f64 / wall.max(1e-9),
        if st.interrupted { " (interrupted)" } else { "" }
    );
    Ok(())
}

/// `--to zenoh`: the bridge's keys and the player's queryables on one session; the
/// queries reach the play loop over the control channel; SIGINT/SIGTERM stop it.
fn run_zenoh(
    rec: &Recording,
    z: &ZenohArgs,
    robot: &str,
    model: &Robot,
    toml: &str,
    opts: &PlayOptions,
) -> Result<PlayStats> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || s.store(true, Ordering::Relaxed))
        .context("installing the SIGINT/SIGTERM handler")?;
    let (tx, rx) = mpsc::channel();
    let config = z.build(cdpr_zenoh::Role::Bridge)?;
    let mut sink = cdpr_record::zplay::ZenohSink::open(config, robot, model, toml, tx, stop)?;
    let listen = if z.zenoh_config.is_none() && z.listen.is_empty() {
        cdpr_zenoh::DEFAULT_ENDPOINT.to_string()
    } else {
        z.listen.join(",")
    };
    eprintln!(
        "cdpr play: playing on Zenoh ({listen}); control: {}",
        cdpr_zenoh::Keys::new(robot).player_control()
    );
    let st = play_controlled(rec, &mut sink, opts, Some(&rx));
    sink.close();
    Ok(st?)
}

/// The player on a thread, the UI in player mode here; returns when both are done.
fn run_with_tui(
    model: &Robot,
    names: &ServiceNames,
    ipc: &cdpr_rt::ipc::Config,
    prefix: Option<&str>,
    rec: &Recording,
    opts: PlayOptions,
    rate: f64,
) -> Result<PlayStats> {
    let (tx, rx) = mpsc::channel();
    let (ready_tx, ready_rx) = mpsc::sync_channel::<Result<(), String>>(1);
    let stop = Arc::new(AtomicBool::new(false));
    let paused = opts.start_paused;
    std::thread::scope(|scope| {
        let player = {
            let (names, ipc, stop) = (names.clone(), ipc.clone(), stop.clone());
            std::thread::Builder::new()
                .name("cdpr-play".into())
                .spawn_scoped(scope, move || -> Result<PlayStats> {
                    let opened = cdpr_rt::ipc::node("cdpr-play", &ipc)
                        .map_err(anyhow::Error::from)
                        .and_then(|n| Ok((PlayerPorts::open(&n, &names)?, n)));
                    let (ports, node) = match opened {
                        Ok(x) => x,
                        Err(e) => {
                            let _ = ready_tx.send(Err(format!("{e:#}")));
                            return Err(e);
                        }
                    };
                    let _ = ready_tx.send(Ok(()));
                    let mut sink = IceoryxSink {
                        node: &node,
                        ports: &ports,
                    };
                    let r = play_controlled(rec, &mut sink, &opts, Some(&rx));
                    // SIGINT/SIGTERM (or a failure) ends the UI too; a finished play leaves it up.
                    // (Quitting the UI closes the channel, which also ends the play "interrupted".)
                    if r.as_ref().map_or(true, |s| s.interrupted) {
                        stop.store(true, Ordering::Relaxed);
                    }
                    Ok(r?)
                })?
        };
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => anyhow::bail!("the player: {e}"),
            Err(_) => anyhow::bail!("the player thread ended before opening its ports"),
        }
        let ui = (|| -> Result<()> {
            let (reply_tx, replies) = mpsc::channel();
            // Holds a sender too: it drops with the UI, so quitting still stops the player.
            let mut source = WithPlayerStatus {
                ice: cdpr_tui::IceoryxSource::open_with_config(names, ipc, prefix.unwrap_or("default"))?,
                control: tx.clone(),
                reply_tx,
                replies,
                next: std::time::Instant::now(),
            };
            let mut state = cdpr_tui::AppState::new(model, cdpr_tui::Mode::Player);
            state.player.paused = paused;
            state.player.rate = if rate > 0.0 {
                rate.clamp(
                    cdpr_tui::action::PLAYER_RATE_MIN,
                    cdpr_tui::action::PLAYER_RATE_MAX,
                )
            } else {
                cdpr_tui::action::PLAYER_RATE_MAX
            };
            let mut sink = PlayerSink(tx);
            cdpr_tui::run(
                &mut source,
                &mut sink,
                state,
                cdpr_tui::RunOptions {
                    title: format!("cdpr play — {}", names.robot()),
                    mode: cdpr_tui::Mode::Player,
                    stop: stop.clone(),
                    ..cdpr_tui::RunOptions::default()
                },
            )?;
            Ok(())
        })();
        // The sink (the sender) is gone now: the player sees the channel close and stops.
        let played = player
            .join()
            .map_err(|_| anyhow::anyhow!("the player thread panicked"))?;
        ui?;
        played
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sink_forwards_player_requests_and_refuses_the_rest() {
        let (tx, rx) = mpsc::channel();
        let mut sink = PlayerSink(tx);
        sink.send(&Outgoing::Player(PlayerControl::TogglePause)).unwrap();
        sink.send(&Outgoing::Player(PlayerControl::SetRate(2.0))).unwrap();
        sink.send(&Outgoing::Player(PlayerControl::Seek(-5.0))).unwrap();
        let got: Vec<_> = rx.try_iter().map(|c| c.command).collect();
        assert_eq!(
            got,
            [
                PlayerCommand::TogglePause,
                PlayerCommand::SetRate(2.0),
                PlayerCommand::Seek(-5.0)
            ]
        );
        for o in [
            Outgoing::Estop,
            Outgoing::Hold,
            Outgoing::Acquire,
            Outgoing::Reset,
        ] {
            let e = sink.send(&o).unwrap_err();
            assert!(
                matches!(&e, SourceError::Other(m) if m == "a recording cannot be commanded"),
                "{e}"
            );
        }
        assert!(rx.try_recv().is_err());
        drop(rx);
        assert!(sink.send(&Outgoing::Player(PlayerControl::TogglePause)).is_err());
    }
}
