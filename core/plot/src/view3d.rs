//! A small orthographic 3-D view drawn with 2-D primitives.
//!
//! plotters' `Cartesian3d` stretches every axis to the same pixel length, puts its
//! axis panels where its own heuristics choose and has no axis titles; a robot frame
//! must keep its true proportions (4 m × 3.5 m × 4 m is not a cube once a plate hangs
//! in it), points must be painted far to near, and the labels must not land on the
//! data. An explicit projection gives all three in a few lines, and both 3-D pictures
//! (workspace and arrangement) share it.

use crate::render::{fmt_tick, nice_ticks, text_at, Area, DrawResult, INK};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

/// Light grey of the floor grid.
const GRID: RGBColor = RGBColor(0xe2, 0xe2, 0xe2);

/// Camera azimuth and elevation, and the pixel mapping that fits a box into a region.
#[derive(Debug, Clone, Copy)]
pub(crate) struct View {
    right: [f64; 3],
    up: [f64; 3],
    fwd: [f64; 3],
    center: [f64; 3],
    scale: f64,
    origin: (f64, f64),
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl View {
    /// A camera `az` radians around the vertical from the front (looking along +y), `el`
    /// radians above the horizon, scaled so the box `lo..hi` fills the pixel rectangle
    /// `(x0, y0)..(x1, y1)` with equal scale on every axis.
    pub fn fit(az: f64, el: f64, lo: [f64; 3], hi: [f64; 3], rect: (i32, i32, i32, i32)) -> Self {
        let (s, c) = az.sin_cos();
        let (se, ce) = el.sin_cos();
        let right = [c, s, 0.0];
        let horiz = [-s, c, 0.0];
        // Farther points (along `horiz`) rise on screen because the camera looks down.
        let up = [horiz[0] * se, horiz[1] * se, ce];
        let fwd = [horiz[0] * ce, horiz[1] * ce, -se];
        let center = [
            0.5 * (lo[0] + hi[0]),
            0.5 * (lo[1] + hi[1]),
            0.5 * (lo[2] + hi[2]),
        ];
        let mut v = View {
            right,
            up,
            fwd,
            center,
            scale: 1.0,
            origin: (0.0, 0.0),
        };
        let (mut umin, mut umax, mut vmin, mut vmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for corner in box_corners(lo, hi) {
            let (u, w) = v.screen(corner);
            umin = umin.min(u);
            umax = umax.max(u);
            vmin = vmin.min(w);
            vmax = vmax.max(w);
        }
        let (x0, y0, x1, y1) = rect;
        let sx = (x1 - x0) as f64 / (umax - umin).max(1e-9);
        let sy = (y1 - y0) as f64 / (vmax - vmin).max(1e-9);
        v.scale = sx.min(sy);
        let (cx, cy) = (0.5 * (x0 + x1) as f64, 0.5 * (y0 + y1) as f64);
        v.origin = (
            cx - v.scale * 0.5 * (umin + umax),
            cy + v.scale * 0.5 * (vmin + vmax),
        );
        v
    }

    /// Screen coordinates in metres (right, up), before the pixel mapping.
    fn screen(&self, p: [f64; 3]) -> (f64, f64) {
        let d = [
            p[0] - self.center[0],
            p[1] - self.center[1],
            p[2] - self.center[2],
        ];
        (dot(d, self.right), dot(d, self.up))
    }

    /// Pixel position of a point.
    pub fn px(&self, p: [f64; 3]) -> (i32, i32) {
        let (u, w) = self.screen(p);
        (
            (self.origin.0 + self.scale * u).round() as i32,
            (self.origin.1 - self.scale * w).round() as i32,
        )
    }

    /// Distance from the viewer along the line of sight (larger is farther): paint in
    /// decreasing depth so near points cover far ones.
    pub fn depth(&self, p: [f64; 3]) -> f64 {
        let d = [
            p[0] - self.center[0],
            p[1] - self.center[1],
            p[2] - self.center[2],
        ];
        dot(d, self.fwd)
    }

    /// Pixels per metre.
    pub fn scale(&self) -> f64 {
        self.scale
    }
}

pub(crate) fn box_corners(lo: [f64; 3], hi: [f64; 3]) -> [[f64; 3]; 8] {
    let mut out = [[0.0; 3]; 8];
    for (k, c) in out.iter_mut().enumerate() {
        *c = [
            if k & 1 == 0 { lo[0] } else { hi[0] },
            if k & 2 == 0 { lo[1] } else { hi[1] },
            if k & 4 == 0 { lo[2] } else { hi[2] },
        ];
    }
    out
}

/// The 12 edges of a box as corner pairs.
pub(crate) fn box_edges(lo: [f64; 3], hi: [f64; 3]) -> Vec<([f64; 3], [f64; 3])> {
    let c = box_corners(lo, hi);
    let mut out = Vec::with_capacity(12);
    for i in 0..8 {
        for bit in [1, 2, 4] {
            if i & bit == 0 {
                out.push((c[i], c[i | bit]));
            }
        }
    }
    out
}

/// A straight 3-D segment as a pixel path.
pub(crate) fn segment(area: &Area, view: &View, a: [f64; 3], b: [f64; 3], style: ShapeStyle) -> DrawResult {
    area.draw(&PathElement::new(vec![view.px(a), view.px(b)], style))
}

/// A dashed 3-D segment (dashes of about `dash` pixels), for outlines that must not be
/// mistaken for cables or data.
pub(crate) fn dashed(
    area: &Area,
    view: &View,
    a: [f64; 3],
    b: [f64; 3],
    dash: f64,
    style: ShapeStyle,
) -> DrawResult {
    let (pa, pb) = (view.px(a), view.px(b));
    let len = (((pb.0 - pa.0).pow(2) + (pb.1 - pa.1).pow(2)) as f64).sqrt();
    let n = ((len / dash).ceil() as usize).max(1);
    for k in (0..n).step_by(2) {
        let t0 = k as f64 / n as f64;
        let t1 = ((k + 1) as f64 / n as f64).min(1.0);
        let at = |t: f64| {
            (
                (pa.0 as f64 + (pb.0 - pa.0) as f64 * t).round() as i32,
                (pa.1 as f64 + (pb.1 - pa.1) as f64 * t).round() as i32,
            )
        };
        area.draw(&PathElement::new(vec![at(t0), at(t1)], style))?;
    }
    Ok(())
}

/// Draws the floor grid of the box `lo..hi` (at `lo[2]`) with metre ticks on the two
/// floor edges nearest the viewer and a height scale on the leftmost vertical edge,
/// each with its axis title. Labels sit off the edge on the side away from the floor's
/// centre, so they line up along it and never cover the data.
pub(crate) fn draw_axes(area: &Area, view: &View, lo: [f64; 3], hi: [f64; 3]) -> DrawResult {
    let z0 = lo[2];
    let grid = ShapeStyle::from(&GRID).stroke_width(1);
    let edge = ShapeStyle::from(&INK.mix(0.6)).stroke_width(1);
    let xt = nice_ticks(lo[0], hi[0], 8);
    let yt = nice_ticks(lo[1], hi[1], 8);
    let zt = nice_ticks(lo[2], hi[2], 8);
    for &x in &xt {
        segment(area, view, [x, lo[1], z0], [x, hi[1], z0], grid)?;
    }
    for &y in &yt {
        segment(area, view, [lo[0], y, z0], [hi[0], y, z0], grid)?;
    }
    let mid = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), z0];
    let floor_center = view.px(mid);
    let tick = text_at(14.0, HPos::Center, VPos::Center);
    let title = text_at(16.0, HPos::Center, VPos::Center);
    let step = |t: &[f64]| if t.len() > 1 { t[1] - t[0] } else { 1.0 };

    // x ticks along the nearer of the floor edges y = lo / y = hi, y ticks likewise.
    let nearer = |a: f64, b: f64, at: &dyn Fn(f64) -> [f64; 3]| {
        if view.depth(at(a)) < view.depth(at(b)) {
            a
        } else {
            b
        }
    };
    let y_edge = nearer(lo[1], hi[1], &|y| [mid[0], y, z0]);
    let x_edge = nearer(lo[0], hi[0], &|x| [x, mid[1], z0]);
    // The two edges meet at one corner; only the x axis labels it.
    type Axis<'t> = (&'t str, [f64; 3], [f64; 3], &'t Vec<f64>, usize, f64);
    let axes: [Axis; 2] = [
        (
            "x (m)",
            [lo[0], y_edge, z0],
            [hi[0], y_edge, z0],
            &xt,
            0,
            f64::NAN,
        ),
        ("y (m)", [x_edge, lo[1], z0], [x_edge, hi[1], z0], &yt, 1, y_edge),
    ];
    for (name, a, b, ticks, axis, skip) in axes {
        segment(area, view, a, b, edge)?;
        let off = away_from(view.px(a), view.px(b), floor_center);
        let at = |v: f64| {
            let mut p = a;
            p[axis] = v;
            view.px(p)
        };
        for &v in ticks
            .iter()
            .filter(|&&v| (v - skip).abs() > 1e-9 || skip.is_nan())
        {
            let p = at(v);
            let q = (p.0 + (off.0 * 6.0) as i32, p.1 + (off.1 * 6.0) as i32);
            area.draw(&PathElement::new(vec![p, q], edge))?;
            let l = (p.0 + (off.0 * 20.0) as i32, p.1 + (off.1 * 20.0) as i32);
            area.draw_text(&fmt_tick(v, step(ticks)), &tick, l)?;
        }
        let m = at(0.5 * (a[axis] + b[axis]));
        area.draw_text(
            name,
            &title,
            (m.0 + (off.0 * 46.0) as i32, m.1 + (off.1 * 46.0) as i32),
        )?;
    }

    // Height scale on the vertical edge that projects furthest left.
    let corner = box_corners(lo, hi)[..4]
        .iter()
        .copied()
        .min_by_key(|c| view.px(*c).0)
        .unwrap_or(lo);
    segment(area, view, corner, [corner[0], corner[1], hi[2]], edge)?;
    let ztick = text_at(14.0, HPos::Right, VPos::Center);
    let mut widest = 0;
    for &z in &zt {
        let p = view.px([corner[0], corner[1], z]);
        area.draw(&PathElement::new(vec![p, (p.0 - 6, p.1)], edge))?;
        let s = fmt_tick(z, step(&zt));
        widest = widest.max(s.len() as i32);
        area.draw_text(&s, &ztick, (p.0 - 9, p.1))?;
    }
    let m = view.px([corner[0], corner[1], 0.5 * (lo[2] + hi[2])]);
    let ztitle = text_at(16.0, HPos::Center, VPos::Center).transform(FontTransform::Rotate270);
    area.draw_text("z (m)", &ztitle, (m.0 - 22 - 9 * widest, m.1))?;
    Ok(())
}

/// Unit screen vector perpendicular to the segment `a`-`b`, pointing away from `c`.
fn away_from(a: (i32, i32), b: (i32, i32), c: (i32, i32)) -> (f64, f64) {
    let (ex, ey) = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
    let n = (ex * ex + ey * ey).sqrt().max(1e-9);
    let (mut px, mut py) = (-ey / n, ex / n);
    let (mx, my) = (0.5 * (a.0 + b.0) as f64, 0.5 * (a.1 + b.1) as f64);
    if px * (mx - c.0 as f64) + py * (my - c.1 as f64) < 0.0 {
        px = -px;
        py = -py;
    }
    (px, py)
}
