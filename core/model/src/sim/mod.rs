//! Plant simulator components: winch servos and encoders, the sphere on its omni-wheel
//! friction contacts, the IMU inside the sphere, and their assembly around a pluggable
//! plate model.
//!
//! Every component is deterministic given the seed of [`SimParams`] (its own PRNG,
//! [`Rng`], no external crate), takes the clock as an argument (`step(.., dt)`: nothing
//! reads a wall clock), keeps its state in plain `Copy` structs and never allocates in a
//! step (`tests/sim_alloc.rs` counts).
//!
//! # How the plant assembles (one step of `dt`)
//! 1. **Servos** ([`WinchServos`]): the controller's `q_cmd` (and velocity feedforward)
//!    moves the eight winches within their bandwidth and velocity/acceleration limits,
//!    giving the actual paid-out cable `q`. The **encoders** ([`Encoder`]) quantise `q` for
//!    the controller.
//! 2. **Plate** ([`PlateModel`]): the actual `q` and the last step's sphere moment
//!    `m_ext` give the plate pose, wheel angles `φ` and tensions. The plate is quasi-static:
//!    forward kinetostatics (`crate::kinetostatics::forward`, warm-started:
//!    [`KinetostaticPlate`], which by default leaves `m_ext` out, see its docs) for a plate
//!    on its cables, [`FixedPlate`] for a plate on its support. The loops turn the wheels by
//!    `φ_k = (q_j − q_i − (l_j − l_i)) / (2 r_d)` ([`wheel_angles_from_loops`]).
//! 3. **Rates**: `ω_p = log(R₁ R₀ᵀ)/dt`, `φ̇ = (φ₁ − φ₀)/dt`.
//! 4. **Wrist** ([`WristSim`]): given `R`, `ω_p` and `φ̇`, the sphere follows
//!    `ω_rel = J_w φ̇` while every contact force stays within `μN`, and slips otherwise;
//!    caster balls add friction. Out come the sphere's absolute rate (F0), its orientation
//!    `0R2`, the contact torques and the `m_ext` for the next plate solve.
//! 5. **IMU** ([`Imu`]): gyro and accelerometer in F2 (the sphere centre's acceleration
//!    from the second difference of `O2 = p + R c₂`) and a noisy orientation.
//!
//! [`Plant`] runs exactly this sequence; a different plate model is a different `P`.
//! [`KinetostaticPlate`] is the plate on its cables (quasi-static forward kinetostatics,
//! with a switchable support), and [`Simulation`] runs a whole trajectory through a
//! controller (`crate::control`) and that plant, recording a [`Tick`] per step.

mod contact;
mod imu;
mod kinetostatic_plate;
mod params;
mod pipeline;
mod plant;
mod record;
mod rng;
mod servo;
mod simulation;
mod sphere;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_plant;
#[cfg(test)]
mod tests_sim;
#[cfg(test)]
mod tests_task;

pub use contact::{solve as solve_contacts, ContactSolution};
pub use imu::{Imu, ImuSample, ImuState, ImuTruth, IMU_STREAM};
pub use kinetostatic_plate::{
    check_start, KinetostaticPlate, PlateCounters, PlateError, PlateReport, PlateStatus,
};
pub use params::{
    CasterParams, CasterSection, ContactParams, ContactSection, EncoderResolution, EncoderSection, ImuParams,
    ImuSection, ServoOrder, ServoParams, ServoSection, SimParams, SimSection, SphereParams, SphereSection,
    SphereShell, DEFAULT_COUNTS_PER_REV,
};
pub use plant::{wheel_angles_from_loops, FixedPlate, Plant, PlantOutput, PlateModel, PlateSolution};
pub use record::{SimSummary, SummaryAccumulator, Tick, N_COLUMNS};
pub use rng::Rng;
pub use servo::{Encoder, ServoState, WinchServos};
pub use simulation::{SimError, SimOptions, Simulation};
pub use sphere::{SphereState, WristInput, WristSim, WristStep};
