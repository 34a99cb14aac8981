//! Kinetostatics as the real-time loop uses it: forward and inverse solves warm-started from
//! the previous 1 ms tick along a slow path (a closed circle, 1 mm per tick, so the
//! benchmark's wrap-around is a tick like any other), and the cold starts.
//!
//! The task law's solve (the sphere centre held, the plate origin solved with the
//! orientation) is measured the same way, alone and as the whole controller step.
//!
//! The robot is the shipped default. The path circles the point near the workspace centre
//! whose least-tilt equilibrium is stable and tilts least (printed at start).

use cdpr_model::control::trajectory::Trajectory;
use cdpr_model::control::{ControlInput, ControlOutput, Controller, TaskController};
use cdpr_model::kinetostatics::{
    forward, forward_cold, inverse, inverse_sphere_center, ForwardOptions, ForwardSolution, InverseOptions,
    InverseSolution,
};
use cdpr_model::{Robot, Vector3, Vector8};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

const TICKS: usize = 600;
const RADIUS: f64 = 0.1;

/// The candidate near the workspace centre whose least-tilt equilibrium is stable and tilts
/// least: the most representative place for a tick loop.
fn centre(robot: &Robot) -> Vector3 {
    let (lo, hi) = (robot.workspace_min, robot.workspace_max);
    let mid = (lo + hi) * 0.5;
    let span = hi - lo;
    let o = InverseOptions::default();
    let mut best = (f64::INFINITY, mid);
    for k in 0..64 {
        let f =
            Vector3::new((k % 4) as f64, ((k / 4) % 4) as f64, (k / 16) as f64) / 3.0 - Vector3::repeat(0.5);
        let p = mid + f.component_mul(&span) * 0.3;
        let inv = inverse(robot, &p, &Vector3::zeros(), &Vector3::zeros(), None, &o);
        if inv.feasible && inv.stability.stable && inv.theta_e < best.0 {
            best = (inv.theta_e, p);
        }
    }
    best.1
}

fn path(c: &Vector3) -> Vec<Vector3> {
    (0..TICKS)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / TICKS as f64;
            c + Vector3::new(RADIUS * (a.cos() - 1.0), RADIUS * a.sin(), 0.0)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let robot = Robot::default_robot();
    let (m0, phi) = (Vector3::zeros(), Vector3::zeros());
    let (fo, io) = (ForwardOptions::default(), InverseOptions::default());
    let ctr = centre(&robot);
    let ps = path(&ctr);
    // Inverse solutions along the path (one lap to settle the warm start), and their q.
    let mut inv = inverse(&robot, &ps[0], &m0, &phi, None, &io);
    let mut invs: Vec<InverseSolution> = Vec::with_capacity(TICKS);
    for lap in 0..2 {
        for p in &ps {
            inv = inverse(&robot, p, &m0, &phi, Some(&inv), &io);
            if lap == 1 {
                invs.push(inv);
            }
        }
    }
    let qs: Vec<Vector8> = invs.iter().map(|s| s.q).collect();
    let feasible = invs.iter().filter(|s| s.feasible).count();
    let max_tilt = invs.iter().map(|s| s.theta_e).fold(0.0, f64::max);
    let stable = invs.iter().filter(|s| s.stability.stable).count();
    eprintln!(
        "kinetostatics bench: robot `{}`, path centre {:.3?}, radius {RADIUS} m, {TICKS} ticks \
         ({:.1} mm per tick); {feasible}/{TICKS} ticks balance, {stable} stable, max theta_e {:.2} deg",
        robot.name,
        ctr.as_slice(),
        1e3 * std::f64::consts::TAU * RADIUS / TICKS as f64,
        max_tilt.to_degrees()
    );

    let mut fw: ForwardSolution = forward_cold(&robot, &qs[0], &m0, &fo);
    let mut i = 0;
    c.bench_function("kinetostatics/forward warm (previous tick)", |b| {
        b.iter(|| {
            i = (i + 1) % TICKS;
            fw = forward(&robot, black_box(&qs[i]), &m0, &fw.guess(), &fo);
            black_box(&fw);
        })
    });
    let no_stab = ForwardOptions {
        stability: false,
        ..fo
    };
    c.bench_function("kinetostatics/forward warm, no stability", |b| {
        b.iter(|| {
            i = (i + 1) % TICKS;
            fw = forward(&robot, black_box(&qs[i]), &m0, &fw.guess(), &no_stab);
            black_box(&fw);
        })
    });
    c.bench_function("kinetostatics/forward cold", |b| {
        b.iter(|| {
            i = (i + 37) % TICKS;
            black_box(forward_cold(&robot, black_box(&qs[i]), &m0, &fo))
        })
    });
    let mut inv = invs[0];
    c.bench_function("kinetostatics/inverse warm (previous tick)", |b| {
        b.iter(|| {
            i = (i + 1) % TICKS;
            inv = inverse(&robot, black_box(&ps[i]), &m0, &phi, Some(&inv), &io);
            black_box(&inv);
        })
    });
    // The task law: the sphere centre on the same path.
    let c_s = robot.wrist.params.center;
    let xs: Vec<Vector3> = ps.iter().map(|p| p + c_s).collect();
    let mut task = inverse_sphere_center(&robot, &xs[0], &m0, &phi, None, &io);
    for x in &xs {
        task = inverse_sphere_center(&robot, x, &m0, &phi, Some(&task), &io);
    }
    c.bench_function("kinetostatics/inverse sphere centre warm (previous tick)", |b| {
        b.iter(|| {
            i = (i + 1) % TICKS;
            task = inverse_sphere_center(&robot, black_box(&xs[i]), &m0, &phi, Some(&task), &io);
            black_box(&task);
        })
    });
    let text = format!(
        "[start]\nplate_position = [{}, {}, {}]\n[[segments]]\nduration = 1.0\n",
        ctr.x, ctr.y, ctr.z
    );
    let tr = Trajectory::from_toml_str(&text, "bench.toml").expect("bench trajectory");
    let mut ctl = TaskController::new(&robot);
    let mut out = ControlOutput::at_rest(Vector8::zeros());
    let mut input = ControlInput {
        dt: 1e-3,
        setpoint: tr.sample(0.0),
        q_measured: Vector8::zeros(),
        sphere_orientation: None,
        sphere_gyro: None,
        plate_measured: None,
    };
    for p in &ps {
        input.setpoint.plate_position = *p;
        ctl.step(&input, &mut out);
    }
    c.bench_function("control/task step (warm, predicted)", |b| {
        b.iter(|| {
            i = (i + 1) % TICKS;
            input.setpoint.plate_position = ps[i];
            ctl.step(black_box(&input), &mut out);
            black_box(&out);
        })
    });
    c.bench_function("kinetostatics/inverse cold", |b| {
        b.iter(|| {
            i = (i + 37) % TICKS;
            black_box(inverse(&robot, black_box(&ps[i]), &m0, &phi, None, &io))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
