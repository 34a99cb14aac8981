//! The health panel: loop rate, jitter, compute time, overruns, safety state and reason,
//! who holds control, how old our last command is, and the connection.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use cdpr_msgs::Telemetry;

use super::{connection_span, panel, safety_spans, RenderInto};
use crate::state::AppState;

/// Rows: 7 lines and borders.
pub const HEIGHT: u16 = 9;

pub fn draw(area: Rect, buf: &mut Buffer, state: &AppState) {
    let block = panel(" Health ");
    let inner = block.inner(area);
    block.render_into(area, buf);
    let mut lines = Vec::with_capacity(7);
    lines.push(Line::from(safety_spans(state)));
    match &state.telemetry {
        Some(t) => {
            let hz = if t.period_ns > 0 {
                1e9 / t.period_ns as f64
            } else {
                0.0
            };
            lines.push(Line::raw(format!(
                "rate {hz:.1} Hz  jitter {:.1} µs  compute {:.1} µs",
                t.jitter_ns as f64 * 1e-3,
                t.compute_ns as f64 * 1e-3
            )));
            lines.push(Line::from(vec![
                Span::styled(
                    format!("overruns {}", t.overruns),
                    Style::new().fg(if t.overruns > 0 {
                        Color::Yellow
                    } else {
                        Color::Reset
                    }),
                ),
                Span::raw(format!("  seq {}  cmd seq {}", t.sequence, t.command_sequence)),
            ]));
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
    lines.push(Line::raw(format!(
        "control {holder}{}",
        c.me.as_ref().map(|m| format!("  me {m}")).unwrap_or_default()
    )));
    let age = match state.console.last_sent {
        Some(t) => format!("{:.1} s ago", (state.now - t).max(0.0)),
        None => "never".to_string(),
    };
    lines.push(Line::raw(format!("last command sent {age}")));
    lines.push(Line::from(vec![
        Span::raw("link "),
        connection_span(state.connection),
        Span::raw(format!("  {}", state.source)),
    ]));
    Paragraph::new(lines).render_into(inner, buf);
}
