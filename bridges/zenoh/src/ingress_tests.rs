use super::*;
use cdpr_json::ControlAction;

const S: u64 = 1_000_000_000;

fn limits() -> CommandLimits {
    cdpr_rt::TickConfig::for_robot(&cdpr_model::Robot::default_robot(), 1000.0).command_limits
}

fn ingress() -> Ingress {
    Ingress::new(limits(), LeaseLimits::default(), 1000)
}

fn acquire(i: &mut Ingress, who: &str, now: u64) {
    let req = ControlRequest {
        operator: who.into(),
        action: ControlAction::Acquire,
        lease_s: Some(1.0),
    };
    assert!(i.on_control(&req, now).0.granted);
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
    let r = i
        .on_command(CommandKind::Velocity, &vel("alice", 0.1), 0)
        .unwrap_err();
    assert_eq!(r.reason, Reason::RejectedNotInControl);
    acquire(&mut i, "alice", 0);
    i.on_command(CommandKind::Velocity, &vel("alice", 0.1), 1)
        .unwrap();
    let r = i
        .on_command(CommandKind::Velocity, &vel("bob", 0.1), 2)
        .unwrap_err();
    assert!(r.message.contains("alice"), "{}", r.message);
    let out = drained(&mut i);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].source(), Some("alice"));
    assert_eq!(i.counters.not_in_control, 2);
}

#[test]
fn estop_from_anyone_goes_first() {
    let mut i = ingress();
    acquire(&mut i, "alice", 0);
    i.on_command(CommandKind::Velocity, &vel("alice", 0.1), 1)
        .unwrap();
    i.on_command(CommandKind::Estop, br#"{"operator":"bob"}"#, 2)
        .unwrap();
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
        i.on_command(CommandKind::Velocity, &vel("alice", 0.1 * (k % 2) as f64), k)
            .unwrap();
    }
    let out = drained(&mut i);
    assert_eq!(out.len(), 1);
    assert_eq!(i.counters.commands_coalesced, 9_999);
    assert_eq!(
        out[0].plate_linear_velocity[0], 0.1,
        "the newest command survives"
    );
    // Ordered kinds are kept in order, bounded.
    for k in 0..100 {
        i.on_command(CommandKind::Hold, br#"{"operator":"alice"}"#, 20_000 + k)
            .unwrap();
    }
    assert_eq!(drained(&mut i).len(), QUEUE_CAPACITY);
    let seqs: Vec<u32> = {
        i.on_command(CommandKind::Reset, br#"{"operator":"alice"}"#, 30_000)
            .unwrap();
        i.on_command(CommandKind::Velocity, &vel("alice", 0.1), 30_001)
            .unwrap();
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
        let r = i.on_command(CommandKind::Velocity, payload, 1).unwrap_err();
        assert!(
            r.field.starts_with(field),
            "{:?} -> {r:?}",
            String::from_utf8_lossy(payload)
        );
    }
    assert!(drained(&mut i).is_empty());
    assert_eq!(i.counters.invalid_payloads + i.counters.commands_rejected, 4);
}

#[test]
fn losing_control_queues_a_stop_and_drops_the_holders_commands() {
    let mut i = ingress();
    acquire(&mut i, "alice", 0);
    i.on_command(CommandKind::Velocity, &vel("alice", 0.1), 1)
        .unwrap();
    assert!(i.tick(S / 2).is_none());
    let lost = i.tick(S).expect("lease of 1 s lapsed");
    assert_eq!(lost.operator, "alice");
    let out = drained(&mut i);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].mode(), Ok(CommandMode::Hold));
    assert_eq!(out[0].source(), Some(BRIDGE_SOURCE));
    assert!(i.arbiter.holder().is_none());

    acquire(&mut i, "bob", 2 * S);
    assert!(i.operator_gone("alice", 2 * S).is_none(), "not the holder");
    assert!(i.operator_gone("bob", 2 * S).is_some());
    assert_eq!(drained(&mut i)[0].mode(), Ok(CommandMode::Hold));
}

#[test]
fn releasing_control_stops_the_robot() {
    let mut i = ingress();
    acquire(&mut i, "alice", 0);
    i.on_command(CommandKind::Velocity, &vel("alice", 0.1), 1)
        .unwrap();
    let req = ControlRequest {
        operator: "alice".into(),
        action: ControlAction::Release,
        lease_s: None,
    };
    assert!(i.on_control(&req, 2).0.granted);
    let out = drained(&mut i);
    assert_eq!(out.len(), 1, "the queued velocity is dropped");
    assert_eq!(out[0].mode(), Ok(CommandMode::Hold));
}
