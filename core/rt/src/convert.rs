//! Conversions between the model's types and the `cdpr-msgs` payload fields.

use cdpr_model::safety::{SafetyReason, SafetyState as ModelState};
use cdpr_model::{Matrix3, Vector3, Vector8};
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

/// `[w, x, y, z]` of a rotation matrix (Shepperd's method).
pub fn quaternion_of(r: &Matrix3) -> [f64; 4] {
    let t = r.trace();
    let q = if t > 0.0 {
        let s = (t + 1.0).sqrt() * 2.0;
        [
            0.25 * s,
            (r[(2, 1)] - r[(1, 2)]) / s,
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(1, 0)] - r[(0, 1)]) / s,
        ]
    } else if r[(0, 0)] > r[(1, 1)] && r[(0, 0)] > r[(2, 2)] {
        let s = (1.0 + r[(0, 0)] - r[(1, 1)] - r[(2, 2)]).sqrt() * 2.0;
        [
            (r[(2, 1)] - r[(1, 2)]) / s,
            0.25 * s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
        ]
    } else if r[(1, 1)] > r[(2, 2)] {
        let s = (1.0 + r[(1, 1)] - r[(0, 0)] - r[(2, 2)]).sqrt() * 2.0;
        [
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            0.25 * s,
            (r[(1, 2)] + r[(2, 1)]) / s,
        ]
    } else {
        let s = (1.0 + r[(2, 2)] - r[(0, 0)] - r[(1, 1)]).sqrt() * 2.0;
        [
            (r[(1, 0)] - r[(0, 1)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
            (r[(1, 2)] + r[(2, 1)]) / s,
            0.25 * s,
        ]
    };
    if q[0] < 0.0 {
        [-q[0], -q[1], -q[2], -q[3]]
    } else {
        q
    }
}

/// The rotation matrix of a quaternion `[w, x, y, z]`, normalised first (so a slightly
/// off-unit sample still gives a rotation); a zero or non-finite one gives the identity,
/// so a display or a check never turns a bad sample into NaNs.
pub fn matrix_of(q: &[f64; 4]) -> Matrix3 {
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    let [w, x, y, z] = if n > 0.0 && n.is_finite() {
        q.map(|c| c / n)
    } else {
        [1.0, 0.0, 0.0, 0.0]
    };
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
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
