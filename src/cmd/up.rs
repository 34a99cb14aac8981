//! `cdpr up`: the whole system on the simulated robot, from one command.
//!
//! The core, the simulated drives and the bridge run as child processes of this one (the
//! same `cdpr` binary), exactly as they would on a robot, so nothing here is a special
//! in-process mode: what `up` runs is what the tests and a real deployment run. The TUI
//! (or, with `--headless`, a line saying where to connect) runs in this process. Ctrl-C,
//! SIGTERM or `q` stops everything; a child that dies stops the rest and says which.

use crate::args::{ConfigArg, ZenohArgs};
use crate::cmd::core::PREFIX_ENV;
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(clap::Args, Debug)]
pub struct UpArgs {
    #[command(flatten)]
    pub config: ConfigArg,
    /// No terminal UI: print where to connect and run until Ctrl-C / SIGTERM.
    #[arg(long)]
    pub headless: bool,
    /// Zenoh endpoint the bridge listens on.
    #[arg(short = 'l', long = "listen", value_name = "ENDPOINT", default_value = cdpr_zenoh::DEFAULT_ENDPOINT)]
    pub listen: String,
    /// A Zenoh JSON5 config for the bridge (replaces the loopback default; see configs/zenoh/).
    #[arg(long = "zenoh-config", value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Core loop rate.
    #[arg(long, value_name = "HZ", default_value_t = 1000.0)]
    pub rate: f64,
    /// The core's control law: `kinetostatic`, `task` (the operator drives the sphere
    /// centre and the sphere's absolute orientation) or `plain`.
    #[arg(long, default_value = "kinetostatic")]
    pub controller: cdpr_model::control::ControllerKind,
    /// Bench mode: the simulated plate is clamped level on a support at x,y,z (m), as for
    /// the paper's Trajectory 1; only the sphere turns, plate motion is refused
    /// (`plate_on_support`). Passed to the core and the simulated drive.
    #[arg(long, value_name = "X,Y,Z")]
    pub support: Option<String>,
    /// Trajectory directory for the core (`*.toml`, named by file stem). Default: the
    /// built-in ones (`trajectory1`-`3`, `workspace-tour`).
    #[arg(long, value_name = "DIR")]
    pub trajectories: Option<std::path::PathBuf>,
    /// iceoryx2 prefix (isolates parallel systems on one machine).
    #[arg(long, value_name = "PREFIX")]
    pub iceoryx_prefix: Option<String>,
    /// Record the whole session (every stream, MCAP) into FILE; see `cdpr info`, `play`,
    /// `replay`.
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Serve the robot live to the Foxglove app from the bridge (see `cdpr bridge
    /// --foxglove`); bare `--foxglove` binds 127.0.0.1:8765, this machine only.
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1, default_missing_value = cdpr_foxglove::DEFAULT_ADDR)]
    pub foxglove: Option<String>,
    #[command(flatten)]
    pub ros2: crate::cmd::bridge::Ros2Args,
    /// Where the children's logs go (default: a new directory under the system temp dir).
    #[arg(long, value_name = "DIR")]
    pub log_dir: Option<PathBuf>,
}

struct Proc {
    name: &'static str,
    child: Child,
}

struct System {
    procs: Vec<Proc>,
    log_dir: PathBuf,
}

impl System {
    fn spawn(a: &UpArgs, prefix: &str) -> Result<Self> {
        let exe = std::env::current_exe().context("locating the cdpr binary")?;
        let log_dir = match &a.log_dir {
            Some(d) => d.clone(),
            None => std::env::temp_dir().join(format!("cdpr-up-{}", std::process::id())),
        };
        std::fs::create_dir_all(&log_dir).with_context(|| format!("log dir {}", log_dir.display()))?;
        let config: Vec<String> = match &a.config.config {
            Some(p) => vec!["--config".into(), p.display().to_string()],
            None => vec![],
        };
        let rate = a.rate.to_string();
        let mut bridge = vec!["bridge".to_string()];
        match &a.zenoh_config {
            Some(z) => bridge.extend(["--zenoh-config".into(), z.display().to_string()]),
            None => bridge.extend(["--listen".into(), a.listen.clone()]),
        }
        if let Some(addr) = &a.foxglove {
            bridge.extend(["--foxglove".into(), addr.clone()]);
        }
        bridge.extend(a.ros2.to_args());
        // The bridge lists the core's trajectories (`cdpr teleop trajectories`).
        if let Some(d) = &a.trajectories {
            bridge.extend(["--trajectories".into(), d.display().to_string()]);
        }
        let controller = a.controller.as_str().to_string();
        let support: Vec<String> = match &a.support {
            Some(s) => vec!["--support".into(), s.clone()],
            None => vec![],
        };
        let trajectories: Vec<String> = match &a.trajectories {
            Some(d) => vec!["--trajectories".into(), d.display().to_string()],
            None => vec![],
        };
        let mut plan: Vec<(&'static str, Vec<String>)> = Vec::new();
        // The recorder first, so that it sees the core's first tick (`cdpr replay` needs
        // the whole session to reproduce it bit for bit).
        if let Some(f) = &a.record {
            plan.push((
                "record",
                vec!["record".into(), "--out".into(), f.display().to_string()],
            ));
        }
        plan.extend([
            (
                "core",
                vec![
                    "core".into(),
                    "--rate".into(),
                    rate.clone(),
                    "--controller".into(),
                    controller.clone(),
                ]
                .into_iter()
                .chain(support.iter().cloned())
                .chain(trajectories)
                .collect(),
            ),
            (
                "sim",
                vec![
                    "sim".into(),
                    "--rate".into(),
                    rate,
                    "--controller".into(),
                    controller,
                ]
                .into_iter()
                .chain(support)
                .collect(),
            ),
            ("bridge", bridge),
        ]);
        let mut sys = System {
            procs: Vec::new(),
            log_dir,
        };
        for (name, mut args) in plan {
            args.extend(config.iter().cloned());
            args.extend(["--iceoryx-prefix".into(), prefix.to_string()]);
            let log = std::fs::File::create(sys.log_dir.join(format!("{name}.log")))?;
            let mut cmd = Command::new(&exe);
            stop_with_parent(&mut cmd);
            let child = cmd
                .args(&args)
                .stdin(Stdio::null())
                .stdout(log.try_clone()?)
                .stderr(log)
                .env(
                    "RUST_LOG",
                    std::env::var("RUST_LOG").unwrap_or_else(|_| "info".into()),
                )
                .spawn()
                .with_context(|| format!("starting `cdpr {}`", args.join(" ")))?;
            tracing::info!(name, pid = child.id(), "started");
            sys.procs.push(Proc { name, child });
            if name == "record" {
                sys.wait_for_log("record", "recording")?;
            }
        }
        Ok(sys)
    }

    /// Waits until `name`'s log contains `text` (bounded), failing if it exits first.
    fn wait_for_log(&mut self, name: &str, text: &str) -> Result<()> {
        let end = Instant::now() + Duration::from_secs(30);
        while Instant::now() < end {
            if self.log_tail(name).contains(text) {
                return Ok(());
            }
            if let Some((n, status)) = self.exited() {
                bail!(
                    "`cdpr {n}` exited ({status}) while starting:\n{}",
                    self.log_tail(n)
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        bail!("`cdpr {name}` did not start in 30 s:\n{}", self.log_tail(name))
    }

    /// The first child that has exited, with its status.
    fn exited(&mut self) -> Option<(&'static str, std::process::ExitStatus)> {
        self.procs
            .iter_mut()
            .find_map(|p| p.child.try_wait().ok().flatten().map(|s| (p.name, s)))
    }

    fn log_tail(&self, name: &str) -> String {
        let text = std::fs::read_to_string(self.log_dir.join(format!("{name}.log"))).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(8)..].join("\n")
    }

    /// SIGTERM to every child, then SIGKILL to any still running after `grace`. The
    /// recorder goes last, so that it records the others' final samples.
    fn stop(&mut self, grace: Duration) {
        let (mut rec, mut rest): (Vec<Proc>, Vec<Proc>) =
            self.procs.drain(..).partition(|p| p.name == "record");
        terminate(&mut rest, grace);
        terminate(&mut rec, grace);
    }
}

/// Makes the child receive SIGTERM when this process dies, however it dies (SIGKILL
/// included): it then stops as on Ctrl-C, the core bringing the robot to rest and braking,
/// instead of running on under init. Linux `PR_SET_PDEATHSIG`; the
/// signal is tied to the thread that spawned, which is this process's main thread.
fn stop_with_parent(cmd: &mut Command) {
    use std::os::unix::process::CommandExt;
    // SAFETY: getpid(2) is async-signal-safe.
    let parent = unsafe { libc::getpid() };
    // SAFETY: the closure runs in the forked child before exec and calls only
    // async-signal-safe functions (prctl, getppid, raise), allocating nothing.
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong, 0, 0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The parent may have died between fork and prctl: then no signal would come.
            if libc::getppid() != parent {
                libc::raise(libc::SIGTERM);
            }
            Ok(())
        });
    }
}

/// Refuses to start beside a live system of the same robot on the same iceoryx2 prefix:
/// its core would fight ours over the drive, and our TUI would show its telemetry.
fn refuse_beside_live_system(robot: &str, names: &cdpr_rt::msgs::ServiceNames, prefix: &str) -> Result<()> {
    let config = cdpr_rt::ipc::config(Some(prefix))?;
    for role in [cdpr_rt::run::CORE_NODE, cdpr_rt::run::DRIVE_NODE] {
        let name = cdpr_rt::run::node_name(role, names);
        let n = cdpr_rt::ipc::live_nodes(&name, &config)?;
        if n > 0 {
            bail!(
                "a cdpr system for robot `{robot}` is already running on iceoryx2 prefix `{prefix}` \
                 ({n} live `{name}` node{}); stop it first, or start this one with another \
                 --iceoryx-prefix",
                if n == 1 { "" } else { "s" }
            );
        }
    }
    Ok(())
}

/// Stops `procs` (and reaps them: each pid is signalled only while it is still our child).
fn terminate(procs: &mut [Proc], grace: Duration) {
    for p in procs.iter_mut() {
        if p.child.try_wait().ok().flatten().is_none() {
            // SAFETY: kill(2) on a child we spawned and have not reaped (try_wait just
            // said it is still running), so the pid cannot have been reused.
            unsafe {
                libc::kill(p.child.id() as libc::pid_t, libc::SIGTERM);
            }
        }
    }
    let end = Instant::now() + grace;
    for p in procs.iter_mut() {
        while Instant::now() < end && p.child.try_wait().ok().flatten().is_none() {
            std::thread::sleep(Duration::from_millis(20));
        }
        if p.child.try_wait().ok().flatten().is_none() {
            tracing::warn!(name = p.name, "did not stop in time: killing");
            let _ = p.child.kill();
        }
        let _ = p.child.wait();
    }
}

impl Drop for System {
    fn drop(&mut self) {
        self.stop(Duration::from_secs(3));
    }
}

/// Waits until telemetry reaches Zenoh: the core is up, the sim feeds it and the bridge
/// serves it, which is what "ready" means to anyone connecting. (Zenoh rather than a local
/// iceoryx2 node, so that this process leaves SIGINT/SIGTERM to its own handler.)
fn wait_for_telemetry(sys: &mut System, robot: &str, endpoint: &str) -> Result<()> {
    let config = cdpr_zenoh::ZenohOptions::connect_to(endpoint).build(cdpr_zenoh::Role::Client)?;
    let client = cdpr_zenoh::Client::connect(config, robot, None)?;
    let state = client.state()?;
    let end = Instant::now() + Duration::from_secs(60);
    while Instant::now() < end {
        if let Some((name, status)) = sys.exited() {
            bail!(
                "`cdpr {name}` exited ({status}) while starting; its log ({}):\n{}",
                sys.log_dir.join(format!("{name}.log")).display(),
                sys.log_tail(name)
            );
        }
        if state
            .recv_timeout(Duration::from_millis(100))
            .is_some_and(|t| t.estimate_valid)
        {
            return Ok(());
        }
    }
    bail!(
        "no telemetry on Zenoh after 60 s; logs in {}",
        sys.log_dir.display()
    )
}

/// When the terminal goes away (SIGHUP: the window closed, the SSH link dropped), the UI
/// thread can be stuck inside crossterm's event poll, which spins on a hung-up tty and never
/// returns to look at the stop flag. So once `stop` is set, this thread gives the UI 2 s to
/// return; if it has not, it stops the children itself (SIGTERM, then SIGKILL after 3 s)
/// and exits the process.
static UI_RETURNED: AtomicBool = AtomicBool::new(false);

fn hangup_watchdog(stop: &Arc<AtomicBool>, pids: Vec<u32>) {
    let stop = stop.clone();
    std::thread::spawn(move || {
        while !stop.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(100));
        }
        std::thread::sleep(Duration::from_secs(2));
        if UI_RETURNED.load(Ordering::SeqCst) {
            // The main thread is stopping the children in order (the recorder last).
            return;
        }
        let alive = |pid: u32| std::path::Path::new(&format!("/proc/{pid}")).exists();
        for &pid in &pids {
            // SAFETY: kill(2) on our own children; they are not reaped while the main
            // thread is stuck, so the pids cannot have been reused.
            unsafe {
                libc::kill(pid as libc::pid_t, libc::SIGTERM);
            }
        }
        let end = Instant::now() + Duration::from_secs(3);
        while Instant::now() < end && pids.iter().any(|&p| alive(p)) {
            std::thread::sleep(Duration::from_millis(50));
        }
        for &pid in &pids {
            // SAFETY: as above.
            unsafe {
                libc::kill(pid as libc::pid_t, libc::SIGKILL);
            }
        }
        std::process::exit(0);
    });
}

pub fn run(a: UpArgs) -> Result<()> {
    anyhow::ensure!(
        a.rate.is_finite() && a.rate > 0.0,
        "--rate must be a positive number"
    );
    if let Some(addr) = &a.foxglove {
        cdpr_foxglove::live::parse_addr(addr).context("--foxglove")?;
    }
    let robot = a.config.load()?;
    a.ros2.config(&robot.name)?;
    let names = cdpr_rt::msgs::ServiceNames::new(&robot.name)?;
    // The prefix is shared with `cdpr tui` run from another terminal unless one is given.
    let prefix = a
        .iceoryx_prefix
        .clone()
        .or_else(|| std::env::var(PREFIX_ENV).ok())
        .unwrap_or_else(|| "iox2_".to_string());
    let stop = Arc::new(AtomicBool::new(false));
    {
        let s = stop.clone();
        ctrlc::set_handler(move || s.store(true, Ordering::SeqCst))
            .context("installing the Ctrl-C handler")?;
    }
    refuse_beside_live_system(&robot.name, &names, &prefix)?;
    let mut sys = System::spawn(&a, &prefix)?;
    // With a Zenoh config of its own the bridge listens where that file says; cdpr's
    // default endpoint is the best guess for reaching it from here.
    let local = if a.zenoh_config.is_some() {
        cdpr_zenoh::DEFAULT_ENDPOINT.to_string()
    } else {
        a.listen.clone()
    };
    wait_for_telemetry(&mut sys, names.robot(), &local)?;
    let endpoint = local.clone();
    if a.headless {
        println!(
            "cdpr up: robot `{}` running (core {} Hz + simulated drives + Zenoh bridge on {endpoint}).",
            robot.name, a.rate
        );
        println!("  watch:    cdpr tui --remote {endpoint}");
        println!("  drive:    cdpr teleop -e {endpoint} velocity --linear 0.05,0,0 --for 2");
        if let Some(f) = &a.record {
            println!("  recording: {} (cdpr info / play / replay)", f.display());
        }
        if let Some(addr) = &a.foxglove {
            println!("  3-D view: Foxglove app → Open connection → Foxglove WebSocket → ws://{addr}");
        }
        if a.ros2.ros2 {
            println!(
                "  ROS 2:    node cdpr_{} (rmw_zenoh, domain {}): ros2 topic list; see docs/ros2.md",
                robot.name, a.ros2.ros_domain
            );
        }
        println!("  logs:     {}", sys.log_dir.display());
        println!("  Ctrl-C stops everything.");
        while !stop.load(Ordering::SeqCst) {
            if let Some((name, status)) = sys.exited() {
                std::thread::sleep(Duration::from_millis(200));
                if stop.load(Ordering::SeqCst) {
                    break;
                }
                bail!(
                    "`cdpr {name}` exited unexpectedly ({status}); its log:\n{}",
                    sys.log_tail(name)
                );
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    } else {
        let zenoh = ZenohArgs {
            connect: vec![local],
            ..ZenohArgs::default()
        };
        hangup_watchdog(&stop, sys.procs.iter().map(|p| p.child.id()).collect());
        let ui = crate::cmd::tui::run_local(&robot, &names, &prefix, Some(&zenoh), "tui", stop.clone());
        UI_RETURNED.store(true, Ordering::SeqCst);
        ui?;
    }
    eprintln!("cdpr up: stopping");
    sys.stop(Duration::from_secs(3));
    eprintln!("cdpr up: stopped; logs in {}", sys.log_dir.display());
    Ok(())
}
