//! Who may move the robot, over real Zenoh sessions on 127.0.0.1 against `cdpr core`,
//! `cdpr sim` and `cdpr bridge`:
//! control bound to the session that acquired it, operator ids validated and backed by a
//! liveliness token, every put on `cmd/estop` an e-stop, decode errors named as such and
//! `check` refusing what `cmd/pose` refuses. Ports 18110..18119; one system at a time;
//! bounded waits, no timing asserts.

mod remote_support;
mod support;

use std::time::{Duration, Instant};

use cdpr_json::{CommandKind, ControlAction, PoseCheckRequest};
use remote_support::*;
use support::wait_for;

/// Another session that writes the holder's id into its payloads (and control requests)
/// cannot move the robot, renew or release the holder's control, nor take it over; each
/// attempt is announced. The holder's own session keeps driving.
#[test]
fn another_session_cannot_impersonate_the_holder() {
    let _one = serial();
    let ep = "tcp/127.0.0.1:18111";
    let _sys = System::start("safety-identity", ep, &[]);
    let alice = operator(ep, Some("alice"));
    let w = Watch::new(ep);
    let (watcher, state, events) = (&w.client, &w.state, &w.events);
    state_until(state, "telemetry", || {}, |t| t.estimate_valid);
    let _control = wait_for("alice's control", || alice.keep_control(2.0).ok());
    drive_a_little(&alice, state);

    // Mallory: an authenticated peer of its own (here: its own session, its own liveliness
    // token), writing alice's id, with no token or a made-up one.
    let mallory = operator(ep, Some("mallory"));
    let forged = "0123456789abcdef0123456789abcdef";
    let velocity = br#"{"operator":"alice","plate_linear_velocity":[0.0,0.1,0.0]}"#;
    // Let alice's motion end (the watchdog stops it), then try to move the robot.
    let rest = state_until(state, "the robot at rest", || {}, |t| t.safety_state == "stopped");
    let start = Instant::now();
    let mut refusals = 0;
    while start.elapsed() < Duration::from_millis(1500) {
        let attachment = [None, Some(forged)][refusals % 2];
        let mut put = mallory.session().put(key("cmd/velocity"), velocity.to_vec());
        if let Some(a) = attachment {
            put = put.attachment(a.as_bytes().to_vec());
        }
        zenoh::Wait::wait(put).unwrap();
        refusals += 1;
        std::thread::sleep(Duration::from_millis(20));
    }
    let e = event_until(events, "the impersonation's rejection", |e| {
        e.kind == "command_rejected" && e.source_id.as_deref() == Some("alice")
    });
    assert_eq!(e.reason, "not_the_holder_session", "{e:?}");
    let after = newest(state);
    assert!(
        moved(&rest, &after) < 1e-3,
        "the impersonator moved the robot: {:?} -> {:?}",
        rest.commanded_position,
        after.commanded_position
    );

    // Nor renew, release or re-acquire alice's control.
    for action in ["renew", "release", "acquire"] {
        let body = format!(r#"{{"operator":"alice","action":"{action}","lease_s":30}}"#);
        for attachment in [None, Some(forged)] {
            let r = raw_query(mallory.session(), "control", &body, attachment);
            assert_eq!(r["granted"], false, "{action} {attachment:?}: {r}");
            assert!(r["token"].is_null(), "{r}");
        }
        let e = event_until(events, "the control impersonation's announcement", |e| {
            e.kind == "command_rejected" && e.reason == "not_the_holder_session"
        });
        assert_eq!(e.source_id.as_deref(), Some("alice"));
    }
    let status = watcher.status().unwrap();
    assert_eq!(status.holder.as_deref(), Some("alice"));
    assert!(status.lease_remaining_s.unwrap() <= 2.0 + 1e-9, "{status:?}");
    assert!(status.counters.not_the_holder_session >= 6, "{status:?}");

    // Alice's own session still drives.
    drive_a_little(&alice, state);
}

/// Ids the docs forbid never hold control; an id needs its liveliness token to acquire,
/// and loses control the moment the token goes.
#[test]
fn ghost_ids_and_tokenless_sessions_never_hold_control() {
    let _one = serial();
    let ep = "tcp/127.0.0.1:18112";
    let _sys = System::start("safety-ghost", ep, &[]);
    let w = Watch::new(ep);
    let (watcher, state, events) = (&w.client, &w.state, &w.events);
    state_until(state, "telemetry", || {}, |t| t.estimate_valid);
    let raw = raw_session(ep);
    for id in ["", &"x".repeat(40), "a/b", "opA ", "é", "*"] {
        let body = serde_json::json!({"operator": id, "action": "acquire", "lease_s": 30.0}).to_string();
        let r = raw_query(&raw, "control", &body, None);
        assert_eq!(r["error"], "invalid_payload", "{id:?}: {r}");
        assert_eq!(r["field"], "operator", "{id:?}: {r}");
    }
    // A well-formed id, but no liveliness token: refused (and announced).
    let body = r#"{"operator":"ghost","action":"acquire"}"#;
    let r = raw_query(&raw, "control", body, None);
    assert_eq!(r["granted"], false, "{r}");
    event_until(events, "the tokenless acquire's announcement", |e| {
        e.kind == "command_rejected"
            && e.reason == "not_the_holder_session"
            && e.source_id.as_deref() == Some("ghost")
    });
    assert!(watcher.status().unwrap().holder.is_none());

    // With the token: granted; without it again: control is gone at once.
    let token = zenoh::Wait::wait(raw.liveliness().declare_token(key("operators/ghost"))).unwrap();
    let r = wait_for("the acquire once the token is seen", || {
        let r = raw_query(&raw, "control", body, None);
        (r["granted"] == true).then_some(r)
    });
    assert_eq!(r["token"].as_str().map(str::len), Some(32), "{r}");
    zenoh::Wait::wait(token.undeclare()).unwrap();
    event_until(events, "control lost with the token", |e| {
        e.kind == "control_changed" && e.message.as_deref().unwrap_or("").contains("vanished")
    });
    assert!(watcher.status().unwrap().holder.is_none());
}

/// Any put on `cmd/estop` latches the e-stop, whatever it carries and whoever sends it.
#[test]
fn every_estop_put_latches_the_estop_whatever_its_payload() {
    let _one = serial();
    let ep = "tcp/127.0.0.1:18113";
    let _sys = System::start("safety-estop", ep, &[]);
    let alice = operator(ep, Some("alice"));
    let w = Watch::new(ep);
    let (state, events) = (&w.state, &w.events);
    state_until(state, "telemetry", || {}, |t| t.estimate_valid);
    let _control = wait_for("alice's control", || alice.keep_control(2.0).ok());
    let stranger = raw_session(ep);
    let big = vec![b'{'; 10 << 20];
    let payloads: [&[u8]; 6] = [
        b"",
        b"{}",
        b"stop",
        br#"{"operator":"a/b"}"#,
        br#"{"operator":"alice","extra":true}"#,
        &big,
    ];
    for p in payloads {
        let shown = String::from_utf8_lossy(&p[..p.len().min(24)]).into_owned();
        raw_put(&stranger, "cmd/estop", p, None);
        state_until(
            state,
            &format!("the e-stop from {shown:?}"),
            || {},
            |t| t.safety_state == "estop_latched",
        );
        let e = event_until(events, "the invalid e-stop's announcement", |e| {
            e.kind == "estop_latched" && e.reason == "invalid_payload"
        });
        assert!(e.message.as_deref().unwrap_or("").contains("obeyed"), "{e:?}");
        // Re-arm for the next payload.
        state_until(
            state,
            "the reset",
            || alice.reset().unwrap(),
            |t| t.safety_state != "estop_latched",
        );
    }
    let status = alice.status().unwrap();
    assert_eq!(status.counters.estops_with_invalid_payload, 6, "{status:?}");
}

/// Decode errors carry `invalid_payload`; `check` refuses the quaternions `cmd/pose`
/// refuses, with the same field.
#[test]
fn decode_errors_are_named_and_check_validates_like_cmd_pose() {
    let _one = serial();
    let ep = "tcp/127.0.0.1:18114";
    let _sys = System::start("safety-decode", ep, &[]);
    let alice = operator(ep, Some("alice"));
    let w = Watch::new(ep);
    let (state, events) = (&w.state, &w.events);
    state_until(state, "telemetry", || {}, |t| t.estimate_valid);
    let _control = wait_for("alice's control", || alice.keep_control(2.0).ok());
    let cases: [(&[u8], &str); 5] = [
        (b"{not json", "invalid_payload"),
        (
            br#"{"operator":"alice","plate_linear_velocity":[0.1,"x",0]}"#,
            "invalid_payload",
        ),
        (br#"{"plate_linear_velocity":[0.1,0,0]}"#, "invalid_payload"),
        (
            br#"{"operator":"alice","plate_linear_velocity":[0.1,0,0],"turbo":1}"#,
            "invalid_payload",
        ),
        (
            br#"{"operator":"alice","plate_linear_velocity":[50,0,0]}"#,
            "out_of_range_command",
        ),
    ];
    for (payload, reason) in cases {
        alice.put_raw(CommandKind::Velocity, payload.to_vec()).unwrap();
        let e = event_until(events, "a rejection", |e| e.kind == "command_rejected");
        assert_eq!(e.reason, reason, "{:?}: {e:?}", String::from_utf8_lossy(payload));
    }

    let centre = [2.0, 1.75, 1.6];
    let ok = alice
        .check(&PoseCheckRequest {
            position: centre,
            orientation: Some([1.0, 0.0, 0.0, 0.0]),
        })
        .unwrap();
    assert!(
        !ok.reason.as_deref().unwrap_or("").contains("orientation"),
        "{ok:?}"
    );
    for q in [[0.0, 0.0, 0.0, 0.0], [1e308, 0.0, 0.0, 0.0]] {
        let r = alice
            .check(&PoseCheckRequest {
                position: centre,
                orientation: Some(q),
            })
            .unwrap();
        assert!(!r.reachable, "check {q:?}: {r:?}");
        assert!(r.reason.as_deref().unwrap_or("").contains("orientation"), "{r:?}");
        let pose = serde_json::json!({"operator": "alice", "position": centre,
            "plate_orientation": q, "duration_s": 2.0});
        alice
            .put_raw(CommandKind::Pose, pose.to_string().into_bytes())
            .unwrap();
        let e = event_until(events, "the pose's rejection", |e| e.kind == "command_rejected");
        assert_eq!(e.field.as_deref(), Some("plate_orientation"), "{q:?}: {e:?}");
    }
    assert!(alice.control(ControlAction::Release, None).unwrap().granted);
}
