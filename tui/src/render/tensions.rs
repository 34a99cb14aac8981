//! The tensions panel: one bar per cable over `t_min..t_max`, coloured by how near a bound
//! it is, the loop strand it belongs to, and the wheel torques the loops' tension
//! differences imply (`tau_k = r_d (t_i - t_j)`).
//!
//! The bars are drawn cell by cell (not with `Gauge`) so the fill colour is exactly the
//! bound colour and the tests can check it in the buffer.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

use cdpr_msgs::Telemetry;

use super::{panel, Look, RenderInto};
use crate::state::AppState;

/// Rows: 8 cables, the torque line, borders.
pub const HEIGHT: u16 = 11;
/// Within this fraction of the range from a bound, a bar turns yellow.
pub const NEAR_FRACTION: f64 = 0.1;

/// Green inside, yellow within `NEAR_FRACTION` of the range from a bound, red at or
/// beyond a bound (or not a number).
pub fn tension_color(t: f64, t_min: f64, t_max: f64) -> Color {
    let near = NEAR_FRACTION * (t_max - t_min);
    if t.is_nan() || t <= t_min || t >= t_max {
        Color::Red
    } else if t - t_min < near || t_max - t < near {
        Color::Yellow
    } else {
        Color::Green
    }
}

/// Rows in the compact arrangement: the title rule, two columns of four cables, the
/// torque line.
pub const RULED_HEIGHT: u16 = 6;

/// The title: bounds, the commanded tensions' margin, the pose's capacity margin.
fn title(state: &AppState) -> Line<'static> {
    let r = &state.robot;
    let mut title = vec![Span::raw(format!(" Tensions [{:.0}..{:.0} N]", r.t_min, r.t_max))];
    if let Some(t) = &state.telemetry {
        let feasible = t.has(Telemetry::FEASIBLE);
        title.push(Span::styled(
            format!(" margin {:.1} N", t.tension_margin),
            Style::new().fg(if feasible { Color::Green } else { Color::Red }),
        ));
        // The margin above is the commanded distribution's (0 whenever it rests on a
        // bound); the capacity margin is what the pose itself allows (see
        // `AppState::capacity_margin`).
        let (cap, color) = match state.capacity_margin {
            Some(c) => (format!("{c:.1} N"), tension_margin_color(c, r.t_max - r.t_min)),
            None => ("none".to_string(), Color::Red),
        };
        title.push(Span::raw("  capacity "));
        title.push(Span::styled(cap, Style::new().fg(color)));
        if !feasible {
            title.push(Span::styled(" INFEASIBLE", Style::new().fg(Color::Red)));
        }
    }
    title.push(Span::raw(" "));
    Line::from(title)
}

/// A capacity margin is yellow within `NEAR_FRACTION` of the range, like a bar near a bound.
fn tension_margin_color(margin: f64, range: f64) -> Color {
    if margin <= 0.0 {
        Color::Red
    } else if margin < NEAR_FRACTION * range {
        Color::Yellow
    } else {
        Color::Green
    }
}

pub fn draw(area: Rect, buf: &mut Buffer, state: &AppState, look: Look) {
    let block = panel(title(state), look);
    let inner = block.inner(area);
    block.render(area, buf);
    if inner.height == 0 {
        return;
    }
    // One column of eight where there are rows for it, else two of four.
    let (rows_h, cols) = if inner.height >= 9 { (8, 1) } else { (4, 2) };
    let rows = Rect {
        height: inner.height.saturating_sub(1).min(rows_h),
        ..inner
    };
    if cols == 1 {
        draw_rows(rows, buf, state, 0..8);
    } else {
        let [a, b] = Layout::horizontal([Constraint::Ratio(1, 2), Constraint::Ratio(1, 2)])
            .spacing(2)
            .areas(rows);
        draw_rows(a, buf, state, 0..4);
        draw_rows(b, buf, state, 4..8);
    }
    if inner.height > rows_h {
        let line = Rect {
            y: inner.y + rows_h,
            height: 1,
            ..inner
        };
        torque_line(state).render_into(line, buf);
    }
}

/// The wheel torques line.
fn torque_line(state: &AppState) -> Paragraph<'static> {
    let r = &state.robot;
    let mut spans = vec![Span::raw("wheel τ = r_d(t_i-t_j):")];
    match &state.telemetry {
        Some(t) => {
            for (k, tau) in r.wheel_torques(&t.tensions).iter().enumerate() {
                spans.push(Span::raw(format!(" L{} {tau:+.2}", k + 1)));
            }
            spans.push(Span::raw(" N·m"));
        }
        None => spans.push(Span::raw(" -")),
    }
    Paragraph::new(Line::from(spans))
}

/// One row per cable of `cables` (as many as fit in `area`): label, bar, value.
pub fn draw_rows(area: Rect, buf: &mut Buffer, state: &AppState, cables: std::ops::Range<usize>) {
    if area.width < 16 {
        return;
    }
    let r = &state.robot;
    let t = state.telemetry.as_ref();
    let measured = t.and_then(|t| t.tensions_measured());
    // "C1 L1+ " | bar | " 1234.5" [" m 1234.5"]
    let label_w = 7u16;
    let value_w = if measured.is_some() && area.width >= 34 {
        18
    } else {
        8
    };
    let bar_w = area.width.saturating_sub(label_w + value_w);
    for (row, c) in cables.enumerate() {
        if row as u16 >= area.height {
            break;
        }
        let y = area.y + row as u16;
        let strand = match r.loop_of(c) {
            Some((k, 0)) => format!("L{}+", k + 1),
            Some((k, _)) => format!("L{}-", k + 1),
            None => "   ".to_string(),
        };
        let label = format!("C{} {strand} ", c + 1);
        buf.set_stringn(area.x, y, &label, label_w as usize, Style::new());
        let bar_x = area.x + label_w;
        match t {
            Some(tel) => {
                let v = tel.tensions[c];
                let color = tension_color(v, r.t_min, r.t_max);
                let frac = ((v - r.t_min) / (r.t_max - r.t_min)).clamp(0.0, 1.0);
                let frac = if frac.is_nan() { 1.0 } else { frac };
                // At least one cell so a bar at t_min still shows its (red) colour.
                let filled = ((frac * f64::from(bar_w)).round() as u16).clamp(1, bar_w.max(1));
                for i in 0..bar_w {
                    let cell = &mut buf[(bar_x + i, y)];
                    if i < filled {
                        cell.set_symbol("█").set_fg(color);
                    } else {
                        cell.set_symbol("·").set_fg(Color::DarkGray);
                    }
                }
                let mut value = format!(" {v:7.1}");
                if let (Some(m), true) = (measured, value_w > 8) {
                    value.push_str(&format!(" m {:7.1}", m[c]));
                }
                buf.set_stringn(bar_x + bar_w, y, &value, value_w as usize, Style::new().fg(color));
            }
            None => {
                buf.set_stringn(bar_x, y, "-", bar_w as usize, Style::new().fg(Color::DarkGray));
            }
        }
    }
}
