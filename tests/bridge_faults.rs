//! What the bridge does when a process dies or freezes, over real Zenoh sessions on
//! 127.0.0.1 against `cdpr core`, `cdpr sim` and `cdpr bridge`:
//! a killed core is announced, reported and refused, and its return announced; a frozen
//! operator loses control with its lease (at most 5 s) and cannot move the robot when it
//! wakes; after a command-watchdog stop the holder must renew before moving again; a killed
//! operator's control goes with its liveliness token. Ports 18120..18129; one system at a
//! time; bounded waits, no timing asserts.

mod remote_support;
mod support;

use std::time::Duration;

use cdpr_json::{ControlAction, CoreLink};
use remote_support::*;
use support::{wait_for, Proc};

/// SIGKILL of the core: `core_lost` event, `status` says so (never "ok"), motion commands
/// and control requests refused; the core restarted: `core_back`.
#[test]
fn a_killed_core_is_announced_refused_and_its_return_announced() {
    let _one = serial();
    let ep = "tcp/127.0.0.1:18121";
    let mut sys = System::start("faults-core", ep, &[]);
    let alice = operator(ep, Some("alice"));
    let w = Watch::new(ep);
    let (watcher, state, events) = (&w.client, &w.state, &w.events);
    state_until(state, "telemetry", || {}, |t| t.estimate_valid);
    assert_eq!(watcher.status().unwrap().core, CoreLink::Live);
    let got = wait_for("alice's control", || {
        alice
            .control(ControlAction::Acquire, Some(5.0))
            .ok()
            .filter(|r| r.granted)
    });
    assert!(got.token.is_some());

    sys.core.as_mut().unwrap().stop("KILL");
    let e = event_until(events, "core_lost", |e| e.kind == "core_lost");
    assert_eq!(e.reason, "core_lost");
    let status = watcher.status().unwrap();
    assert_eq!(status.core, CoreLink::Lost, "{status:?}");
    assert_eq!(status.safety_state, None, "{status:?}");
    assert_eq!(status.reason.as_deref(), Some("core_lost"), "{status:?}");

    alice.velocity([0.1, 0.0, 0.0], [0.0; 3]).unwrap();
    let e = event_until(events, "the motion's refusal", |e| e.kind == "command_rejected");
    assert_eq!(e.reason, "core_lost", "{e:?}");
    let r = alice.control(ControlAction::Renew, Some(5.0)).unwrap();
    assert!(!r.granted, "renew while the core is lost: {r:?}");
    let bob = operator(ep, Some("bob"));
    let r = bob.acquire(1.0).unwrap();
    assert!(!r.granted, "acquire while the core is lost: {r:?}");

    sys.restart_core("core-restarted");
    let e = event_until(events, "core_back", |e| e.kind == "core_back");
    assert_eq!(e.reason, "none");
    let status = wait_for("status live", || {
        watcher.status().ok().filter(|s| s.core == CoreLink::Live)
    });
    assert!(status.safety_state.is_some(), "{status:?}");
}

/// The holder stops sending (the core's watchdog stops the robot): its next motion command
/// is refused until it renews; after the renew it moves again.
#[test]
fn after_a_watchdog_stop_the_holder_must_renew_before_moving() {
    let _one = serial();
    let ep = "tcp/127.0.0.1:18122";
    let _sys = System::start("faults-watchdog", ep, &[]);
    let alice = operator(ep, Some("alice"));
    let w = Watch::new(ep);
    let (state, events) = (&w.state, &w.events);
    state_until(state, "telemetry", || {}, |t| t.estimate_valid);
    // Acquired by hand: no background renewals.
    wait_for("alice's control", || {
        alice
            .control(ControlAction::Acquire, Some(5.0))
            .ok()
            .filter(|r| r.granted)
    });
    drive_a_little(&alice, state);
    state_until(
        state,
        "the watchdog stop",
        || {},
        |t| t.reason == "command_timeout",
    );
    let rest = state_until(state, "the robot at rest", || {}, |t| t.safety_state == "stopped");
    event_until(events, "the renew demand", |e| {
        e.kind == "control_changed" && e.reason == "command_timeout"
    });
    alice.velocity([0.1, 0.0, 0.0], [0.0; 3]).unwrap();
    let e = event_until(events, "the refusal", |e| e.kind == "command_rejected");
    assert_eq!(e.reason, "command_timeout", "{e:?}");
    let still = newest(state);
    assert!(moved(&rest, &still) < 1e-3, "moved without a renew");
    assert!(alice.control(ControlAction::Renew, Some(5.0)).unwrap().granted);
    drive_a_little(&alice, state);
}

/// `cdpr teleop` frozen by SIGSTOP while driving loses control with its lease (asked 30 s,
/// granted at most 5 s); after SIGCONT it cannot move the robot. A `cdpr teleop` killed by
/// SIGKILL loses control with its liveliness token, and another operator can acquire.
#[test]
fn a_frozen_or_killed_operator_loses_control_and_cannot_move_the_robot() {
    let _one = serial();
    let ep = "tcp/127.0.0.1:18123";
    let sys = System::start("faults-operator", ep, &[]);
    let w = Watch::new(ep);
    let (watcher, state, events) = (&w.client, &w.state, &w.events);
    state_until(state, "telemetry", || {}, |t| t.estimate_valid);
    let teleop = |id: &str| -> Proc {
        let args: Vec<String> = [
            "teleop",
            "-e",
            ep,
            "--robot",
            ROBOT,
            "--operator",
            id,
            "--lease",
            "30",
            "velocity",
            "--linear",
            "0.03,0,0",
            "--for",
            "120",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        spawn(id, &args, &sys.dir)
    };

    let mut frozen = teleop("frozen");
    wait_for("the teleop's control", || {
        watcher
            .status()
            .ok()
            .filter(|s| s.holder.as_deref() == Some("frozen"))
    });
    let x0 = newest(state).commanded_position[0];
    state_until(
        state,
        "the teleop's motion",
        || {},
        |t| t.commanded_position[0] - x0 > 0.005,
    );
    let granted = watcher.status().unwrap().lease_remaining_s.unwrap();
    assert!(granted <= 5.0 + 1e-9, "lease {granted} s");
    frozen.signal("STOP");
    // The lease (at most 5 s) lapses; 20 s is generous, and shorter than the old 30 s.
    event_within(
        events,
        Duration::from_secs(20),
        "the frozen teleop's lease lapse",
        |e| e.kind == "control_changed" && e.message.as_deref().unwrap_or("").contains("lease not renewed"),
    );
    let rest = state_until(state, "the robot at rest", || {}, |t| t.safety_state == "stopped");
    frozen.signal("CONT");
    // It wakes and streams again: refused, so it stops with an error, and the robot stays
    // put.
    let e = event_until(events, "the woken teleop's refusal", |e| {
        e.kind == "command_rejected" && e.source_id.as_deref() == Some("frozen")
    });
    assert!(
        ["rejected_not_in_control", "not_the_holder_session"].contains(&e.reason.as_str()),
        "{e:?}"
    );
    assert!(!frozen.wait_exit(), "a refused teleop must fail");
    assert!(
        frozen.log().contains("the robot refused the command"),
        "{}",
        frozen.log()
    );
    let after = newest(state);
    assert!(
        moved(&rest, &after) < 1e-3,
        "the woken operator moved the robot: {:?} -> {:?}",
        rest.commanded_position,
        after.commanded_position
    );
    assert!(watcher.status().unwrap().holder.is_none());

    // SIGKILL: the session's link closes, its liveliness token goes, and so does control.
    let mut killed = teleop("killed");
    wait_for("the second teleop's control", || {
        watcher
            .status()
            .ok()
            .filter(|s| s.holder.as_deref() == Some("killed"))
    });
    killed.stop("KILL");
    event_until(events, "control lost with the token", |e| {
        e.kind == "control_changed" && e.message.as_deref().unwrap_or("").contains("vanished")
    });
    let bob = operator(ep, Some("bob"));
    let r = bob.acquire(1.0).unwrap();
    assert!(r.granted, "{r:?}");
}
