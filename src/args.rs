//! Argument pieces shared by several subcommands: the robot config and vector parsing.

use anyhow::{bail, Context, Result};
use cdpr_model::sim::SimParams;
use cdpr_model::Robot;
use std::path::PathBuf;

/// `--config F`: a robot config file; the embedded `configs/creator.toml` when absent.
#[derive(clap::Args, Debug, Clone)]
pub struct ConfigArg {
    /// Robot config (TOML). Default: the embedded configs/creator.toml.
    #[arg(long, short = 'c', value_name = "FILE")]
    pub config: Option<PathBuf>,
}

impl ConfigArg {
    /// The robot. Its `[sim]` section is checked too (every loader below parses the file
    /// once and validates both halves), so every command refuses a bad key anywhere.
    pub fn load(&self) -> Result<Robot> {
        Ok(self.parse()?.0)
    }

    /// The robot and its plant's parameters (the `[sim]` section, `SimParams`).
    pub fn load_plant(&self) -> Result<(Robot, SimParams)> {
        let (robot, plant, _) = self.parse()?;
        Ok((robot, plant))
    }

    /// The robot and the config text it came from (to rewrite it).
    pub fn load_with_text(&self) -> Result<(Robot, String)> {
        let (robot, _, text) = self.parse()?;
        Ok((robot, text))
    }

    fn parse(&self) -> Result<(Robot, SimParams, String)> {
        use cdpr_model::geometry::config::{DEFAULT_CONFIG_ORIGIN, DEFAULT_CONFIG_TOML};
        let (text, origin) = match &self.config {
            Some(p) => (
                std::fs::read_to_string(p).with_context(|| format!("{}: cannot read", p.display()))?,
                p.display().to_string(),
            ),
            None => (DEFAULT_CONFIG_TOML.to_string(), DEFAULT_CONFIG_ORIGIN.to_string()),
        };
        let cfg = cdpr_model::RobotConfig::from_toml_str(&text, &origin)?;
        let robot = Robot::from_config(&cfg, &origin)?;
        let plant = SimParams::from_config(&cfg, &origin)?;
        Ok((robot, plant, text))
    }
}

/// Parses `N` comma-separated finite numbers, e.g. `1.5,2,-0.3`.
/// Zenoh connection arguments, named as in zenoh's own examples.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ZenohArgs {
    /// A Zenoh JSON5 config file (see configs/zenoh/). Without one, cdpr stays on loopback
    /// with multicast scouting off.
    #[arg(long = "zenoh-config", value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Override one Zenoh config key, VALUE in JSON5 (repeatable), e.g.
    /// `--cfg 'scouting/multicast/enabled:true'`.
    #[arg(long = "cfg", value_name = "KEY:VALUE")]
    pub cfg: Vec<String>,
    /// An endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(short = 'l', long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// An endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(short = 'e', long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Zenoh session mode.
    #[arg(long, value_parser = ["peer", "client", "router"])]
    pub mode: Option<String>,
}

impl ZenohArgs {
    pub fn options(&self) -> cdpr_zenoh::ZenohOptions {
        cdpr_zenoh::ZenohOptions {
            config: self.zenoh_config.clone(),
            cfg: self.cfg.clone(),
            listen: self.listen.clone(),
            connect: self.connect.clone(),
            mode: self.mode.clone(),
        }
    }

    pub fn build(&self, role: cdpr_zenoh::Role) -> Result<zenoh::Config> {
        Ok(self.options().build(role)?)
    }
}

pub fn parse_floats<const N: usize>(s: &str, what: &str) -> Result<[f64; N]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        bail!(
            "{what}: expected {N} comma-separated numbers, got {} in `{s}`",
            parts.len()
        );
    }
    let mut out = [0.0; N];
    for (i, p) in parts.iter().enumerate() {
        let v: f64 = p
            .parse()
            .with_context(|| format!("{what}: `{p}` is not a number"))?;
        if !v.is_finite() {
            bail!("{what}: `{p}` is not a finite number");
        }
        out[i] = v;
    }
    Ok(out)
}

/// Parses `N` comma-separated positive integers, e.g. a grid `10,10,10`.
pub fn parse_counts<const N: usize>(s: &str, what: &str) -> Result<[usize; N]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        bail!(
            "{what}: expected {N} comma-separated integers, got {} in `{s}`",
            parts.len()
        );
    }
    let mut out = [0; N];
    for (i, p) in parts.iter().enumerate() {
        let v: usize = p
            .parse()
            .with_context(|| format!("{what}: `{p}` is not a non-negative integer"))?;
        if v == 0 {
            bail!("{what}: every value must be at least 1");
        }
        out[i] = v;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats() {
        assert_eq!(parse_floats::<3>("1, -2.5,3e-1", "p").unwrap(), [1.0, -2.5, 0.3]);
        assert!(parse_floats::<3>("1,2", "p")
            .unwrap_err()
            .to_string()
            .contains("expected 3"));
        assert!(parse_floats::<3>("1,x,2", "p")
            .unwrap_err()
            .to_string()
            .contains("`x` is not a number"));
        assert!(parse_floats::<3>("1,NaN,2", "p")
            .unwrap_err()
            .to_string()
            .contains("not a finite"));
        assert!(parse_floats::<3>("1,inf,2", "p").is_err());
    }

    #[test]
    fn counts() {
        assert_eq!(parse_counts::<3>("10,5,1", "g").unwrap(), [10, 5, 1]);
        assert!(parse_counts::<3>("10,0,1", "g").is_err());
        assert!(parse_counts::<3>("10,-1,1", "g").is_err());
    }
}
