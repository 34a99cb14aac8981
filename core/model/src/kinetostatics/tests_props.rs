//! Property tests: the analytic Jacobian against finite differences over random states,
//! round trips at random positions, forward solutions for random motor commands.

use super::tests::{assert_solves, fd_jacobian, fixture, guess_of, point};
use super::*;
use crate::geometry::kinematics::Pose;
use crate::{Vector3, Vector8};
use proptest::prelude::*;

proptest! {
    #[test]
    fn analytic_jacobian_equals_finite_differences(
        f in prop::array::uniform3(0.0f64..1.0),
        rpy in prop::array::uniform3(-0.7f64..0.7),
        phi in prop::array::uniform3(-3.0f64..3.0),
        t in prop::array::uniform8(0.0f64..150.0),
        m in prop::array::uniform3(-1.0f64..1.0),
    ) {
        let robot = fixture();
        let pose = Pose::from_rpy(point(&robot, f), rpy[0], rpy[1], rpy[2]);
        let (phi, t, m) = (Vector3::from(phi), Vector8::from(t), Vector3::from(m));
        let j = forward_jacobian(&robot, &pose, &t, &m).unwrap();
        let jfd = fd_jacobian(&robot, &pose, &phi, &t, &m);
        let err = (j - jfd).amax();
        prop_assert!(err < 1e-6 * (1.0 + j.amax()), "|J - J_fd| = {:e}", err);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn round_trip_at_random_positions(f in prop::array::uniform3(0.1f64..0.9)) {
        let robot = fixture();
        let m0 = Vector3::zeros();
        let inv = inverse(&robot, &point(&robot, f), &m0, &Vector3::zeros(), None, &InverseOptions::default());
        prop_assume!(inv.feasible);
        prop_assert_eq!(inv.status, InverseStatus::Optimal);
        let warm = forward(&robot, &inv.q, &m0, &guess_of(&inv), &ForwardOptions { cold_fallback: false, ..Default::default() });
        assert_solves(&robot, &warm, &inv.q, &m0);
        prop_assert!((warm.pose.p - inv.pose.p).norm() < 1e-8);
        prop_assert!((warm.pose.r - inv.pose.r).amax() < 1e-8);
        prop_assert!((warm.tensions - inv.tensions).amax() < 1e-8 * robot.mass * robot.gravity);
        if inv.stability.stable {
            let cold = forward_cold(&robot, &inv.q, &m0, &ForwardOptions::default());
            assert_solves(&robot, &cold, &inv.q, &m0);
            prop_assert!((cold.pose.p - inv.pose.p).norm() < 1e-8, "cold start found another equilibrium");
        }
    }

    #[test]
    fn forward_solves_random_motor_commands(
        f in prop::array::uniform3(0.25f64..0.75),
        dq in prop::array::uniform8(-0.04f64..0.04),
    ) {
        // Whatever the winches do near an equilibrium, the solver returns a state that solves
        // the equations in force, with its slack cables named and none pushing, or says
        // that no pose meets the commanded lengths.
        let robot = fixture();
        let m0 = Vector3::zeros();
        let inv = inverse(&robot, &point(&robot, f), &m0, &Vector3::zeros(), None, &InverseOptions::default());
        prop_assume!(inv.feasible && inv.stability.stable);
        let q = inv.q + Vector8::from(dq);
        let s = forward(&robot, &q, &m0, &guess_of(&inv), &ForwardOptions::default());
        if s.status == ForwardStatus::Overstretched {
            // Only a winch that reeled in can over-tighten; the diagnosis shows the stretch.
            prop_assert!(dq.iter().any(|&d| d < 0.0));
            let l = robot.motor_coordinates(&s.pose, &s.phi).unwrap();
            prop_assert!((0..8).any(|i| l[i] - q[i] > 1e-8));
        } else {
            assert_solves(&robot, &s, &q, &m0);
            prop_assert!(s.stability.stable || s.stability.min_eigenvalue <= 1e-9);
        }
    }
}
