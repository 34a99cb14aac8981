//! Tension distribution benchmarks: one call per iteration, cycling through 100 fixed
//! poses spread over the workspace (so branch prediction cannot memorise one pose).
//!
//! Two wrench sets: `gravity` (the robot's own weight, `m_ext = 0`: what a workspace sweep
//! asks; the infeasible share, printed in the table, also pays for the bounded
//! least-squares fallback — in Full mode that is every pose) and `feasible` (wrenches
//! balanced by random in-bound tensions: the cost of a successful solve).
//!
//! `capacity/*` measures `TensionSolver::capacity_margin` (the real-time loop calls it up to
//! twice per tick) on the same pose sets: Plate mode (null space of dimension 2, the LP
//! case that matters) on both wrench sets, and Full mode (dimension 0) for the floor.
//!
//! Besides criterion's estimates, a per-call latency table (median and p99 over 200,000
//! individually timed calls, timer overhead of ~20-40 ns included) is printed first,
//! because tail latency matters for the real-time loop and criterion reports neither.

use cdpr_model::tension::{Method, Mode, TensionSolver};
use cdpr_model::{Eval, Pose, Robot, Vector3, Vector8};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Instant;

const N_POSES: usize = 100;

/// 100 poses on a scrambled 5×5×4 grid over the workspace box with small rotations.
fn evals(robot: &Robot, feasible: bool) -> Vec<Eval> {
    let mut s: u64 = 0x853C_49E6_748F_EA9B;
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let span = robot.workspace_max - robot.workspace_min;
    (0..N_POSES)
        .map(|k| {
            let f = Vector3::new(
                ((k % 5) as f64 + rnd()) / 5.0,
                ((k / 5 % 5) as f64 + rnd()) / 5.0,
                ((k / 25) as f64 + rnd()) / 4.0,
            );
            let p = robot.workspace_min + span.component_mul(&f);
            let pose = Pose::from_rpy(p, 0.2 * rnd() - 0.1, 0.2 * rnd() - 0.1, 0.2 * rnd() - 0.1);
            let mut e = robot.eval(&pose, &Vector3::zeros()).unwrap();
            if feasible {
                let t = Vector8::from_fn(|_, _| robot.t_min + (robot.t_max - robot.t_min) * rnd());
                e.w_e = -(e.w * t);
            }
            e
        })
        .collect()
}

/// The cases measured: name, wrench set, mode, and `None` for `is_feasible`.
const CASES: [(&str, bool, Mode, Option<Method>); 10] = [
    (
        "plate/min-norm/feasible",
        true,
        Mode::Plate,
        Some(Method::MinNorm),
    ),
    (
        "plate/closed-form/feasible",
        true,
        Mode::Plate,
        Some(Method::ClosedForm),
    ),
    (
        "plate/improved-closed-form/feasible",
        true,
        Mode::Plate,
        Some(Method::ImprovedClosedForm),
    ),
    ("plate/is-feasible/feasible", true, Mode::Plate, None),
    (
        "plate/min-norm/gravity",
        false,
        Mode::Plate,
        Some(Method::MinNorm),
    ),
    ("plate/is-feasible/gravity", false, Mode::Plate, None),
    ("full/min-norm/feasible", true, Mode::Full, Some(Method::MinNorm)),
    ("full/min-norm/gravity", false, Mode::Full, Some(Method::MinNorm)),
    ("full/is-feasible/feasible", true, Mode::Full, None),
    ("full/is-feasible/gravity", false, Mode::Full, None),
];

/// The `capacity_margin` cases: name, wrench set, mode.
const CAPACITY: [(&str, bool, Mode); 3] = [
    ("capacity/plate/feasible", true, Mode::Plate),
    ("capacity/plate/gravity", false, Mode::Plate),
    ("capacity/full/feasible", true, Mode::Full),
];

fn call(solver: &mut TensionSolver, robot: &Robot, e: &Eval, mode: Mode, method: Option<Method>) -> f64 {
    match method {
        Some(m) => solver.solve(robot, e, mode, m).residual,
        None => solver.is_feasible(robot, e, mode) as u8 as f64,
    }
}

/// Per-call median and p99 (ns) over individually timed calls, and the feasible share.
fn latency_table(robot: &Robot, sets: &[Vec<Eval>; 2]) {
    println!(
        "{:<40} {:>10} {:>10} {:>10}",
        "tension, per call (ns)", "median", "p99", "feasible"
    );
    let mut solver = TensionSolver::new(robot);
    for (name, feasible, mode, method) in CASES {
        let set = &sets[feasible as usize];
        let ok = set
            .iter()
            .filter(|e| match method {
                Some(m) => solver.solve(robot, e, mode, m).feasible,
                None => solver.is_feasible(robot, e, mode),
            })
            .count();
        let (median, p99) = time_calls(set, |e| call(&mut solver, robot, e, mode, method));
        println!("{name:<40} {median:>10} {p99:>10} {:>7}/{N_POSES}", ok);
    }
    for (name, feasible, mode) in CAPACITY {
        let set = &sets[feasible as usize];
        let ok = set
            .iter()
            .filter(|e| solver.capacity_margin(robot, e, mode).is_some())
            .count();
        let (median, p99) = time_calls(set, |e| solver.capacity_margin(robot, e, mode).unwrap_or(-1.0));
        println!("{name:<40} {median:>10} {p99:>10} {:>7}/{N_POSES}", ok);
    }
}

/// Median and p99 (ns) of `f` over 200,000 individually timed calls cycling through `set`,
/// after 20,000 warm-up calls.
fn time_calls(set: &[Eval], mut f: impl FnMut(&Eval) -> f64) -> (u32, u32) {
    for e in set.iter().cycle().take(20_000) {
        black_box(f(black_box(e)));
    }
    let mut v: Vec<u32> = Vec::with_capacity(200_000);
    for e in set.iter().cycle().take(200_000) {
        let t = Instant::now();
        black_box(f(black_box(e)));
        v.push(t.elapsed().as_nanos() as u32);
    }
    v.sort_unstable();
    (v[v.len() / 2], v[v.len() * 99 / 100])
}

fn bench(c: &mut Criterion) {
    let robot = Robot::default_robot();
    let sets = [evals(&robot, false), evals(&robot, true)];
    latency_table(&robot, &sets);
    let mut solver = TensionSolver::new(&robot);
    for (name, feasible, mode, method) in CASES {
        let set = &sets[feasible as usize];
        let mut i = 0;
        c.bench_function(&format!("tension/{name}"), |b| {
            b.iter(|| {
                i = (i + 1) % N_POSES;
                black_box(call(&mut solver, &robot, black_box(&set[i]), mode, method))
            })
        });
    }
    for (name, feasible, mode) in CAPACITY {
        let set = &sets[feasible as usize];
        let mut i = 0;
        c.bench_function(&format!("tension/{name}"), |b| {
            b.iter(|| {
                i = (i + 1) % N_POSES;
                black_box(solver.capacity_margin(&robot, black_box(&set[i]), mode))
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
