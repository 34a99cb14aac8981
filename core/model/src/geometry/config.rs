//! The robot configuration file (TOML) as it is written by people, before validation.
//!
//! Every table uses `deny_unknown_fields`: a misspelt key is an error, not a silently
//! ignored default. Angles are in degrees where the key ends in `_deg`; everything else
//! is SI. [`crate::Robot::from_config`] turns this into typed, checked parameters.

use serde::Deserialize;

/// The whole file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    pub robot: RobotSection,
    pub frame: FrameSection,
    pub plate: PlateSection,
    /// Cable `i` (1-based, in file order): which exit point and which anchor point.
    pub cables: Vec<CableEntry>,
    pub loops: LoopsSection,
    pub wrist: WristSection,
    pub mass: MassSection,
    pub tension: TensionSection,
    pub winch: WinchSection,
    pub workspace: WorkspaceSection,
    /// The plant simulator's `[sim]` section, carried unread: the simulator owns its
    /// parameters and validates them (`sim::SimParams::from_config`), so the robot's
    /// geometry does not depend on the simulator.
    #[serde(default)]
    pub sim: toml::Table,
}

impl RobotConfig {
    /// Parses TOML text (no validation: `Robot::from_config` and `SimParams::from_config`
    /// check their halves). Parse once and hand the result to both when both are needed.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, crate::error::ConfigError> {
        crate::error::parse_toml(text, origin)
    }
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// Short name, used as a prefix for service and key names by later layers.
    pub name: String,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FrameSection {
    /// Exit points A1..A8 in F0 (m).
    pub exit_points: Vec<[f64; 3]>,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlateSection {
    /// Candidate anchor points R1..R15 in F1 (m).
    pub anchor_points: Vec<[f64; 3]>,
    /// The three pairs of points reserved for the cable loops, e.g. `[["R3","R4"], ...]`.
    /// Pair k belongs to the drum of loop k.
    pub loop_points: Vec<[String; 2]>,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CableEntry {
    /// Exit point number, 1..=8.
    pub exit: usize,
    /// Anchor point name, `R1`..`R15`.
    pub anchor: String,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LoopsSection {
    /// Radius of the drum on the plate that each loop turns (m).
    pub drum_radius: f64,
    /// Loop k drives omni-wheel k: `[i, j]` (1-based cables); `tau_k = r_d (t_i - t_j)`.
    pub pairs: Vec<[usize; 2]>,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WristSection {
    pub sphere_radius: f64,
    pub omniwheel_radius: f64,
    pub alpha_deg: f64,
    pub beta_deg: f64,
    pub gamma_deg: [f64; 3],
    /// Sphere centre O2 in F1 (m).
    pub sphere_center: [f64; 3],
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MassSection {
    /// Mass of everything the cables carry (kg).
    pub mass: f64,
    /// Its centre of mass in F1 (m).
    pub center_of_mass: [f64; 3],
    /// Magnitude of gravity (m/s^2); it points along -z0.
    #[serde(default = "default_gravity")]
    pub gravity: f64,
}

fn default_gravity() -> f64 {
    9.81
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TensionSection {
    pub min: f64,
    pub max: f64,
    /// How far inside both bounds (N) the controllers keep commanded tensions, so that the
    /// servo lag of a moving robot (a fraction of a millimetre on stiff cables, tens of
    /// newtons) does not push a tension across a bound. Relaxed to 0 only where no
    /// equilibrium has it (and then said). Default 10 N.
    #[serde(default = "default_tension_margin")]
    pub margin: f64,
}

fn default_tension_margin() -> f64 {
    DEFAULT_TENSION_MARGIN
}

/// Default of `[tension] margin`, N. ASSUMPTION: twice the largest overshoot measured on the
/// simulated robot with the margin off (5.4 N on Trajectory 2), rounded up.
pub const DEFAULT_TENSION_MARGIN: f64 = 10.0;

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WinchSection {
    /// Radius of the ground winch drums (m): motor angle = paid-out cable / radius.
    pub drum_radius: f64,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceSection {
    /// Lower corner of the box of plate positions O1 that the workspace grid covers (m).
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
    /// Default grid intervals `[n_x, n_y, n_z]`.
    #[serde(default = "default_grid")]
    pub grid: [usize; 3],
}

fn default_grid() -> [usize; 3] {
    [10, 10, 10]
}

/// The default robot config, embedded so `cdpr` works with no files around it.
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../../../configs/creator.toml");
/// Name shown in messages for the embedded default.
pub const DEFAULT_CONFIG_ORIGIN: &str = "configs/creator.toml (embedded)";
