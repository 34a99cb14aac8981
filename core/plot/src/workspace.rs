//! The static-workspace picture: where in the frame the plate can hold its pose.
//!
//! One picture answers the two questions a reader of the paper's section 4 asks: how
//! much of the box is feasible (`N_S`, `R_S` in the caption) and where (the 3-D view
//! shows the shape, the x-y slices show it without the perspective guessing, with the
//! infeasible cells marked so a hole is visibly a hole and not missing data).

use crate::colormap::ValueRange;
use crate::render::{
    draw_colorbar, fmt_axis, fmt_value, halo_text, input_error, text, text_at, write_png, Area, DrawResult,
    FAINT, INK,
};
use crate::view3d::{box_edges, dashed, draw_axes, segment, View};
use crate::{PlotError, WorkspacePoint};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use std::path::Path;

/// Picture size: wide enough for the 3-D view and four legible slices side by side.
pub(crate) const SIZE: (u32, u32) = (1600, 900);
/// Infeasible cells in the slices: lighter than `FAINT` so the cross on them reads.
const EMPTY_CELL: RGBColor = RGBColor(0xee, 0xee, 0xee);
/// Feasible points whose value is NaN: visibly feasible, visibly not on the scale.
const NO_VALUE: RGBColor = RGBColor(0x90, 0x90, 0x90);

/// Draws `points` (a workspace grid) as `path`: a 3-D view coloured by `value` next to
/// x-y slices at up to four grid heights, with `R_S` and `N_S` in the caption.
///
/// `bounds_min` / `bounds_max` is the box the grid covers (drawn dashed);
/// `exit_points` are the frame's pulleys A1..An. Points with a non-finite coordinate
/// are skipped, NaN values are kept out of the colour range, and an empty or wholly
/// infeasible grid still gives a picture that says so.
pub fn workspace_png(
    path: &Path,
    title: &str,
    points: &[WorkspacePoint],
    bounds_min: [f64; 3],
    bounds_max: [f64; 3],
    exit_points: &[[f64; 3]],
    value_label: &str,
) -> Result<(), PlotError> {
    for k in 0..3 {
        if !(bounds_min[k].is_finite() && bounds_max[k].is_finite()) || bounds_min[k] > bounds_max[k] {
            return Err(input_error(
                path,
                format!(
                    "workspace bounds must be finite with min <= max, got {bounds_min:?} .. {bounds_max:?}"
                ),
            ));
        }
    }
    let pts: Vec<WorkspacePoint> = points
        .iter()
        .copied()
        .filter(|p| p.p.iter().all(|c| c.is_finite()))
        .collect();
    let exits: Vec<[f64; 3]> = exit_points
        .iter()
        .copied()
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .collect();
    let scene = Scene::new(pts, bounds_min, bounds_max, exits);
    write_png(path, SIZE, |root| draw(root, title, &scene, value_label))
}

/// Everything derived from the input once: clean points, colour range, grid spacing.
pub(crate) struct Scene {
    pts: Vec<WorkspacePoint>,
    lo: [f64; 3],
    hi: [f64; 3],
    exits: Vec<[f64; 3]>,
    range: ValueRange,
    n_feasible: usize,
    /// Grid spacing per axis (the smallest gap between distinct coordinates).
    step: [f64; 3],
}

impl Scene {
    fn new(pts: Vec<WorkspacePoint>, lo: [f64; 3], hi: [f64; 3], exits: Vec<[f64; 3]>) -> Self {
        let range = ValueRange::from_values(pts.iter().filter(|p| p.feasible).map(|p| p.value));
        let n_feasible = pts.iter().filter(|p| p.feasible).count();
        let step = std::array::from_fn(|k| {
            let levels = levels(pts.iter().map(|p| p.p[k]), hi[k] - lo[k]);
            let gap = levels
                .windows(2)
                .map(|w| w[1] - w[0])
                .fold(f64::INFINITY, f64::min);
            if gap.is_finite() {
                gap
            } else {
                ((hi[k] - lo[k]) / 10.0).max(0.1)
            }
        });
        Scene {
            pts,
            lo,
            hi,
            exits,
            range,
            n_feasible,
            step,
        }
    }

    /// The box everything drawn in 3-D fits in: bounds, exit points and grid points.
    fn extent(&self) -> ([f64; 3], [f64; 3]) {
        let (mut lo, mut hi) = (self.lo, self.hi);
        for p in self.exits.iter().chain(self.pts.iter().map(|p| &p.p)) {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        for k in 0..3 {
            if hi[k] - lo[k] < 1e-6 {
                lo[k] -= 0.5;
                hi[k] += 0.5;
            }
        }
        (lo, hi)
    }

    fn caption(&self, value_label: &str) -> String {
        let total = self.pts.len();
        let rs = if total > 0 {
            format!("{:.1} %", 100.0 * self.n_feasible as f64 / total as f64)
        } else {
            "n/a".into()
        };
        let values = if self.n_feasible == 0 {
            String::new()
        } else if self.range.has_data {
            let (lo, hi) = self.value_extremes();
            format!(
                "     {value_label} over the feasible points: {} to {}",
                fmt_value(lo),
                fmt_value(hi)
            )
        } else {
            format!("     (no {value_label} values)")
        };
        format!(
            "N_S = {} feasible of {total} grid points,  R_S = {rs}{values}",
            self.n_feasible
        )
    }

    /// The true min and max of the finite feasible values (the colour range may have
    /// been widened for a constant field).
    fn value_extremes(&self) -> (f64, f64) {
        let vals = self
            .pts
            .iter()
            .filter(|p| p.feasible && p.value.is_finite())
            .map(|p| p.value);
        vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        })
    }
}

/// The distinct values of one coordinate, merging those closer than a millionth of the
/// span: grid coordinates computed as `min + i * h` are not bit-identical.
pub(crate) fn levels(values: impl Iterator<Item = f64>, span: f64) -> Vec<f64> {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let tol = 1e-6 * span.abs().max(1e-3);
    let mut out: Vec<(f64, usize)> = Vec::new();
    for x in v {
        match out.last_mut() {
            Some((sum, n)) if x - *sum / *n as f64 <= tol => {
                *sum += x;
                *n += 1;
            }
            _ => out.push((x, 1)),
        }
    }
    out.into_iter().map(|(s, n)| s / n as f64).collect()
}

/// Up to `n` slice heights: the grid levels nearest to `n` evenly spread heights
/// inside the bounds (1/2n, 3/2n, ...), so neither the often empty floor nor the
/// ceiling level takes a panel, deduplicated when the grid has few levels.
pub(crate) fn slice_heights(levels: &[f64], lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if levels.len() <= n {
        return levels.to_vec();
    }
    let mut out: Vec<f64> = Vec::new();
    for i in 0..n {
        let target = lo + (hi - lo) * (2 * i + 1) as f64 / (2 * n) as f64;
        let best = levels
            .iter()
            .copied()
            .min_by(|a, b| (a - target).abs().total_cmp(&(b - target).abs()))
            .unwrap_or(target);
        if !out.contains(&best) {
            out.push(best);
        }
    }
    out
}

fn draw(root: &Area, title: &str, scene: &Scene, value_label: &str) -> DrawResult {
    let (w, h) = root.dim_in_pixel();
    let (header, rest) = root.split_vertically(56);
    let (body, footer) = rest.split_vertically(h as i32 - 56 - 46);
    header.draw_text(
        title,
        &text_at(26.0, HPos::Center, VPos::Center),
        (w as i32 / 2, 28),
    )?;
    footer.draw(&PathElement::new(vec![(20, 0), (w as i32 - 20, 0)], FAINT))?;
    footer.draw_text(
        &scene.caption(value_label),
        &text_at(18.0, HPos::Center, VPos::Center),
        (w as i32 / 2, 23),
    )?;
    let (left, right) = body.split_horizontally(880);
    let (view_area, bar_area) = left.split_horizontally(880 - 96);
    draw_3d(&view_area, scene)?;
    let bar = bar_area.margin(40, 60, 4, 10);
    draw_colorbar(&bar, &scene.range, value_label)?;
    draw_slices(&right.margin(0, 10, 10, 20), scene)
}

fn draw_3d(area: &Area, scene: &Scene) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    let (lo, hi) = scene.extent();
    let view = View::fit(
        (-32f64).to_radians(),
        22f64.to_radians(),
        lo,
        hi,
        (95, 70, w as i32 - 40, h as i32 - 75),
    );
    draw_axes(area, &view, lo, hi)?;

    // The frame (box of the exit points) thin and light, the workspace bounds dashed:
    // context that must not compete with the points.
    if scene.exits.len() >= 2 {
        let (mut flo, mut fhi) = (scene.exits[0], scene.exits[0]);
        for e in &scene.exits {
            for k in 0..3 {
                flo[k] = flo[k].min(e[k]);
                fhi[k] = fhi[k].max(e[k]);
            }
        }
        for (a, b) in box_edges(flo, fhi) {
            segment(
                area,
                &view,
                a,
                b,
                ShapeStyle::from(&RGBColor(0xb0, 0xb0, 0xb0)).stroke_width(1),
            )?;
        }
    }
    for (a, b) in box_edges(scene.lo, scene.hi) {
        dashed(
            area,
            &view,
            a,
            b,
            7.0,
            ShapeStyle::from(&INK.mix(0.55)).stroke_width(1),
        )?;
    }

    let spacing_px = scene.step.iter().fold(f64::INFINITY, |m, &s| m.min(s)) * view.scale();
    let r = (0.28 * spacing_px).clamp(2.0, 7.0) as i32;
    for p in scene.pts.iter().filter(|p| !p.feasible) {
        area.draw(&Circle::new(view.px(p.p), 1, FAINT.filled()))?;
    }
    let mut feasible: Vec<&WorkspacePoint> = scene.pts.iter().filter(|p| p.feasible).collect();
    feasible.sort_by(|a, b| view.depth(b.p).total_cmp(&view.depth(a.p)));
    let outline = ShapeStyle::from(&INK.mix(0.45)).stroke_width(1);
    for p in feasible {
        let c = if p.value.is_finite() {
            scene.range.color(p.value)
        } else {
            NO_VALUE
        };
        let at = view.px(p.p);
        area.draw(&Circle::new(at, r, c.filled()))?;
        area.draw(&Circle::new(at, r, outline))?;
    }

    let label = text_at(15.0, HPos::Left, VPos::Bottom);
    for (i, e) in scene.exits.iter().enumerate() {
        let at = view.px(*e);
        area.draw(&TriangleMarker::new(at, 7, INK.filled()))?;
        halo_text(area, &format!("A{}", i + 1), &label, (at.0 + 8, at.1 - 5))?;
    }
    draw_legend(area, (16, 10), r)
}

/// The key to the 3-D view's symbols, in its empty top-left corner.
fn draw_legend(area: &Area, (x, y): (i32, i32), r: i32) -> DrawResult {
    let t = text_at(15.0, HPos::Left, VPos::Center);
    let rows = 4;
    let row = 22;
    area.draw(&Rectangle::new(
        [(x, y), (x + 268, y + 10 + rows * row)],
        WHITE.mix(0.85).filled(),
    ))?;
    area.draw(&Rectangle::new([(x, y), (x + 268, y + 10 + rows * row)], FAINT))?;
    let cx = x + 18;
    let mut cy = y + 5 + row / 2;
    area.draw(&Circle::new((cx, cy), r, crate::colormap::viridis(0.6).filled()))?;
    area.draw_text("feasible (colour = value)", &t, (cx + 16, cy))?;
    cy += row;
    area.draw(&Circle::new((cx, cy), 2, FAINT.filled()))?;
    area.draw_text("infeasible", &t, (cx + 16, cy))?;
    cy += row;
    area.draw(&TriangleMarker::new((cx, cy), 7, INK.filled()))?;
    area.draw_text("cable exit point A_i", &t, (cx + 16, cy))?;
    cy += row;
    area.draw(&PathElement::new(
        vec![(cx - 10, cy), (cx - 3, cy)],
        INK.mix(0.55),
    ))?;
    area.draw(&PathElement::new(
        vec![(cx + 3, cy), (cx + 10, cy)],
        INK.mix(0.55),
    ))?;
    area.draw_text("workspace bounds", &t, (cx + 16, cy))
}

fn draw_slices(area: &Area, scene: &Scene) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    let z_levels = levels(scene.pts.iter().map(|p| p.p[2]), scene.hi[2] - scene.lo[2]);
    let heights = slice_heights(&z_levels, scene.lo[2], scene.hi[2], 4);
    let head = text_at(18.0, HPos::Center, VPos::Center);
    if heights.is_empty() {
        return area.draw_text("no grid points to slice", &head, (w as i32 / 2, h as i32 / 2));
    }
    area.draw_text(
        "x-y slices at grid heights (top view); grey cells: infeasible",
        &head,
        (w as i32 / 2, 14),
    )?;
    let (_, grid) = area.split_vertically(30);
    let cols = if heights.len() == 1 { 1 } else { 2 };
    let rows = heights.len().div_ceil(cols);
    let panels = grid.split_evenly((rows, cols));
    for (panel, &z) in panels.iter().zip(&heights) {
        draw_slice(panel, scene, z)?;
    }
    Ok(())
}

fn draw_slice(panel: &Area, scene: &Scene, z: f64) -> DrawResult {
    let tol = 0.25 * scene.step[2];
    let cells: Vec<&WorkspacePoint> = scene.pts.iter().filter(|p| (p.p[2] - z).abs() <= tol).collect();
    let n_ok = cells.iter().filter(|p| p.feasible).count();
    let (hx, hy) = (0.5 * scene.step[0], 0.5 * scene.step[1]);
    let (mut x0, mut x1) = (scene.lo[0] - hx, scene.hi[0] + hx);
    let (mut y0, mut y1) = (scene.lo[1] - hy, scene.hi[1] + hy);
    // Equal scale on x and y: widen the range that is short for the panel's shape.
    let (pw, ph) = panel.dim_in_pixel();
    let (plot_w, plot_h) = ((pw as f64 - 70.0).max(10.0), (ph as f64 - 86.0).max(10.0));
    let per_px = ((x1 - x0) / plot_w).max((y1 - y0) / plot_h);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    (x0, x1) = (cx - 0.5 * per_px * plot_w, cx + 0.5 * per_px * plot_w);
    (y0, y1) = (cy - 0.5 * per_px * plot_h, cy + 0.5 * per_px * plot_h);

    let caption = format!("z = {:.2} m:  {n_ok} of {} feasible", z, cells.len());
    let mut chart = ChartBuilder::on(panel)
        .caption(caption, text(16.0))
        .margin(6)
        .x_label_area_size(38)
        .y_label_area_size(48)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(6)
        .y_labels(6)
        .x_desc("x (m)")
        .y_desc("y (m)")
        .x_label_formatter(&fmt_axis)
        .y_label_formatter(&fmt_axis)
        .label_style(text(13.0))
        .axis_desc_style(text(14.0))
        .draw()?;
    // Large cells keep a one-pixel white gap so neighbours stay distinguishable, and
    // infeasible ones get a cross; on a fine grid both would only add moire, so cells
    // tile and the light fill alone marks "infeasible".
    let cell_px = scene.step[0].min(scene.step[1]) / per_px;
    let shrink = if cell_px >= 8.0 { per_px } else { 0.0 };
    let (gx, gy) = (hx - shrink, hy - shrink);
    let crosses = cell_px >= 10.0;
    let mark = ShapeStyle::from(&RGBColor(0xa8, 0xa8, 0xa8)).stroke_width(1);
    for p in &cells {
        let [x, y, _] = p.p;
        let rect = [(x - gx, y - gy), (x + gx, y + gy)];
        if p.feasible {
            let c = if p.value.is_finite() {
                scene.range.color(p.value)
            } else {
                NO_VALUE
            };
            chart.draw_series(std::iter::once(Rectangle::new(rect, c.filled())))?;
        } else {
            chart.draw_series(std::iter::once(Rectangle::new(rect, EMPTY_CELL.filled())))?;
            if !crosses {
                continue;
            }
            let s = (0.35 * gx, 0.35 * gy);
            let diag = [
                vec![(x - s.0, y - s.1), (x + s.0, y + s.1)],
                vec![(x - s.0, y + s.1), (x + s.0, y - s.1)],
            ];
            chart.draw_series(diag.into_iter().map(|d| PathElement::new(d, mark)))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
