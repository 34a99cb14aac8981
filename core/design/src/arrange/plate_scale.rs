//! Plates with the anchor points spread wider or closer (`cdpr arrange --plate-scale`):
//! the paper blames the prototype's sensitivity on anchor points "very close to each other";
//! scaling the candidates R1..R15 radially about the plate centre tests that diagnosis.
//!
//! What is scaled: the x and y coordinates (F1) of every candidate anchor point, about the
//! plate centre O1 (the origin of F1, on the axis of the wrist). What is not: z, the
//! offsets of the points above and below the plate's mid-plane (`±0.03 m` in
//! `creator.toml`), since those come from the plate's thickness, which a wider plate need
//! not change; nor the wrist (sphere, wheels, drum radius), the mass, the centre of mass
//! and the workspace box: the same wrist on a wider plate. The weight of a wider plate is
//! not modelled.

use cdpr_model::geometry::robot::Robot;
use cdpr_model::N_ANCHORS;

/// A plate scale that cannot be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlateScaleError {
    #[error("plate scale must be a positive finite number, got {0}")]
    NotPositive(f64),
    /// With the robot's own arrangement the scaled plate is invalid (a zero-length cable
    /// inside the workspace box, say).
    #[error("plate scale {scale}: {field}: {reason}")]
    Invalid {
        scale: f64,
        field: String,
        reason: String,
    },
}

/// The same robot with every candidate anchor point's x and y multiplied by `scale` (z
/// kept), and the anchors `b_i` of its arrangement resolved again.
pub fn scaled_plate(robot: &Robot, scale: f64) -> Result<Robot, PlateScaleError> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(PlateScaleError::NotPositive(scale));
    }
    let mut r = robot.clone();
    for a in 0..N_ANCHORS {
        r.anchor_candidates[a].x *= scale;
        r.anchor_candidates[a].y *= scale;
    }
    r.with_arrangement(robot.arrangement)
        .map_err(|(field, reason)| PlateScaleError::Invalid { scale, field, reason })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_x_and_y_only_and_keeps_the_arrangement() {
        let r = Robot::default_robot();
        let s = scaled_plate(&r, 1.5).unwrap();
        for a in 0..N_ANCHORS {
            let (p, q) = (r.anchor_candidates[a], s.anchor_candidates[a]);
            assert!((q.x - 1.5 * p.x).abs() < 1e-15 && (q.y - 1.5 * p.y).abs() < 1e-15);
            assert_eq!(q.z, p.z);
        }
        assert_eq!(s.arrangement, r.arrangement);
        assert_eq!(s.loops, r.loops);
        for i in 0..8 {
            assert_eq!(s.b[i], s.anchor_candidates[s.arrangement.anchor[i]]);
        }
        assert_eq!(s.wrist_block, r.wrist_block);
        assert_eq!(scaled_plate(&r, 1.0).unwrap(), r);
    }

    proptest::proptest! {
        /// Scaling by s then by 1/s gives the plate back; distances from the plate axis
        /// scale by s, heights do not change.
        #[test]
        fn scaling_is_radial_and_invertible(s in 0.2f64..5.0) {
            let r = Robot::default_robot();
            let a = scaled_plate(&r, s).unwrap();
            let back = scaled_plate(&a, 1.0 / s).unwrap();
            for k in 0..N_ANCHORS {
                let (p, q) = (r.anchor_candidates[k], a.anchor_candidates[k]);
                proptest::prop_assert!((q.xy().norm() - s * p.xy().norm()).abs() < 1e-12);
                proptest::prop_assert!((back.anchor_candidates[k] - p).norm() < 1e-12);
            }
        }
    }

    #[test]
    fn refuses_non_positive_scales() {
        let r = Robot::default_robot();
        for s in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                scaled_plate(&r, s),
                Err(PlateScaleError::NotPositive(_))
            ));
        }
    }
}
