//! The events panel: the most recent events, newest first, coloured by severity, each
//! with its sender's clock and number (`core#12`, `bridge#3`; narrow: `c12`, `b3`) and how
//! many repeats it stands for (`×40`).

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use super::{fit, panel, severity_style, Look, RenderInto};
use crate::state::{AppState, Severity};

/// Narrower than this (inside), the shorter line prefix.
const SHORT_BELOW: u16 = 60;

pub fn draw(area: Rect, buf: &mut Buffer, state: &AppState, look: Look) {
    let block = panel(format!(" Events ({}) ", state.events.len()), look);
    let inner = block.inner(area);
    block.render_into(area, buf);
    if state.events.is_empty() {
        Paragraph::new(Line::styled("no events", Style::new().fg(Color::DarkGray))).render_into(inner, buf);
        return;
    }
    let short = inner.width < SHORT_BELOW;
    let lines: Vec<Line> = state
        .events
        .iter()
        .rev()
        .take(inner.height as usize)
        .map(|e| {
            let dim = Style::new().fg(Color::DarkGray);
            // The sender's clock (the core's or the bridge's since its start), s, and the
            // sender's number: in order per sender (see `crate::eventlog`).
            let (time, tag, number) = if short {
                (
                    format!("{:>7.2}s ", e.timestamp_ns as f64 * 1e-9),
                    format!("{} ", &severity_tag(e.severity)[..1]),
                    format!("{}{} ", &e.origin.as_str()[..1], e.sequence),
                )
            } else {
                (
                    format!("{:>9.3}s ", e.timestamp_ns as f64 * 1e-9),
                    format!("{:<5} ", severity_tag(e.severity)),
                    format!("{:>6}#{:<5} ", e.origin.as_str(), e.sequence),
                )
            };
            let mut text = if short {
                // The words that carry least go first: `safety stopping→stopped`.
                e.text.replacen("_changed", "", 1).replace(" -> ", "→")
            } else {
                e.text.clone()
            };
            if e.count > 1 {
                text.push_str(&format!(" ×{}", e.count));
            }
            let used = time.chars().count() + tag.chars().count() + number.chars().count();
            let room = usize::from(inner.width).saturating_sub(used);
            Line::from(vec![
                Span::styled(time, dim),
                Span::styled(tag, severity_style(e.severity)),
                Span::styled(number, dim),
                Span::styled(fit(&text, room), severity_style(e.severity)),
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
