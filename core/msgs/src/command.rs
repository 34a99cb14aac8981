//! [`OperatorCommand`]: what an operator (through the Zenoh bridge or the terminal UI)
//! asks the core to do. The only inbound message from outside the robot, so it is the one
//! validated most carefully.

use iceoryx2::prelude::ZeroCopySend;

use crate::layout::pin_layout;
use crate::names::NameError;
use crate::text::{decode_id, encode_id, SOURCE_ID_LEN, TRAJECTORY_NAME_LEN};
use crate::validate::{self, names3, names4, Rejection};
use crate::{CommandMode, Reason, UnknownCode, IDENTITY_QUATERNION};

/// One operator command (type name `cdpr/OperatorCommand/v1`, 240 bytes, align 8).
///
/// One flat struct for every mode rather than a union: the layout stays trivially
/// `repr(C)`, a JSON bridge maps it field by field, and the fields a mode does not use are
/// simply zero. Which fields a mode reads:
///
/// | mode | fields |
/// |---|---|
/// | `velocity` | `plate_linear_velocity`, `plate_angular_velocity`, `sphere_angular_velocity` |
/// | `pose_target` | `plate_position`, `duration_s`; `plate_orientation` / `sphere_orientation` if their flag is set |
/// | `trajectory` | `trajectory` (a name the core resolves in its own trajectory directory) |
/// | `hold`, `estop`, `reset` | none |
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cdpr/OperatorCommand/v1")]
#[repr(C)]
pub struct OperatorCommand {
    /// Sender's monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Per-source sequence number; the core refuses one not newer than the last it accepted.
    pub sequence: u32,
    /// A [`CommandMode`] code; read it with [`Self::mode`].
    pub mode: u32,
    /// Who sends this (`[A-Za-z0-9_-]`, NUL-padded): the key of arbitration.
    pub source_id: [u8; SOURCE_ID_LEN],
    /// Bit mask of `PLATE_ORIENTATION`, `SPHERE_ORIENTATION`; other bits are refused.
    pub flags: u32,
    /// Write zero; ignored by v1 readers.
    pub reserved: u32,
    /// Velocity of the plate origin O1, F0, m/s.
    pub plate_linear_velocity: [f64; 3],
    /// Angular velocity of the plate, F0, rad/s. The plate's tilt is not freely
    /// controllable (9 DOF, 8 motors); limits may set its maximum to zero.
    pub plate_angular_velocity: [f64; 3],
    /// Absolute angular velocity of the sphere, F0, rad/s (as in trajectory setpoints).
    pub sphere_angular_velocity: [f64; 3],
    /// Target position of O1, F0, m.
    pub plate_position: [f64; 3],
    /// Target plate orientation `0R1`, quaternion `[w, x, y, z]`, used if `PLATE_ORIENTATION`
    /// is set; otherwise the core picks the orientation of least parasitic inclination.
    pub plate_orientation: [f64; 4],
    /// Target sphere orientation `0R2`, quaternion `[w, x, y, z]`, used if
    /// `SPHERE_ORIENTATION` is set; otherwise the sphere keeps its orientation.
    pub sphere_orientation: [f64; 4],
    /// Time to reach the pose target (quintic time law), s.
    pub duration_s: f64,
    /// Trajectory name (`[A-Za-z0-9_-]`, NUL-padded). Never a path.
    pub trajectory: [u8; TRAJECTORY_NAME_LEN],
}

pin_layout!(OperatorCommand, size = 240, align = 8, {
    timestamp_ns: u64 = 0,
    sequence: u32 = 8,
    mode: u32 = 12,
    source_id: [u8; 16] = 16,
    flags: u32 = 32,
    reserved: u32 = 36,
    plate_linear_velocity: [f64; 3] = 40,
    plate_angular_velocity: [f64; 3] = 64,
    sphere_angular_velocity: [f64; 3] = 88,
    plate_position: [f64; 3] = 112,
    plate_orientation: [f64; 4] = 136,
    sphere_orientation: [f64; 4] = 168,
    duration_s: f64 = 200,
    trajectory: [u8; 32] = 208,
});

/// What the core accepts from operators. Robot-specific, so it has no `Default`: the loop
/// builds it from the robot config.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandLimits {
    /// Largest `|plate_linear_velocity|`, m/s.
    pub max_plate_speed: f64,
    /// Largest `|plate_angular_velocity|`, rad/s (0 allows only zero).
    pub max_plate_angular_speed: f64,
    /// Largest `|sphere_angular_velocity|`, rad/s.
    pub max_sphere_angular_speed: f64,
    /// Corner of the box a pose target's `plate_position` must lie in, m, F0.
    pub position_min: [f64; 3],
    /// Opposite corner of that box.
    pub position_max: [f64; 3],
    /// Shortest accepted `duration_s`, s (> 0 keeps accelerations bounded).
    pub min_duration_s: f64,
    /// Longest accepted `duration_s`, s.
    pub max_duration_s: f64,
    /// Largest accepted `| |q| - 1 |` of an orientation quaternion.
    pub quaternion_tolerance: f64,
}

const PLATE_LINEAR_VELOCITY: [&str; 3] = names3!("plate_linear_velocity");
const PLATE_ANGULAR_VELOCITY: [&str; 3] = names3!("plate_angular_velocity");
const SPHERE_ANGULAR_VELOCITY: [&str; 3] = names3!("sphere_angular_velocity");
const PLATE_POSITION: [&str; 3] = names3!("plate_position");
const PLATE_ORIENTATION: [&str; 4] = names4!("plate_orientation");
const SPHERE_ORIENTATION: [&str; 4] = names4!("sphere_orientation");

impl OperatorCommand {
    /// The iceoryx2 type name (equal to the `#[type_name]` attribute; a test checks it).
    pub const TYPE_NAME: &'static str = "cdpr/OperatorCommand/v1";
    /// `size_of::<Self>()`.
    pub const SIZE: usize = 240;

    /// Flag: `plate_orientation` is part of the pose target.
    pub const PLATE_ORIENTATION: u32 = 1 << 0;
    /// Flag: `sphere_orientation` is part of the pose target.
    pub const SPHERE_ORIENTATION: u32 = 1 << 1;
    /// Every flag v1 defines.
    pub const KNOWN_FLAGS: u32 = Self::PLATE_ORIENTATION | Self::SPHERE_ORIENTATION;

    /// A `hold` command from `source` (1 to 16 bytes of `[A-Za-z0-9_-]`); the other
    /// constructors below turn it into another mode.
    pub fn new(source: &str, sequence: u32, timestamp_ns: u64) -> Result<Self, NameError> {
        Ok(Self {
            timestamp_ns,
            sequence,
            mode: CommandMode::Hold.code(),
            source_id: encode_id("source id", source)?,
            ..Self::default()
        })
    }

    /// Velocity teleoperation with the given plate twist and sphere angular velocity.
    pub fn velocity(mut self, linear: [f64; 3], angular: [f64; 3], sphere: [f64; 3]) -> Self {
        self.mode = CommandMode::Velocity.code();
        self.plate_linear_velocity = linear;
        self.plate_angular_velocity = angular;
        self.sphere_angular_velocity = sphere;
        self
    }

    /// A pose target: reach `position` in `duration_s`, with optional orientations.
    pub fn pose_target(
        mut self,
        position: [f64; 3],
        plate_orientation: Option<[f64; 4]>,
        sphere_orientation: Option<[f64; 4]>,
        duration_s: f64,
    ) -> Self {
        self.mode = CommandMode::PoseTarget.code();
        self.plate_position = position;
        self.duration_s = duration_s;
        self.flags &= !Self::KNOWN_FLAGS;
        if let Some(q) = plate_orientation {
            self.plate_orientation = q;
            self.flags |= Self::PLATE_ORIENTATION;
        }
        if let Some(q) = sphere_orientation {
            self.sphere_orientation = q;
            self.flags |= Self::SPHERE_ORIENTATION;
        }
        self
    }

    /// Play the trajectory called `name` (1 to 32 bytes of `[A-Za-z0-9_-]`).
    pub fn trajectory(mut self, name: &str) -> Result<Self, NameError> {
        self.mode = CommandMode::Trajectory.code();
        self.trajectory = encode_id("trajectory name", name)?;
        Ok(self)
    }

    /// An e-stop request.
    pub fn estop(mut self) -> Self {
        self.mode = CommandMode::Estop.code();
        self
    }

    /// A reset request.
    pub fn reset(mut self) -> Self {
        self.mode = CommandMode::Reset.code();
        self
    }

    /// The mode, if its code is known.
    pub fn mode(&self) -> Result<CommandMode, UnknownCode> {
        CommandMode::from_code(self.mode)
    }

    /// The source id, if well formed.
    pub fn source(&self) -> Option<&str> {
        decode_id(&self.source_id)
    }

    /// The trajectory name, if well formed.
    pub fn trajectory_name(&self) -> Option<&str> {
        decode_id(&self.trajectory)
    }

    /// The target plate orientation, if the pose target has one.
    pub fn plate_orientation_target(&self) -> Option<[f64; 4]> {
        (self.flags & Self::PLATE_ORIENTATION != 0).then_some(self.plate_orientation)
    }

    /// The target sphere orientation, if the pose target has one.
    pub fn sphere_orientation_target(&self) -> Option<[f64; 4]> {
        (self.flags & Self::SPHERE_ORIENTATION != 0).then_some(self.sphere_orientation)
    }

    /// Refuses a command the core must not act on, naming the first bad field. Checks, in
    /// order: the mode code; then, except for `estop` (an e-stop is honoured however
    /// malformed the rest is), the source id, the flags, that *every* float is finite (the
    /// core logs and records whole commands, and a NaN anywhere means a broken sender), and
    /// the ranges of the fields the mode uses. Allocation-free.
    ///
    /// Arbitration, sequence order and staleness need the core's state and are checked
    /// there ([`Reason::RejectedNotInControl`], [`Reason::StaleCommand`]).
    pub fn validate(&self, limits: &CommandLimits) -> Result<(), Rejection> {
        let mode = self
            .mode()
            .map_err(|_| Rejection::new("mode", Reason::UnknownMode))?;
        if mode == CommandMode::Estop {
            return Ok(());
        }
        if self.source().is_none() {
            return Err(Rejection::new("source_id", Reason::InvalidId));
        }
        validate::known_bits(self.flags, Self::KNOWN_FLAGS, "flags")?;
        self.check_finite()?;

        let bad = Reason::OutOfRangeCommand;
        match mode {
            CommandMode::Velocity => {
                let l = limits;
                validate::norm_at_most(
                    &self.plate_linear_velocity,
                    l.max_plate_speed,
                    "plate_linear_velocity",
                    bad,
                )?;
                validate::norm_at_most(
                    &self.plate_angular_velocity,
                    l.max_plate_angular_speed,
                    "plate_angular_velocity",
                    bad,
                )?;
                validate::norm_at_most(
                    &self.sphere_angular_velocity,
                    l.max_sphere_angular_speed,
                    "sphere_angular_velocity",
                    bad,
                )?;
            }
            CommandMode::PoseTarget => {
                let (min, max) = (&limits.position_min, &limits.position_max);
                validate::within(&self.plate_position, min, max, &PLATE_POSITION, bad)?;
                let d = self.duration_s;
                if !(limits.min_duration_s <= d && d <= limits.max_duration_s) {
                    return Err(Rejection::new("duration_s", bad));
                }
                let tol = limits.quaternion_tolerance;
                if let Some(q) = self.plate_orientation_target() {
                    validate::unit_quaternion(&q, tol, "plate_orientation", bad)?;
                }
                if let Some(q) = self.sphere_orientation_target() {
                    validate::unit_quaternion(&q, tol, "sphere_orientation", bad)?;
                }
            }
            CommandMode::Trajectory => {
                if self.trajectory_name().is_none() {
                    return Err(Rejection::new("trajectory", Reason::InvalidId));
                }
            }
            CommandMode::Hold | CommandMode::Estop | CommandMode::Reset => {}
        }
        Ok(())
    }

    fn check_finite(&self) -> Result<(), Rejection> {
        let nf = Reason::NonFiniteCommand;
        validate::finite(&self.plate_linear_velocity, &PLATE_LINEAR_VELOCITY, nf)?;
        validate::finite(&self.plate_angular_velocity, &PLATE_ANGULAR_VELOCITY, nf)?;
        validate::finite(&self.sphere_angular_velocity, &SPHERE_ANGULAR_VELOCITY, nf)?;
        validate::finite(&self.plate_position, &PLATE_POSITION, nf)?;
        validate::finite(&self.plate_orientation, &PLATE_ORIENTATION, nf)?;
        validate::finite(&self.sphere_orientation, &SPHERE_ORIENTATION, nf)?;
        validate::finite1(self.duration_s, "duration_s", nf)
    }
}

impl Default for OperatorCommand {
    /// All zero, identity quaternions, and mode code 0, which no mode has: a default command
    /// is refused until a constructor gives it a mode.
    fn default() -> Self {
        Self {
            timestamp_ns: 0,
            sequence: 0,
            mode: 0,
            source_id: [0; SOURCE_ID_LEN],
            flags: 0,
            reserved: 0,
            plate_linear_velocity: [0.0; 3],
            plate_angular_velocity: [0.0; 3],
            sphere_angular_velocity: [0.0; 3],
            plate_position: [0.0; 3],
            plate_orientation: IDENTITY_QUATERNION,
            sphere_orientation: IDENTITY_QUATERNION,
            duration_s: 0.0,
            trajectory: [0; TRAJECTORY_NAME_LEN],
        }
    }
}
