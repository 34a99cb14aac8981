//! The simulator's `[sim]` config section (as written) and its validated form [`SimParams`].
//!
//! Every key has a default, so a robot file without `[sim]` simulates a plausible plant;
//! none of these values comes from the paper, so each default says why it was chosen
//! (ASSUMPTION). Tables deny unknown keys, as in the rest of the robot config. SI units
//! throughout; noise densities are per √Hz, random walks per √s.

use crate::error::ConfigError;
use crate::geometry::config::RobotConfig;
use serde::Deserialize;

/// `[sim]`: seed and the component tables.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimSection {
    /// Seed of every random stream. Default 1. ASSUMPTION: any fixed value; a fixed default
    /// makes every run reproducible, change it to draw another noise realisation.
    pub seed: u64,
    pub servo: ServoSection,
    pub encoder: EncoderSection,
    pub sphere: SphereSection,
    pub contact: ContactSection,
    pub caster: CasterSection,
    pub imu: ImuSection,
}

/// `[sim.servo]`: the position-controlled winches (all eight alike), in metres of cable.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ServoSection {
    /// 1 (velocity follows the position error at once) or 2 (cascaded position/velocity
    /// loops). Default 2. ASSUMPTION: the paper's Parker TPD-M drives run cascaded loops,
    /// which track like a damped second-order system.
    pub order: u8,
    /// Tracking bandwidth (Hz): natural frequency for order 2, corner for order 1. Default
    /// 10. ASSUMPTION: typical of a position loop on a winch drum with cable, 5–20 Hz.
    pub bandwidth_hz: f64,
    /// Damping ratio (order 2). Default 0.9. ASSUMPTION: drives are tuned near critical
    /// damping because an overshoot of paid-out cable slackens the cable.
    pub damping: f64,
    /// Cable speed limit (m/s). Default 2. ASSUMPTION: well under the SME60's 3000 rpm on a
    /// 3 cm drum (9 m/s) and far above what the trajectories ask (< 0.5 m/s).
    pub max_velocity: f64,
    /// Cable acceleration limit (m/s²). Default 20. ASSUMPTION: the motor's peak torque on
    /// the drum and rotor inertia; comfortably above the trajectories' needs.
    pub max_acceleration: f64,
}

/// `[sim.encoder]`: give `resolution` (m of cable per count) or `counts_per_rev` (per winch
/// drum turn, converted with `winch.drum_radius`), not both. Neither: 16384 counts/rev.
/// ASSUMPTION: a 14-bit resolver-to-digital conversion, common on servo drives (11.5 µm of
/// cable per count on the default 3 cm drum).
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderSection {
    pub resolution: Option<f64>,
    pub counts_per_rev: Option<u32>,
}

/// `[sim.sphere]`: the end-effector's rotational inertia.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SphereSection {
    /// Mass (kg). Default 0.6. ASSUMPTION: a 0.2 m acrylic shell with the Pixhawk and its
    /// battery inside, a third of the PSW's 1.87 kg.
    pub mass: f64,
    /// `"hollow"` (thin shell, `I = 2/3 m r²`) or `"solid"` (`I = 2/5 m r²`). Default
    /// hollow. ASSUMPTION: the paper's sphere is a transparent shell with the IMU inside.
    pub shell: SphereShell,
    /// Radius for the inertia (m). Default: `wrist.sphere_radius`. ASSUMPTION: one radius for
    /// geometry and inertia, so the two cannot disagree unless asked to.
    pub radius: Option<f64>,
}

/// How the sphere's mass is distributed.
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SphereShell {
    #[default]
    Hollow,
    Solid,
}

impl SphereShell {
    /// `I / (m r²)`.
    pub fn inertia_factor(self) -> f64 {
        match self {
            SphereShell::Hollow => 2.0 / 3.0,
            SphereShell::Solid => 2.0 / 5.0,
        }
    }
}

/// `[sim.contact]`: the omni-wheel/sphere friction contacts.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSection {
    /// Static friction coefficient: a sticking contact holds up to `mu_static · N`. Default
    /// 0.6. ASSUMPTION: polyurethane rollers on acrylic, dry, 0.4–0.8.
    pub mu_static: f64,
    /// Kinetic friction coefficient: a slipping contact transmits `mu_kinetic · N`. Default
    /// 0.5. ASSUMPTION: a little under the static value, as for most dry pairs.
    pub mu_kinetic: f64,
    /// Normal force of each wheel's preload spring (N), wheels 1..3. Default 10 each.
    /// ASSUMPTION: springs firm enough to drive the sphere, soft enough to turn it by hand;
    /// lower one value to model the paper's "bad contacts" on one arm.
    pub normal_force: [f64; 3],
}

/// `[sim.caster]`: friction of the three caster balls carrying the sphere, on its rotation
/// relative to the plate: `m = -viscous ω_rel - coulomb ω_rel/√(|ω_rel|² + smoothing²)`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CasterSection {
    /// Viscous coefficient (N·m·s/rad). Default 0.002. ASSUMPTION: greased ball transfer
    /// units; small beside the Coulomb part at the trajectories' rates.
    pub viscous: f64,
    /// Coulomb torque (N·m). Default 0.02. ASSUMPTION: rolling resistance ~0.01 of a ~20 N
    /// load on a 0.1 m lever.
    pub coulomb: f64,
    /// Rate below which the Coulomb torque fades linearly to zero (rad/s). Default 0.01.
    /// ASSUMPTION: small enough to be invisible at working rates, large enough to keep the
    /// friction smooth (it is applied implicitly, so any value is stable).
    pub smoothing: f64,
}

/// `[sim.imu]`: the Pixhawk in the sphere. Default values follow the data sheets of its
/// MEMS sensors (ICM-20689 / MPU-6000 class): ASSUMPTION, the paper gives no noise figures.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ImuSection {
    /// Gyro white noise density (rad/s/√Hz). Default 8.7e-5. ASSUMPTION: 0.005 deg/s/√Hz,
    /// the data-sheet figure of the Pixhawk's gyros.
    pub gyro_noise_density: f64,
    /// Gyro bias random walk (rad/s/√s). Default 1e-4. ASSUMPTION: a few deg/h of bias
    /// drift per minute, typical of consumer MEMS gyros.
    pub gyro_bias_random_walk: f64,
    /// Standard deviation of the gyro bias at start (rad/s). Default 0.002. ASSUMPTION: the
    /// residual after the Pixhawk's start-up gyro calibration (~0.1 deg/s).
    pub gyro_bias_initial: f64,
    /// Accelerometer white noise density (m/s²/√Hz). Default 0.002. ASSUMPTION: ~200 µg/√Hz,
    /// the data-sheet figure of the Pixhawk's accelerometers.
    pub accel_noise_density: f64,
    /// Accelerometer bias random walk (m/s²/√s). Default 3e-4. ASSUMPTION: typical of
    /// consumer MEMS accelerometers; it matters only over minutes.
    pub accel_bias_random_walk: f64,
    /// Standard deviation of the accelerometer bias at start (m/s²). Default 0.05.
    /// ASSUMPTION: ~5 mg left after calibration.
    pub accel_bias_initial: f64,
    /// Standard deviation of the orientation error about each axis (rad). Default 0.001.
    /// ASSUMPTION: the attitude jitter of the Pixhawk's estimator, a small fraction of a degree.
    pub orientation_noise: f64,
}

impl Default for SimSection {
    fn default() -> Self {
        Self {
            seed: 1,
            servo: ServoSection::default(),
            encoder: EncoderSection::default(),
            sphere: SphereSection::default(),
            contact: ContactSection::default(),
            caster: CasterSection::default(),
            imu: ImuSection::default(),
        }
    }
}

impl Default for ServoSection {
    fn default() -> Self {
        Self {
            order: 2,
            bandwidth_hz: 10.0,
            damping: 0.9,
            max_velocity: 2.0,
            max_acceleration: 20.0,
        }
    }
}

/// The encoder default when neither key is given (see [`EncoderSection`]).
pub const DEFAULT_COUNTS_PER_REV: u32 = 16384;

impl Default for SphereSection {
    fn default() -> Self {
        Self {
            mass: 0.6,
            shell: SphereShell::Hollow,
            radius: None,
        }
    }
}

impl Default for ContactSection {
    fn default() -> Self {
        Self {
            mu_static: 0.6,
            mu_kinetic: 0.5,
            normal_force: [10.0; 3],
        }
    }
}

impl Default for CasterSection {
    fn default() -> Self {
        Self {
            viscous: 0.002,
            coulomb: 0.02,
            smoothing: 0.01,
        }
    }
}

impl Default for ImuSection {
    fn default() -> Self {
        Self {
            gyro_noise_density: 8.7e-5,
            gyro_bias_random_walk: 1e-4,
            gyro_bias_initial: 0.002,
            accel_noise_density: 0.002,
            accel_bias_random_walk: 3e-4,
            accel_bias_initial: 0.05,
            orientation_noise: 0.001,
        }
    }
}

/// Servo tracking law.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServoOrder {
    First,
    Second,
}

/// Validated servo parameters (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoParams {
    pub order: ServoOrder,
    pub bandwidth_hz: f64,
    pub damping: f64,
    pub max_velocity: f64,
    pub max_acceleration: f64,
}

/// Encoder resolution, resolved against the winch drum radius by [`EncoderResolution::metres`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EncoderResolution {
    /// Metres of cable per count.
    Metres(f64),
    /// Counts per drum revolution.
    CountsPerRev(u32),
}

impl EncoderResolution {
    /// Metres of cable per count on a winch drum of radius `drum_radius`.
    pub fn metres(&self, drum_radius: f64) -> f64 {
        match *self {
            EncoderResolution::Metres(m) => m,
            EncoderResolution::CountsPerRev(n) => std::f64::consts::TAU * drum_radius / n as f64,
        }
    }
}

/// Validated sphere parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereParams {
    pub mass: f64,
    pub shell: SphereShell,
    /// `None`: use the wrist's sphere radius.
    pub radius: Option<f64>,
}

impl SphereParams {
    /// Scalar moment of inertia (kg·m²) with `default_radius` when no radius was given.
    pub fn inertia(&self, default_radius: f64) -> f64 {
        let r = self.radius.unwrap_or(default_radius);
        self.shell.inertia_factor() * self.mass * r * r
    }
}

/// Validated contact parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    pub mu_static: f64,
    pub mu_kinetic: f64,
    pub normal_force: [f64; 3],
}

/// Validated caster friction parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CasterParams {
    pub viscous: f64,
    pub coulomb: f64,
    pub smoothing: f64,
}

/// Validated IMU parameters (field meanings as in [`ImuSection`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuParams {
    pub gyro_noise_density: f64,
    pub gyro_bias_random_walk: f64,
    pub gyro_bias_initial: f64,
    pub accel_noise_density: f64,
    pub accel_bias_random_walk: f64,
    pub accel_bias_initial: f64,
    pub orientation_noise: f64,
}

impl ImuParams {
    /// A perfect IMU: no noise, no bias.
    pub fn ideal() -> Self {
        Self {
            gyro_noise_density: 0.0,
            gyro_bias_random_walk: 0.0,
            gyro_bias_initial: 0.0,
            accel_noise_density: 0.0,
            accel_bias_random_walk: 0.0,
            accel_bias_initial: 0.0,
            orientation_noise: 0.0,
        }
    }
}

/// Everything the simulator components need, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimParams {
    pub seed: u64,
    pub servo: ServoParams,
    pub encoder: EncoderResolution,
    pub sphere: SphereParams,
    pub contact: ContactParams,
    pub caster: CasterParams,
    pub imu: ImuParams,
}

impl Default for SimParams {
    /// The documented defaults of [`SimSection`].
    fn default() -> Self {
        SimSection::default()
            .validate("sim defaults")
            .expect("the default sim section is valid (a test checks it)")
    }
}

impl SimParams {
    /// The `[sim]` section of a parsed robot config, checked (every key has a default, an
    /// unknown one is an error naming it: `sim.servo.bandwith_hz`, say).
    pub fn from_config(cfg: &RobotConfig, origin: &str) -> Result<Self, ConfigError> {
        let section: SimSection = serde_path_to_error::deserialize(toml::Value::Table(cfg.sim.clone()))
            .map_err(|e| ConfigError::Parse {
                origin: origin.to_string(),
                // The toml value deserializer appends "in `table`": the path says it.
                reason: format!(
                    "sim.{}: {}",
                    e.path(),
                    e.inner().to_string().lines().next().unwrap_or_default()
                ),
            })?;
        section.validate(origin)
    }

    /// The `[sim]` section of a robot config file's text (the rest of the file is only
    /// parsed, not validated: that is `Robot::from_toml_str`'s job).
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        Self::from_config(&RobotConfig::from_toml_str(text, origin)?, origin)
    }

    /// Reads a robot config file and checks its `[sim]` section.
    pub fn load(path: &std::path::Path) -> Result<Self, ConfigError> {
        let (text, origin) = crate::error::read_config(path)?;
        Self::from_toml_str(&text, &origin)
    }

    /// The embedded default robot's plant (`configs/creator.toml`'s `[sim]`).
    pub fn default_robot() -> Self {
        Self::from_toml_str(
            crate::geometry::config::DEFAULT_CONFIG_TOML,
            crate::geometry::config::DEFAULT_CONFIG_ORIGIN,
        )
        .expect("the embedded default config is valid (a test checks it)")
    }

    /// The same plant with a perfect IMU (for tests and noise-free studies).
    pub fn without_noise(mut self) -> Self {
        self.imu = ImuParams::ideal();
        self
    }

    /// The same plant with wheels that never slip: friction so large no torque exceeds it.
    pub fn with_perfect_grip(mut self) -> Self {
        self.contact.mu_static = 1e12;
        self.contact.mu_kinetic = 1e12;
        self
    }
}

struct Check<'a> {
    origin: &'a str,
}

impl Check<'_> {
    fn err(&self, field: &str, reason: String) -> ConfigError {
        ConfigError::Invalid {
            origin: self.origin.to_string(),
            field: format!("sim.{field}"),
            reason,
        }
    }
    fn positive(&self, field: &str, v: f64) -> Result<f64, ConfigError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be a positive number, got {v}")))
        }
    }
    fn non_negative(&self, field: &str, v: f64) -> Result<f64, ConfigError> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be a finite number >= 0, got {v}")))
        }
    }
}

impl SimSection {
    /// Checks every value; `origin` (the config file) prefixes every message and fields are
    /// named `sim.<table>.<key>`.
    pub fn validate(&self, origin: &str) -> Result<SimParams, ConfigError> {
        let c = Check { origin };
        let s = &self.servo;
        let order = match s.order {
            1 => ServoOrder::First,
            2 => ServoOrder::Second,
            n => return Err(c.err("servo.order", format!("must be 1 or 2, got {n}"))),
        };
        let servo = ServoParams {
            order,
            bandwidth_hz: c.positive("servo.bandwidth_hz", s.bandwidth_hz)?,
            damping: c.positive("servo.damping", s.damping)?,
            max_velocity: c.positive("servo.max_velocity", s.max_velocity)?,
            max_acceleration: c.positive("servo.max_acceleration", s.max_acceleration)?,
        };
        let encoder = match (self.encoder.resolution, self.encoder.counts_per_rev) {
            (Some(_), Some(_)) => {
                return Err(c.err(
                    "encoder",
                    "give either resolution (m per count) or counts_per_rev, not both".into(),
                ))
            }
            (Some(r), None) => EncoderResolution::Metres(c.positive("encoder.resolution", r)?),
            (None, Some(0)) => return Err(c.err("encoder.counts_per_rev", "must be at least 1".into())),
            (None, Some(n)) => EncoderResolution::CountsPerRev(n),
            (None, None) => EncoderResolution::CountsPerRev(DEFAULT_COUNTS_PER_REV),
        };
        let sphere = SphereParams {
            mass: c.positive("sphere.mass", self.sphere.mass)?,
            shell: self.sphere.shell,
            radius: match self.sphere.radius {
                Some(r) => Some(c.positive("sphere.radius", r)?),
                None => None,
            },
        };
        let k = &self.contact;
        let mu_static = c.non_negative("contact.mu_static", k.mu_static)?;
        let mu_kinetic = c.non_negative("contact.mu_kinetic", k.mu_kinetic)?;
        if mu_kinetic > mu_static {
            return Err(c.err(
                "contact.mu_kinetic",
                format!(
                    "({mu_kinetic}) must not exceed mu_static ({mu_static}): a slipping contact \
                     cannot grip harder than a sticking one"
                ),
            ));
        }
        for (i, &n) in k.normal_force.iter().enumerate() {
            c.non_negative(&format!("contact.normal_force[{i}]"), n)?;
        }
        let caster = CasterParams {
            viscous: c.non_negative("caster.viscous", self.caster.viscous)?,
            coulomb: c.non_negative("caster.coulomb", self.caster.coulomb)?,
            smoothing: c.positive("caster.smoothing", self.caster.smoothing)?,
        };
        let m = &self.imu;
        let imu = ImuParams {
            gyro_noise_density: c.non_negative("imu.gyro_noise_density", m.gyro_noise_density)?,
            gyro_bias_random_walk: c.non_negative("imu.gyro_bias_random_walk", m.gyro_bias_random_walk)?,
            gyro_bias_initial: c.non_negative("imu.gyro_bias_initial", m.gyro_bias_initial)?,
            accel_noise_density: c.non_negative("imu.accel_noise_density", m.accel_noise_density)?,
            accel_bias_random_walk: c.non_negative("imu.accel_bias_random_walk", m.accel_bias_random_walk)?,
            accel_bias_initial: c.non_negative("imu.accel_bias_initial", m.accel_bias_initial)?,
            orientation_noise: c.non_negative("imu.orientation_noise", m.orientation_noise)?,
        };
        Ok(SimParams {
            seed: self.seed,
            servo,
            encoder,
            sphere,
            contact: ContactParams {
                mu_static,
                mu_kinetic,
                normal_force: k.normal_force,
            },
            caster,
            imu,
        })
    }
}
