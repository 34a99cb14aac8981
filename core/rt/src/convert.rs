//! Conversions between the model's types and the `cdpr-msgs` payload fields.

use cdpr_model::control::safety::{SafetyReason, SafetyState as ModelState};
use cdpr_model::{Vector3, Vector8};
use cdpr_msgs::{Reason, SafetyState};

pub(crate) fn state_code(s: ModelState) -> SafetyState {
    match s {
        ModelState::Ok => SafetyState::Ok,
        ModelState::Stopping => SafetyState::Stopping,
        ModelState::Stopped => SafetyState::Stopped,
        ModelState::EstopLatched => SafetyState::EstopLatched,
        ModelState::Fault => SafetyState::Fault,
        ModelState::Restarted => SafetyState::Restarted,
    }
}

pub(crate) fn reason_code(r: SafetyReason) -> Reason {
    match r {
        SafetyReason::None => Reason::None,
        SafetyReason::CommandTimeout => Reason::CommandTimeout,
        SafetyReason::FeedbackLost => Reason::FeedbackLost,
        SafetyReason::Estop => Reason::Estop,
        SafetyReason::TensionBound => Reason::TensionBound,
        SafetyReason::Requested => Reason::OperatorRequest,
        SafetyReason::Restarted => Reason::CoreRestarted,
    }
}

pub(crate) fn arr3(v: &Vector3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

pub(crate) fn arr8(v: &Vector8) -> [f64; 8] {
    let mut a = [0.0; 8];
    a.copy_from_slice(v.as_slice());
    a
}

/// `a` is newer than `b` in wrapping `u32` sequence order.
pub(crate) fn newer(a: u32, b: u32) -> bool {
    a != b && a.wrapping_sub(b) < (1 << 31)
}
