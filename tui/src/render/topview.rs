//! The top view: the frame's exit points (labelled by cable), the workspace box, the
//! feasible positions of the workspace slice at the plate's height (shaded, boundary
//! brighter), and the plate.
//!
//! Seen from above, x to the right and y up, as in `cdpr workspace`'s x-y slices.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Rectangle};

use super::{panel, Look, RenderInto};
use crate::robot_view::SLICE_N;
use crate::state::AppState;

pub fn draw(area: Rect, buf: &mut Buffer, state: &AppState, look: Look) {
    let r = &state.robot;
    let s = &state.slice;
    let title = if s.z.is_finite() {
        let full = format!(
            " Top view z {:.2} m: {}/{} feasible ({:.1} ms) ",
            s.z,
            s.count,
            SLICE_N * SLICE_N,
            s.compute_s * 1e3
        );
        if full.chars().count() + 2 <= usize::from(area.width) {
            full
        } else {
            format!(
                " Top view z {:.2} m: {:.0}% feasible ",
                s.z,
                100.0 * s.count as f64 / (SLICE_N * SLICE_N) as f64
            )
        }
    } else {
        " Top view ".to_string()
    };
    // Bounds: the frame and the box, with a margin for the labels.
    let (mut x0, mut x1, mut y0, mut y1) = (
        r.workspace_min[0],
        r.workspace_max[0],
        r.workspace_min[1],
        r.workspace_max[1],
    );
    for p in &r.exit_points {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    let m = 0.05 * (x1 - x0).max(y1 - y0);
    let (x0, x1, y0, y1) = (x0 - m, x1 + m, y0 - m, y1 + m);

    // Upper and lower exit points share x-y: one label per place, e.g. `1/5`.
    let mut labels: Vec<([f64; 2], String)> = Vec::with_capacity(8);
    for (c, p) in r.exit_points.iter().enumerate() {
        match labels
            .iter_mut()
            .find(|(q, _)| (q[0] - p[0]).abs() < 0.01 && (q[1] - p[1]).abs() < 0.01)
        {
            Some((_, l)) => l.push_str(&format!("/{}", c + 1)),
            None => labels.push(([p[0], p[1]], format!("{}", c + 1))),
        }
    }
    let plate = state.plate_position();
    let canvas = Canvas::default()
        .marker(Marker::Braille)
        .x_bounds([x0, x1])
        .y_bounds([y0, y1])
        .paint(|ctx| {
            ctx.draw(&Rectangle {
                x: r.workspace_min[0],
                y: r.workspace_min[1],
                width: r.workspace_max[0] - r.workspace_min[0],
                height: r.workspace_max[1] - r.workspace_min[1],
                color: Color::DarkGray,
            });
            ctx.layer();
            for (p, label) in &labels {
                ctx.print(
                    p[0],
                    p[1],
                    Span::styled(label.clone(), Style::new().fg(Color::Cyan)),
                );
            }
            if let Some(p) = plate {
                ctx.print(p[0], p[1], Line::styled("◆", Style::new().fg(Color::Yellow)));
            }
        });
    let block = panel(title, look);
    let inner = block.inner(area);
    block.render_into(area, buf);
    canvas.render_into(inner, buf);
    // After the canvas, which paints its own background over its whole area.
    if s.z.is_finite() {
        shade_slice(inner, buf, state, [x0, x1], [y0, y1]);
    }
}

/// Background of a terminal cell whose nearest slice point is feasible.
pub const FEASIBLE_BG: Color = Color::Rgb(0, 60, 0);
/// Background of a cell on the slice's boundary.
pub const BOUNDARY_BG: Color = Color::Rgb(0, 130, 0);

/// Shades each cell of `area` by the slice point nearest its centre, as a background, so
/// the slice reads as a filled region (41 points as dots would look like a dotted grid)
/// and the canvas's lines and labels stay readable in it. The mapping is the
/// canvas's: `x_bounds` across the columns, `y_bounds` up the rows.
fn shade_slice(area: Rect, buf: &mut Buffer, state: &AppState, xb: [f64; 2], yb: [f64; 2]) {
    let s = &state.slice;
    let n = (SLICE_N - 1) as f64;
    for row in 0..area.height {
        let y = yb[1] - (f64::from(row) + 0.5) / f64::from(area.height) * (yb[1] - yb[0]);
        let fy = (y - s.y_range[0]) / (s.y_range[1] - s.y_range[0]) * n;
        for col in 0..area.width {
            let x = xb[0] + (f64::from(col) + 0.5) / f64::from(area.width) * (xb[1] - xb[0]);
            let fx = (x - s.x_range[0]) / (s.x_range[1] - s.x_range[0]) * n;
            if !(-0.5..=n + 0.5).contains(&fx) || !(-0.5..=n + 0.5).contains(&fy) {
                continue;
            }
            let (ix, iy) = (
                fx.round().clamp(0.0, n) as usize,
                fy.round().clamp(0.0, n) as usize,
            );
            let bg = if s.is_boundary(ix, iy) {
                BOUNDARY_BG
            } else if s.is_feasible(ix, iy) {
                FEASIBLE_BG
            } else {
                continue;
            };
            buf[(area.x + col, area.y + row)].set_bg(bg);
        }
    }
}
