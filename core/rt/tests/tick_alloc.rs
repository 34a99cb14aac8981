//! No allocation in 10,000 ticks with commands (a trajectory among them) and feedback.

// The counting allocator is the model crate's, shared rather than copied.
mod support;

#[global_allocator]
static GLOBAL: cdpr_testing::Counting = cdpr_testing::Counting;

#[test]
fn ten_thousand_ticks_allocate_nothing() {
    let mut rig = support::Rig::with_trajectories(vec![("move".into(), support::move_trajectory())]);
    // Warm up (first ticks may not be representative of the loop: none should allocate,
    // but construction did).
    for _ in 0..10 {
        rig.velocity([0.05, 0.0, 0.0]);
    }
    let before = cdpr_testing::allocs();
    let mut played = (false, false);
    for k in 0..10_000u32 {
        let v = if (k / 2000) % 2 == 0 { 0.05 } else { -0.05 };
        if k < 1500 {
            // Go to the trajectory's start, then play it.
            let c = rig.command().trajectory("move").unwrap();
            rig.step(&[c]);
            for e in rig.out.events() {
                played.0 |= e.kind() == Ok(cdpr_msgs::EventKind::TrajectoryStarted);
                played.1 |= e.kind() == Ok(cdpr_msgs::EventKind::TrajectoryFinished);
            }
            continue;
        }
        match k % 1000 {
            500 => {
                let c = rig.command().velocity([f64::NAN, 0.0, 0.0], [0.0; 3], [0.0; 3]);
                rig.step(&[c]);
            }
            700 => rig.step(&[]),
            800 if k == 3800 => {
                let c = rig.command().estop();
                rig.step(&[c]);
            }
            900 if k == 3900 => {
                let c = rig.command().reset();
                rig.step(&[c]);
            }
            _ => rig.velocity([v, 0.02, 0.0]),
        }
    }
    let n = cdpr_testing::allocs() - before;
    assert_eq!(n, 0, "{n} allocations in 10,000 ticks");
    assert_eq!(played, (true, true), "the trajectory played");
    assert!(rig.out.telemetry.has(cdpr_msgs::Telemetry::ESTIMATE_VALID));
    assert_eq!(rig.out.telemetry.safety_state(), Ok(cdpr_msgs::SafetyState::Ok));
}
