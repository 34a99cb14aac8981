//! Static workspace of one arrangement, single-threaded: the feasibility count the
//! arrangement search uses, and the full minimum-norm evaluation `cdpr workspace` prints.
//! Grids of 11 and 12 points per axis (10 and 11 intervals).

use cdpr_design::workspace::{count_feasible, evaluate, Grid};
use cdpr_model::tension::{Method, Mode};
use cdpr_model::{Matrix3, Robot, Vector3};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let robot = Robot::default_robot();
    let mut g = c.benchmark_group("workspace");
    g.sample_size(30);
    for n in [10usize, 11] {
        let grid = Grid::of(&robot, [n, n, n]);
        let pts = grid.len();
        g.bench_function(format!("feasibility count, {pts} points"), |b| {
            b.iter(|| {
                black_box(count_feasible(
                    &robot,
                    &grid,
                    &Matrix3::identity(),
                    Mode::Plate,
                    &Vector3::zeros(),
                ))
            })
        });
        g.bench_function(format!("min-norm evaluate, {pts} points"), |b| {
            b.iter(|| {
                let mut n_s = 0usize;
                evaluate(
                    &robot,
                    &grid,
                    &Matrix3::identity(),
                    Mode::Plate,
                    Method::MinNorm,
                    &Vector3::zeros(),
                    |p| n_s += usize::from(p.feasible()),
                );
                black_box(n_s)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
