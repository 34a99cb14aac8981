//! The sphere panel: desired vs measured absolute sphere rate about x, y and z over the
//! history window (one chart per axis, so each has its own scale), with the current error;
//! on a simulated robot also the *true* rate (the drive's ground truth), so a measurement
//! that disagrees with what the sphere really does is seen at once.
//!
//! Too small for charts, it falls back to the numbers.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis as ChartAxis, Chart, Dataset, GraphType, Paragraph};

use super::{fit, panel, Look, RenderInto};
use crate::history::HISTORY_WINDOW_S;
use crate::state::AppState;

const AXES: [&str; 3] = ["x", "y", "z"];
/// Rows in the compact arrangement, `width` wide: the title rule and the three axes, plus
/// a column heading when the labelled lines do not fit (see [`numbers`]).
pub fn ruled_height(state: &AppState, width: u16) -> u16 {
    let truth = state.fresh_truth(state.now).is_some();
    // `ωx des +0.000 meas +0.000 err +0.000`, and ` true +0.000`.
    let labelled = 36 + if truth { 12 } else { 0 };
    if labelled <= width {
        4
    } else {
        5
    }
}

/// The rates shown now, per axis.
struct Current {
    desired: [f64; 3],
    /// Absent while the core's estimate is not valid.
    measured: Option<[f64; 3]>,
    /// Absent unless a fresh truth sample exists (simulated drive only).
    truth: Option<[f64; 3]>,
}

fn current(state: &AppState) -> Option<Current> {
    let t = state.telemetry.as_ref()?;
    Some(Current {
        desired: t.sphere_rate_desired,
        measured: t.sphere_rate_measured().copied(),
        truth: state.fresh_truth(state.now).map(|x| x.sphere_angular_velocity),
    })
}

pub fn draw(area: Rect, buf: &mut Buffer, state: &AppState, look: Look) {
    let has_truth = state.fresh_truth(state.now).is_some();
    let mut title = vec![
        Span::raw(" Sphere rate (rad/s): "),
        Span::styled("desired", Style::new().fg(Color::Cyan)),
        Span::raw(" vs "),
        Span::styled("measured", Style::new().fg(Color::Yellow)),
    ];
    if has_truth {
        title.push(Span::raw(" vs "));
        title.push(Span::styled("true", Style::new().fg(Color::Green)));
    }
    title.push(Span::raw(" "));
    // Narrow, the title's words give way to the rows' column heading.
    let wide_title: usize = title.iter().map(|s| s.content.chars().count()).sum();
    let title = if wide_title + 2 > usize::from(area.width) {
        Line::raw(" Sphere rate (rad/s) ")
    } else {
        Line::from(title)
    };
    let block = panel(title, look);
    let inner = block.inner(area);
    block.render_into(area, buf);
    let Some(Current {
        desired: des,
        measured: meas,
        truth,
    }) = current(state)
    else {
        Paragraph::new(Line::styled(
            "waiting for telemetry",
            Style::new().fg(Color::DarkGray),
        ))
        .render_into(inner, buf);
        return;
    };
    if inner.height < 9 || inner.width < 30 {
        numbers(inner, buf, des, meas, truth);
        return;
    }
    let t_end = state.history.latest().map_or(0.0, |s| s.t);
    let t_start = t_end - HISTORY_WINDOW_S;
    let rows = Layout::vertical([Constraint::Ratio(1, 3); 3]).split(inner);
    for k in 0..3 {
        let desired: Vec<(f64, f64)> = state
            .history
            .iter()
            .filter(|s| s.t >= t_start)
            .map(|s| (s.t - t_end, s.desired[k]))
            .collect();
        let measured: Vec<(f64, f64)> = state
            .history
            .iter()
            .filter(|s| s.t >= t_start)
            .filter_map(|s| s.measured.map(|m| (s.t - t_end, m[k])))
            .collect();
        let truth_line: Vec<(f64, f64)> = state
            .history
            .iter()
            .filter(|s| s.t >= t_start)
            .filter_map(|s| s.truth.map(|m| (s.t - t_end, m[k])))
            .collect();
        let peak = desired
            .iter()
            .chain(&measured)
            .chain(&truth_line)
            .fold(0.1f64, |a, p| a.max(p.1.abs()))
            * 1.1;
        let err = match meas {
            Some(m) => format!("err {:+.3}", des[k] - m[k]),
            None => "meas -".to_string(),
        };
        let true_now = truth.map(|tr| format!(" true {:+.3}", tr[k])).unwrap_or_default();
        let title = format!("ω{} des {:+.3} {err}{true_now}", AXES[k], des[k]);
        let chart = Chart::new(vec![
            Dataset::default()
                .name("desired")
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::new().fg(Color::Cyan))
                .data(&desired),
            Dataset::default()
                .name("measured")
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::new().fg(Color::Yellow))
                .data(&measured),
            Dataset::default()
                .name("true")
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::new().fg(Color::Green))
                .data(&truth_line),
        ])
        .block(ratatui::widgets::Block::new().title(Line::raw(title)))
        .x_axis(ChartAxis::default().bounds([-HISTORY_WINDOW_S, 0.0]))
        .y_axis(
            ChartAxis::default()
                .bounds([-peak, peak])
                .labels([format!("{:+.1}", -peak), format!("{:+.1}", peak)]),
        )
        .legend_position(None);
        chart.render_into(rows[k], buf);
    }
}

/// Too small for charts: the numbers, one line per axis, labelled where the width allows,
/// else as a table under a heading (`des meas err true`), which needs a row more.
fn numbers(inner: Rect, buf: &mut Buffer, des: [f64; 3], meas: Option<[f64; 3]>, truth: Option<[f64; 3]>) {
    let labelled: Vec<String> = (0..3)
        .map(|k| {
            let mut line = match meas {
                Some(m) => format!(
                    "ω{} des {:+.3} meas {:+.3} err {:+.3}",
                    AXES[k],
                    des[k],
                    m[k],
                    des[k] - m[k]
                ),
                None => format!("ω{} des {:+.3} meas -", AXES[k], des[k]),
            };
            if let Some(tr) = truth {
                line.push_str(&format!(" true {:+.3}", tr[k]));
            }
            line
        })
        .collect();
    let fits = labelled
        .iter()
        .all(|l| l.chars().count() <= usize::from(inner.width));
    let lines: Vec<Line> = if fits || inner.height < 4 {
        labelled
            .iter()
            .map(|l| Line::raw(fit(l, usize::from(inner.width))))
            .collect()
    } else {
        let cell = |v: Option<f64>| v.map_or_else(|| format!("{:>8}", "-"), |v| format!("{v:>+8.3}"));
        let mut head = format!("  {:>8}{:>8}{:>8}", "des", "meas", "err");
        if truth.is_some() {
            head.push_str(&format!("{:>8}", "true"));
        }
        let mut v = vec![Line::styled(head, Style::new().fg(Color::DarkGray))];
        for k in 0..3 {
            let m = meas.map(|m| m[k]);
            let mut row = format!(
                "ω{}{}{}{}",
                AXES[k],
                cell(Some(des[k])),
                cell(m),
                cell(m.map(|m| des[k] - m))
            );
            if let Some(tr) = truth {
                row.push_str(&cell(Some(tr[k])));
            }
            v.push(Line::raw(row));
        }
        v
    };
    Paragraph::new(lines).render_into(inner, buf);
}
