//! `cdpr core`: the real-time loop on the iceoryx2 services, until SIGINT/SIGTERM; and the
//! arguments every process on those services shares (`cdpr sim` uses them too).

use crate::args::{parse_floats, ConfigArg};
use anyhow::{Context, Result};
use cdpr_model::control::ControllerKind;
use cdpr_model::{Robot, Vector3};
use cdpr_rt::msgs::ServiceNames;
use cdpr_rt::TickConfig;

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
    /// Control law: `kinetostatic` (least-tilt equilibrium, compensated wheels) or `plain`.
    #[arg(long, default_value = "kinetostatic")]
    pub controller: ControllerKind,
    /// iceoryx2 prefix (a private namespace, e.g. for tests). Default: $CDPR_ICEORYX_PREFIX,
    /// else iceoryx2's global config.
    #[arg(long, value_name = "PREFIX")]
    pub iceoryx_prefix: Option<String>,
}

pub struct Process {
    pub robot: Robot,
    pub names: ServiceNames,
    pub home: Vector3,
    pub config: cdpr_rt::ipc::Config,
}

impl ProcessArgs {
    pub fn resolve(&self) -> Result<Process> {
        anyhow::ensure!(
            self.rate.is_finite() && self.rate > 0.0,
            "--rate must be a positive number"
        );
        let robot = self.config.load()?;
        let name = self.robot.clone().unwrap_or_else(|| robot.name.clone());
        let names = ServiceNames::new(&name).with_context(|| format!("robot name `{name}`"))?;
        let home = match &self.home {
            Some(s) => Vector3::from(parse_floats::<3>(s, "--home")?),
            None => (robot.workspace_min + robot.workspace_max) * 0.5,
        };
        let prefix = self
            .iceoryx_prefix
            .clone()
            .or_else(|| std::env::var(PREFIX_ENV).ok());
        let config = cdpr_rt::ipc::config(prefix.as_deref())?;
        Ok(Process {
            robot,
            names,
            home,
            config,
        })
    }
}

#[derive(clap::Args, Debug)]
pub struct CoreArgs {
    #[command(flatten)]
    pub process: ProcessArgs,
}

pub fn run(a: CoreArgs) -> Result<()> {
    let p = a.process.resolve()?;
    let mut cfg = TickConfig::for_robot(&p.robot, a.process.rate);
    cfg.home = p.home;
    cfg.controller = a.process.controller;
    let ticks = cdpr_rt::run::run_core(&p.robot, cfg, &p.names, &p.config)?;
    eprintln!("cdpr core: stopped after {ticks} ticks");
    Ok(())
}
