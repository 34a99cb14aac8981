//! `cdpr tui`: the terminal UI, reading telemetry locally over iceoryx2 or remotely over
//! Zenoh; with `--console` (and always inside `cdpr up`) it is also an operator console
//! whose commands go through the bridge's arbitration.

use crate::args::{ConfigArg, ZenohArgs};
use crate::cmd::core::PREFIX_ENV;
use anyhow::{Context, Result};
use cdpr_model::Robot;
use cdpr_rt::msgs::ServiceNames;
use cdpr_tui::remote::{ControlFeed, Link};
use cdpr_tui::{AppState, DataSource, IceoryxSource, Mode, NullSink, RunOptions, SourceError, Update};
use cdpr_zenoh::{Client, Role};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(clap::Args, Debug)]
pub struct TuiArgs {
    /// Robot config for the geometry (local mode; remote mode asks the bridge for it).
    #[command(flatten)]
    pub config: ConfigArg,
    /// Read over Zenoh instead of iceoryx2, from ENDPOINT (default tcp/127.0.0.1:7447), or
    /// as `--zenoh-config` / `-e` say.
    #[arg(long, value_name = "ENDPOINT", num_args = 0..=1, default_missing_value = cdpr_zenoh::DEFAULT_ENDPOINT)]
    pub remote: Option<String>,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// Operator console: acquire control with `c`, drive with the motion keys.
    #[arg(long)]
    pub console: bool,
    /// Operator id of the console.
    #[arg(long, value_name = "ID", default_value = "tui")]
    pub operator: String,
    /// Robot name (default: the config's name).
    #[arg(long, value_name = "NAME")]
    pub robot: Option<String>,
    /// iceoryx2 prefix of the local system (default: $CDPR_ICEORYX_PREFIX or iceoryx2's).
    #[arg(long, value_name = "PREFIX")]
    pub iceoryx_prefix: Option<String>,
}

/// Local data plus the Zenoh link's control reports.
struct LocalWithControl {
    ice: IceoryxSource,
    feed: Option<ControlFeed>,
}

impl DataSource for LocalWithControl {
    fn poll(&mut self, out: &mut Vec<Update>) -> Result<(), SourceError> {
        self.ice.poll(out)?;
        if let Some(f) = &self.feed {
            f.drain(out);
        }
        Ok(())
    }

    fn describe(&self) -> String {
        self.ice.describe()
    }
}

fn options(mode: Mode, title: String, stop: Arc<AtomicBool>) -> RunOptions {
    RunOptions {
        title,
        mode,
        stop,
        ..RunOptions::default()
    }
}

/// The UI on this host's iceoryx2 services; with `zenoh`, also the console over the bridge.
pub fn run_local(
    robot: &Robot,
    names: &ServiceNames,
    prefix: &str,
    zenoh: Option<&ZenohArgs>,
    operator: &str,
    stop: Arc<AtomicBool>,
) -> Result<()> {
    let ice = IceoryxSource::open(names, Some(prefix))?;
    let title = format!("cdpr — {}", names.robot());
    match zenoh {
        Some(z) => {
            let client = Client::connect(z.build(Role::Client)?, names.robot(), Some(operator))?;
            let Link { sink, feed, .. } = Link::new(client, false)?;
            let mut sink = sink;
            let mut source = LocalWithControl { ice, feed };
            let state = AppState::new(robot, Mode::Console);
            cdpr_tui::run(&mut source, &mut sink, state, options(Mode::Console, title, stop))?;
        }
        None => {
            let mut source = LocalWithControl { ice, feed: None };
            let state = AppState::new(robot, Mode::Monitor);
            cdpr_tui::run(
                &mut source,
                &mut NullSink,
                state,
                options(Mode::Monitor, title, stop),
            )?;
        }
    }
    Ok(())
}

/// The UI over Zenoh only: geometry from the bridge's `config` queryable.
fn run_remote(zenoh: &ZenohArgs, robot: &str, operator: Option<&str>, stop: Arc<AtomicBool>) -> Result<()> {
    let client = Client::connect(zenoh.build(Role::Client)?, robot, operator)?;
    let config = client
        .config()
        .with_context(|| format!("asking robot `{robot}` for its config"))?;
    let model = Robot::from_toml_str(&config.toml, &format!("the config of robot `{robot}`"))?;
    let mode = if operator.is_some() {
        Mode::Console
    } else {
        Mode::Monitor
    };
    let Link { source, sink, .. } = Link::new(client, true)?;
    let mut source = source.expect("a link with data has a source");
    let state = AppState::new(&model, mode);
    let title = format!("cdpr — {robot} (remote)");
    match mode {
        Mode::Console => {
            let mut sink = sink;
            cdpr_tui::run(&mut source, &mut sink, state, options(mode, title, stop))?
        }
        _ => cdpr_tui::run(&mut source, &mut NullSink, state, options(mode, title, stop))?,
    }
    Ok(())
}

/// `cdpr teleop keys`: the console over Zenoh.
pub fn run_remote_console(zenoh: &ZenohArgs, robot: &str, operator: &str) -> Result<()> {
    run_remote(zenoh, robot, Some(operator), stop_on_signals()?)
}

/// SIGTERM or SIGHUP (the window closed, the SSH link dropped) stop the UI. On a hung-up
/// terminal crossterm's event poll can spin without ever returning to look at the flag, so
/// 2 s after the signal a watchdog ends the process if the UI has not ended it first (a
/// standalone UI has no children to stop; `cdpr up` has its own watchdog for those).
fn stop_on_signals() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || s.store(true, Ordering::SeqCst)).context("installing the signal handler")?;
    let s = stop.clone();
    std::thread::spawn(move || {
        while !s.load(Ordering::SeqCst) {
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
        std::thread::sleep(std::time::Duration::from_secs(2));
        std::process::exit(0);
    });
    Ok(stop)
}

pub fn run(a: TuiArgs) -> Result<()> {
    let remote = a.remote.is_some() || a.zenoh.zenoh_config.is_some() || !a.zenoh.connect.is_empty();
    let operator = a.console.then_some(a.operator.as_str());
    if remote {
        let mut z = a.zenoh.clone();
        if let Some(ep) = &a.remote {
            z.connect.push(ep.clone());
        }
        let name = a.robot.clone().unwrap_or_else(|| Robot::default_robot().name);
        return run_remote(&z, &name, operator, stop_on_signals()?);
    }
    let robot = a.config.load()?;
    let name = a.robot.clone().unwrap_or_else(|| robot.name.clone());
    let names = ServiceNames::new(&name).with_context(|| format!("robot name `{name}`"))?;
    let prefix = a
        .iceoryx_prefix
        .clone()
        .or_else(|| std::env::var(PREFIX_ENV).ok())
        .unwrap_or_else(|| "iox2_".to_string());
    let zenoh = operator.map(|_| a.zenoh.clone());
    run_local(
        &robot,
        &names,
        &prefix,
        zenoh.as_ref(),
        &a.operator,
        stop_on_signals()?,
    )
}
