//! Key → action → update → outgoing: the console's rules.

mod common;

use cdpr_tui::action::{DEADMAN_TIMEOUT_S, FIRST_PRESS_GRACE_S, SEND_PERIOD_S, SPEED_MAX, SPEED_MIN};
use cdpr_tui::app::step;
use cdpr_tui::source::{CommandSink, ScriptSource, SourceError};
use cdpr_tui::{
    action_for_key, console_tick, update, Action, AppState, Axis, ControlInfo, Mode, NullSink, Outgoing,
    PlayerControl, Update,
};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

fn key(c: KeyCode) -> KeyEvent {
    KeyEvent::new(c, KeyModifiers::NONE)
}

fn ch(c: char) -> KeyEvent {
    key(KeyCode::Char(c))
}

/// Presses `k` at `now` through the whole path.
fn press(s: &mut AppState, k: KeyEvent, now: f64) -> Option<Outgoing> {
    let a = action_for_key(k, s)?;
    update(s, a, now)
}

fn console() -> AppState {
    let mut s = AppState::new(&cdpr_model::Robot::default_robot(), Mode::Console);
    s.on_control(ControlInfo {
        holder: Some("me".into()),
        me: Some("me".into()),
    });
    s
}

#[test]
fn keys_map_to_actions() {
    let s = console();
    assert_eq!(action_for_key(ch('q'), &s), Some(Action::Quit));
    assert_eq!(action_for_key(ch('?'), &s), Some(Action::ToggleHelp));
    assert_eq!(action_for_key(ch(' '), &s), Some(Action::Estop));
    assert_eq!(action_for_key(ch('r'), &s), Some(Action::Reset));
    assert_eq!(
        action_for_key(ch('c'), &s),
        Some(Action::ReleaseControl),
        "we hold it"
    );
    assert_eq!(
        action_for_key(ch('w'), &s),
        Some(Action::Move {
            axis: Axis::Y,
            dir: 1
        })
    );
    assert_eq!(
        action_for_key(key(KeyCode::PageDown), &s),
        Some(Action::Move {
            axis: Axis::Z,
            dir: -1
        })
    );
    assert_eq!(
        action_for_key(ch('u'), &s),
        Some(Action::Sphere {
            axis: Axis::Z,
            dir: 1
        })
    );
    assert_eq!(action_for_key(ch('+'), &s), Some(Action::SpeedUp));
    assert_eq!(
        action_for_key(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL), &s),
        Some(Action::Quit)
    );
    let mut release = ch('w');
    release.kind = KeyEventKind::Release;
    assert_eq!(action_for_key(release, &s), Some(Action::DeadMan(false)));
    let mut p = console();
    p.mode = Mode::Player;
    assert_eq!(action_for_key(ch(' '), &p), Some(Action::PlayerTogglePause));
    assert_eq!(
        action_for_key(key(KeyCode::Left), &p),
        Some(Action::PlayerSeek(-5.0))
    );
    assert_eq!(
        action_for_key(key(KeyCode::Up), &p),
        Some(Action::PlayerRate(2.0))
    );
}

#[test]
fn held_key_streams_velocity_and_lapses_to_one_hold() {
    let mut s = console();
    let v = s.console.speed_scale * cdpr_tui::action::FULL_LINEAR;
    assert_eq!(
        press(&mut s, ch('d'), 1.0),
        Some(Outgoing::Velocity {
            linear: [v, 0.0, 0.0],
            sphere: [0.0; 3]
        })
    );
    // Within the first-press grace nothing lapses; velocity goes out at <= 20 Hz.
    let mut sent = Vec::new();
    let mut t = 1.0;
    while t < 1.0 + FIRST_PRESS_GRACE_S - 0.01 {
        t += 0.01;
        if let Some(o) = console_tick(&mut s, t) {
            sent.push((t, o));
        }
    }
    assert!(sent.iter().all(|(_, o)| matches!(o, Outgoing::Velocity { .. })));
    for w in sent.windows(2) {
        assert!(w[1].0 - w[0].0 >= SEND_PERIOD_S - 1e-9, "{sent:?}");
    }
    assert!(sent.len() >= 10, "{}", sent.len());
    // Auto-repeat arrives: the deadline becomes the short timeout.
    let rep = 1.0 + FIRST_PRESS_GRACE_S - 0.05;
    assert_eq!(
        press(&mut s, ch('d'), rep),
        None,
        "a repeat does not send by itself"
    );
    assert!(s.console.deadman_held());
    // No more repeats: Hold exactly once after the timeout.
    let before = rep + DEADMAN_TIMEOUT_S - 0.01;
    assert!(matches!(
        console_tick(&mut s, before),
        Some(Outgoing::Velocity { .. }) | None
    ));
    assert_eq!(
        console_tick(&mut s, rep + DEADMAN_TIMEOUT_S + 0.001),
        Some(Outgoing::Hold)
    );
    assert_eq!(console_tick(&mut s, rep + 1.0), None);
    assert!(!s.console.deadman_held());
}

#[test]
fn release_event_stops_at_once() {
    let mut s = console();
    press(&mut s, ch('i'), 0.0).unwrap();
    let mut r = ch('i');
    r.kind = KeyEventKind::Release;
    assert_eq!(press(&mut s, r, 0.1), Some(Outgoing::Hold));
}

#[test]
fn motion_is_refused_while_another_holds_control_but_estop_is_not() {
    let mut s = console();
    s.on_control(ControlInfo {
        holder: Some("other".into()),
        me: Some("me".into()),
    });
    assert_eq!(press(&mut s, ch('w'), 0.0), None);
    assert!(s.status.as_ref().unwrap().text.contains("other holds control"));
    assert_eq!(console_tick(&mut s, 0.1), None);
    assert_eq!(press(&mut s, ch('r'), 0.2), None, "reset refused too");
    assert_eq!(press(&mut s, ch(' '), 0.3), Some(Outgoing::Estop));
    assert_eq!(
        press(&mut s, ch('c'), 0.4),
        Some(Outgoing::Acquire),
        "asking is allowed"
    );
}

#[test]
fn losing_control_while_moving_drops_the_intent() {
    let mut s = console();
    press(&mut s, ch('a'), 0.0).unwrap();
    s.on_control(ControlInfo {
        holder: Some("other".into()),
        me: Some("me".into()),
    });
    assert!(!s.console.deadman_held());
    assert_eq!(console_tick(&mut s, 0.1), None);
}

#[test]
fn monitor_mode_sends_only_estop() {
    let mut s = AppState::new(&cdpr_model::Robot::default_robot(), Mode::Monitor);
    assert_eq!(press(&mut s, ch('w'), 0.0), None);
    assert_eq!(press(&mut s, ch('r'), 0.0), None);
    assert_eq!(press(&mut s, ch('c'), 0.0), None);
    assert_eq!(console_tick(&mut s, 0.5), None);
    assert_eq!(press(&mut s, ch(' '), 1.0), Some(Outgoing::Estop));
}

#[test]
fn speed_scale_clamps() {
    let mut s = console();
    for i in 0..30 {
        update(&mut s, Action::SpeedUp, i as f64);
    }
    assert!((s.console.speed_scale - SPEED_MAX).abs() < 1e-12);
    for i in 0..30 {
        update(&mut s, Action::SpeedDown, i as f64);
    }
    assert!((s.console.speed_scale - SPEED_MIN).abs() < 1e-12);
    update(&mut s, Action::SpeedUp, 0.0);
    assert!(
        (s.console.speed_scale - 0.2).abs() < 1e-12,
        "{}",
        s.console.speed_scale
    );
}

#[test]
fn player_keys_only_in_player_mode() {
    let mut s = console();
    assert_eq!(update(&mut s, Action::PlayerSeek(5.0), 0.0), None);
    s.mode = Mode::Player;
    assert_eq!(
        update(&mut s, Action::PlayerSeek(5.0), 0.0),
        Some(Outgoing::Player(PlayerControl::Seek(5.0)))
    );
    for _ in 0..10 {
        update(&mut s, Action::PlayerRate(2.0), 0.0);
    }
    assert_eq!(
        update(&mut s, Action::PlayerRate(2.0), 0.0),
        Some(Outgoing::Player(PlayerControl::SetRate(16.0)))
    );
    assert_eq!(
        update(&mut s, Action::PlayerTogglePause, 0.0),
        Some(Outgoing::Player(PlayerControl::TogglePause))
    );
    assert!(s.player.paused);
}

#[derive(Default)]
struct Recorder(Vec<Outgoing>);

impl CommandSink for Recorder {
    fn send(&mut self, o: &Outgoing) -> Result<(), SourceError> {
        self.0.push(*o);
        Ok(())
    }
}

#[test]
fn the_loop_step_sends_what_update_and_tick_produce() {
    let robot = cdpr_model::Robot::default_robot();
    let mut s = console();
    let mut src = ScriptSource::new([Update::Telemetry(common::telemetry(&robot, 0.0))], 1);
    let mut sink = Recorder::default();
    let mut buf = Vec::new();
    step(&mut s, &mut src, &mut sink, &[ch('w')], 0.0, &mut buf);
    assert!(s.telemetry.is_some());
    assert!(matches!(sink.0[..], [Outgoing::Velocity { .. }]), "{:?}", sink.0);
    let mut t = 0.0;
    while t < 2.0 {
        t += 0.01;
        step(&mut s, &mut src, &mut sink, &[], t, &mut buf);
    }
    assert_eq!(sink.0.last(), Some(&Outgoing::Hold));
    assert_eq!(sink.0.iter().filter(|o| **o == Outgoing::Hold).count(), 1);
    // A monitor's null sink refuses, and the header says so.
    let mut m = AppState::new(&robot, Mode::Monitor);
    step(&mut m, &mut src, &mut NullSink, &[ch(' ')], 0.0, &mut buf);
    assert!(m.status.unwrap().text.contains("E-STOP NOT sent"));
}

/// The header follows the request: "control requested", then "control granted" when the
/// grant arrives (it used to keep saying "requested"), or why it was refused.
#[test]
fn the_header_says_when_control_is_granted_or_refused() {
    let mut s = AppState::new(&cdpr_model::Robot::default_robot(), Mode::Console);
    s.on_control(ControlInfo {
        holder: None,
        me: Some("me".into()),
    });
    assert_eq!(press(&mut s, ch('c'), 0.0), Some(Outgoing::Acquire));
    assert_eq!(s.status.as_ref().unwrap().text, "control requested");
    cdpr_tui::app::apply(
        &mut s,
        Update::Control(ControlInfo {
            holder: Some("me".into()),
            me: Some("me".into()),
        }),
        0.1,
    );
    assert_eq!(s.status.as_ref().unwrap().text, "control granted");
    cdpr_tui::app::apply(&mut s, Update::ControlRefused("held by bob".into()), 0.2);
    assert_eq!(s.status.as_ref().unwrap().text, "control refused: held by bob");
}

/// The speed scale says what it is in physical units, in the header and the footer.
#[test]
fn the_speed_scale_is_given_in_units() {
    let mut s = console();
    update(&mut s, Action::SpeedUp, 0.0);
    let text = &s.status.as_ref().unwrap().text;
    assert_eq!(text, "speed 40 % (0.20 m/s, 1.2 rad/s per axis)");
    let screen = cdpr_tui::render_to_buffer(&s, 200, 48);
    let all: String = screen.content().iter().map(|c| c.symbol()).collect();
    assert!(all.contains("speed 40% = 0.20 m/s"), "{all}");
}
