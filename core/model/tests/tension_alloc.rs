//! Tension distribution allocates nothing: a counting global allocator watches `solve`
//! (every mode and method, feasible and infeasible poses, so the BVLS fallback, the SVD
//! fallback and the least-distance path are all exercised) and `is_feasible`.

use cdpr_model::tension::{Method, Mode, TensionSolver};
use cdpr_model::{Eval, Pose, Robot, Vector3, Vector8};

use cdpr_testing::allocs;

#[global_allocator]
static GLOBAL: cdpr_testing::Counting = cdpr_testing::Counting;

#[test]
fn tension_distribution_allocates_nothing() {
    let robot = Robot::default_robot();
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let span = robot.workspace_max - robot.workspace_min;
    // Evaluations made before counting: gravity wrenches (always infeasible in Full
    // mode), wrenches balanced by in-bound tensions (feasible), and a
    // rank-deficient one (all cables vertical: SVD and least-distance paths).
    let mut evals: Vec<Eval> = (0..3000)
        .map(|k| {
            let p = robot.workspace_min + Vector3::new(rnd() * span.x, rnd() * span.y, rnd() * span.z);
            let pose = Pose::from_rpy(p, 0.3 * rnd() - 0.15, 0.3 * rnd() - 0.15, 0.3 * rnd() - 0.15);
            let m_ext = Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.2;
            let mut e = robot.eval(&pose, &m_ext).unwrap();
            if k % 2 == 0 {
                let t = Vector8::from_fn(|_, _| robot.t_min + (robot.t_max - robot.t_min) * rnd());
                e.w_e = -(e.w * t);
            }
            e
        })
        .collect();
    let mut vertical = robot.clone();
    let p = Vector3::new(2.0, 1.75, 2.0);
    for (k, (x, y)) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
        .iter()
        .enumerate()
    {
        let b = Vector3::new(0.1 * x, 0.1 * y, 0.0);
        vertical.b[k] = b;
        vertical.a[k] = p + b + Vector3::new(0.0, 0.0, 1.5);
        vertical.b[k + 4] = b;
        vertical.a[k + 4] = p + b - Vector3::new(0.0, 0.0, 1.2);
    }
    evals.push(vertical.eval(&Pose::at(p), &Vector3::zeros()).unwrap());

    let mut solver = TensionSolver::new(&robot);
    let (mut feasible, mut infeasible, mut acc) = (0usize, 0usize, 0.0);
    let before = allocs();
    for e in &evals {
        for mode in Mode::ALL {
            for method in Method::ALL {
                let r = solver.solve(&robot, e, mode, method);
                acc += r.tensions.sum() + r.residual + r.iterations as f64;
                if r.feasible {
                    feasible += 1;
                } else {
                    infeasible += 1;
                }
            }
            acc += solver.is_feasible(&robot, e, mode) as u8 as f64;
        }
    }
    let after = allocs();
    assert!(acc.is_finite());
    assert!(
        feasible > 1000 && infeasible > 1000,
        "{feasible} / {infeasible}: both paths exercised"
    );
    assert_eq!(
        after - before,
        0,
        "tension distribution allocated {} times",
        after - before
    );
    // The counter works: a Vec allocates.
    let before = allocs();
    let v: Vec<u8> = Vec::with_capacity(16);
    assert!(allocs() > before);
    drop(v);
}
