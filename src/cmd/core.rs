//! `cdpr core`: the real-time loop on the iceoryx2 services, until SIGINT/SIGTERM; and the
//! arguments every process on those services shares (`cdpr sim` uses them too).
//!
//! `--trajectories DIR`: every `*.toml` file directly in DIR is loaded and validated at
//! start, named by its file stem (`trajectory1.toml` is `trajectory1`); a `trajectory`
//! command names one of them. A file that does not load is an error at start. Without it,
//! the trajectories built into the binary ([`EMBEDDED_TRAJECTORIES`], those of
//! `configs/trajectories/`), wherever the core is started. `--rt` requests SCHED_FIFO (`--priority`),
//! mlockall and, with `--cpu N`, CPU N for the loop; each refusal is a warning and the loop
//! runs anyway (`cdpr_rt::rt`).

use crate::args::{parse_floats, ConfigArg};
use anyhow::{Context, Result};
use cdpr_model::control::trajectory::Trajectory;
use cdpr_model::control::ControllerKind;
use cdpr_model::sim::SimParams;
use cdpr_model::{Robot, Vector3};
use cdpr_rt::msgs::ServiceNames;
use cdpr_rt::rt::RtRequest;
use cdpr_rt::{CoreTick, TickConfig};
use std::path::{Path, PathBuf};

/// Environment variable giving the iceoryx2 prefix when `--iceoryx-prefix` is absent.
pub const PREFIX_ENV: &str = "CDPR_ICEORYX_PREFIX";

#[derive(clap::Args, Debug, Clone)]
pub struct ProcessArgs {
    #[command(flatten)]
    pub config: ConfigArg,
    /// Loop rate (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 1000.0)]
    pub rate: f64,
    /// Robot name of the services (`cdpr/<robot>/...`). Default: the config's robot name.
    #[arg(long, value_name = "NAME")]
    pub robot: Option<String>,
    /// Start (home) plate position x,y,z in metres. Default: the centre of the workspace box.
    #[arg(long, value_name = "X,Y,Z")]
    pub home: Option<String>,
    /// Bench mode: the plate is clamped level on a support (a stand) at x,y,z in metres, as
    /// for the paper's Trajectory 1, and this is home. `cdpr sim` holds its plate there;
    /// `cdpr core` commands the support pose, turns only the sphere, and refuses commands
    /// that would move the plate (`plate_on_support`). Give the same to both.
    #[arg(long, value_name = "X,Y,Z", conflicts_with = "home")]
    pub support: Option<String>,
    /// Control law: `kinetostatic` (least-tilt equilibrium, compensated wheels), `task` (the
    /// sphere is driven: commanded positions are the sphere centre's, the plate tilts under
    /// it, the sphere's absolute orientation follows the command) or `plain`.
    #[arg(long, default_value = "kinetostatic")]
    pub controller: ControllerKind,
    /// iceoryx2 prefix (a private namespace, e.g. for tests). Default: $CDPR_ICEORYX_PREFIX,
    /// else iceoryx2's global config.
    #[arg(long, value_name = "PREFIX")]
    pub iceoryx_prefix: Option<String>,
}

pub struct Process {
    pub robot: Robot,
    /// The config's `[sim]` (what `cdpr sim` simulates; checked for every process).
    pub plant: SimParams,
    pub names: ServiceNames,
    pub home: Vector3,
    /// Bench mode's support position (then also `home`).
    pub support: Option<Vector3>,
    pub config: cdpr_rt::ipc::Config,
}

impl ProcessArgs {
    pub fn resolve(&self) -> Result<Process> {
        anyhow::ensure!(
            self.rate.is_finite() && self.rate > 0.0,
            "--rate must be a positive number"
        );
        let (robot, plant) = self.config.load_plant()?;
        let name = self.robot.clone().unwrap_or_else(|| robot.name.clone());
        let names = ServiceNames::new(&name).with_context(|| format!("robot name `{name}`"))?;
        let support = match &self.support {
            Some(s) => Some(check_support(
                &robot,
                Vector3::from(parse_floats::<3>(s, "--support")?),
            )?),
            None => None,
        };
        let home = match (&self.home, support) {
            (Some(s), _) => Vector3::from(parse_floats::<3>(s, "--home")?),
            (None, Some(p)) => p,
            (None, None) => (robot.workspace_min + robot.workspace_max) * 0.5,
        };
        let prefix = self
            .iceoryx_prefix
            .clone()
            .or_else(|| std::env::var(PREFIX_ENV).ok());
        let config = cdpr_rt::ipc::config(prefix.as_deref())?;
        Ok(Process {
            robot,
            plant,
            names,
            home,
            support,
            config,
        })
    }
}

/// A support must hold the plate inside the workspace box, where the robot's cables reach.
fn check_support(robot: &Robot, p: Vector3) -> Result<Vector3> {
    anyhow::ensure!(
        robot.in_workspace_box(&p),
        "--support {:?} is outside the workspace box {:?}..{:?}",
        <[f64; 3]>::from(p),
        <[f64; 3]>::from(robot.workspace_min),
        <[f64; 3]>::from(robot.workspace_max)
    );
    robot
        .cables(&cdpr_model::Pose::at(p))
        .with_context(|| format!("--support {:?}", <[f64; 3]>::from(p)))?;
    Ok(p)
}

/// The paper's three trajectories and the workspace tour, built in like the default robot
/// config, so that `cdpr teleop trajectory trajectory1` works from any directory.
pub const EMBEDDED_TRAJECTORIES: [(&str, &str); 4] = [
    (
        "trajectory1",
        include_str!("../../configs/trajectories/trajectory1.toml"),
    ),
    (
        "trajectory2",
        include_str!("../../configs/trajectories/trajectory2.toml"),
    ),
    (
        "trajectory3",
        include_str!("../../configs/trajectories/trajectory3.toml"),
    ),
    (
        "workspace-tour",
        include_str!("../../configs/trajectories/workspace-tour.toml"),
    ),
];

#[derive(clap::Args, Debug)]
pub struct CoreArgs {
    #[command(flatten)]
    pub process: ProcessArgs,
    /// Directory of trajectory files (`*.toml`, named by file stem) loaded at start.
    /// Default: the built-in ones (`trajectory1`-`3`, `workspace-tour`).
    #[arg(long, value_name = "DIR")]
    pub trajectories: Option<PathBuf>,
    /// Request real-time scheduling: SCHED_FIFO, mlockall and (with --cpu) a CPU. Each
    /// refusal is a warning; the loop runs anyway.
    #[arg(long)]
    pub rt: bool,
    /// SCHED_FIFO priority with --rt (1-99).
    #[arg(long, value_name = "P", default_value_t = 80, value_parser = clap::value_parser!(i32).range(1..=99))]
    pub priority: i32,
    /// CPU to pin the loop to with --rt.
    #[arg(long, value_name = "N", requires = "rt")]
    pub cpu: Option<usize>,
}

/// Loads every `*.toml` directly in `dir` (sorted by name), named by its file stem.
pub fn load_trajectories(dir: &Path) -> Result<Vec<(String, Trajectory)>> {
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("trajectory directory {}", dir.display()))? {
        let path = entry?.path();
        if path.is_file() && path.extension().is_some_and(|e| e == "toml") {
            paths.push(path);
        }
    }
    paths.sort();
    let mut out = Vec::with_capacity(paths.len());
    for path in paths {
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .with_context(|| format!("trajectory file name {}", path.display()))?
            .to_string();
        // The name must fit a command's `trajectory` field.
        cdpr_rt::msgs::OperatorCommand::default()
            .trajectory(&name)
            .with_context(|| format!("trajectory file {}: not a valid trajectory name", path.display()))?;
        let t = Trajectory::load(&path)?;
        out.push((name, t));
    }
    Ok(out)
}

/// The trajectories of `--trajectories DIR`, or the built-in ones (the core and a replay
/// of it must know the same ones).
pub fn trajectories_from(dir: Option<&Path>) -> Result<Vec<(String, Trajectory)>> {
    match dir {
        Some(d) => load_trajectories(d),
        None => EMBEDDED_TRAJECTORIES
            .iter()
            .map(|(name, text)| {
                let t = Trajectory::from_toml_str(text, &format!("(built-in) {name}.toml"))?;
                Ok((name.to_string(), t))
            })
            .collect(),
    }
}

pub fn run(a: CoreArgs) -> Result<()> {
    let p = a.process.resolve()?;
    let mut cfg = TickConfig::for_robot(&p.robot, a.process.rate);
    cfg.home = p.home;
    cfg.support = p.support;
    cfg.controller = a.process.controller;
    let trajectories = trajectories_from(a.trajectories.as_deref())?;
    let tick = CoreTick::with_trajectories(&p.robot, cfg, trajectories);
    tracing::info!(
        trajectories = ?tick.trajectory_names().collect::<Vec<_>>(),
        "trajectories loaded"
    );
    let rt = a.rt.then_some(RtRequest {
        priority: a.priority,
        cpu: a.cpu,
    });
    let ticks = cdpr_rt::run::run_core_with(tick, &p.names, &p.config, rt.as_ref())?;
    eprintln!("cdpr core: stopped after {ticks} ticks");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The built-in trajectories are exactly the files of `configs/trajectories/`, each
    /// loading as it does from the directory.
    #[test]
    fn the_built_in_trajectories_are_those_of_the_config_directory() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/trajectories");
        let from_dir = load_trajectories(&dir).unwrap();
        let built_in = trajectories_from(None).unwrap();
        let names = |v: &[(String, Trajectory)]| v.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
        assert_eq!(names(&built_in), names(&from_dir));
        for ((n, a), (_, b)) in built_in.iter().zip(&from_dir) {
            // Equal but for where they came from.
            assert_eq!(a.segments(), b.segments(), "{n}");
            assert_eq!(a.description(), b.description(), "{n}");
            assert_eq!(a.plate_orientation(), b.plate_orientation(), "{n}");
        }
    }
}
