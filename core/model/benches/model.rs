//! One full model evaluation (lengths, unit vectors, `W` with the wrist rows, wrench) and
//! its parts, cycling through poses spread over the default workspace.

use cdpr_model::{Pose, Robot, Twist, Vector3};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn poses(robot: &Robot, n: usize) -> Vec<Pose> {
    let span = robot.workspace_max - robot.workspace_min;
    (0..n)
        .map(|i| {
            let f = |k: usize| ((i * (7 + 4 * k) + 3 * k) % n) as f64 / n as f64;
            let p = robot.workspace_min + Vector3::new(f(0) * span.x, f(1) * span.y, f(2) * span.z);
            Pose::from_rpy(p, 0.3 * (f(0) - 0.5), 0.3 * (f(1) - 0.5), f(2) - 0.5)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let robot = Robot::default_robot();
    let ps = poses(&robot, 128);
    let tw = Twist {
        v: Vector3::new(0.1, 0.0, 0.0),
        omega: Vector3::new(0.0, 0.0, 0.1),
        omega_rel: Vector3::new(1.0, 0.0, 0.0),
    };
    let mut i = 0;
    c.bench_function("model/eval (lengths, W 9x8, w_e)", |b| {
        b.iter(|| {
            i = (i + 1) % ps.len();
            black_box(robot.eval(black_box(&ps[i]), &Vector3::zeros()).unwrap())
        })
    });
    c.bench_function("model/eval + q + q_dot", |b| {
        b.iter(|| {
            i = (i + 1) % ps.len();
            let e = robot.eval(black_box(&ps[i]), &Vector3::zeros()).unwrap();
            let q = robot.motor_coordinates_from_lengths(&e.cables.lengths, &Vector3::zeros());
            black_box((q, robot.motor_rates(&e.w, &tw)))
        })
    });
    c.bench_function("model/condition number W 9x8 (SVD)", |b| {
        let e = robot.eval(&ps[0], &Vector3::zeros()).unwrap();
        b.iter(|| black_box(cdpr_model::condition_number_9x8(black_box(&e.w))))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
