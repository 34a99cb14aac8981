//! The events panel: the most recent events, newest first, coloured by severity.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use super::{panel, severity_style, RenderInto};
use crate::state::{AppState, Severity};

pub fn draw(area: Rect, buf: &mut Buffer, state: &AppState) {
    let block = panel(format!(" Events ({}) ", state.events.len()));
    let inner = block.inner(area);
    block.render_into(area, buf);
    if state.events.is_empty() {
        Paragraph::new(Line::styled("no events", Style::new().fg(Color::DarkGray))).render_into(inner, buf);
        return;
    }
    let lines: Vec<Line> = state
        .events
        .iter()
        .rev()
        .take(inner.height as usize)
        .map(|e| {
            let dim = Style::new().fg(Color::DarkGray);
            Line::from(vec![
                // The sender's clock (the core's since its start), s: events of one sender
                // are in order of it.
                Span::styled(format!("{:>9.3}s ", e.timestamp_ns as f64 * 1e-9), dim),
                Span::styled(
                    format!("{:<5} ", severity_tag(e.severity)),
                    severity_style(e.severity),
                ),
                Span::styled(format!("#{:<5} ", e.sequence), dim),
                Span::styled(e.text.clone(), severity_style(e.severity)),
            ])
        })
        .collect();
    Paragraph::new(lines).render_into(inner, buf);
}

/// The severity in words, so it reads without colour too (a log, a screenshot, `NO_COLOR`).
fn severity_tag(s: Severity) -> &'static str {
    match s {
        Severity::Info => "info",
        Severity::Warn => "WARN",
        Severity::Alarm => "ALARM",
    }
}
