//! The help popup: every key of the current mode, and how the dead man works.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::text::Line;
use ratatui::widgets::{Clear, Paragraph, Wrap};

use super::{panel, Look, RenderInto};
use crate::state::{AppState, Mode};

/// The key lines of `mode`.
pub fn key_lines(mode: Mode) -> Vec<&'static str> {
    let mut v = vec!["q / Ctrl-C   quit", "? / F1       this help (Esc closes)"];
    match mode {
        Mode::Player => v.extend([
            "space        pause / resume",
            "left/right   seek -5 s / +5 s",
            "up/down      rate x2 / x0.5",
        ]),
        Mode::Monitor | Mode::Console => {
            v.push("space        E-STOP (always sent)");
            if mode == Mode::Console {
                v.extend([
                    "r            reset (clear e-stop / fault)",
                    "c            acquire / release control",
                    "w/s a/d      plate +y/-y  -x/+x",
                    "PgUp/PgDn    plate +z / -z",
                    "i/k l/j u/o  sphere +x/-x +y/-y +z/-z",
                    "+ / -        speed scale",
                    "x / Esc      stop (hold)",
                    "",
                    "Dead man: hold a motion key. Motion stops 250 ms",
                    "after its key stops repeating (0.7 s after a",
                    "first press), or at once on release where the",
                    "terminal reports releases.",
                ]);
            } else {
                v.push("(monitor: display only; run with --console to operate)");
            }
        }
    }
    v
}

pub fn draw(area: Rect, buf: &mut Buffer, state: &AppState) {
    let lines = key_lines(state.mode);
    let w = 56u16.min(area.width);
    let h = (lines.len() as u16 + 2).min(area.height);
    let popup = Rect {
        x: area.x + (area.width - w) / 2,
        y: area.y + (area.height - h) / 2,
        width: w,
        height: h,
    };
    Clear.render_into(popup, buf);
    let block = panel(" Help: keys ", Look::Boxed).border_style(Style::new().fg(Color::Cyan));
    Paragraph::new(lines.into_iter().map(Line::raw).collect::<Vec<_>>())
        .wrap(Wrap { trim: false })
        .block(block)
        .render_into(popup, buf);
}
