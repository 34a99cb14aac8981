//! The per-pose model evaluation allocates nothing: a counting global allocator watches
//! 10,000 evaluations (lengths, `W`, `J_w`-based rows, wrench, `q`, rates, conditions).

use cdpr_model::geometry::rotation::{rpy_of, theta_e};
use cdpr_model::{Pose, Robot, Twist, Vector3};

use cdpr_testing::allocs;

#[global_allocator]
static GLOBAL: cdpr_testing::Counting = cdpr_testing::Counting;

#[test]
fn model_evaluation_allocates_nothing() {
    let robot = Robot::default_robot();
    // Poses made before counting, with a tiny LCG (no allocation, deterministic).
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let span = robot.workspace_max - robot.workspace_min;
    let poses: Vec<Pose> = (0..10_000)
        .map(|_| {
            let p = robot.workspace_min + Vector3::new(rnd() * span.x, rnd() * span.y, rnd() * span.z);
            Pose::from_rpy(p, rnd() - 0.5, rnd() - 0.5, rnd() - 0.5)
        })
        .collect();
    let tw = Twist {
        v: Vector3::new(0.1, 0.2, -0.1),
        omega: Vector3::new(0.0, 0.1, 0.2),
        omega_rel: Vector3::new(1.0, 0.0, -1.0),
    };
    let phi = Vector3::new(0.1, 0.2, 0.3);
    let mut acc = 0.0;

    let before = allocs();
    for pose in &poses {
        let e = robot.eval(pose, &Vector3::zeros()).unwrap();
        let q = robot.motor_coordinates_from_lengths(&e.cables.lengths, &phi);
        let qd = robot.motor_rates(&e.w, &tw);
        let phid = robot.wheel_rates(&pose.r, &tw.omega_rel);
        acc += q.sum() + qd.sum() + phid.sum() + theta_e(&pose.r) + rpy_of(&pose.r).x;
        acc += cdpr_model::condition_number_6x8(&e.w_tp()) + cdpr_model::condition_number_9x8(&e.w);
    }
    let after = allocs();
    assert!(acc.is_finite());
    assert_eq!(
        after - before,
        0,
        "model evaluation allocated {} times",
        after - before
    );
    // The counter works: a Vec allocates.
    let v: Vec<u8> = std::hint::black_box(Vec::with_capacity(16));
    assert!(allocs() > after && v.capacity() >= 16);
}
