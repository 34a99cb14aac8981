//! [`Truth`]: the simulated plant's true state, published by a simulated drive (`cdpr sim`)
//! on its own stream, `cdpr/<robot>/truth`.
//!
//! Why a stream of its own: the core must control from what a real robot would give it
//! (encoders, the IMU), so the truth is never on the drive's feedback and the core never
//! subscribes to it. Recorders, displays and tests do: they compare what the core measured
//! and showed with what the robot really did, which is how a wrong live sphere rate is
//! seen at all. A real drive simply has no truth stream.

use iceoryx2::prelude::ZeroCopySend;

use crate::layout::pin_layout;
use crate::validate::{self, names3, names4, names8, Rejection};
use crate::{Reason, IDENTITY_QUATERNION, N_LOOPS, N_MOTORS};

/// The plant's true state after one drive cycle (type name `cdpr/Truth/v1`, 384 bytes,
/// align 8). Frames and units as in the crate docs: F0, SI, quaternions `[w, x, y, z]`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cdpr/Truth/v1")]
#[repr(C)]
pub struct Truth {
    /// Drive's monotonic clock, ns (the same clock and instant as the drive's feedback).
    pub timestamp_ns: u64,
    /// Sequence of the [`crate::DriveFeedback`] published with this state.
    pub feedback_sequence: u32,
    /// Bit mask: `SLACK` (a cable is slack), `FELL` (the plate left its equilibrium
    /// branch this cycle), `SLIP_1 << k` (omni-wheel k+1 slips on the sphere).
    pub flags: u32,
    /// Plate origin O1, F0, m.
    pub plate_position: [f64; 3],
    /// Plate orientation `0R1`.
    pub plate_orientation: [f64; 4],
    /// Plate angular velocity, F0, rad/s.
    pub plate_angular_velocity: [f64; 3],
    /// Sphere centre O2, F0, m.
    pub sphere_center: [f64; 3],
    /// Sphere orientation `0R2`.
    pub sphere_orientation: [f64; 4],
    /// Sphere absolute angular velocity, F0, rad/s.
    pub sphere_angular_velocity: [f64; 3],
    /// Sphere angular velocity relative to the plate, F0, rad/s.
    pub sphere_relative_velocity: [f64; 3],
    /// Slip speed at each omni-wheel contact, m/s (0 while it sticks).
    pub wheel_slip: [f64; N_LOOPS],
    /// Omni-wheel angles `φ`, rad.
    pub wheel_angles: [f64; N_LOOPS],
    /// True cable tensions, N (0 for a slack cable; all 0 while the plate rests on a support,
    /// where the model has none).
    pub tensions: [f64; N_MOTORS],
    /// Motor positions the winches really are at (before encoder quantisation), m.
    pub motor_positions: [f64; N_MOTORS],
    /// Parasitic inclination `theta_e` of the true plate orientation, rad.
    pub theta_e: f64,
}

pin_layout!(Truth, size = 384, align = 8, {
    timestamp_ns: u64 = 0,
    feedback_sequence: u32 = 8,
    flags: u32 = 12,
    plate_position: [f64; 3] = 16,
    plate_orientation: [f64; 4] = 40,
    plate_angular_velocity: [f64; 3] = 72,
    sphere_center: [f64; 3] = 96,
    sphere_orientation: [f64; 4] = 120,
    sphere_angular_velocity: [f64; 3] = 152,
    sphere_relative_velocity: [f64; 3] = 176,
    wheel_slip: [f64; 3] = 200,
    wheel_angles: [f64; 3] = 224,
    tensions: [f64; 8] = 248,
    motor_positions: [f64; 8] = 312,
    theta_e: f64 = 376,
});

const PLATE_POSITION: [&str; 3] = names3!("plate_position");
const PLATE_ORIENTATION: [&str; 4] = names4!("plate_orientation");
const PLATE_RATE: [&str; 3] = names3!("plate_angular_velocity");
const SPHERE_CENTER: [&str; 3] = names3!("sphere_center");
const SPHERE_ORIENTATION: [&str; 4] = names4!("sphere_orientation");
const SPHERE_RATE: [&str; 3] = names3!("sphere_angular_velocity");
const SPHERE_REL: [&str; 3] = names3!("sphere_relative_velocity");
const WHEEL_SLIP: [&str; 3] = names3!("wheel_slip");
const WHEEL_ANGLES: [&str; 3] = names3!("wheel_angles");
const TENSIONS: [&str; 8] = names8!("tensions");
const MOTOR_POSITIONS: [&str; 8] = names8!("motor_positions");

impl Truth {
    /// The iceoryx2 type name (equal to the `#[type_name]` attribute; a test checks it).
    pub const TYPE_NAME: &'static str = "cdpr/Truth/v1";
    /// `size_of::<Self>()`.
    pub const SIZE: usize = 384;

    /// Flag: at least one cable is slack (true tension below zero).
    pub const SLACK: u32 = 1 << 0;
    /// Flag: the plate fell this cycle (its equilibrium branch was lost).
    pub const FELL: u32 = 1 << 1;
    /// Flag of omni-wheel 1 slipping; wheel k+1 is `SLIP_1 << k`.
    pub const SLIP_1: u32 = 1 << 2;
    /// Flag: the drive is braking, not following setpoints (`ENABLE` clear, or no setpoint
    /// within the drive's timeout): what the drive really did after a fault.
    pub const BRAKED: u32 = 1 << 5;
    /// Flag: the plate is clamped on its support (a bench stand, `cdpr sim --support`): it
    /// cannot move and the cables' tensions are unknown (`tensions` are 0). Added within v1:
    /// the layout is unchanged, only a bit that was always 0 is now defined.
    pub const ON_SUPPORT: u32 = 1 << 6;
    /// Every flag v1 defines.
    pub const KNOWN_FLAGS: u32 =
        Self::SLACK | Self::FELL | (0b111 * Self::SLIP_1) | Self::BRAKED | Self::ON_SUPPORT;

    /// Whether `flag` is set.
    pub fn has(&self, flag: u32) -> bool {
        self.flags & flag != 0
    }

    /// Sets or clears `flag`.
    pub fn set(&mut self, flag: u32, on: bool) {
        if on {
            self.flags |= flag;
        } else {
            self.flags &= !flag;
        }
    }

    /// Structural checks a reader applies before trusting a sample (from a file or another
    /// process): known flags, every number finite, orientations unit within `tol`.
    pub fn validate(&self, quaternion_tolerance: f64) -> Result<(), Rejection> {
        let bad = Reason::NonFiniteFeedback;
        validate::known_bits(self.flags, Self::KNOWN_FLAGS, "flags")?;
        validate::finite(&self.plate_position, &PLATE_POSITION, bad)?;
        validate::finite(&self.plate_orientation, &PLATE_ORIENTATION, bad)?;
        validate::finite(&self.plate_angular_velocity, &PLATE_RATE, bad)?;
        validate::finite(&self.sphere_center, &SPHERE_CENTER, bad)?;
        validate::finite(&self.sphere_orientation, &SPHERE_ORIENTATION, bad)?;
        validate::finite(&self.sphere_angular_velocity, &SPHERE_RATE, bad)?;
        validate::finite(&self.sphere_relative_velocity, &SPHERE_REL, bad)?;
        validate::finite(&self.wheel_slip, &WHEEL_SLIP, bad)?;
        validate::finite(&self.wheel_angles, &WHEEL_ANGLES, bad)?;
        validate::finite(&self.tensions, &TENSIONS, bad)?;
        validate::finite(&self.motor_positions, &MOTOR_POSITIONS, bad)?;
        validate::finite1(self.theta_e, "theta_e", bad)?;
        let off = Reason::OutOfRangeFeedback;
        validate::unit_quaternion(
            &self.plate_orientation,
            quaternion_tolerance,
            "plate_orientation",
            off,
        )?;
        validate::unit_quaternion(
            &self.sphere_orientation,
            quaternion_tolerance,
            "sphere_orientation",
            off,
        )?;
        Ok(())
    }
}

impl Default for Truth {
    fn default() -> Self {
        Self {
            timestamp_ns: 0,
            feedback_sequence: 0,
            flags: 0,
            plate_position: [0.0; 3],
            plate_orientation: IDENTITY_QUATERNION,
            plate_angular_velocity: [0.0; 3],
            sphere_center: [0.0; 3],
            sphere_orientation: IDENTITY_QUATERNION,
            sphere_angular_velocity: [0.0; 3],
            sphere_relative_velocity: [0.0; 3],
            wheel_slip: [0.0; N_LOOPS],
            wheel_angles: [0.0; N_LOOPS],
            tensions: [0.0; N_MOTORS],
            motor_positions: [0.0; N_MOTORS],
            theta_e: 0.0,
        }
    }
}
