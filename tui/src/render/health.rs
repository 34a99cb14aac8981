//! The health panel: loop rate, jitter, compute time, overruns, safety state and reason,
//! who holds control, how old our last command is, and the connection.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use cdpr_msgs::Telemetry;

use super::{connection_span, fit, panel, safety_spans, Look, RenderInto};
use crate::state::AppState;

/// Rows: 7 lines and borders.
pub const HEIGHT: u16 = 9;
/// Rows in the compact arrangement: the title rule and 7 lines.
pub const RULED_HEIGHT: u16 = 8;
/// Narrower than this (inside), the loop statistics take two lines instead of one.
const SPLIT_BELOW: u16 = 52;

/// Narrow, the loop statistics take a line more; then, if the rows are short, the safety
/// line goes: the header shows the same state and reason on every screen.
pub fn draw(area: Rect, buf: &mut Buffer, state: &AppState, look: Look) {
    let block = panel(" Health ", look);
    let inner = block.inner(area);
    block.render_into(area, buf);
    let split = inner.width < SPLIT_BELOW;
    let mut lines = Vec::with_capacity(8);
    if !split || inner.height >= 8 {
        lines.push(Line::from(safety_spans(state)));
    }
    match &state.telemetry {
        Some(t) => {
            let hz = if t.period_ns > 0 {
                1e9 / t.period_ns as f64
            } else {
                0.0
            };
            let jitter = format!("jitter {:.1} µs", t.jitter_ns as f64 * 1e-3);
            let compute = format!("compute {:.1} µs", t.compute_ns as f64 * 1e-3);
            let overruns = Span::styled(
                format!("overruns {}", t.overruns),
                Style::new().fg(if t.overruns > 0 {
                    Color::Yellow
                } else {
                    Color::Reset
                }),
            );
            let seq = format!("seq {}  cmd seq {}", t.sequence, t.command_sequence);
            if split {
                lines.push(Line::raw(format!("rate {hz:.1} Hz  {jitter}")));
                lines.push(Line::from(vec![Span::raw(format!("{compute}  ")), overruns]));
                lines.push(Line::raw(seq));
            } else {
                lines.push(Line::raw(format!("rate {hz:.1} Hz  {jitter}  {compute}")));
                lines.push(Line::from(vec![overruns, Span::raw(format!("  {seq}"))]));
            }
            let mut flags = Vec::new();
            for (f, name) in [
                (Telemetry::FEASIBLE, "feasible"),
                (Telemetry::COMPENSATION_ACTIVE, "comp"),
                (Telemetry::TASK_CONTROL, "task"),
                (Telemetry::ON_SUPPORT, "support"),
                (Telemetry::PLAYBACK, "PLAYBACK"),
                (Telemetry::ESTIMATE_VALID, "est"),
            ] {
                if t.has(f) {
                    flags.push(name);
                }
            }
            lines.push(Line::raw(format!("flags {}", flags.join(" "))));
        }
        None => lines.push(Line::styled("no telemetry yet", Style::new().fg(Color::DarkGray))),
    }
    let c = &state.control;
    let holder = match (&c.holder, c.we_hold) {
        (Some(h), true) => format!("{h} (you)"),
        (Some(h), false) => h.clone(),
        (None, _) => "none".to_string(),
    };
    lines.push(Line::raw(fit(
        &format!(
            "control {holder}{}",
            c.me.as_ref().map(|m| format!("  me {m}")).unwrap_or_default()
        ),
        usize::from(inner.width),
    )));
    let age = match state.console.last_sent {
        Some(t) => format!("{:.1} s ago", (state.now - t).max(0.0)),
        None => "never".to_string(),
    };
    lines.push(Line::raw(format!("last command sent {age}")));
    let link = connection_span(state);
    let room = usize::from(inner.width).saturating_sub(7 + link.content.chars().count());
    lines.push(Line::from(vec![
        Span::raw("link "),
        link,
        Span::raw(format!("  {}", fit(&state.source, room))),
    ]));
    Paragraph::new(lines).render_into(inner, buf);
}
