//! # cdpr-model
//!
//! The pure model of the hybrid robot: a cable-driven parallel robot (8 cables) whose top
//! plate carries a parallel spherical wrist driven by three cable loops. Conventions are
//! those of `docs/model.md` (SI units, `R = Rz Ry Rx`, `W = [W_TP; W_SW]`, `W t + w_e = 0`).
//!
//! No I/O beyond reading a config file, no transport, no terminal: later layers (the
//! real-time loop, bridges, UI) call into this crate. Per-pose functions work on
//! fixed-size nalgebra types and never allocate.

pub mod control;
pub mod error;
pub mod geometry;
pub mod kinetostatics;
pub mod sim;
pub mod tension;

pub use error::{ConfigError, ModelError};
pub use geometry::config::RobotConfig;
pub use geometry::kinematics::{Cables, Eval, Pose, Twist};
pub use geometry::robot::{Arrangement, Robot};
pub use geometry::wrist::{Wrist, WristParams};

/// Number of cables (and winches).
pub const N_CABLES: usize = 8;
/// Number of candidate anchor points on the plate (R1..R15).
pub const N_ANCHORS: usize = 15;
/// Number of cable loops (and omni-wheels).
pub const N_LOOPS: usize = 3;

pub type Vector3 = nalgebra::Vector3<f64>;
pub type Vector6 = nalgebra::Vector6<f64>;
pub type Vector8 = nalgebra::SVector<f64, 8>;
pub type Vector9 = nalgebra::SVector<f64, 9>;
pub type Matrix3 = nalgebra::Matrix3<f64>;
pub type Matrix3x8 = nalgebra::SMatrix<f64, 3, 8>;
pub type Matrix6x8 = nalgebra::SMatrix<f64, 6, 8>;
pub type Matrix9x8 = nalgebra::SMatrix<f64, 9, 8>;

macro_rules! cond_fn {
    ($name:ident, $t:ty) => {
        /// 2-norm condition number `sigma_max / sigma_min` (infinite when rank deficient).
        /// Allocation-free: the SVD of a fixed-size matrix lives on the stack.
        pub fn $name(m: &$t) -> f64 {
            let sv = m.singular_values();
            let (max, min) = (sv.max(), sv.min());
            if min.is_nan() || min <= max * 1e-15 {
                f64::INFINITY
            } else {
                max / min
            }
        }
    };
}
cond_fn!(condition_number, Matrix3);
cond_fn!(condition_number_6x8, Matrix6x8);
cond_fn!(condition_number_9x8, Matrix9x8);
