//! `cdpr bridge`: the Zenoh bridge process (remote commands in, telemetry out).

use crate::args::{ConfigArg, ZenohArgs};
use crate::cmd::core::PREFIX_ENV;
use anyhow::{Context, Result};
use cdpr_rt::msgs::ServiceNames;
use cdpr_zenoh::arbiter::LeaseLimits;
use cdpr_zenoh::{BridgeOptions, FrontEnds, Role, Served};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

#[derive(clap::Args, Debug, Clone)]
pub struct BridgeArgs {
    #[command(flatten)]
    pub config: ConfigArg,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// Robot name of the services (default: the config's name).
    #[arg(long, value_name = "NAME")]
    pub robot: Option<String>,
    /// Rate of the `state` and `tensions` publications.
    #[arg(long, value_name = "HZ", default_value_t = 100.0)]
    pub state_rate: f64,
    /// Control lease granted when an operator asks for none.
    #[arg(long, value_name = "S", default_value_t = 2.0)]
    pub lease: f64,
    /// Longest control lease granted (at most 5 s).
    #[arg(long, value_name = "S", default_value_t = LeaseLimits::MAX_S)]
    pub max_lease: f64,
    /// iceoryx2 prefix (isolates parallel systems; default: $CDPR_ICEORYX_PREFIX or iceoryx2's).
    #[arg(long, value_name = "PREFIX")]
    pub iceoryx_prefix: Option<String>,
    /// The trajectory directory the core was given (`config` lists its trajectories, and
    /// `cdpr teleop trajectories` shows them). Default: the built-in ones.
    #[arg(long, value_name = "DIR")]
    pub trajectories: Option<std::path::PathBuf>,
    /// Also serve the robot live to the Foxglove app (WebSocket, Foxglove's schemas):
    /// the 3-D scene, transforms, events and telemetry for plots. Bare `--foxglove` binds
    /// 127.0.0.1:8765 (this machine only); another ADDR:PORT serves beyond it,
    /// unauthenticated: read docs/security.md first. Port 0 takes any free port.
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1, default_missing_value = cdpr_foxglove::DEFAULT_ADDR)]
    pub foxglove: Option<String>,
    #[command(flatten)]
    pub ros2: Ros2Args,
}

/// The ROS 2 node (`--ros2`), shared by `cdpr bridge` and `cdpr up`.
#[derive(clap::Args, Debug, Clone)]
pub struct Ros2Args {
    /// Also be a ROS 2 node `cdpr_<robot>` on the bridge's Zenoh session, in rmw_zenoh's
    /// wire format (ROS 2 Jazzy with RMW_IMPLEMENTATION=rmw_zenoh_cpp): joint_states,
    /// /tf, robot_description, cables, diagnostics; cmd_vel in; Trigger services for
    /// control and e-stop. See docs/ros2.md.
    #[arg(long)]
    pub ros2: bool,
    /// ROS_DOMAIN_ID of the node.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "ros2")]
    pub ros_domain: u32,
    /// Namespace of the node's topics and services (default: /cdpr/<robot>).
    #[arg(long, value_name = "NS", requires = "ros2")]
    pub ros_namespace: Option<String>,
    /// What a twist's `angular` drives: the sphere's rate (default) or the plate's.
    #[arg(long, value_name = "WHAT", default_value = "sphere", value_parser = ["sphere", "plate"], requires = "ros2")]
    pub ros_angular: String,
}

impl Ros2Args {
    /// The node's settings, checked.
    pub fn config(&self, robot: &str) -> Result<Option<cdpr_ros2::Ros2Config>> {
        if !self.ros2 {
            return Ok(None);
        }
        let ns = self
            .ros_namespace
            .clone()
            .unwrap_or_else(|| format!("/cdpr/{robot}"));
        let node = cdpr_ros2::graph::NodeName::new(self.ros_domain, &ns, &format!("cdpr_{robot}"))
            .context("--ros2")?;
        let angular = if self.ros_angular == "plate" {
            cdpr_ros2::AngularMapping::Plate
        } else {
            cdpr_ros2::AngularMapping::Sphere
        };
        Ok(Some(cdpr_ros2::Ros2Config { node, angular }))
    }

    /// The same flags for a child `cdpr bridge`.
    pub fn to_args(&self) -> Vec<String> {
        if !self.ros2 {
            return vec![];
        }
        let mut v = vec![
            "--ros2".into(),
            "--ros-domain".into(),
            self.ros_domain.to_string(),
        ];
        if let Some(ns) = &self.ros_namespace {
            v.extend(["--ros-namespace".into(), ns.clone()]);
        }
        v.extend(["--ros-angular".into(), self.ros_angular.clone()]);
        v
    }
}

impl BridgeArgs {
    fn options(&self) -> Result<BridgeOptions> {
        let pos = |v: f64, what: &str| {
            anyhow::ensure!(
                v.is_finite() && v > 0.0,
                "{what} must be a positive number, got {v}"
            );
            Ok(())
        };
        pos(self.state_rate, "--state-rate")?;
        pos(self.lease, "--lease")?;
        pos(self.max_lease, "--max-lease")?;
        anyhow::ensure!(
            self.lease <= self.max_lease,
            "--lease {} is longer than --max-lease {}",
            self.lease,
            self.max_lease
        );
        Ok(BridgeOptions {
            state_rate_hz: self.state_rate,
            lease: LeaseLimits {
                default_s: self.lease,
                min_s: LeaseLimits::default().min_s.min(self.lease),
                max_s: self.max_lease,
            },
            ..BridgeOptions::default()
        })
    }
}

pub fn run(a: BridgeArgs) -> Result<()> {
    let options = a.options()?;
    let (robot, toml) = a.config.load_with_text()?;
    let name = a.robot.clone().unwrap_or_else(|| robot.name.clone());
    let names = ServiceNames::new(&name).with_context(|| format!("robot name `{name}`"))?;
    let zenoh = a.zenoh.build(Role::Bridge)?;
    let prefix = a
        .iceoryx_prefix
        .clone()
        .or_else(|| std::env::var(PREFIX_ENV).ok());
    let ice = cdpr_rt::ipc::config(prefix.as_deref())?;
    let listen = if a.zenoh.zenoh_config.is_none() && a.zenoh.listen.is_empty() {
        cdpr_zenoh::DEFAULT_ENDPOINT.to_string()
    } else {
        a.zenoh.listen.join(",")
    };
    eprintln!("cdpr bridge: robot `{name}` on Zenoh (listen: {listen}); keys under cdpr/{name}/");
    let mut front_ends = FrontEnds::zenoh(zenoh);
    let live = match &a.foxglove {
        Some(addr) => {
            let addr = cdpr_foxglove::live::parse_addr(addr).context("--foxglove")?;
            let live = Arc::new(cdpr_foxglove::LiveView::start(&robot, &name, addr)?);
            eprintln!(
                "cdpr bridge: Foxglove live view on ws://{} (Foxglove app: Open connection → Foxglove WebSocket)",
                live.addr()
            );
            front_ends.sinks.push(live.clone());
            Some(live)
        }
        None => None,
    };
    if let Some(cfg) = a.ros2.config(&name)? {
        eprintln!(
            "cdpr bridge: ROS 2 node {}/cdpr_{name} on domain {} (rmw_zenoh; docs/ros2.md)",
            cfg.node.namespace().trim_end_matches('/'),
            cfg.node.domain()
        );
        front_ends
            .on_session
            .push(Box::new(cdpr_ros2::Ros2FrontEnd::new(&robot, &name, cfg)));
    }
    let stop = Arc::new(AtomicBool::new(false));
    let trajectories = crate::cmd::core::trajectories_from(a.trajectories.as_deref())?
        .iter()
        .map(|(name, t)| cdpr_json::TrajectoryInfo {
            name: name.clone(),
            duration_s: t.duration(),
        })
        .collect();
    let served = Served {
        robot: &robot,
        toml: &toml,
        trajectories,
    };
    let counters = cdpr_zenoh::run_bridge(served, &names, &ice, front_ends, options, stop)?;
    if let Some(live) = live.filter(|l| l.dropped() > 0) {
        eprintln!(
            "cdpr bridge: the Foxglove view fell behind and dropped {} items",
            live.dropped()
        );
    }
    eprintln!(
        "cdpr bridge: stopped; {} commands forwarded, {} rejected, {} coalesced, {} invalid payloads",
        counters.commands_forwarded,
        counters.commands_rejected,
        counters.commands_coalesced,
        counters.invalid_payloads
    );
    Ok(())
}
