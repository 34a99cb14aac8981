//! State updates: connection staleness, the history ring, events, the robot view and the
//! workspace slice.

mod common;

use cdpr_model::Robot;
use cdpr_msgs::{Event, EventKind, Reason};
use cdpr_tui::history::{RateHistory, RateSample};
use cdpr_tui::robot_view::{SLICE_DZ, SLICE_N};
use cdpr_tui::state::MAX_EVENTS;
use cdpr_tui::{AppState, Connection, ControlInfo, Mode, RobotView, WorkspaceSlice};

#[test]
fn connection_goes_waiting_live_stale_lost_and_back() {
    let robot = Robot::default_robot();
    let mut s = AppState::new(&robot, Mode::Monitor);
    s.on_tick(10.0);
    assert_eq!(s.connection, Connection::Waiting);
    s.on_telemetry(&common::telemetry(&robot, 1.0), 10.0);
    assert_eq!(s.connection, Connection::Live);
    s.on_tick(10.4);
    assert_eq!(s.connection, Connection::Live);
    s.on_tick(10.6);
    match s.connection {
        Connection::Stale { age_s } => assert!((age_s - 0.6).abs() < 1e-9),
        c => panic!("{c:?}"),
    }
    s.on_tick(12.9);
    assert!(matches!(s.connection, Connection::Stale { .. }));
    s.on_tick(13.0);
    assert_eq!(s.connection, Connection::Lost);
    s.on_telemetry(&common::telemetry(&robot, 2.0), 13.1);
    assert_eq!(s.connection, Connection::Live);
    s.on_link(false, 13.2);
    assert_eq!(s.connection, Connection::Lost);
    s.on_link(true, 13.3);
    assert_eq!(s.connection, Connection::Live);
}

#[test]
fn history_ring_wraps_and_keeps_the_newest() {
    let mut h = RateHistory::new(10, 1.0); // min spacing 0.1 s
    for i in 0..25 {
        let t = i as f64 * 0.1;
        assert!(h.push(RateSample {
            t,
            desired: [t, 0.0, 0.0],
            measured: None,
            truth: None,
        }));
    }
    assert_eq!(h.len(), 10);
    assert_eq!(h.capacity(), 10);
    let ts: Vec<f64> = h.iter().map(|s| s.t).collect();
    for (k, t) in ts.iter().enumerate() {
        assert!((t - (15 + k) as f64 * 0.1).abs() < 1e-9, "{ts:?}");
    }
    // Too close to the last one: dropped.
    assert!(!h.push(RateSample {
        t: 2.45,
        desired: [0.0; 3],
        measured: None,
        truth: None,
    }));
    // Time going back clears.
    assert!(h.push(RateSample {
        t: 0.0,
        desired: [0.0; 3],
        measured: None,
        truth: None,
    }));
    assert_eq!(h.len(), 1);
}

#[test]
fn state_history_spans_the_window_at_a_high_rate() {
    let robot = Robot::default_robot();
    let mut s = AppState::new(&robot, Mode::Monitor);
    let cap = s.history.capacity();
    for i in 0..20_000 {
        let t = i as f64 * 0.001; // 1 kHz for 20 s
        s.on_telemetry(&common::telemetry(&robot, t), t);
    }
    assert_eq!(s.history.capacity(), cap, "no growth");
    let first = s.history.iter().next().unwrap().t;
    let last = s.history.latest().unwrap().t;
    assert!(last - first >= 9.9 && last - first <= 10.1, "{first}..{last}");
}

#[test]
fn events_keep_the_last_fifty() {
    let robot = Robot::default_robot();
    let mut s = AppState::new(&robot, Mode::Monitor);
    for i in 0..60 {
        let mut e = Event::rejected(
            &cdpr_msgs::Rejection {
                field: "plate_linear_velocity",
                reason: Reason::OutOfRangeCommand,
            },
            i,
            i,
            0,
        );
        // Distinct senders: a repeat of one would be folded into one line.
        e.set_source(&format!("op{i}")).unwrap();
        s.on_event(&e);
    }
    assert_eq!(s.events.len(), MAX_EVENTS);
    assert_eq!(s.events.front().unwrap().sequence, 10);
    let last = s.events.back().unwrap();
    assert_eq!(last.kind, Some(EventKind::CommandRejected));
    assert!(last.text.contains("out_of_range_command"), "{}", last.text);
    assert!(last.text.contains("field=plate_linear_velocity"), "{}", last.text);
    assert!(last.text.contains("by op59"), "{}", last.text);
}

#[test]
fn control_comes_from_telemetry_until_the_source_reports_it() {
    let robot = Robot::default_robot();
    let mut s = AppState::new(&robot, Mode::Console);
    let mut t = common::telemetry(&robot, 0.0);
    t.source_id[..3].copy_from_slice(b"op1");
    s.on_telemetry(&t, 0.0);
    assert_eq!(s.control.holder.as_deref(), Some("op1"));
    assert!(s.control.other_holds());
    s.on_control(ControlInfo {
        holder: Some("me".into()),
        me: Some("me".into()),
    });
    s.on_telemetry(&t, 0.1);
    assert!(s.control.we_hold, "the report wins over telemetry");
}

#[test]
fn robot_view_of_the_default_robot() {
    let r = Robot::default_robot();
    let v = RobotView::new(&r);
    assert_eq!(v.name, r.name);
    assert_eq!(v.t_min, r.t_min);
    assert_eq!(v.t_max, r.t_max);
    assert_eq!(v.loops, r.loops);
    for c in 0..8 {
        assert_eq!(v.exit_points[c], [r.a[c].x, r.a[c].y, r.a[c].z]);
    }
    // Every loop cable is found with its strand; loop cables are 6 of 8.
    let in_loops = (0..8).filter(|&c| v.loop_of(c).is_some()).count();
    assert_eq!(in_loops, 6);
    // Wheel torques agree with the model's W_c t.
    let t: [f64; 8] = std::array::from_fn(|i| 50.0 + 10.0 * i as f64);
    let model = r.wheel_torques(&cdpr_model::Vector8::from(t));
    let ours = v.wheel_torques(&t);
    for k in 0..3 {
        assert!((model[k] - ours[k]).abs() < 1e-12, "{model:?} {ours:?}");
    }
}

#[test]
fn workspace_slice_matches_the_model_and_recomputes_only_on_z_moves() {
    let r = Robot::default_robot();
    let mut s = WorkspaceSlice::new(&r);
    let z = 0.5 * (r.workspace_min.z + r.workspace_max.z);
    assert!(s.update(&r, z));
    eprintln!(
        "workspace slice {SLICE_N}x{SLICE_N} at z {z:.2}: {} feasible, one recompute {:.2} ms",
        s.count,
        s.compute_s * 1e3
    );
    assert_eq!(s.count, s.feasible.iter().filter(|&&f| f).count());
    assert!(s.count > 0 && s.count < SLICE_N * SLICE_N, "{}", s.count);
    // Same answer as the model's grid evaluation on the equivalent 2-D grid.
    let grid = cdpr_design::workspace::Grid {
        n: [SLICE_N - 1, SLICE_N - 1, 1],
        min: cdpr_model::Vector3::new(r.workspace_min.x, r.workspace_min.y, z),
        max: cdpr_model::Vector3::new(r.workspace_max.x, r.workspace_max.y, z),
    };
    let n = cdpr_design::workspace::count_feasible(
        &r,
        &grid,
        &cdpr_model::Matrix3::identity(),
        cdpr_model::tension::Mode::Plate,
        &cdpr_model::Vector3::zeros(),
    );
    assert_eq!(n, 2 * s.count, "two identical layers");
    assert!(!s.update(&r, z + 0.5 * SLICE_DZ));
    assert_eq!(s.computes, 1);
    assert!(s.update(&r, z + 1.5 * SLICE_DZ));
    assert_eq!(s.computes, 2);
}

/// The cost of one recompute over the box's heights (printed; a z with many infeasible
/// points costs more, the exact search runs there).
#[test]
fn workspace_slice_cost_over_heights() {
    let r = Robot::default_robot();
    let mut s = WorkspaceSlice::new(&r);
    let mut worst: f64 = 0.0;
    for k in 0..=10 {
        let z = r.workspace_min.z + (r.workspace_max.z - r.workspace_min.z) * k as f64 / 10.0;
        s.compute(&r, z);
        worst = worst.max(s.compute_s);
        eprintln!(
            "slice z {z:.2}: {:4} feasible, {:.2} ms",
            s.count,
            s.compute_s * 1e3
        );
    }
    eprintln!("worst slice recompute {:.2} ms", worst * 1e3);
    assert_eq!(s.computes, 11);
}
