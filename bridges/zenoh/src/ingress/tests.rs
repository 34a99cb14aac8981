use super::*;
use crate::frontend::json::{decode_command, decode_control};
use cdpr_json::ControlAction;

const S: u64 = 1_000_000_000;

fn limits() -> CommandLimits {
    cdpr_rt::TickConfig::for_robot(&cdpr_model::Robot::default_robot(), 1000.0).command_limits
}

fn ingress() -> Ingress {
    let mut i = Ingress::new(limits(), LeaseLimits::default(), 1000);
    i.set_core(CoreLink::Live);
    for who in ["alice", "bob"] {
        i.operator_present(sid(who));
    }
    i
}

fn sid(s: &str) -> SourceId {
    SourceId::parse(s).unwrap()
}

fn token(n: u8) -> ControlToken {
    ControlToken::from_bytes([n; ControlToken::BYTES])
}

fn request(who: &str, action: ControlAction) -> ControlCall {
    ControlCall {
        operator: sid(who),
        action,
        lease_s: Some(1.0),
    }
}

/// Acquires for `who`; the token is `token(who's first byte)`.
fn acquire(i: &mut Ingress, who: &str, now: u64) -> ControlToken {
    let t = token(who.as_bytes()[0]);
    let d = i.on_control(&request(who, ControlAction::Acquire), None, Some(t.clone()), now);
    assert!(d.reply.granted, "{d:?}");
    assert_eq!(d.reply.token, Some(t.to_hex()));
    t
}

/// A put of `bytes` on `cmd/<kind>` with attachment `t`, decoded as the Zenoh front-end does.
fn put(
    i: &mut Ingress,
    kind: CommandKind,
    bytes: &[u8],
    t: Option<&ControlToken>,
    now: u64,
) -> Result<Accepted, Rejected> {
    i.on_command(decode_command(kind, bytes), t, now)
}

/// A command from `who` carrying `who`'s token (as its own session would).
fn cmd(i: &mut Ingress, kind: CommandKind, bytes: &[u8], now: u64) -> Result<Accepted, Rejected> {
    let who = decode_command(kind, bytes)
        .map(|c| c.source.as_str().to_string())
        .unwrap_or_default();
    let t = who.as_bytes().first().map(|b| token(*b));
    put(i, kind, bytes, t.as_ref(), now)
}

fn vel(who: &str, vx: f64) -> Vec<u8> {
    format!(r#"{{"operator":"{who}","plate_linear_velocity":[{vx},0,0]}}"#).into_bytes()
}

fn drained(i: &mut Ingress) -> Vec<OperatorCommand> {
    let mut v = Vec::new();
    i.drain(&mut v);
    v
}

#[test]
fn only_the_holder_moves_the_robot() {
    let mut i = ingress();
    let r = cmd(&mut i, CommandKind::Velocity, &vel("alice", 0.1), 0).unwrap_err();
    assert_eq!(r.reason(), Reason::RejectedNotInControl);
    acquire(&mut i, "alice", 0);
    cmd(&mut i, CommandKind::Velocity, &vel("alice", 0.1), 1).unwrap();
    let r = cmd(&mut i, CommandKind::Velocity, &vel("bob", 0.1), 2).unwrap_err();
    assert!(r.message().contains("alice"), "{}", r.message());
    let out = drained(&mut i);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].source(), Some("alice"));
    assert_eq!(i.counters().not_in_control, 2);
}

#[test]
fn estop_from_anyone_goes_first() {
    let mut i = ingress();
    acquire(&mut i, "alice", 0);
    cmd(&mut i, CommandKind::Velocity, &vel("alice", 0.1), 1).unwrap();
    cmd(&mut i, CommandKind::Estop, br#"{"operator":"bob"}"#, 2).unwrap();
    let out = drained(&mut i);
    assert_eq!(out[0].mode(), Ok(CommandMode::Estop));
    assert_eq!(out[0].source(), Some("bob"));
    assert_eq!(out[1].mode(), Ok(CommandMode::Velocity));
}

#[test]
fn a_flood_is_coalesced_and_counted() {
    let mut i = ingress();
    acquire(&mut i, "alice", 0);
    for k in 0..10_000 {
        cmd(
            &mut i,
            CommandKind::Velocity,
            &vel("alice", 0.1 * (k % 2) as f64),
            k,
        )
        .unwrap();
    }
    let out = drained(&mut i);
    assert_eq!(out.len(), 1);
    assert_eq!(i.counters().commands_coalesced, 9_999);
    assert_eq!(
        out[0].plate_linear_velocity[0], 0.1,
        "the newest command survives"
    );
    // Ordered kinds are kept in order, bounded.
    for k in 0..100 {
        cmd(&mut i, CommandKind::Hold, br#"{"operator":"alice"}"#, 20_000 + k).unwrap();
    }
    assert_eq!(drained(&mut i).len(), QUEUE_CAPACITY);
    let seqs: Vec<u32> = {
        cmd(&mut i, CommandKind::Reset, br#"{"operator":"alice"}"#, 30_000).unwrap();
        cmd(&mut i, CommandKind::Velocity, &vel("alice", 0.1), 30_001).unwrap();
        drained(&mut i).iter().map(|c| c.sequence).collect()
    };
    assert!(
        seqs[0] < seqs[1],
        "a reset followed by a velocity keeps both, in order"
    );
}

#[test]
fn invalid_payloads_are_named_and_never_queued() {
    let mut i = ingress();
    acquire(&mut i, "alice", 0);
    let cases: [(&[u8], &str); 4] = [
        (
            br#"{"operator":"alice","plate_linear_velocity":[0.1,"x",0]}"#,
            "plate_linear_velocity",
        ),
        (br#"{"plate_linear_velocity":[0.1,0,0]}"#, "operator"),
        (
            br#"{"operator":"alice","plate_linear_velocity":[1e999,0,0]}"#,
            "plate_linear_velocity",
        ),
        (
            br#"{"operator":"alice","plate_linear_velocity":[50,0,0]}"#,
            "plate_linear_velocity",
        ),
    ];
    for (payload, field) in cases {
        let r = cmd(&mut i, CommandKind::Velocity, payload, 1).unwrap_err();
        assert!(
            r.field().starts_with(field),
            "{:?} -> {r:?}",
            String::from_utf8_lossy(payload)
        );
    }
    assert!(drained(&mut i).is_empty());
    assert_eq!(i.counters().commands_rejected, 4);
    assert_eq!(i.counters().invalid_payloads, 3);
}

#[test]
fn losing_control_queues_a_stop_and_drops_the_holders_commands() {
    let mut i = ingress();
    acquire(&mut i, "alice", 0);
    cmd(&mut i, CommandKind::Velocity, &vel("alice", 0.1), 1).unwrap();
    assert!(i.tick(S / 2).is_none());
    let lost = i.tick(S).expect("lease of 1 s lapsed");
    assert_eq!(lost.operator, "alice");
    let out = drained(&mut i);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].mode(), Ok(CommandMode::Hold));
    assert_eq!(out[0].source(), Some(SourceId::BRIDGE.as_str()));
    assert!(i.arbiter().holder().is_none());

    let _ = acquire(&mut i, "bob", 2 * S);
    assert!(i.operator_gone(sid("alice"), 2 * S).is_none(), "not the holder");
    assert!(i.operator_gone(sid("bob"), 2 * S).is_some());
    assert_eq!(drained(&mut i)[0].mode(), Ok(CommandMode::Hold));
}

#[test]
fn releasing_control_stops_the_robot() {
    let mut i = ingress();
    acquire(&mut i, "alice", 0);
    cmd(&mut i, CommandKind::Velocity, &vel("alice", 0.1), 1).unwrap();
    let t = token(b'a');
    let req = request("alice", ControlAction::Release);
    assert!(i.on_control(&req, Some(&t), Some(token(0)), 2).reply.granted);
    let out = drained(&mut i);
    assert_eq!(out.len(), 1, "the queued velocity is dropped");
    assert_eq!(out[0].mode(), Ok(CommandMode::Hold));
}

#[test]
fn another_session_writing_the_holders_id_is_refused() {
    let mut i = ingress();
    let t = acquire(&mut i, "alice", 0);
    for wrong in [None, Some(token(b'x'))] {
        let r = i
            .on_command(
                decode_command(CommandKind::Velocity, &vel("alice", 0.1)),
                wrong.as_ref(),
                1,
            )
            .unwrap_err();
        assert_eq!(r.reason(), Reason::NotTheHolderSession);
        for action in [
            ControlAction::Renew,
            ControlAction::Release,
            ControlAction::Acquire,
        ] {
            let d = i.on_control(&request("alice", action), wrong.as_ref(), Some(token(9)), 2);
            assert!(!d.reply.granted);
            assert_eq!(d.refused, Some(Reason::NotTheHolderSession));
        }
    }
    assert!(drained(&mut i).is_empty());
    assert_eq!(i.counters().not_the_holder_session, 8);
    assert_eq!(i.arbiter().holder(), Some(sid("alice")));
    i.on_command(
        decode_command(CommandKind::Velocity, &vel("alice", 0.1)),
        Some(&t),
        3,
    )
    .unwrap();
    assert_eq!(drained(&mut i).len(), 1);
}

#[test]
fn any_estop_put_stops_the_robot_whatever_its_payload() {
    let mut i = ingress();
    let big = vec![b'x'; 10 << 20];
    let payloads: [&[u8]; 7] = [
        b"",
        b"{}",
        b"stop",
        br#"{"operator":"a/b"}"#,
        br#"{"operator":"bob","extra":1}"#,
        br#"{"operator":"bob"}"#,
        &big,
    ];
    for p in payloads {
        let a = put(&mut i, CommandKind::Estop, p, None, 1).unwrap();
        let out = drained(&mut i);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].mode(), Ok(CommandMode::Estop));
        let valid = p == br#"{"operator":"bob"}"#;
        assert_eq!(
            a == Accepted::Queued,
            valid,
            "{:?}",
            String::from_utf8_lossy(&p[..p.len().min(40)])
        );
        assert_eq!(
            out[0].source(),
            Some(if valid { "bob" } else { SourceId::BRIDGE.as_str() })
        );
    }
    assert_eq!(i.counters().estops_with_invalid_payload, 6);
    // Also without a core link: an e-stop is never held back.
    i.set_core(CoreLink::Lost);
    put(&mut i, CommandKind::Estop, b"", None, 2).unwrap();
    assert_eq!(drained(&mut i)[0].mode(), Ok(CommandMode::Estop));
}

#[test]
fn decode_errors_are_invalid_payload_and_limits_out_of_range() {
    let mut i = ingress();
    let _ = acquire(&mut i, "alice", 0);
    let cases: [(&[u8], Reason); 6] = [
        (b"{not json", Reason::InvalidPayload),
        (
            br#"{"operator":"alice","plate_linear_velocity":[0.1,"x",0]}"#,
            Reason::InvalidPayload,
        ),
        (br#"{"plate_linear_velocity":[0.1,0,0]}"#, Reason::InvalidPayload),
        (
            br#"{"operator":"alice","plate_linear_velocity":[0.1,0,0],"turbo":1}"#,
            Reason::InvalidPayload,
        ),
        (
            br#"{"operator":"alice","plate_linear_velocity":[50,0,0]}"#,
            Reason::OutOfRangeCommand,
        ),
        (
            br#"{"operator":"a b","plate_linear_velocity":[0,0,0]}"#,
            Reason::InvalidId,
        ),
    ];
    for (p, reason) in cases {
        let r = cmd(&mut i, CommandKind::Velocity, p, 1).unwrap_err();
        assert_eq!(r.reason(), reason, "{:?}", String::from_utf8_lossy(p));
    }
}

#[test]
fn without_the_core_nothing_moves_and_control_is_frozen() {
    let mut i = ingress();
    let t = acquire(&mut i, "alice", 0);
    assert_eq!(i.set_core(CoreLink::Lost), Some(CoreLink::Live));
    assert_eq!(i.set_core(CoreLink::Lost), None);
    let r = cmd(&mut i, CommandKind::Velocity, &vel("alice", 0.1), 1).unwrap_err();
    assert_eq!(r.reason(), Reason::CoreLost);
    for action in [ControlAction::Renew, ControlAction::Acquire] {
        let d = i.on_control(&request("alice", action), Some(&t), Some(token(9)), 2);
        assert_eq!((d.reply.granted, d.refused), (false, Some(Reason::CoreLost)));
    }
    let d = i.on_control(&request("bob", ControlAction::Acquire), None, Some(token(9)), 2);
    assert_eq!(d.refused, Some(Reason::CoreLost));
    assert!(drained(&mut i).is_empty());
    i.set_core(CoreLink::Live);
    cmd(&mut i, CommandKind::Velocity, &vel("alice", 0.1), 3).unwrap();
    // Release stays possible while the core is lost.
    i.set_core(CoreLink::Lost);
    let d = i.on_control(
        &request("alice", ControlAction::Release),
        Some(&t),
        Some(token(9)),
        4,
    );
    assert!(d.reply.granted);
}

#[test]
fn a_watchdog_stop_of_a_motion_needs_a_renew_before_moving_again() {
    let mut i = ingress();
    let t = acquire(&mut i, "alice", 0);
    let timeout = Some(Reason::CommandTimeout);
    // A watchdog stop after a hold: no renew needed.
    assert!(!i.on_telemetry(timeout, Some(CommandMode::Hold)));
    assert!(!i.on_telemetry(None, Some(CommandMode::Hold)));
    cmd(&mut i, CommandKind::Velocity, &vel("alice", 0.1), 1).unwrap();
    // The holder froze while moving: flagged once, on the edge.
    assert!(!i.on_telemetry(None, Some(CommandMode::Velocity)));
    assert!(i.on_telemetry(timeout, Some(CommandMode::Velocity)));
    assert!(
        !i.on_telemetry(timeout, Some(CommandMode::Velocity)),
        "an edge, not a level"
    );
    let r = cmd(&mut i, CommandKind::Velocity, &vel("alice", 0.1), 2).unwrap_err();
    assert_eq!(r.reason(), Reason::CommandTimeout);
    let d = i.on_control(
        &request("alice", ControlAction::Renew),
        Some(&t),
        Some(token(9)),
        3,
    );
    assert!(d.reply.granted);
    cmd(&mut i, CommandKind::Velocity, &vel("alice", 0.1), 4).unwrap();
}

#[test]
fn bad_operator_ids_never_reach_the_arbiter() {
    for id in ["", &"x".repeat(40), "a/b", "opA ", "é", "*"] {
        let body = serde_json::json!({"operator": id, "action": "acquire"}).to_string();
        let e = decode_control(body.as_bytes()).unwrap_err();
        assert_eq!(e.field, "operator", "{id:?}");
    }
    assert!(decode_control(br#"{"operator":"op_A-1","action":"acquire"}"#).is_ok());
}

#[test]
fn refusals_keep_their_order_fields_and_sentences() {
    let mut i = ingress();
    let fast = vel("bob", 50.0);
    // Too fast and not in control: arbitration is checked before the limits.
    let r = cmd(&mut i, CommandKind::Velocity, &fast, 0).unwrap_err();
    assert_eq!(
        (r.reason(), r.field()),
        (Reason::RejectedNotInControl, "operator")
    );
    assert_eq!(
        r.message(),
        "nobody holds control: acquire it first (query cdpr/<robot>/control)"
    );
    assert_eq!((r.operator, r.kind), (Some(sid("bob")), CommandKind::Velocity));
    acquire(&mut i, "bob", 0);
    let r = cmd(&mut i, CommandKind::Velocity, &fast, 1).unwrap_err();
    assert_eq!(
        (r.reason(), r.field()),
        (Reason::OutOfRangeCommand, "plate_linear_velocity")
    );
    assert_eq!(
        r.message(),
        format!("plate_linear_velocity is {}", Reason::OutOfRangeCommand)
    );
    // Without the core, the core link is named first, whatever else is wrong.
    i.set_core(CoreLink::Lost);
    let r = cmd(&mut i, CommandKind::Velocity, &fast, 2).unwrap_err();
    assert_eq!((r.reason(), r.field()), (Reason::CoreLost, ""));
    assert_eq!(
        r.message(),
        "the bridge hears no core (lost): nothing is forwarded"
    );
    // A payload that does not decode names no operator.
    let r = cmd(&mut i, CommandKind::Hold, b"{", 3).unwrap_err();
    assert_eq!(
        (r.reason(), r.operator, r.seq),
        (Reason::InvalidPayload, None, None)
    );
    assert!(matches!(r.refusal, Refusal::Malformed(_)));
    assert_eq!(i.counters().commands_rejected, 4);
    assert_eq!(i.counters().refused_core_lost, 1);
}
