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
    let height = usize::from(inner.height);
    let mut lines: Vec<Line> = Vec::with_capacity(height);
    for e in state.events.iter().rev() {
        if lines.len() >= height {
            break;
        }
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
        // A line too long for the panel goes on below, indented, rather than being
        // cut: an event's reason is what the operator needs. Only the oldest shown
        // event may be cut, by the panel's bottom edge (marked `…`).
        let mut parts = wrap(&text, room).into_iter();
        let first = parts.next().unwrap_or_default();
        lines.push(Line::from(vec![
            Span::styled(time, dim),
            Span::styled(tag, severity_style(e.severity)),
            Span::styled(number, dim),
            Span::styled(first, severity_style(e.severity)),
        ]));
        let rest: Vec<String> = parts.collect();
        for (k, part) in rest.iter().enumerate() {
            if lines.len() >= height {
                break;
            }
            let last_row = lines.len() + 1 == height && k + 1 < rest.len();
            let part = if last_row {
                fit(&format!("{part} …"), room)
            } else {
                part.clone()
            };
            lines.push(Line::from(vec![
                Span::raw(" ".repeat(used)),
                Span::styled(part, severity_style(e.severity)),
            ]));
        }
    }
    Paragraph::new(lines).render_into(inner, buf);
}

/// `s` in lines of at most `width` characters, broken at spaces where a word fits (a word
/// longer than a line is broken inside it).
fn wrap(s: &str, width: usize) -> Vec<String> {
    if width == 0 {
        return vec![String::new()];
    }
    let mut out = Vec::new();
    let mut line = String::new();
    for word in s.split(' ') {
        let mut word: Vec<char> = word.chars().collect();
        loop {
            let have = line.chars().count();
            let sep = usize::from(have > 0);
            if have + sep + word.len() <= width {
                if sep == 1 {
                    line.push(' ');
                }
                line.extend(word.iter());
                break;
            }
            if have > 0 {
                out.push(std::mem::take(&mut line));
                continue;
            }
            // A word longer than the whole line.
            let rest = word.split_off(width);
            out.push(word.into_iter().collect());
            word = rest;
        }
    }
    if !line.is_empty() || out.is_empty() {
        out.push(line);
    }
    out
}

/// The severity in words, so it reads without colour too (a log, a screenshot, `NO_COLOR`).
fn severity_tag(s: Severity) -> &'static str {
    match s {
        Severity::Info => "info",
        Severity::Warn => "WARN",
        Severity::Alarm => "ALARM",
    }
}

#[cfg(test)]
mod tests {
    use super::wrap;

    #[test]
    fn wrapping_keeps_every_character_and_the_width() {
        let s = "safety stopping→stopped (operator_request) by a_very_long_operator_name_here";
        for width in 1..40 {
            let lines = wrap(s, width);
            assert!(
                lines.iter().all(|l| l.chars().count() <= width),
                "{width}: {lines:?}"
            );
            let joined: String = lines.concat();
            assert_eq!(joined.replace(' ', ""), s.replace(' ', ""), "{width}");
        }
        assert_eq!(wrap("a b", 10), ["a b"]);
        assert_eq!(wrap("", 10), [""]);
    }
}
