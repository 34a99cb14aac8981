//! `cdpr teleop`: a scripted remote operator over Zenoh (and `keys`, the keyboard console).
//!
//! Every motion command acquires control first, keeps the lease renewed while it runs,
//! re-sends its command at 20 Hz (the core stops on a 200 ms command watchdog, so a
//! remote operator's command is also its heartbeat), then holds and releases control.

use crate::args::{parse_floats, ZenohArgs};
use anyhow::{bail, Context, Result};
use cdpr_json::{CommandKind, EventJson, PoseCheckRequest, PoseCommand, TelemetryJson, TrajectoryCommand};
use cdpr_zenoh::{Client, Role};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(clap::Args, Debug)]
pub struct TeleopArgs {
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// Robot name (its keys are cdpr/<NAME>/...).
    #[arg(long, value_name = "NAME", default_value = "creator")]
    pub robot: String,
    /// Operator id: 1-16 characters of A-Z a-z 0-9 _ -.
    #[arg(long, value_name = "ID", default_value = "teleop")]
    pub operator: String,
    /// Control lease to ask for, seconds.
    #[arg(long, value_name = "S", default_value_t = 2.0)]
    pub lease: f64,
    /// Print JSON (one object per line) instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(subcommand)]
    pub action: Action,
}

#[derive(clap::Subcommand, Debug)]
pub enum Action {
    /// Print the robot's status (safety state, holder, counters).
    Status,
    /// Print the robot config the bridge serves.
    Config,
    /// Ask whether the plate can go to X,Y,Z.
    Check { position: String },
    /// Print telemetry (and events) for a while.
    Watch {
        #[arg(long = "for", value_name = "S", default_value_t = 5.0)]
        duration: f64,
    },
    /// Drive with a plate velocity and a sphere rate for a while, then hold.
    Velocity {
        #[arg(long, value_name = "VX,VY,VZ", default_value = "0,0,0")]
        linear: String,
        #[arg(long, value_name = "WX,WY,WZ", default_value = "0,0,0")]
        sphere: String,
        #[arg(long = "for", value_name = "S", default_value_t = 2.0)]
        duration: f64,
    },
    /// Go to a plate position in DURATION seconds.
    Pose {
        position: String,
        #[arg(long, value_name = "S", default_value_t = 3.0)]
        duration: f64,
    },
    /// List the trajectories the robot can play (name, duration).
    Trajectories,
    /// Play a trajectory the core knows by name (see `trajectories`).
    Trajectory {
        name: String,
        #[arg(long = "for", value_name = "S", default_value_t = 30.0)]
        duration: f64,
    },
    /// Controlled stop.
    Hold,
    /// Emergency stop (obeyed from any operator; latches until reset).
    Estop,
    /// Clear a latched e-stop or fault.
    Reset,
    /// Keyboard teleop in the terminal UI, with a dead-man key.
    Keys,
}

pub fn run(a: TeleopArgs) -> Result<()> {
    anyhow::ensure!(
        a.lease.is_finite() && a.lease > 0.0,
        "--lease must be a positive number"
    );
    if matches!(a.action, Action::Keys) {
        return crate::cmd::tui::run_remote_console(&a.zenoh, &a.robot, &a.operator);
    }
    let config = a.zenoh.build(Role::Client)?;
    let client = Arc::new(Client::connect(config, &a.robot, Some(&a.operator))?);
    match &a.action {
        Action::Status => print(&a, &client.status()?),
        Action::Config => {
            let c = client.config()?;
            if a.json {
                print(&a, &c)
            } else {
                print!("{}", c.toml);
                Ok(())
            }
        }
        Action::Trajectories => {
            let c = client.config()?;
            if a.json {
                return print(&a, &c.trajectories);
            }
            if c.trajectories.is_empty() {
                println!(
                    "robot `{}` lists no trajectories (a recording plays, or an older bridge)",
                    c.robot
                );
            }
            for t in &c.trajectories {
                println!("{:<24} {:>7.1} s", t.name, t.duration_s);
            }
            Ok(())
        }
        Action::Check { position } => {
            let p = parse_floats::<3>(position, "position")?;
            let r = client.check(&PoseCheckRequest {
                position: p,
                orientation: None,
            })?;
            print(&a, &r)
        }
        Action::Watch { duration } => watch(&a, &client, *duration),
        Action::Velocity {
            linear,
            sphere,
            duration,
        } => {
            let v = parse_floats::<3>(linear, "--linear")?;
            let w = parse_floats::<3>(sphere, "--sphere")?;
            drive(&a, &client, *duration, |c| c.velocity(v, w))
        }
        Action::Pose { position, duration } => {
            let p = parse_floats::<3>(position, "position")?;
            let cmd = PoseCommand {
                operator: a.operator.clone(),
                seq: None,
                position: p,
                plate_orientation: None,
                sphere_orientation: None,
                duration_s: *duration,
            };
            drive(&a, &client, duration + 1.0, |c| {
                c.put_command(CommandKind::Pose, &cmd)
            })
        }
        Action::Trajectory { name, duration } => {
            let cmd = TrajectoryCommand {
                operator: a.operator.clone(),
                seq: None,
                name: name.clone(),
            };
            drive(&a, &client, *duration, |c| {
                c.put_command(CommandKind::Trajectory, &cmd)
            })
        }
        Action::Hold => once(&client, |c| c.hold()),
        Action::Estop => {
            client.estop()?;
            eprintln!("e-stop sent");
            Ok(())
        }
        Action::Reset => once(&client, |c| c.reset()),
        Action::Keys => unreachable!("handled above"),
    }
}

fn print<T: serde::Serialize + std::fmt::Debug>(a: &TeleopArgs, v: &T) -> Result<()> {
    if a.json {
        println!("{}", serde_json::to_string(v)?);
    } else {
        println!("{}", serde_json::to_string_pretty(v)?);
    }
    Ok(())
}

fn once(client: &Arc<Client>, f: impl Fn(&Client) -> Result<(), cdpr_zenoh::ClientError>) -> Result<()> {
    let guard = client.keep_control(2.0).context("acquiring control")?;
    f(client)?;
    // Let the bridge forward it before control is released.
    std::thread::sleep(Duration::from_millis(100));
    drop(guard);
    Ok(())
}

fn line(t: &TelemetryJson) -> String {
    let p = t.estimated_position;
    let c = t.commanded_position;
    let v3 = |v: [f64; 3]| format!("[{:+.3} {:+.3} {:+.3}]", v[0], v[1], v[2]);
    let measured = t.sphere_rate_measured.map_or("(no IMU)".to_string(), v3);
    format!(
        "seq {:>8}  {:<13} cmd [{:+.3} {:+.3} {:+.3}]  est [{:+.3} {:+.3} {:+.3}]  theta_e {:5.2}°  margin {:6.1} N  sphere rad/s des {} meas {}",
        t.sequence,
        t.safety_state,
        c[0],
        c[1],
        c[2],
        p[0],
        p[1],
        p[2],
        t.theta_e.to_degrees(),
        t.tension_margin,
        v3(t.sphere_rate_desired),
        measured
    )
}

/// What an event changed, for people: `mode velocity -> hold`, `safety ok -> stopping`.
fn transition(e: &EventJson) -> String {
    let mut parts = Vec::new();
    if let (Some(from), Some(to)) = (&e.previous_mode, &e.mode) {
        parts.push(format!("mode {from} -> {to}"));
    }
    if let (Some(from), Some(to)) = (&e.previous_safety_state, &e.safety_state) {
        parts.push(format!("safety {from} -> {to}"));
    }
    parts.join(", ")
}

/// Prints events and a telemetry line. A stdout that went away (`| head -1`) is an
/// error of kind `BrokenPipe`, for the caller to end quietly on.
fn report(a: &TeleopArgs, t: Option<&TelemetryJson>, events: &[EventJson]) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    for e in events {
        if a.json {
            writeln!(out, "{}", serde_json::json!({ "event": e }))?;
        } else {
            let msg = e.message.clone().unwrap_or_default();
            let change = transition(e);
            let sep = if change.is_empty() || msg.is_empty() {
                ""
            } else {
                "; "
            };
            eprintln!("event: {} ({}) {change}{sep}{msg}", e.kind, e.reason);
        }
    }
    if let Some(t) = t {
        if a.json {
            writeln!(out, "{}", serde_json::json!({ "state": t }))?;
        } else {
            writeln!(out, "{}", line(t))?;
        }
    }
    out.flush()
}

fn broken_pipe(e: &std::io::Error) -> bool {
    e.kind() == std::io::ErrorKind::BrokenPipe
}

fn watch(a: &TeleopArgs, client: &Client, duration: f64) -> Result<()> {
    anyhow::ensure!(
        duration.is_finite() && duration > 0.0,
        "--for must be a positive number"
    );
    let state = client.state()?;
    let events = client.events()?;
    let end = Instant::now() + Duration::from_secs_f64(duration);
    let mut seen = 0u64;
    let mut last_print = Instant::now() - Duration::from_secs(1);
    while Instant::now() < end {
        let t = state.recv_timeout(Duration::from_millis(100));
        seen += t.is_some() as u64;
        let ev = events.drain();
        let due = last_print.elapsed() >= Duration::from_millis(200) || a.json;
        if due || !ev.is_empty() {
            match report(a, t.as_ref().filter(|_| due), &ev) {
                // Nobody reads any more (`| head -1`): done, quietly.
                Err(e) if broken_pipe(&e) => return Ok(()),
                r => r.context("writing to stdout")?,
            }
            if due && t.is_some() {
                last_print = Instant::now();
            }
        }
    }
    if seen == 0 {
        bail!("no telemetry from robot `{}` in {duration} s", a.robot);
    }
    Ok(())
}

fn drive(
    a: &TeleopArgs,
    client: &Arc<Client>,
    duration: f64,
    send: impl Fn(&Client) -> Result<(), cdpr_zenoh::ClientError>,
) -> Result<()> {
    anyhow::ensure!(
        duration.is_finite() && duration > 0.0,
        "--for/--duration must be a positive number"
    );
    let state = client.state()?;
    let events = client.events()?;
    let guard = client.keep_control(a.lease).context("acquiring control")?;
    let end = Instant::now() + Duration::from_secs_f64(duration);
    let mut last_print = Instant::now() - Duration::from_secs(1);
    let mut latest = None;
    // Whether stdout is still read: a closed pipe ends the printing, not the motion asked
    // for (which stops at its end as always).
    let mut printing = true;
    while Instant::now() < end {
        send(client)?;
        std::thread::sleep(Duration::from_millis(50));
        if let Some(t) = state.drain().pop() {
            latest = Some(t);
        }
        let ev = events.drain();
        // A refusal of our own command ends the run with an error: the robot will not do
        // what was asked, and a script must see that in the exit status.
        let refused = ev
            .iter()
            .find(|e| e.kind == "command_rejected" && e.source_id.as_deref() == Some(a.operator.as_str()))
            .cloned();
        let due = last_print.elapsed() >= Duration::from_millis(250);
        if printing && (due || !ev.is_empty()) {
            match report(a, latest.as_ref().filter(|_| due), &ev) {
                Err(e) if broken_pipe(&e) => printing = false,
                r => r.context("writing to stdout")?,
            }
            if due {
                last_print = Instant::now();
            }
        }
        if let Some(e) = refused {
            // Hold is never refused for a motion reason; it is only courtesy here.
            let _ = client.hold();
            drop(guard);
            let field = e.field.map(|f| format!(" `{f}`")).unwrap_or_default();
            let msg = e.message.map(|m| format!(": {m}")).unwrap_or_default();
            bail!("the robot refused the command{field} ({}){msg}", e.reason);
        }
    }
    client.hold()?;
    std::thread::sleep(Duration::from_millis(100));
    drop(guard);
    if printing {
        match report(a, latest.as_ref(), &events.drain()) {
            Err(e) if broken_pipe(&e) => {}
            r => r.context("writing to stdout")?,
        }
    }
    Ok(())
}
