//! The lines around the panels: the header (title, mode, connection, safety, status), the
//! player's progress line, and the footer's key help.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use super::{connection_span, fit, fmt_rate, safety_spans, severity_style, RenderInto};
use crate::state::{AppState, Mode};

/// Title, `[mode]`, connection, safety; the status message takes what room is left (cut
/// with `…` rather than at the edge).
pub fn header(area: Rect, buf: &mut Buffer, state: &AppState) {
    let mut spans = vec![
        Span::styled(state.title.clone(), Style::new().add_modifier(Modifier::BOLD)),
        Span::raw(format!(" [{}] ", state.mode.as_str())),
        connection_span(state),
        Span::raw("  "),
    ];
    spans.extend(safety_spans(state));
    if let Some(s) = &state.status {
        let used: usize = spans.iter().map(|s| s.content.chars().count()).sum();
        let room = usize::from(area.width).saturating_sub(used + 2);
        if room >= 8 {
            spans.push(Span::raw("  "));
            spans.push(Span::styled(fit(&s.text, room), severity_style(s.severity)));
        }
    }
    Paragraph::new(Line::from(spans)).render_into(area, buf);
}

/// The key help of the mode as items (`key what`), for [`footer_lines`] to lay out.
fn footer_items(state: &AppState) -> Vec<String> {
    let mut v = vec!["q quit".to_string(), "? help".to_string()];
    match state.mode {
        Mode::Monitor => v.push("space e-stop".into()),
        Mode::Console => {
            v.extend(
                [
                    "space E-STOP",
                    "r reset",
                    "c control",
                    "wasd PgUp/PgDn move",
                    "ijkl uo sphere",
                    "x stop",
                ]
                .map(String::from),
            );
            v.push(format!(
                "+/- speed {:.0}% = {:.2} m/s",
                state.console.speed_scale * 100.0,
                state.console.speed_scale * crate::action::FULL_LINEAR
            ));
        }
        Mode::Player => {
            v.extend(["space pause", "<-/-> seek"].map(String::from));
            v.push(format!("up/down rate x{}", fmt_rate(state.player.rate)));
        }
    }
    v
}

/// The footer as lines of at most `width` columns: every key's help, whole (an item is
/// never split), on as few lines as it takes, at most two (a third would be cut).
pub fn footer_lines(state: &AppState, width: u16) -> Vec<String> {
    let width = usize::from(width);
    let mut lines: Vec<String> = vec![String::new()];
    for item in footer_items(state) {
        let n = lines.len();
        let last = lines.last_mut().expect("never empty");
        if last.is_empty() {
            last.push_str(&item);
        } else if last.chars().count() + 2 + item.chars().count() <= width {
            last.push_str("  ");
            last.push_str(&item);
        } else if n < 2 {
            lines.push(item);
        } else {
            last.push_str("  ");
            last.push_str(&item);
        }
    }
    lines.into_iter().map(|l| fit(&l, width)).collect()
}

/// The player's line: state, position / duration, a progress bar, the rate.
pub fn player_progress(area: Rect, buf: &mut Buffer, state: &AppState) {
    let p = &state.player;
    let (word, color) = if p.paused {
        ("paused", Color::Yellow)
    } else {
        ("playing", Color::Green)
    };
    let rate = format!("  x{}", fmt_rate(p.rate));
    let (pos, frac) = match (p.position_s, p.duration_s) {
        (Some(x), Some(d)) => (
            format!(" {x:.1} / {d:.1} s "),
            if d > 0.0 { (x / d).clamp(0.0, 1.0) } else { 1.0 },
        ),
        _ => (" - / - s ".to_string(), 0.0),
    };
    let used = word.chars().count() + pos.chars().count() + rate.chars().count() + 7;
    let bar_w = usize::from(area.width).saturating_sub(used);
    let filled = (frac * bar_w as f64).round() as usize;
    let spans = vec![
        Span::styled(word, Style::new().fg(color).add_modifier(Modifier::BOLD)),
        Span::raw(pos),
        Span::styled("█".repeat(filled), Style::new().fg(Color::Cyan)),
        Span::styled("·".repeat(bar_w - filled), Style::new().fg(Color::DarkGray)),
        Span::raw(format!(" {:>3.0}%", frac * 100.0)),
        Span::raw(rate),
    ];
    Paragraph::new(Line::from(spans)).render_into(area, buf);
}
