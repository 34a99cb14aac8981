//! What an operator reads: the capacity margin beside the commanded tensions' margin,
//! events in order per sender and not flooded by repeats, and the player's position,
//! progress and state in the header.

mod common;

use cdpr_json::EventJson;
use cdpr_model::geometry::kinematics::Pose;
use cdpr_model::tension::{Mode as TensionMode, TensionSolver};
use cdpr_model::{Robot, Vector3};
use cdpr_msgs::{Event, EventKind, Reason, Telemetry};
use cdpr_tui::app::apply;
use cdpr_tui::remote::update_of_event;
use cdpr_tui::{render_to_buffer, AppState, Mode, PlayerStatus, Update};

use common::{live_state, telemetry, text};

fn screen(s: &AppState, w: u16, h: u16) -> String {
    text(&render_to_buffer(s, w, h))
}

/// The first line of the screen that contains `needle`.
fn line_with<'a>(t: &'a str, needle: &str) -> &'a str {
    t.lines()
        .find(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("no {needle:?} in\n{t}"))
}

#[test]
fn the_capacity_margin_is_the_models_at_the_commanded_pose() {
    let robot = Robot::default_robot();
    let mut s = AppState::new(&robot, Mode::Monitor);
    let mut t = telemetry(&robot, 1.0);
    // The minimum-norm distribution rests on a bound: its own margin says nothing.
    t.tension_margin = 0.0;
    s.on_telemetry(&t, 1.0);
    let p = Vector3::from(t.commanded_position);
    let eval = robot.eval(&Pose::at(p), &Vector3::zeros()).unwrap();
    let want = TensionSolver::new(&robot)
        .capacity_margin(&robot, &eval, TensionMode::Plate)
        .expect("the box centre is in the static workspace");
    assert!(want > 1.0, "{want}");
    assert_eq!(s.capacity_margin, Some(want));
    for (w, h) in [(80, 24), (160, 48)] {
        let screen = screen(&s, w, h);
        let title = line_with(&screen, "Tensions");
        assert!(title.contains("margin 0.0 N"), "{title}");
        assert!(title.contains(&format!("capacity {want:.1} N")), "{title}");
    }
    // Where no tensions within the bounds hold the plate, there is no capacity.
    t.commanded_position = [
        robot.workspace_max.x + 50.0,
        robot.workspace_max.y,
        robot.workspace_max.z + 50.0,
    ];
    s.on_telemetry(&t, 1.1);
    assert_eq!(s.capacity_margin, None);
    assert!(line_with(&screen(&s, 80, 24), "Tensions").contains("capacity none"));
}

/// An event as the bridge's `events` key carries it: the core's forwarded as stamped,
/// the bridge's own with its sentence.
fn wire(kind: EventKind, sequence: u32, ts_s: f64, message: Option<&str>) -> EventJson {
    wire_by("tui", kind, sequence, ts_s, message)
}

fn wire_by(source: &str, kind: EventKind, sequence: u32, ts_s: f64, message: Option<&str>) -> EventJson {
    let mut e = Event::new(kind, Reason::OperatorRequest, sequence, (ts_s * 1e9) as u64);
    e.set_source(source).unwrap();
    let mut j = EventJson::from(&e);
    j.message = message.map(String::from);
    j
}

/// Per sender, the numbers shown (newest first) only go down. Over Zenoh the core's and
/// the bridge's numbers were shown as one sequence: `#7 #3 #6 #2`.
#[test]
fn event_numbers_are_in_order_per_sender() {
    let mut s = live_state(Mode::Monitor);
    // The order they arrived in during a real `cdpr tui --remote` session.
    let arrivals = [
        wire(
            EventKind::ControlChanged,
            2,
            46.873,
            Some("`tui`: acquire granted"),
        ),
        wire_by("bridge", EventKind::ControlChanged, 6, 46.891, None),
        wire(
            EventKind::ControlChanged,
            3,
            47.879,
            Some("`tui`: release granted"),
        ),
        wire(EventKind::ControlChanged, 7, 53.901, None),
        wire(EventKind::ModeChanged, 8, 53.901, None),
    ];
    for j in &arrivals {
        let u = update_of_event(j).expect("decodable");
        let now = s.now;
        apply(&mut s, u, now);
    }
    let t = screen(&s, 160, 48);
    let numbers = |sender: &str| -> Vec<u32> {
        t.lines()
            .filter_map(|l| {
                let i = l.find(&format!("{sender}#"))?;
                let rest = &l[i + sender.len() + 1..];
                rest.split_whitespace().next()?.parse().ok()
            })
            .collect()
    };
    let core = numbers("core");
    let bridge = numbers("bridge");
    assert_eq!(core, vec![8, 7, 6], "{t}");
    assert_eq!(bridge, vec![3, 2], "{t}");
    // The bridge's sentence says what the code cannot: which control action.
    assert!(t.contains("control_changed: `tui`: release granted"), "{t}");
}

/// Lease renewals (a bridge that announces them, every third of a 2 s lease) fold into
/// one line that counts them; the events around them stay in view.
#[test]
fn lease_renewals_do_not_flood_the_events() {
    let mut s = live_state(Mode::Monitor);
    let mut seq = 1;
    let mut announce = |s: &mut AppState, msg: &str, ts: f64| {
        let u = update_of_event(&wire(EventKind::ControlChanged, seq, ts, Some(msg))).unwrap();
        seq += 1;
        apply(s, u, ts);
    };
    announce(&mut s, "`tui`: acquire granted", 1.0);
    let mut core = Event::new(EventKind::ModeChanged, Reason::OperatorRequest, 40, 1_500_000_000);
    core.set_source("tui").unwrap();
    s.on_event(&core);
    for i in 0..60 {
        announce(&mut s, "`tui`: renew granted", 2.0 + f64::from(i) * 0.67);
    }
    assert_eq!(s.events.len(), 3, "{:#?}", s.events);
    let t = screen(&s, 160, 48);
    let renew = line_with(&t, "renew granted");
    assert!(renew.contains("×60"), "{renew}");
    // The line carries the newest renewal's number.
    assert!(renew.contains("bridge#61"), "{renew}");
    assert!(t.contains("acquire granted"), "{t}");
    assert!(t.contains("mode_changed"), "{t}");
    // A different event breaks the run: the next renewal starts a new line.
    announce(&mut s, "`tui`: release granted", 50.0);
    announce(&mut s, "`tui`: renew granted", 51.0);
    assert_eq!(s.events.len(), 5);
}

fn player_state() -> AppState {
    let robot = Robot::default_robot();
    let mut s = AppState::new(&robot, Mode::Player);
    let mut t = telemetry(&robot, 3.0);
    t.set(Telemetry::PLAYBACK, true);
    s.on_telemetry(&t, 3.0);
    s
}

#[test]
fn the_player_shows_position_progress_and_playback() {
    let mut s = player_state();
    apply(
        &mut s,
        Update::Player(PlayerStatus {
            position_s: 12.5,
            duration_s: 50.0,
            rate: 2.0,
            paused: false,
        }),
        3.0,
    );
    for (w, h) in [(80, 24), (160, 48)] {
        let t = screen(&s, w, h);
        let header = t.lines().next().unwrap();
        assert!(header.contains("playback"), "{header}");
        assert!(!header.contains("live"), "{header}");
        let progress = line_with(&t, "12.5 / 50.0 s");
        assert!(progress.contains("playing"), "{progress}");
        assert!(progress.contains(" 25%"), "{progress}");
        assert!(progress.contains("x2"), "{progress}");
        // A quarter of the bar is filled.
        let (full, empty) = (progress.matches('█').count(), progress.matches('·').count());
        assert!(
            full > 0 && (full as f64 / (full + empty) as f64 - 0.25).abs() < 0.05,
            "{progress}"
        );
    }
}

/// Paused, no telemetry arrives: that is a paused player, not a stale or lost link.
#[test]
fn a_paused_player_says_paused_not_stale_or_lost() {
    let mut s = player_state();
    let paused = PlayerStatus {
        position_s: 20.0,
        duration_s: 50.0,
        rate: 1.0,
        paused: true,
    };
    apply(&mut s, Update::Player(paused), 3.1);
    for later in [3.8, 10.0] {
        s.on_tick(later);
        let t = screen(&s, 80, 24);
        let header = t.lines().next().unwrap();
        assert!(header.contains("paused"), "{header}");
        assert!(!header.contains("stale") && !header.contains("LOST"), "{header}");
        assert!(line_with(&t, "20.0 / 50.0 s").contains("paused"), "{t}");
    }
    // At its end, a player that stopped publishing has ended.
    apply(
        &mut s,
        Update::Player(PlayerStatus {
            position_s: 50.0,
            paused: false,
            ..paused
        }),
        10.0,
    );
    s.on_tick(20.0);
    let header = screen(&s, 80, 24).lines().next().unwrap().to_string();
    assert!(header.contains("ended"), "{header}");
    assert!(!header.contains("LOST"), "{header}");
}

/// A monitor watching a recording (`cdpr play` beside `cdpr tui`) says `playback` too.
#[test]
fn a_monitor_of_a_recording_says_playback() {
    let robot = Robot::default_robot();
    let mut s = AppState::new(&robot, Mode::Monitor);
    let mut t = telemetry(&robot, 1.0);
    s.on_telemetry(&t, 1.0);
    assert!(screen(&s, 80, 24).lines().next().unwrap().contains("live"));
    t.set(Telemetry::PLAYBACK, true);
    s.on_telemetry(&t, 1.1);
    let header = screen(&s, 80, 24).lines().next().unwrap().to_string();
    assert!(
        header.contains("playback") && !header.contains("live"),
        "{header}"
    );
}
