use super::*;

const S: u64 = 1_000_000_000;

fn id(s: &str) -> SourceId {
    SourceId::parse(s).unwrap()
}

fn arb() -> Arbiter {
    let mut a = Arbiter::new(LeaseLimits::default());
    for who in ["alice", "bob"] {
        a.operator_present(id(who));
    }
    a
}

fn tok(n: u8) -> ControlToken {
    ControlToken::from_bytes([n; ControlToken::BYTES])
}

/// Acquires for `who` with token `n`; returns the token handed out.
fn acquire(a: &mut Arbiter, now: u64, who: &str, lease: Option<f64>, n: u8) -> Option<ControlToken> {
    let d = a.request(now, id(who), ControlAction::Acquire, lease, None, Some(tok(n)));
    d.reply
        .granted
        .then(|| ControlToken::parse(d.reply.token.unwrap().as_bytes()).unwrap())
}

fn ask(a: &mut Arbiter, now: u64, who: &str, action: ControlAction, t: Option<&ControlToken>) -> Decision {
    a.request(now, id(who), action, Some(1.0), t, None)
}

#[test]
fn one_holder_at_a_time() {
    let mut a = arb();
    let t = acquire(&mut a, 0, "alice", Some(1.0), 1).expect("granted");
    assert_eq!(t, tok(1));
    let d = a.request(S / 2, id("bob"), ControlAction::Acquire, None, None, Some(tok(2)));
    assert!(!d.reply.granted);
    assert_eq!(d.reply.holder.as_deref(), Some("alice"));
    assert_eq!(d.reply.token, None);
    assert!(a.allows(S / 2, id("alice"), Some(&t), true).is_ok());
    let e = a.allows(S / 2, id("bob"), None, true).unwrap_err();
    assert_eq!(
        (e.holder, e.reason),
        (Some(id("alice")), Reason::RejectedNotInControl)
    );
}

#[test]
fn only_the_session_with_the_token_is_the_holder() {
    let mut a = arb();
    let t = acquire(&mut a, 0, "alice", Some(1.0), 1).unwrap();
    // Another session writing alice's id: no token, or a wrong one.
    for wrong in [None, Some(&tok(7))] {
        assert_eq!(
            a.allows(1, id("alice"), wrong, true).unwrap_err().reason,
            Reason::NotTheHolderSession
        );
        for action in [
            ControlAction::Acquire,
            ControlAction::Renew,
            ControlAction::Release,
        ] {
            let d = ask(&mut a, 1, "alice", action, wrong);
            assert!(!d.reply.granted, "{action:?}");
            assert_eq!(d.refused, Some(Reason::NotTheHolderSession), "{action:?}");
            assert_eq!(d.reply.token, None);
        }
    }
    assert_eq!(a.holder(), Some(id("alice")));
    // The holder's own session: renew, acquire again (same token), release.
    assert!(
        ask(&mut a, 2, "alice", ControlAction::Renew, Some(&t))
            .reply
            .granted
    );
    let d = ask(&mut a, 3, "alice", ControlAction::Acquire, Some(&t));
    assert_eq!(d.reply.token, Some(t.to_hex()));
    assert!(
        ask(&mut a, 4, "alice", ControlAction::Release, Some(&t))
            .reply
            .granted
    );
    assert_eq!(a.holder(), None);
    // The released token is worth nothing, even for the same id later.
    let t2 = acquire(&mut a, 5, "alice", None, 3).unwrap();
    assert_ne!(t2, t);
    assert_eq!(
        a.allows(6, id("alice"), Some(&t), true).unwrap_err().reason,
        Reason::NotTheHolderSession
    );
}

/// Only a new grant needs a fresh token: renew and release go without one (the bridge
/// draws none for them), an acquire without one is refused, not granted tokenless.
#[test]
fn only_a_new_grant_uses_the_fresh_token() {
    let mut a = arb();
    let d = a.request(0, id("alice"), ControlAction::Acquire, None, None, None);
    assert!(!d.reply.granted && d.reply.token.is_none());
    assert_eq!(a.holder(), None);
    let t = acquire(&mut a, 0, "alice", None, 1).unwrap();
    let d = a.request(1, id("alice"), ControlAction::Renew, None, Some(&t), None);
    assert!(d.reply.granted && d.reply.token.is_none());
    let d = a.request(2, id("alice"), ControlAction::Acquire, None, Some(&t), None);
    assert_eq!(
        d.reply.token,
        Some(t.to_hex()),
        "re-acquire hands the same token back"
    );
    let d = a.request(3, id("alice"), ControlAction::Release, None, Some(&t), None);
    assert!(d.reply.granted);
    assert_eq!(a.holder(), None);
}

#[test]
fn acquire_needs_the_liveliness_token() {
    let mut a = arb();
    let d = a.request(0, id("ghost"), ControlAction::Acquire, None, None, Some(tok(1)));
    assert!(!d.reply.granted);
    assert_eq!(d.refused, Some(Reason::NotTheHolderSession));
    a.operator_present(id("ghost"));
    assert!(acquire(&mut a, 0, "ghost", None, 1).is_some());
    assert_eq!(a.operator_gone(id("ghost")).unwrap().why, LostWhy::LivelinessLost);
    assert!(acquire(&mut a, 1, "ghost", None, 2).is_none(), "gone again");
}

#[test]
fn lease_lapses_unless_renewed() {
    let mut a = arb();
    let t = acquire(&mut a, 0, "alice", Some(1.0), 1).unwrap();
    assert!(a.expire(S / 2).is_none());
    assert!(
        ask(&mut a, S * 9 / 10, "alice", ControlAction::Renew, Some(&t))
            .reply
            .granted
    );
    assert!(a.expire(S * 3 / 2).is_none(), "renewed until 1.9 s");
    assert!(
        a.allows(S * 19 / 10, id("alice"), Some(&t), true).is_err(),
        "not allowed once lapsed"
    );
    let lost = a.expire(S * 2).expect("lapsed");
    assert_eq!(lost.why, LostWhy::LeaseLapsed);
    assert_eq!(a.holder(), None);
    let d = ask(&mut a, S * 2, "alice", ControlAction::Renew, Some(&t));
    assert!(!d.reply.granted, "renew after losing control is refused");
}

#[test]
fn a_lapsed_holder_does_not_block_others() {
    let mut a = arb();
    acquire(&mut a, 0, "alice", Some(0.5), 1).unwrap();
    let d = a.request(S, id("bob"), ControlAction::Acquire, None, None, Some(tok(2)));
    assert!(d.reply.granted);
    assert_eq!(d.lost.map(|l| l.operator), Some(id("alice")));
    assert_eq!(a.holder(), Some(id("bob")));
}

#[test]
fn liveliness_loss_frees_control_only_for_the_holder() {
    let mut a = arb();
    acquire(&mut a, 0, "alice", None, 1).unwrap();
    assert!(a.operator_gone(id("bob")).is_none());
    assert_eq!(a.operator_gone(id("alice")).unwrap().why, LostWhy::LivelinessLost);
    assert_eq!(a.holder(), None);
}

#[test]
fn release_only_by_the_holder() {
    let mut a = arb();
    let t = acquire(&mut a, 0, "alice", None, 1).unwrap();
    let d = ask(&mut a, 1, "bob", ControlAction::Release, None);
    assert_eq!(
        (d.reply.granted, d.refused),
        (false, Some(Reason::RejectedNotInControl))
    );
    assert!(
        ask(&mut a, 2, "alice", ControlAction::Release, Some(&t))
            .reply
            .granted
    );
    assert_eq!(a.holder(), None);
}

#[test]
fn a_watchdog_stop_needs_a_renew() {
    let mut a = arb();
    assert!(!a.watchdog_stopped(), "nobody to flag");
    let t = acquire(&mut a, 0, "alice", Some(2.0), 1).unwrap();
    assert!(a.watchdog_stopped());
    assert_eq!(
        a.allows(1, id("alice"), Some(&t), true).unwrap_err().reason,
        Reason::CommandTimeout
    );
    assert!(
        a.allows(1, id("alice"), Some(&t), false).is_ok(),
        "hold and reset are not motion"
    );
    assert!(
        ask(&mut a, 2, "alice", ControlAction::Renew, Some(&t))
            .reply
            .granted
    );
    assert!(a.allows(3, id("alice"), Some(&t), true).is_ok());
}

#[test]
fn lease_is_clamped() {
    let mut a = arb();
    let t = acquire(&mut a, 0, "alice", Some(1e6), 1).unwrap();
    let d = a.request(
        0,
        id("alice"),
        ControlAction::Renew,
        Some(1e6),
        Some(&t),
        Some(tok(9)),
    );
    assert_eq!(d.reply.lease_s, Some(LeaseLimits::MAX_S));
    let d = a.request(
        0,
        id("alice"),
        ControlAction::Renew,
        Some(0.0),
        Some(&t),
        Some(tok(9)),
    );
    assert_eq!(d.reply.lease_s, Some(0.2));
    let d = a.request(
        0,
        id("alice"),
        ControlAction::Renew,
        Some(f64::NAN),
        Some(&t),
        Some(tok(9)),
    );
    assert_eq!(d.reply.lease_s, Some(2.0));
}

#[test]
fn a_sign_of_life_extends_the_lease_but_not_past_a_watchdog_stop() {
    let mut a = arb();
    let t = acquire(&mut a, 0, "alice", Some(1.0), 1).unwrap();
    // Another session (no or a wrong token) cannot keep alice's lease alive.
    assert!(!a.keep_alive(S / 2, id("alice"), None));
    assert!(!a.keep_alive(S / 2, id("alice"), Some(&tok(9))));
    assert!(!a.keep_alive(S / 2, id("bob"), Some(&t)));
    // The holder's session can: the default lease (2 s) from now.
    assert!(a.keep_alive(S / 2, id("alice"), Some(&t)));
    assert!(a.allows(2 * S, id("alice"), Some(&t), true).is_ok());
    // After a watchdog stop only an explicit renew (or acquire) brings motion back.
    a.watchdog_stopped();
    assert!(!a.keep_alive(2 * S, id("alice"), Some(&t)));
    assert_eq!(
        a.allows(2 * S, id("alice"), Some(&t), true).unwrap_err().reason,
        Reason::CommandTimeout
    );
    let d = a.request(2 * S, id("alice"), ControlAction::Acquire, None, Some(&t), None);
    assert!(d.reply.granted);
    assert!(a.keep_alive(2 * S, id("alice"), Some(&t)));
    // A lapsed lease is not revived.
    assert!(!a.keep_alive(10 * S, id("alice"), Some(&t)));
}
