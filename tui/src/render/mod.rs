//! Drawing: [`render`] lays the panels out for the terminal's size and draws each from
//! the read-only [`AppState`]; one module per panel.
//!
//! Arrangements ([`arrangement`]): wide (≥ `WIDE_COLS` × `WIDE_ROWS`) puts tensions, pose,
//! health and events on the left and the sphere charts and top view on the right; stacked
//! (narrower, ≥ `STACK_ROWS` rows) stacks tensions, then pose beside health, then the
//! charts beside the top view, then events; anything smaller down to `MIN_COLS` ×
//! `MIN_ROWS` gets the compact arrangement, which keeps every panel and all its data (80 ×
//! 24, a laptop's default terminal, is what it is made for); below that a summary (safety
//! and tensions) asks for a bigger terminal, since the safety state and the tensions are
//! what must stay visible.
//!
//! Every line is written to fit its panel: a line that cannot shows `…` where it was cut.

mod chrome;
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
use ratatui::widgets::{Block, Borders, Paragraph};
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

/// Which arrangement of the panels a terminal of `w` × `h` gets (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arrangement {
    /// Below `MIN_COLS` × `MIN_ROWS`: the safety state, the tensions and a hint.
    Summary,
    /// Every panel, ruled instead of boxed, tensions in two columns, numbers instead of
    /// charts: what fits 80 × 24.
    Compact,
    /// Stacked, boxed panels (narrower than `WIDE_COLS`, at least `STACK_ROWS` rows).
    Stacked,
    /// Two columns of boxed panels (`WIDE_COLS` × `WIDE_ROWS` and more).
    Wide,
}

/// From this height (and `WIDE_COLS` wide), two columns of boxed panels.
pub const WIDE_ROWS: u16 = 40;
/// From this height (narrower than `WIDE_COLS`), the stacked boxed panels.
pub const STACK_ROWS: u16 = 42;

pub fn arrangement(w: u16, h: u16) -> Arrangement {
    if w < MIN_COLS || h < MIN_ROWS {
        Arrangement::Summary
    } else if w >= WIDE_COLS && h >= WIDE_ROWS {
        Arrangement::Wide
    } else if w < WIDE_COLS && h >= STACK_ROWS {
        Arrangement::Stacked
    } else {
        Arrangement::Compact
    }
}

fn draw(area: Rect, buf: &mut Buffer, state: &AppState) {
    let arr = arrangement(area.width, area.height);
    if arr == Arrangement::Summary {
        summary(area, buf, state);
        return;
    }
    let footer = chrome::footer_lines(state, area.width);
    let progress_h = u16::from(state.mode == Mode::Player);
    let [header, progress, body, foot] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(progress_h),
        Constraint::Min(0),
        Constraint::Length(footer.len() as u16),
    ])
    .areas(area);
    chrome::header(header, buf, state);
    if progress_h > 0 {
        chrome::player_progress(progress, buf, state);
    }
    Paragraph::new(
        footer
            .into_iter()
            .map(|l| Line::styled(l, Style::new().fg(Color::DarkGray)))
            .collect::<Vec<_>>(),
    )
    .render_into(foot, buf);
    match arr {
        Arrangement::Wide => wide(body, buf, state),
        Arrangement::Stacked => stacked(body, buf, state),
        _ => ruled(body, buf, state),
    }
    if state.show_help {
        help::draw(area, buf, state);
    }
}

fn wide(body: Rect, buf: &mut Buffer, state: &AppState) {
    let look = Look::Boxed;
    let [left, right] =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(body);
    let [t, p, h, e] = Layout::vertical([
        Constraint::Length(tensions::HEIGHT),
        Constraint::Length(pose::HEIGHT),
        Constraint::Length(health::HEIGHT),
        Constraint::Min(3),
    ])
    .areas(left);
    tensions::draw(t, buf, state, look);
    pose::draw(p, buf, state, look);
    health::draw(h, buf, state, look);
    events::draw(e, buf, state, look);
    let [s, v] = Layout::vertical([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(right);
    sphere::draw(s, buf, state, look);
    topview::draw(v, buf, state, look);
}

fn stacked(body: Rect, buf: &mut Buffer, state: &AppState) {
    let look = Look::Boxed;
    let [t, mid, low, e] = Layout::vertical([
        Constraint::Length(tensions::HEIGHT),
        Constraint::Length(health::HEIGHT),
        Constraint::Min(4),
        Constraint::Length(8),
    ])
    .areas(body);
    tensions::draw(t, buf, state, look);
    let [p, h] = Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(mid);
    pose::draw(p, buf, state, look);
    health::draw(h, buf, state, look);
    let [s, v] = Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(low);
    sphere::draw(s, buf, state, look);
    topview::draw(v, buf, state, look);
    events::draw(e, buf, state, look);
}

/// The compact arrangement: a title rule per panel instead of a box (a box costs two rows
/// per panel, which at 24 rows is the difference between all data and half of it); the
/// tensions in two columns of four; then pose, sphere rates and events on the left,
/// health and the top view on the right. Extra rows go to the events and the top view,
/// extra columns to every panel.
fn ruled(body: Rect, buf: &mut Buffer, state: &AppState) {
    let look = Look::Ruled;
    let [t, rest] =
        Layout::vertical([Constraint::Length(tensions::RULED_HEIGHT), Constraint::Min(0)]).areas(body);
    tensions::draw(t, buf, state, look);
    let [left, right] = Layout::horizontal([Constraint::Ratio(1, 2), Constraint::Ratio(1, 2)])
        .spacing(1)
        .areas(rest);
    let [p, s, e] = Layout::vertical([
        Constraint::Length(pose::RULED_HEIGHT),
        Constraint::Length(sphere::ruled_height(state, left.width)),
        Constraint::Min(2),
    ])
    .areas(left);
    pose::draw(p, buf, state, look);
    sphere::draw(s, buf, state, look);
    events::draw(e, buf, state, look);
    let [h, v] =
        Layout::vertical([Constraint::Length(health::RULED_HEIGHT), Constraint::Min(3)]).areas(right);
    health::draw(h, buf, state, look);
    topview::draw(v, buf, state, look);
}

/// Small terminals: what must stay visible, and a hint.
fn summary(area: Rect, buf: &mut Buffer, state: &AppState) {
    let [head, body, hint] =
        Layout::vertical([Constraint::Length(2), Constraint::Min(0), Constraint::Length(1)]).areas(area);
    let mut lines = vec![Line::from(vec![
        Span::styled(
            state.robot.name.clone(),
            Style::new().add_modifier(Modifier::BOLD),
        ),
        Span::raw(" "),
        connection_span(state),
    ])];
    lines.push(Line::from(safety_spans(state)));
    Paragraph::new(lines).render_into(head, buf);
    tensions::draw_rows(body, buf, state, 0..8);
    Paragraph::new(Line::styled(
        format!("enlarge to {MIN_COLS}x{MIN_ROWS} for all panels (q quits)"),
        Style::new().fg(Color::DarkGray),
    ))
    .render_into(hint, buf);
    if state.show_help {
        help::draw(area, buf, state);
    }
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

/// How fresh the data is, in a word. A recording played back says so: `playback` where
/// live data would say `live`, and `paused` while its player is (no data arrives then, which
/// is not a stale or lost link), `ended` once it reported its end.
pub(crate) fn connection_span(state: &AppState) -> Span<'static> {
    if state.is_playback() {
        let p = &state.player;
        let ended = matches!((p.position_s, p.duration_s), (Some(x), Some(d)) if x >= d - 1e-3);
        if p.paused {
            return Span::styled(
                "paused",
                Style::new().fg(Color::Yellow).add_modifier(Modifier::BOLD),
            );
        }
        match state.connection {
            Connection::Live => return Span::styled("playback", Style::new().fg(Color::Green)),
            Connection::Stale { .. } | Connection::Lost if ended => {
                return Span::styled("ended", Style::new().fg(Color::Cyan))
            }
            _ => {}
        }
    }
    match state.connection {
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

/// How a panel is framed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Look {
    /// A box: where rows are plenty.
    Boxed,
    /// A title rule on top only: the compact arrangement, where the rows a box costs
    /// would be taken from the data.
    Ruled,
}

/// A panel with a title, framed as `look` says.
pub(crate) fn panel(title: impl Into<Line<'static>>, look: Look) -> Block<'static> {
    match look {
        Look::Boxed => Block::bordered(),
        Look::Ruled => Block::new().borders(Borders::TOP),
    }
    .title(title.into())
}

/// `s` cut to `width` columns, with `…` in place of what did not fit, so a cut is seen
/// as one (every character the panels print is one column wide).
pub(crate) fn fit(s: &str, width: usize) -> String {
    if s.chars().count() <= width {
        return s.to_string();
    }
    if width == 0 {
        return String::new();
    }
    let mut out: String = s.chars().take(width - 1).collect();
    out.push('…');
    out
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
