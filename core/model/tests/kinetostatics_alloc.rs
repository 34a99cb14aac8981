//! Kinetostatics allocates nothing per call: a counting global allocator (per-thread
//! counter) watches warm-started forward and inverse solves along a path, as the real-time
//! loop makes them every tick, and the cold, slack, over-tightened and infeasible paths too.

use cdpr_model::kinetostatics::{
    equilibrium_report, forward, forward_cold, inverse, ForwardOptions, ForwardStatus, InverseOptions,
};
use cdpr_model::{Robot, Vector3};

use cdpr_testing::allocs;

#[global_allocator]
static GLOBAL: cdpr_testing::Counting = cdpr_testing::Counting;

/// A robot whose loops lift (the shipped config's geometry, another arrangement), so that
/// inverse kinetostatics balances along the whole path.
const FIXTURE: &str = include_str!("../../../configs/lifting-loops.toml");

#[test]
fn kinetostatics_allocates_nothing() {
    let robot = Robot::from_toml_str(FIXTURE, "fixture").unwrap();
    let mut tight = robot.clone();
    tight.t_max = 6.0;
    let centre = (robot.workspace_min + robot.workspace_max) * 0.5;
    // A slow circle, 1 mm per tick, built before counting.
    let path: Vec<Vector3> = (0..2000)
        .map(|k| {
            let a = k as f64 * 1e-3 / 0.2;
            centre + Vector3::new(0.2 * a.cos() - 0.2, 0.2 * a.sin(), 0.05 * a.sin())
        })
        .collect();
    let (m0, phi) = (Vector3::zeros(), Vector3::zeros());
    let (fo, io) = (ForwardOptions::default(), InverseOptions::default());

    let before = allocs();
    let mut inv = inverse(&robot, &path[0], &m0, &phi, None, &io);
    let mut fw = forward_cold(&robot, &inv.q, &m0, &fo);
    let mut acc = 0.0;
    let mut ok = 0;
    for p in &path[1..] {
        inv = inverse(&robot, p, &m0, &phi, Some(&inv), &io);
        fw = forward(&robot, &inv.q, &m0, &fw.guess(), &fo);
        ok += usize::from(inv.feasible && fw.converged);
        acc += inv.theta_e + fw.tensions.sum() + fw.stability.min_eigenvalue;
    }
    // The other paths: a slack cable, an over-tightened one, no balance in bounds, the report.
    let mut q = inv.q;
    q[6] += 0.05;
    let slack = forward(&robot, &q, &m0, &fw.guess(), &fo);
    q[6] -= 0.2;
    let over = forward(&robot, &q, &m0, &fw.guess(), &fo);
    let infeasible = inverse(&tight, &centre, &m0, &phi, None, &io);
    let rep = equilibrium_report(&robot, &centre, &m0, &phi);
    let after = allocs();

    assert_eq!(
        after - before,
        0,
        "kinetostatics allocated {} times",
        after - before
    );
    assert!(acc.is_finite());
    assert_eq!(ok, path.len() - 1, "every tick balanced and converged");
    assert!(slack.converged && slack.n_slack() > 0);
    assert_eq!(over.status, ForwardStatus::Overstretched);
    assert!(!infeasible.feasible);
    assert!(rep.settled.converged && rep.inverse.feasible);
    // The counter works: a Vec allocates.
    let v: Vec<u8> = std::hint::black_box(Vec::with_capacity(16));
    assert!(allocs() > after && v.capacity() >= 16);
}
