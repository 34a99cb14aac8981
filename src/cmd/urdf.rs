//! `cdpr urdf`: the robot config as a URDF, the same text the ROS 2 node publishes on
//! `robot_description` (for rviz2 without a running robot, or a robot_state_publisher).

use crate::args::ConfigArg;
use anyhow::{Context, Result};
use std::io::Write;

#[derive(clap::Args, Debug, Clone)]
pub struct UrdfArgs {
    #[command(flatten)]
    pub config: ConfigArg,
    /// Write to FILE instead of stdout.
    #[arg(long, short, value_name = "FILE")]
    pub output: Option<std::path::PathBuf>,
}

pub fn run(a: UrdfArgs) -> Result<()> {
    let robot = a.config.load()?;
    let text = cdpr_ros2::urdf::urdf(&robot);
    match &a.output {
        Some(p) => std::fs::write(p, &text).with_context(|| format!("writing {}", p.display()))?,
        None => {
            let mut out = std::io::stdout().lock();
            // A closed pipe (`cdpr urdf | head`) is not an error.
            if let Err(e) = out.write_all(text.as_bytes()) {
                if e.kind() != std::io::ErrorKind::BrokenPipe {
                    return Err(e).context("writing the URDF");
                }
            }
        }
    }
    Ok(())
}
