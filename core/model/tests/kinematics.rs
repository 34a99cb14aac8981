//! Physics checks of the kinematic/static model: finite differences of `q` against
//! `q_dot = -W^T xi`, frame invariance, and the wrench/equilibrium bookkeeping.

use cdpr_model::geometry::rotation::{exp_so3, rot_rpy, theta_e};
use cdpr_model::{Pose, Robot, Twist, Vector3, Vector8};
use proptest::prelude::*;

fn robot() -> Robot {
    Robot::default_robot()
}

fn arb_v3(r: f64) -> impl Strategy<Value = Vector3> {
    prop::array::uniform3(-r..r).prop_map(Vector3::from)
}

/// Plate poses inside the default workspace box with tilts up to ~30 deg.
fn arb_pose() -> impl Strategy<Value = Pose> {
    (
        prop::array::uniform3(0.0f64..1.0),
        prop::array::uniform3(-0.5f64..0.5),
    )
        .prop_map(|(f, rpy)| {
            let r = robot();
            let p = r.workspace_min + (r.workspace_max - r.workspace_min).component_mul(&Vector3::from(f));
            Pose::from_rpy(p, rpy[0], rpy[1], rpy[2])
        })
}

/// `q` along the motion `p + v s`, `exp(omega s) R`, `phi + phi_dot s`.
fn q_along(robot: &Robot, pose: &Pose, phi: &Vector3, tw: &Twist, phi_dot: &Vector3, s: f64) -> Vector8 {
    let moved = Pose {
        p: pose.p + tw.v * s,
        r: exp_so3(&(tw.omega * s)) * pose.r,
    };
    robot.motor_coordinates(&moved, &(phi + phi_dot * s)).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// The identity that ties kinematics and statics together; it catches sign slips in
    /// `W_TP`, `W_SW = R J_w^-T W_c`, the loop signs of `q` and the wrist Jacobian at once.
    #[test]
    fn finite_differences_match_minus_w_transpose_xi(
        pose in arb_pose(), phi in arb_v3(3.0), v in arb_v3(1.0), om in arb_v3(1.0), om_rel in arb_v3(5.0)
    ) {
        let robot = robot();
        let tw = Twist { v, omega: om, omega_rel: om_rel };
        // The wheels turn so that the sphere's rate relative to the plate (F0) is om_rel.
        let phi_dot = robot.wheel_rates(&pose.r, &om_rel);
        let h = 1e-5;
        let fd = (q_along(&robot, &pose, &phi, &tw, &phi_dot, h) - q_along(&robot, &pose, &phi, &tw, &phi_dot, -h)) / (2.0 * h);
        let e = robot.eval(&pose, &Vector3::zeros()).unwrap();
        let q_dot = robot.motor_rates(&e.w, &tw);
        let scale = q_dot.norm().max(1e-3);
        prop_assert!((fd - q_dot).norm() <= 1e-6 * scale, "fd {fd:?} vs {q_dot:?}");
    }

    /// Moving and turning the whole robot (frame, pose) changes no intrinsic quantity:
    /// lengths and motor coordinates stay, directions and wrench rows turn with it.
    #[test]
    fn frame_invariance(pose in arb_pose(), rpy in prop::array::uniform3(-3.0f64..3.0), d in arb_v3(5.0), phi in arb_v3(2.0)) {
        let robot = robot();
        let q_rot = rot_rpy(rpy[0], rpy[1], rpy[2]);
        let mut moved = robot.clone();
        for i in 0..8 {
            moved.a[i] = q_rot * robot.a[i] + d;
        }
        let pose2 = Pose { p: q_rot * pose.p + d, r: q_rot * pose.r };
        let e1 = robot.eval(&pose, &Vector3::zeros()).unwrap();
        let e2 = moved.eval(&pose2, &Vector3::zeros()).unwrap();
        prop_assert!((e1.cables.lengths - e2.cables.lengths).norm() < 1e-12);
        let q1 = robot.motor_coordinates(&pose, &phi).unwrap();
        let q2 = moved.motor_coordinates(&pose2, &phi).unwrap();
        prop_assert!((q1 - q2).norm() < 1e-12);
        for i in 0..8 {
            prop_assert!((q_rot * e1.cables.units[i] - e2.cables.units[i]).norm() < 1e-12);
        }
        for b in 0..3 {
            let r1 = e1.w.fixed_rows::<3>(3 * b);
            let r2 = e2.w.fixed_rows::<3>(3 * b);
            prop_assert!((q_rot * r1 - r2).norm() < 1e-12);
        }
        prop_assert!((cdpr_model::condition_number_9x8(&e1.w) - cdpr_model::condition_number_9x8(&e2.w)).abs()
            < 1e-8 * cdpr_model::condition_number_9x8(&e1.w));
    }

    /// Virtual work: the power the cables deliver, `t · (-q_dot)`, equals the wrench `W t`
    /// applied along the twist, whatever the tensions.
    #[test]
    fn virtual_work(pose in arb_pose(), t in prop::array::uniform8(0.0f64..100.0), v in arb_v3(1.0), om in arb_v3(1.0), om_rel in arb_v3(3.0)) {
        let robot = robot();
        let e = robot.eval(&pose, &Vector3::zeros()).unwrap();
        let t = Vector8::from(t);
        let tw = Twist { v, omega: om, omega_rel: om_rel };
        let p_cables = -t.dot(&robot.motor_rates(&e.w, &tw));
        let p_wrench = (e.w * t).dot(&tw.as_vector());
        prop_assert!((p_cables - p_wrench).abs() < 1e-9 * (1.0 + p_wrench.abs()));
    }

    /// The sphere rows are the wheel torques mapped through the wrist: `W_SW t = R J_w^-T W_c t`.
    #[test]
    fn wrist_rows_are_wheel_torques(pose in arb_pose(), t in prop::array::uniform8(0.0f64..100.0)) {
        let robot = robot();
        let e = robot.eval(&pose, &Vector3::zeros()).unwrap();
        let t = Vector8::from(t);
        let tau = robot.wheel_torques(&t);
        for (k, pair) in robot.loops.iter().enumerate() {
            prop_assert!((tau[k] - robot.drum_radius * (t[pair[0]] - t[pair[1]])).abs() < 1e-12);
        }
        let m = pose.r * robot.wrist.sphere_moment(&tau);
        prop_assert!((e.w.fixed_rows::<3>(6) * t - m).norm() < 1e-9);
    }
}

#[test]
fn gravity_wrench_is_weight_and_its_moment() {
    let robot = robot();
    let pose = Pose::from_rpy(Vector3::new(2.0, 1.7, 2.0), 0.2, -0.1, 0.4);
    let e = robot.eval(&pose, &Vector3::new(0.1, 0.2, 0.3)).unwrap();
    let weight = robot.mass * robot.gravity;
    assert!((e.w_e[2] + weight).abs() < 1e-12 && e.w_e[0] == 0.0 && e.w_e[1] == 0.0);
    // Moment about O1 of the weight at the centre of mass: r × f, horizontal.
    let rc = pose.r * robot.center_of_mass;
    assert!((e.w_e[3] - (-rc.y * weight)).abs() < 1e-12);
    assert!((e.w_e[4] - (rc.x * weight)).abs() < 1e-12);
    assert!(e.w_e[5].abs() < 1e-15);
    assert_eq!(e.w_e[6], 0.1);
    // Upright plate: the weight hangs under O1 and makes no moment.
    let e0 = robot.eval(&Pose::at(pose.p), &Vector3::zeros()).unwrap();
    assert!(e0.w_e.fixed_rows::<3>(3).norm() < 1e-15);
}

#[test]
fn zero_length_and_non_finite_poses_are_refused() {
    let robot = robot();
    let p = robot.a[2] - robot.b[2];
    let err = robot.eval(&Pose::at(p), &Vector3::zeros()).unwrap_err();
    assert_eq!(err, cdpr_model::ModelError::ZeroLength { cable: 3 });
    let nan = Pose::at(Vector3::new(f64::NAN, 1.0, 1.0));
    assert_eq!(
        robot.eval(&nan, &Vector3::zeros()).unwrap_err(),
        cdpr_model::ModelError::NonFinitePose
    );
}

#[test]
fn lengths_and_loop_coordinates() {
    let robot = robot();
    let pose = Pose::from_rpy(Vector3::new(1.0, 2.0, 3.0), 0.1, 0.2, 0.3);
    let phi = Vector3::new(0.5, -1.0, 2.0);
    let c = robot.cables(&pose).unwrap();
    let q = robot.motor_coordinates(&pose, &phi).unwrap();
    for i in 0..8 {
        let l = robot.a[i] - pose.p - pose.r * robot.b[i];
        assert!((c.lengths[i] - l.norm()).abs() < 1e-14);
        assert!((c.units[i].norm() - 1.0).abs() < 1e-14);
    }
    // Turning wheel k pays out one strand and reels in the other: loop length conserved.
    for (k, pair) in robot.loops.iter().enumerate() {
        assert!(((q[pair[0]] + q[pair[1]]) - (c.lengths[pair[0]] + c.lengths[pair[1]])).abs() < 1e-12);
        assert!(
            (q[pair[1]]
                - q[pair[0]]
                - (c.lengths[pair[1]] - c.lengths[pair[0]])
                - 2.0 * robot.drum_radius * phi[k])
                .abs()
                < 1e-12
        );
    }
    assert!(theta_e(&pose.r) > 0.0);
}
