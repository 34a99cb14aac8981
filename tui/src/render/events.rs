//! The events panel: the most recent events, newest first, coloured by severity.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use super::{panel, severity_style, RenderInto};
use crate::state::AppState;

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
            Line::from(vec![
                Span::styled(format!("#{:<5} ", e.sequence), Style::new().fg(Color::DarkGray)),
                Span::styled(e.text.clone(), severity_style(e.severity)),
            ])
        })
        .collect();
    Paragraph::new(lines).render_into(inner, buf);
}
