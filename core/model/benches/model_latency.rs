//! Per-call latency of one full model evaluation (median and p99), beside a baseline that
//! does the same arithmetic on heap-allocated `DMatrix` — what a port of a MATLAB/Python
//! implementation typically looks like. Run: `cargo bench -p cdpr-model --bench model_latency`.

mod common;

use cdpr_model::{Pose, Robot, Vector3};
use common::{header, measure, row, Lcg};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;

/// The same model with dynamically sized, heap-allocated matrices.
fn eval_dynamic(robot: &Robot, pose: &Pose) -> (DMatrix<f64>, DVector<f64>) {
    let r = DMatrix::from_column_slice(3, 3, pose.r.as_slice());
    let p = DVector::from_column_slice(pose.p.as_slice());
    let mut w = DMatrix::zeros(9, 8);
    for i in 0..8 {
        let a = DVector::from_column_slice(robot.a[i].as_slice());
        let b = DVector::from_column_slice(robot.b[i].as_slice());
        let rb = &r * b;
        let l = a - &p - &rb;
        let u = &l / l.norm();
        let d = Vector3::new(rb[0], rb[1], rb[2]).cross(&Vector3::new(u[0], u[1], u[2]));
        for k in 0..3 {
            w[(k, i)] = u[k];
            w[(3 + k, i)] = d[k];
        }
    }
    let jt = DMatrix::from_column_slice(3, 3, robot.wrist.j_w_inv_t.as_slice());
    let wc = DMatrix::from_column_slice(3, 8, robot.w_c.as_slice());
    let sw = &r * jt * wc;
    w.view_mut((6, 0), (3, 8)).copy_from(&sw);
    let f = robot.gravity_vector() * robot.mass;
    let m = (pose.r * robot.center_of_mass).cross(&f);
    let we = DVector::from_iterator(9, f.iter().chain(m.iter()).copied().chain([0.0; 3]));
    (w, we)
}

fn main() {
    let robot = Robot::default_robot();
    let mut rng = Lcg(7);
    let span = robot.workspace_max - robot.workspace_min;
    let poses: Vec<Pose> = (0..256)
        .map(|_| {
            let p = robot.workspace_min
                + Vector3::new(rng.next() * span.x, rng.next() * span.y, rng.next() * span.z);
            Pose::from_rpy(
                p,
                0.3 * (rng.next() - 0.5),
                0.3 * (rng.next() - 0.5),
                rng.next() - 0.5,
            )
        })
        .collect();
    let mut i = 0;
    let mut next = || {
        i = (i + 1) % poses.len();
        &poses[i]
    };
    header();
    let base = measure(32, 20_000, || {
        black_box(eval_dynamic(&robot, black_box(next())));
    });
    let ours = measure(32, 20_000, || {
        black_box(robot.eval(black_box(next()), &Vector3::zeros()).unwrap());
    });
    row("baseline: same model on DMatrix (heap)", &base, None);
    row("cdpr-model eval (lengths, u, W 9x8, w_e)", &ours, Some(&base));
    let full = measure(32, 20_000, || {
        let e = robot.eval(black_box(next()), &Vector3::zeros()).unwrap();
        black_box(robot.motor_coordinates_from_lengths(&e.cables.lengths, &Vector3::zeros()));
    });
    row("cdpr-model eval + motor coordinates q", &full, Some(&base));
}
