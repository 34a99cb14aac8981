//! Rendering tests on `TestBackend`-sized buffers: every panel at three terminal sizes,
//! and the bound colours of the tension bars.

mod common;

use cdpr_msgs::{Event, EventKind, Reason, SafetyState};
use cdpr_tui::render::{BOUNDARY_BG, FEASIBLE_BG};
use cdpr_tui::{render_to_buffer, Mode};
use ratatui::backend::TestBackend;
use ratatui::style::Color;
use ratatui::Terminal;

use common::{find, live_state, text};

const SIZES: [(u16, u16); 4] = [(160, 48), (100, 30), (80, 24), (50, 15)];

#[test]
fn wide_layout_shows_every_panel_and_values() {
    let mut s = live_state(Mode::Console);
    s.on_event(&Event::new(EventKind::EstopLatched, Reason::Estop, 7, 1));
    let buf = render_to_buffer(&s, 160, 48);
    let t = text(&buf);
    for needle in [
        "Tensions",
        "Pose",
        "Sphere rate",
        "Top view",
        "Health",
        "Events",
        "C1 ",
        "C8 ",
        "L1+",
        "L1-",
        "wheel τ",
        "safety: ok",
        "live",
        "1000.0 Hz",
        "jitter 12.3 µs",
        "overruns 3",
        "estop_latched",
        "θe",
        "feasible",
        "desired",
    ] {
        assert!(t.contains(needle), "missing {needle:?} in\n{t}");
    }
}

#[test]
fn narrow_layout_keeps_the_main_panels() {
    let s = live_state(Mode::Monitor);
    let buf = render_to_buffer(&s, 100, 30);
    let t = text(&buf);
    for needle in [
        "Tensions",
        "Pose",
        "Health",
        "Sphere rate",
        "Top view",
        "C8 ",
        "safety: ok",
    ] {
        assert!(t.contains(needle), "missing {needle:?} in\n{t}");
    }
}

#[test]
fn small_terminal_shows_the_compact_summary() {
    let s = live_state(Mode::Monitor);
    let buf = render_to_buffer(&s, 50, 15);
    let t = text(&buf);
    for needle in ["safety: ok", "C1 ", "C8 ", "enlarge"] {
        assert!(t.contains(needle), "missing {needle:?} in\n{t}");
    }
    assert!(!t.contains("Top view"), "{t}");
}

#[test]
fn every_size_renders_through_a_real_terminal_with_and_without_data() {
    for (w, h) in SIZES {
        for state in [live_state(Mode::Player), {
            let r = cdpr_model::Robot::default_robot();
            cdpr_tui::AppState::new(&r, Mode::Console)
        }] {
            let mut term = Terminal::new(TestBackend::new(w, h)).unwrap();
            term.draw(|f| cdpr_tui::render(f, &state)).unwrap();
            let t = text(term.backend().buffer());
            assert!(t.contains("C1 "), "{w}x{h}:\n{t}");
        }
    }
    // Even degenerate sizes must not panic.
    for (w, h) in [(1, 1), (10, 3), (59, 19), (60, 20), (119, 40), (120, 20)] {
        let mut s = live_state(Mode::Console);
        s.show_help = true;
        let _ = render_to_buffer(&s, w, h);
    }
}

#[test]
fn help_popup_lists_the_keys_of_the_mode() {
    let mut s = live_state(Mode::Console);
    s.show_help = true;
    let t = text(&render_to_buffer(&s, 100, 30));
    for needle in ["Help", "E-STOP", "reset", "PgUp/PgDn", "Dead man"] {
        assert!(t.contains(needle), "missing {needle:?}\n{t}");
    }
    s.mode = Mode::Player;
    let t = text(&render_to_buffer(&s, 160, 48));
    assert!(t.contains("seek"), "{t}");
}

/// The colour of the first bar cell of cable `c` (1-based) at `w` x `h`.
fn bar_color(s: &cdpr_tui::AppState, c: usize, w: u16, h: u16) -> Color {
    let buf = render_to_buffer(s, w, h);
    let (x, y) = find(&buf, &format!("C{c} ")).unwrap_or_else(|| panic!("no C{c}\n{}", text(&buf)));
    // Label "C1 L1+ " is 7 cells; the bar starts right after.
    let cell = &buf[(x + 7, y)];
    assert_eq!(cell.symbol(), "█", "row {y}: {}", text(&buf));
    cell.fg
}

#[test]
fn tension_bars_take_the_bound_colours() {
    for (w, h) in SIZES {
        let mut s = live_state(Mode::Monitor);
        let (lo, hi) = (s.robot.t_min, s.robot.t_max);
        let range = hi - lo;
        let mut t = s.telemetry.unwrap();
        t.tensions[0] = hi - 0.05 * range; // near t_max
        t.tensions[1] = hi + 1.0; // beyond
        t.tensions[2] = lo + 0.02 * range; // near t_min
        t.tensions[3] = lo + 0.5 * range; // middle
        t.tensions[4] = lo; // at the bound
        s.on_telemetry(&t, 20.0);
        assert_eq!(bar_color(&s, 1, w, h), Color::Yellow, "{w}x{h}");
        assert_eq!(bar_color(&s, 2, w, h), Color::Red, "{w}x{h}");
        assert_eq!(bar_color(&s, 3, w, h), Color::Yellow, "{w}x{h}");
        assert_eq!(bar_color(&s, 4, w, h), Color::Green, "{w}x{h}");
        assert_eq!(bar_color(&s, 5, w, h), Color::Red, "{w}x{h}");
    }
}

#[test]
fn safety_state_and_lost_link_are_visible() {
    let mut s = live_state(Mode::Monitor);
    let mut t = s.telemetry.unwrap();
    t.safety_state = SafetyState::EstopLatched.code();
    t.reason = Reason::Estop.code();
    s.on_telemetry(&t, 20.0);
    s.on_tick(30.0);
    for (w, h) in SIZES {
        let buf = render_to_buffer(&s, w, h);
        let txt = text(&buf);
        assert!(txt.contains("estop_latched (estop)"), "{w}x{h}\n{txt}");
        assert!(txt.contains("LOST"), "{w}x{h}\n{txt}");
        let (x, y) = find(&buf, "estop_latched").unwrap();
        assert_eq!(buf[(x, y)].fg, Color::Red);
    }
}

#[test]
fn top_view_draws_the_slice_and_the_exit_points() {
    let s = live_state(Mode::Monitor);
    assert!(s.slice.count > 0, "the centre of the box is feasible");
    let buf = render_to_buffer(&s, 160, 48);
    let t = text(&buf);
    assert!(t.contains(&format!("z {:.2} m", s.slice.z)), "{t}");
    // Shaded cells (the slice, boundary brighter) and the plate marker.
    let a = buf.area;
    let cells = |bg| {
        (0..a.height)
            .flat_map(|y| (0..a.width).map(move |x| (x, y)))
            .filter(|&(x, y)| buf[(x, y)].bg == bg)
            .count()
    };
    let (inside, edge) = (cells(FEASIBLE_BG), cells(BOUNDARY_BG));
    assert!(
        inside > 50 && edge > 10,
        "{inside} inside, {edge} boundary cells\n{t}"
    );
    // Exit points sharing x-y are labelled together, lower cable first.
    let e = &s.robot.exit_points;
    for c in 0..8 {
        let same = |j: usize| (e[j][0] - e[c][0]).abs() < 0.01 && (e[j][1] - e[c][1]).abs() < 0.01;
        if (0..c).any(same) {
            continue;
        }
        let label: Vec<String> = (c..8).filter(|&j| same(j)).map(|j| (j + 1).to_string()).collect();
        assert!(
            t.contains(&label.join("/")),
            "exit label {}\n{t}",
            label.join("/")
        );
    }
    assert!(t.contains('◆'), "{t}");
}

/// `cargo test -p cdpr-tui --test render dump -- --ignored --nocapture` prints the screens.
#[test]
#[ignore]
fn dump_screens() {
    let mut s = live_state(Mode::Console);
    s.on_event(&Event::new(EventKind::EstopLatched, Reason::Estop, 7, 1));
    s.on_control(cdpr_tui::ControlInfo {
        holder: Some("op1".into()),
        me: Some("op1".into()),
    });
    for (w, h) in SIZES {
        println!("{}", text(&render_to_buffer(&s, w, h)));
    }
    s.show_help = true;
    println!("{}", text(&render_to_buffer(&s, 100, 30)));
}

/// The CPU cost of one full frame (printed; run with `--release --nocapture` to measure).
#[test]
fn render_cost_is_printed() {
    let mut s = live_state(Mode::Console);
    s.show_help = false;
    let n = 50;
    for (w, h) in SIZES {
        let start = std::time::Instant::now();
        for _ in 0..n {
            std::hint::black_box(render_to_buffer(&s, w, h));
        }
        let per = start.elapsed().as_secs_f64() / n as f64;
        eprintln!("render_to_buffer {w}x{h}: {:.3} ms per frame", per * 1e3);
        assert!(per < 0.2, "{per} s per frame");
    }
}

#[test]
fn the_sphere_panel_shows_the_true_rate_beside_the_measured_one_when_there_is_truth() {
    let mut s = live_state(Mode::Monitor);
    let before = text(&render_to_buffer(&s, 160, 48));
    assert!(!before.contains("true"), "no truth, no true column:\n{before}");
    let truth = cdpr_msgs::Truth {
        sphere_angular_velocity: [0.25, -0.5, 0.125],
        ..cdpr_msgs::Truth::default()
    };
    s.on_truth(&truth, s.now);
    let t = common::telemetry(s.model(), 20.0);
    s.on_telemetry(&t, s.now);
    for (w, h) in [(160, 48), (100, 30)] {
        let screen = text(&render_to_buffer(&s, w, h));
        assert!(screen.contains("true"), "{w}x{h}:\n{screen}");
    }
    let wide = text(&render_to_buffer(&s, 160, 48));
    assert!(wide.contains("true -0.500"), "{wide}");
    // A truth that stopped arriving is not shown as the present.
    s.on_telemetry(&t, s.now + 10.0);
    assert!(s.fresh_truth(s.now).is_none());
}

/// An event line says when (the sender's clock) and how bad, in words as well as colour.
#[test]
fn events_show_their_time_and_severity() {
    let mut s = live_state(Mode::Monitor);
    s.on_event(&Event::new(
        EventKind::EstopLatched,
        Reason::Estop,
        7,
        12_345_000_000,
    ));
    s.on_event(&Event::new(
        EventKind::ModeChanged,
        Reason::OperatorRequest,
        8,
        13_000_000_000,
    ));
    let t = text(&render_to_buffer(&s, 160, 48));
    assert!(t.contains("12.345s ALARM   core#7"), "{t}");
    assert!(t.contains("13.000s info    core#8"), "{t}");
}
