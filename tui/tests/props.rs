//! Properties of the console over random key sequences: whatever is pressed when, velocity
//! never goes out faster than 20 Hz nor while another source holds control, an e-stop key
//! always yields an e-stop, and a lapsed dead man always ends in exactly one hold (an
//! e-stop or a release of control also ends the motion: no hold is owed after them).

use cdpr_tui::action::{FIRST_PRESS_GRACE_S, SEND_PERIOD_S};
use cdpr_tui::{action_for_key, console_tick, update, AppState, ControlInfo, Mode, Outgoing};
use proptest::prelude::*;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

const KEYS: &[char] = &[
    'w', 'a', 's', 'd', 'i', 'j', 'k', 'l', 'u', 'o', '+', '-', 'x', ' ', 'c', 'r', '?', 'z',
];

proptest! {
    #[test]
    fn console_rules_hold(
        steps in prop::collection::vec((0usize..KEYS.len() + 2, 0.0f64..0.4), 1..120),
        other in any::<bool>(),
    ) {
        let mut s = AppState::new(&cdpr_model::Robot::default_robot(), Mode::Console);
        s.on_control(ControlInfo {
            holder: Some(if other { "other" } else { "me" }.into()),
            me: Some("me".into()),
        });
        let mut now = 0.0;
        let mut last_velocity: Option<f64> = None;
        let mut sent = Vec::new();
        for (k, dt) in steps {
            now += dt;
            let mut outs = Vec::new();
            if k < KEYS.len() {
                let key = KeyEvent::new(KeyCode::Char(KEYS[k]), KeyModifiers::NONE);
                if let Some(a) = action_for_key(key, &s) {
                    let o = update(&mut s, a, now);
                    if KEYS[k] == ' ' {
                        prop_assert_eq!(o, Some(Outgoing::Estop));
                    }
                    outs.extend(o);
                }
            }
            outs.extend(console_tick(&mut s, now));
            for o in outs {
                if let Outgoing::Velocity { .. } = o {
                    prop_assert!(!other, "velocity while another holds control");
                    if let Some(t) = last_velocity {
                        prop_assert!(now - t >= SEND_PERIOD_S - 1e-9, "{} then {}", t, now);
                    }
                    last_velocity = Some(now);
                }
                sent.push(o);
            }
        }
        // Let everything lapse: no intent is left, and at most one hold follows.
        let mut tail = Vec::new();
        let mut t = now;
        while t < now + FIRST_PRESS_GRACE_S + 0.5 {
            t += 0.01;
            tail.extend(console_tick(&mut s, t));
        }
        prop_assert!(!s.console.deadman_held());
        prop_assert!(!s.console.moving);
        let holds = tail.iter().filter(|o| **o == Outgoing::Hold).count();
        prop_assert!(holds <= 1, "{:?}", tail);
        if sent.iter().rev().find(|o| matches!(o, Outgoing::Velocity { .. } | Outgoing::Hold | Outgoing::Estop | Outgoing::Release))
            .is_some_and(|o| matches!(o, Outgoing::Velocity { .. }))
        {
            prop_assert_eq!(tail.last(), Some(&Outgoing::Hold), "moving at the end must end in a hold");
        }
    }

    #[test]
    fn tension_colour_is_red_exactly_outside_the_open_range(t in -50.0f64..250.0) {
        use ratatui::style::Color;
        let c = cdpr_tui::render::tension_color(t, 5.0, 150.0);
        prop_assert_eq!(c == Color::Red, t <= 5.0 || t >= 150.0);
        let near = !(5.0 + 14.5..=150.0 - 14.5).contains(&t);
        prop_assert_eq!(c == Color::Green, !near);
    }
}
