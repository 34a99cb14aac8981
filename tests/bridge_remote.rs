//! Remote operators over real Zenoh sessions on 127.0.0.1, against `cdpr core`, `cdpr sim`
//! and `cdpr bridge` as separate processes on their own iceoryx2 prefix and ports.
//! Bounded waits with generous timeouts; no timing asserts.

mod remote_support;
mod support;

use cdpr_json::{CommandKind, ControlAction, EventJson};
use cdpr_zenoh::client::Stream;
use cdpr_zenoh::{Client, Role, ZenohOptions};
use remote_support::state_until;
use std::sync::Arc;
use std::time::{Duration, Instant};
use support::{lifting_loops, temp_dir, wait_for, Proc, TIMEOUT};
use zenoh::Wait;

const ROBOT: &str = "lifting-loops";

/// core + sim (+ bridge with `bridge_args`) on an isolated prefix.
fn system(tag: &str, bridge_args: &[&str]) -> (Vec<Proc>, std::path::PathBuf) {
    let dir = temp_dir(tag);
    let ice = cdpr_testing::isolated_config(tag).unwrap();
    let prefix = ice.global.prefix.to_string();
    let cfg = lifting_loops();
    let cfg = cfg.to_str().unwrap();
    let common = ["--config", cfg, "--iceoryx-prefix", &prefix];
    let home = ["--home", "2,1.75,1.6"];
    let sim = Proc::spawn("sim", &[&["sim"][..], &common, &home].concat(), &dir);
    let core = Proc::spawn("core", &[&["core"][..], &common, &home].concat(), &dir);
    let bridge = Proc::spawn("bridge", &[&["bridge"][..], &common, bridge_args].concat(), &dir);
    (vec![sim, core, bridge], dir)
}

fn operator(endpoint: &str, id: Option<&str>, mode: Option<&str>) -> Arc<Client> {
    let mut o = ZenohOptions::connect_to(endpoint);
    o.mode = mode.map(str::to_string);
    let config = o.build(Role::Client).unwrap();
    Arc::new(Client::connect(config, ROBOT, id).unwrap())
}

fn event_until(s: &Stream<EventJson>, what: &str, mut f: impl FnMut(&EventJson) -> bool) -> EventJson {
    let start = Instant::now();
    loop {
        if let Some(e) = s.recv_timeout(Duration::from_millis(50)) {
            if f(&e) {
                return e;
            }
        }
        assert!(start.elapsed() < TIMEOUT, "timed out waiting for event: {what}");
    }
}

#[test]
fn a_client_through_a_router_drives_core_and_sim_and_sees_telemetry_change() {
    let router_ep = "tcp/127.0.0.1:17611";
    let mut rc = zenoh::Config::default();
    rc.insert_json5("mode", "\"router\"").unwrap();
    rc.insert_json5("scouting/multicast/enabled", "false").unwrap();
    rc.insert_json5("listen/endpoints", &format!("[\"{router_ep}\"]"))
        .unwrap();
    let _router = zenoh::open(rc).wait().unwrap();

    let (_procs, _dir) = system(
        "bridge-router",
        &[
            "--mode",
            "client",
            "-e",
            router_ep,
            "--cfg",
            "listen/endpoints:[]",
        ],
    );
    let alice = operator(router_ep, Some("alice"), Some("client"));
    let state = alice.state().unwrap();
    let t0 = state_until(
        &state,
        "telemetry through the router",
        || {},
        |t| t.estimate_valid,
    );
    let x0 = t0.estimated_position[0];

    let _control = wait_for("control", || alice.keep_control(2.0).ok());
    let moved = state_until(
        &state,
        "the plate to move 3 cm",
        || alice.velocity([0.1, 0.0, 0.0], [0.0, 0.0, 0.5]).unwrap(),
        |t| t.estimated_position[0] - x0 > 0.03,
    );
    assert_eq!(moved.safety_state, "ok");
    let status = alice.status().unwrap();
    assert_eq!(status.holder.as_deref(), Some("alice"));
    assert!(status.counters.commands_forwarded > 0);
    assert!(status.counters.state_published > 0);
}

#[test]
fn one_operator_holds_control_others_are_refused_and_its_disappearance_stops_the_robot() {
    let ep = "tcp/127.0.0.1:17621";
    let (_procs, _dir) = system("bridge-arb", &["-l", ep, "--lease", "1"]);
    let alice = operator(ep, Some("alice"), None);
    let bob = operator(ep, Some("bob"), None);
    let events = bob.events().unwrap();
    let state = bob.state().unwrap();
    state_until(&state, "telemetry", || {}, |t| t.estimate_valid);

    let got = wait_for("alice's control", || {
        alice
            .control(ControlAction::Acquire, Some(5.0))
            .ok()
            .filter(|r| r.granted)
    });
    assert_eq!(got.holder.as_deref(), Some("alice"));
    let refused = bob.control(ControlAction::Acquire, None).unwrap();
    assert!(!refused.granted);
    assert_eq!(refused.holder.as_deref(), Some("alice"));

    // Bob's commands are refused, with the reason and the holder named.
    bob.velocity([0.1, 0.0, 0.0], [0.0; 3]).unwrap();
    let e = event_until(&events, "bob's rejection", |e| {
        e.kind == "command_rejected" && e.source_id.as_deref() == Some("bob")
    });
    assert_eq!(e.reason, "rejected_not_in_control");
    assert!(e.message.as_deref().unwrap_or("").contains("alice"), "{e:?}");

    // Alice drives.
    // The newest sample; when none arrived since the last wait, the next one (a NaN here
    // would make the wait below unsatisfiable).
    let x0 = match state.drain().pop() {
        Some(t) => t.commanded_position[0],
        None => state_until(&state, "telemetry", || {}, |_| true).commanded_position[0],
    };
    state_until(
        &state,
        "alice's motion",
        || alice.velocity([0.1, 0.0, 0.0], [0.0; 3]).unwrap(),
        |t| t.safety_state == "ok" && t.commanded_position[0] - x0 > 0.01,
    );

    // Invalid payloads from the holder: rejected by field, counted, never forwarded.
    let bad: [(&[u8], &str); 4] = [
        (b"{not json", ""),
        (
            br#"{"operator":"alice","plate_linear_velocity":[0.1,"x",0]}"#,
            "plate_linear_velocity",
        ),
        (
            br#"{"operator":"alice","plate_linear_velocity":[1e999,0,0]}"#,
            "plate_linear_velocity",
        ),
        (
            br#"{"operator":"alice","plate_linear_velocity":[0.1,0,0],"turbo":true}"#,
            "turbo",
        ),
    ];
    for (payload, field) in bad {
        alice.put_raw(CommandKind::Velocity, payload.to_vec()).unwrap();
        let e = event_until(&events, "a payload rejection", |e| e.kind == "command_rejected");
        let got = e.field.clone().unwrap_or_default();
        assert!(
            got.starts_with(field),
            "payload {:?}: {e:?}",
            String::from_utf8_lossy(payload)
        );
    }
    let status = bob.status().unwrap();
    assert!(status.counters.invalid_payloads >= 4, "{status:?}");

    // Alice vanishes (her session, and so her liveliness token, goes): the robot stops and
    // control is free.
    drop(alice);
    event_until(&events, "control lost", |e| {
        e.kind == "control_changed" && e.message.as_deref().unwrap_or("").contains("vanished")
    });
    state_until(&state, "a controlled stop", || {}, |t| t.mode == "hold");
    let status = wait_for("control to be free", || {
        bob.status().ok().filter(|s| s.holder.is_none())
    });
    assert!(status.holder.is_none());
    assert!(bob.control(ControlAction::Acquire, None).unwrap().granted);

    // E-stop from anyone is obeyed and latches; reset from the holder clears it.
    let carol = operator(ep, Some("carol"), None);
    carol.estop().unwrap();
    state_until(&state, "the e-stop", || {}, |t| t.safety_state == "estop_latched");
    bob.reset().unwrap();
    state_until(&state, "the reset", || {}, |t| t.safety_state != "estop_latched");
}
