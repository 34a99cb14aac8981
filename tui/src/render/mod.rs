//! Drawing: [`render`] lays the panels out for the terminal's size and draws each from
//! the read-only [`AppState`]; one module per panel.
//!
//! Layouts: wide (≥ `WIDE_COLS` columns) puts tensions, pose, health and events on the
//! left and the sphere charts and top view on the right; narrow stacks tensions, then pose
//! beside health, then the charts beside the top view (events only when tall enough);
//! below `MIN_COLS` × `MIN_ROWS` a compact summary (safety and tensions) asks for a bigger
//! terminal, since the safety state and the tensions are what must stay visible.

mod events;
mod health;
mod help;
mod pose;
mod sphere;
mod tensions;
mod topview;

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph};
use ratatui::Frame;

use cdpr_msgs::SafetyState;

use crate::state::{AppState, Connection, Mode, Severity};

pub use tensions::tension_color;
pub use topview::{BOUNDARY_BG, FEASIBLE_BG};

/// From this width, two columns.
pub const WIDE_COLS: u16 = 120;
/// Below this size, the compact summary.
pub const MIN_COLS: u16 = 60;
pub const MIN_ROWS: u16 = 20;

/// Draws the whole UI.
pub fn render(frame: &mut Frame, state: &AppState) {
    let area = frame.area();
    draw(area, frame.buffer_mut(), state);
}

/// Draws into a fresh `w` × `h` buffer (tests and the CPU benchmark).
pub fn render_to_buffer(state: &AppState, w: u16, h: u16) -> Buffer {
    let area = Rect::new(0, 0, w, h);
    let mut buf = Buffer::empty(area);
    draw(area, &mut buf, state);
    buf
}

fn draw(area: Rect, buf: &mut Buffer, state: &AppState) {
    if area.width < MIN_COLS || area.height < MIN_ROWS {
        compact(area, buf, state);
        return;
    }
    let [header, body, footer] =
        Layout::vertical([Constraint::Length(1), Constraint::Min(0), Constraint::Length(1)]).areas(area);
    header_line(state).render_into(header, buf);
    footer_line(state).render_into(footer, buf);
    if area.width >= WIDE_COLS {
        let [left, right] =
            Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(body);
        let [t, p, h, e] = Layout::vertical([
            Constraint::Length(tensions::HEIGHT),
            Constraint::Length(pose::HEIGHT),
            Constraint::Length(health::HEIGHT),
            Constraint::Min(3),
        ])
        .areas(left);
        tensions::draw(t, buf, state);
        pose::draw(p, buf, state);
        health::draw(h, buf, state);
        events::draw(e, buf, state);
        let [s, v] = Layout::vertical([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(right);
        sphere::draw(s, buf, state);
        topview::draw(v, buf, state);
    } else {
        let events_h = if body.height >= 40 { 8 } else { 0 };
        let [t, mid, low, e] = Layout::vertical([
            Constraint::Length(tensions::HEIGHT),
            Constraint::Length(health::HEIGHT),
            Constraint::Min(4),
            Constraint::Length(events_h),
        ])
        .areas(body);
        tensions::draw(t, buf, state);
        let [p, h] = Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(mid);
        pose::draw(p, buf, state);
        health::draw(h, buf, state);
        let [s, v] = Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(low);
        sphere::draw(s, buf, state);
        topview::draw(v, buf, state);
        if events_h > 0 {
            events::draw(e, buf, state);
        }
    }
    if state.show_help {
        help::draw(area, buf, state);
    }
}

/// Small terminals: what must stay visible, and a hint.
fn compact(area: Rect, buf: &mut Buffer, state: &AppState) {
    let [head, body, hint] =
        Layout::vertical([Constraint::Length(2), Constraint::Min(0), Constraint::Length(1)]).areas(area);
    let mut lines = vec![Line::from(vec![
        Span::styled(
            state.robot.name.clone(),
            Style::new().add_modifier(Modifier::BOLD),
        ),
        Span::raw(" "),
        connection_span(state.connection),
    ])];
    lines.push(Line::from(safety_spans(state)));
    Paragraph::new(lines).render_into(head, buf);
    tensions::draw_rows(body, buf, state);
    Paragraph::new(Line::styled(
        format!("enlarge to {MIN_COLS}x{MIN_ROWS} for all panels (q quits)"),
        Style::new().fg(Color::DarkGray),
    ))
    .render_into(hint, buf);
    if state.show_help {
        help::draw(area, buf, state);
    }
}

fn header_line(state: &AppState) -> Paragraph<'static> {
    let mut spans = vec![
        Span::styled(state.title.clone(), Style::new().add_modifier(Modifier::BOLD)),
        Span::raw(format!(" [{}] ", state.mode.as_str())),
        connection_span(state.connection),
        Span::raw("  "),
    ];
    spans.extend(safety_spans(state));
    if let Some(s) = &state.status {
        spans.push(Span::raw("  "));
        spans.push(Span::styled(s.text.clone(), severity_style(s.severity)));
    }
    Paragraph::new(Line::from(spans))
}

fn footer_line(state: &AppState) -> Paragraph<'static> {
    let text = match state.mode {
        Mode::Monitor => "q quit  ? help  space e-stop".to_string(),
        Mode::Console => format!(
            "q quit  ? help  space E-STOP  r reset  c control  wasd PgUp/PgDn move  ijkl uo sphere  \
             x stop  +/- speed {:.0}% = {:.2} m/s",
            state.console.speed_scale * 100.0,
            state.console.speed_scale * crate::action::FULL_LINEAR
        ),
        Mode::Player => format!(
            "q quit  ? help  space pause  <-/-> seek  up/down rate x{}",
            fmt_rate(state.player.rate)
        ),
    };
    Paragraph::new(Line::styled(text, Style::new().fg(Color::DarkGray)))
}

pub(crate) fn fmt_rate(r: f64) -> String {
    if r >= 1.0 {
        format!("{r:.0}")
    } else {
        format!("{r:.3}")
    }
}

/// `safety <state> (<reason>)`, coloured by state.
pub(crate) fn safety_spans(state: &AppState) -> Vec<Span<'static>> {
    let Some(t) = &state.telemetry else {
        return vec![Span::styled("safety: -", Style::new().fg(Color::DarkGray))];
    };
    let (text, color) = match t.safety_state() {
        Ok(s) => (s.as_str().to_string(), safety_color(s)),
        Err(e) => (e.to_string(), Color::Magenta),
    };
    let mut v = vec![
        Span::raw("safety: "),
        Span::styled(text, Style::new().fg(color).add_modifier(Modifier::BOLD)),
    ];
    match t.reason() {
        Ok(cdpr_msgs::Reason::None) => {}
        Ok(r) => v.push(Span::raw(format!(" ({r})"))),
        Err(e) => v.push(Span::raw(format!(" ({e})"))),
    }
    v
}

pub(crate) fn safety_color(s: SafetyState) -> Color {
    match s {
        SafetyState::Ok => Color::Green,
        SafetyState::Stopping | SafetyState::Stopped => Color::Yellow,
        // Holding after a restart: nothing moves until the holder resets.
        SafetyState::Restarted => Color::Magenta,
        SafetyState::EstopLatched | SafetyState::Fault => Color::Red,
    }
}

pub(crate) fn connection_span(c: Connection) -> Span<'static> {
    match c {
        Connection::Waiting => Span::styled("waiting", Style::new().fg(Color::DarkGray)),
        Connection::Live => Span::styled("live", Style::new().fg(Color::Green)),
        Connection::Stale { age_s } => {
            Span::styled(format!("stale {age_s:.1}s"), Style::new().fg(Color::Yellow))
        }
        Connection::Lost => Span::styled("LOST", Style::new().fg(Color::Red).add_modifier(Modifier::BOLD)),
    }
}

pub(crate) fn severity_style(s: Severity) -> Style {
    match s {
        Severity::Info => Style::new().fg(Color::Cyan),
        Severity::Warn => Style::new().fg(Color::Yellow),
        Severity::Alarm => Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
    }
}

/// A bordered panel with a title.
pub(crate) fn panel(title: impl Into<Line<'static>>) -> Block<'static> {
    Block::bordered().title(title.into())
}

/// `Widget::render` by value into a buffer region (keeps the panel code short).
pub(crate) trait RenderInto {
    fn render_into(self, area: Rect, buf: &mut Buffer);
}

impl<W: ratatui::widgets::Widget> RenderInto for W {
    fn render_into(self, area: Rect, buf: &mut Buffer) {
        self.render(area, buf);
    }
}
