//! Every panel keeps all its data at 80 × 24 (a laptop's default terminal) and at larger
//! sizes, through ratatui's `TestBackend`, as a person would read the screen.

mod common;

use cdpr_msgs::{Event, EventKind, Reason, Telemetry};
use cdpr_tui::render::{arrangement, Arrangement};
use cdpr_tui::{AppState, Mode};
use ratatui::backend::TestBackend;
use ratatui::Terminal;

use common::{find, live_state, text};

const SIZES: [(u16, u16); 3] = [(80, 24), (120, 40), (160, 48)];

/// The screen of `s` through a real `Terminal` on a `TestBackend`.
fn screen(s: &AppState, w: u16, h: u16) -> String {
    let mut term = Terminal::new(TestBackend::new(w, h)).unwrap();
    term.draw(|f| cdpr_tui::render(f, s)).unwrap();
    text(term.backend().buffer())
}

/// A console with truth, measured tensions, control and a few short events.
fn busy_console() -> AppState {
    let mut s = live_state(Mode::Console);
    let robot = cdpr_model::Robot::default_robot();
    let mut t = common::telemetry(&robot, 10.0);
    t.tensions_measured = [77.0; 8];
    t.set(Telemetry::TENSIONS_MEASURED_VALID, true);
    s.on_telemetry(&t, 10.0);
    s.source = "script".into();
    s.on_control(cdpr_tui::ControlInfo {
        holder: Some("tui".into()),
        me: Some("tui".into()),
    });
    s.on_event(&Event::new(EventKind::EstopLatched, Reason::Estop, 7, 1));
    s.on_event(&Event::new(EventKind::Reset, Reason::OperatorRequest, 8, 2));
    s
}

#[test]
fn every_size_shows_every_datum_uncut() {
    let s = busy_console();
    for (w, h) in SIZES {
        let t = screen(&s, w, h);
        let mut needles: Vec<String> = (1..=8).map(|c| format!("C{c} ")).collect();
        needles.extend(
            [
                "Tensions",
                "margin 12.5 N",
                "capacity ",
                "wheel τ",
                "L3 ",
                "N·m",
                "m    77.0",
                "Pose",
                "pos x",
                "cmd x",
                "rpy r",
                "θe",
                "tilt pred",
                "mode velocity",
                "comp off",
                "Sphere rate",
                "ωx",
                "ωy",
                "ωz",
                "Health",
                "1000.0 Hz",
                "jitter 12.3 µs",
                "compute 45.6 µs",
                "overruns 3",
                "cmd seq",
                "flags feasible",
                "control tui (you)",
                "last command sent",
                "link live",
                "Top view",
                "Events (2)",
                "estop_latched",
                "reset",
                "safety: ok",
            ]
            .map(String::from),
        );
        // The whole key help, each item whole.
        needles.extend(
            [
                "q quit",
                "? help",
                "space E-STOP",
                "r reset",
                "c control",
                "wasd PgUp/PgDn move",
                "ijkl uo sphere",
                "x stop",
                "+/- speed 30% = 0.15 m/s",
            ]
            .map(String::from),
        );
        for n in &needles {
            assert!(t.contains(n.as_str()), "{w}x{h}: missing {n:?} in\n{t}");
        }
        // Nothing had to be cut (a line cut to fit ends in `…`).
        assert!(!t.contains('…'), "{w}x{h}: a cut line in\n{t}");
    }
}

#[test]
fn the_arrangement_scales_with_the_terminal() {
    assert_eq!(arrangement(80, 24), Arrangement::Compact);
    assert_eq!(arrangement(120, 40), Arrangement::Wide);
    assert_eq!(arrangement(160, 48), Arrangement::Wide);
    assert_eq!(arrangement(100, 50), Arrangement::Stacked);
    assert_eq!(arrangement(59, 24), Arrangement::Summary);
    // Bigger terminals give the panels more: events lines and the sphere charts.
    let mut s = busy_console();
    for i in 0..30 {
        let mut e = Event::new(EventKind::ModeChanged, Reason::OperatorRequest, 100 + i, 3);
        e.set_source(&format!("op{i}")).unwrap();
        s.on_event(&e);
    }
    let lines = |t: &str| {
        t.lines()
            .filter(|l| l.contains("info") || l.contains(" i c"))
            .count()
    };
    let small = screen(&s, 80, 24);
    let big = screen(&s, 160, 48);
    assert!(
        lines(&big) > lines(&small) + 10,
        "80x24:\n{small}\n160x48:\n{big}"
    );
    assert!(
        big.contains("+0.5") || big.contains("+1.1"),
        "charts' axis labels:\n{big}"
    );
}

/// At 80 × 24 the top view has rows enough that the plate (centred in the box) is drawn
/// inside the panel, not on its title rule or last row.
#[test]
fn compact_top_view_has_room_for_the_plate() {
    let s = busy_console();
    let backend = {
        let mut term = Terminal::new(TestBackend::new(80, 24)).unwrap();
        term.draw(|f| cdpr_tui::render(f, &s)).unwrap();
        term.backend().buffer().clone()
    };
    let (_, title_y) = find(&backend, "Top view").expect("top view title");
    let (_, plate_y) = find(&backend, "◆").expect("the plate");
    // The panel runs from its title rule down to the row above the footer (2 lines).
    let last_y = 24 - 2 - 1;
    assert!(
        last_y - title_y >= 5,
        "top view {} rows\n{}",
        last_y - title_y,
        text(&backend)
    );
    assert!(
        plate_y > title_y + 1 && plate_y < last_y,
        "plate on row {plate_y}, panel {title_y}..={last_y}\n{}",
        text(&backend)
    );
}

/// At 80 × 24 an event too long for its panel goes on below, indented: its reason and who
/// caused it stay readable (they used to be cut: `stopping→stopped (…`).
#[test]
fn a_long_event_wraps_rather_than_being_cut_at_80x24() {
    let mut s = busy_console();
    let mut e = Event::new(EventKind::SafetyChanged, Reason::OperatorRequest, 9, 3);
    e.previous_safety_state = cdpr_msgs::SafetyState::Stopping.code();
    e.safety_state = cdpr_msgs::SafetyState::Stopped.code();
    e.set_source("operator_7").unwrap();
    s.on_event(&e);
    let t = screen(&s, 80, 24);
    // Words wrap whole, so each is on one row (not necessarily the same one).
    for n in ["stopping→stopped", "(operator_request)", "operator_7"] {
        assert!(t.contains(n), "missing {n:?} in\n{t}");
    }
    assert!(!t.contains('…'), "a cut line in\n{t}");
}
