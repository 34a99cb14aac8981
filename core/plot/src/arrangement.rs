//! The cable-arrangement picture: which cable runs from which exit point to which
//! anchor point.
//!
//! An arrangement is a permutation problem (the paper counts 120,960 candidates), and
//! its result is only checkable by eye when both ends are visible at once: the plate's
//! candidate points with the loop pairs (where the drums sit) on the left, the frame
//! with every cable drawn on the right, and a table spelling each cable out below the
//! plate, because eight crossing lines are hard to follow by colour alone.

use crate::render::{
    fmt_axis, fmt_value, halo_text, input_error, text, text_at, write_png, Area, DrawResult, FAINT, INK,
};
use crate::view3d::{box_edges, draw_axes, segment, View};
use crate::PlotError;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use std::path::Path;

pub(crate) const SIZE: (u32, u32) = (1600, 900);

/// Loop colours: Okabe-Ito blue, vermillion, bluish green (distinct for the common
/// colour-vision deficiencies, and none of them close to the black of single cables).
const LOOP_COLORS: [RGBColor; 6] = [
    RGBColor(0x00, 0x72, 0xb2),
    RGBColor(0xd5, 0x5e, 0x00),
    RGBColor(0x00, 0x9e, 0x73),
    RGBColor(0xcc, 0x79, 0xa7),
    RGBColor(0xe6, 0x9f, 0x00),
    RGBColor(0x56, 0xb4, 0xe9),
];
const SINGLE: RGBColor = RGBColor(0x10, 0x10, 0x10);

/// Draws a cable arrangement as `path`.
///
/// `anchor_candidates` are the plate points R1..Rn in F1, `loop_points[k]` the pair of
/// them (0-based) reserved for loop k's drum; `exit_points` are A1..Am in F0. Cable i
/// runs from exit `cable_exit[i]` to anchor `cable_anchor[i]` (0-based), and
/// `loops[k]` names the two cables of loop k. The frame view shows the plate at
/// `plate_center` with orientation R = I, so an anchor sits at `plate_center + b`.
///
/// Index errors (a cable naming a point that does not exist) are input errors, not
/// panics, because arrangements come from files and search results.
#[allow(clippy::too_many_arguments)]
pub fn arrangement_png(
    path: &Path,
    title: &str,
    anchor_candidates: &[[f64; 3]],
    loop_points: &[[usize; 2]],
    exit_points: &[[f64; 3]],
    cable_exit: &[usize],
    cable_anchor: &[usize],
    loops: &[[usize; 2]],
    plate_center: [f64; 3],
) -> Result<(), PlotError> {
    let a = Arrangement::new(
        anchor_candidates,
        loop_points,
        exit_points,
        cable_exit,
        cable_anchor,
        loops,
        plate_center,
    )
    .map_err(|reason| input_error(path, reason))?;
    write_png(path, SIZE, |root| draw(root, title, &a))
}

/// Validated input plus the cable → loop map everything is coloured by.
pub(crate) struct Arrangement<'a> {
    anchors: &'a [[f64; 3]],
    loop_points: &'a [[usize; 2]],
    exits: &'a [[f64; 3]],
    cable_exit: &'a [usize],
    cable_anchor: &'a [usize],
    loops: &'a [[usize; 2]],
    center: [f64; 3],
    /// `loop_of[i]`: the loop cable i belongs to, if any.
    loop_of: Vec<Option<usize>>,
}

impl<'a> Arrangement<'a> {
    pub(crate) fn new(
        anchors: &'a [[f64; 3]],
        loop_points: &'a [[usize; 2]],
        exits: &'a [[f64; 3]],
        cable_exit: &'a [usize],
        cable_anchor: &'a [usize],
        loops: &'a [[usize; 2]],
        center: [f64; 3],
    ) -> Result<Self, String> {
        let finite = |p: &[f64; 3]| p.iter().all(|c| c.is_finite());
        if !anchors.iter().chain(exits).all(finite) || !finite(&center) {
            return Err("anchor points, exit points and the plate centre must be finite".into());
        }
        if cable_exit.len() != cable_anchor.len() {
            return Err(format!(
                "{} cable exits but {} cable anchors",
                cable_exit.len(),
                cable_anchor.len()
            ));
        }
        for (i, (&e, &an)) in cable_exit.iter().zip(cable_anchor).enumerate() {
            if e >= exits.len() {
                return Err(format!(
                    "cable {} uses exit point {} of {}",
                    i + 1,
                    e + 1,
                    exits.len()
                ));
            }
            if an >= anchors.len() {
                return Err(format!(
                    "cable {} uses anchor R{} of {}",
                    i + 1,
                    an + 1,
                    anchors.len()
                ));
            }
        }
        if let Some(&[p, q]) = loop_points
            .iter()
            .find(|lp| lp.iter().any(|&r| r >= anchors.len()))
        {
            return Err(format!(
                "loop point pair R{}/R{} names a missing anchor",
                p + 1,
                q + 1
            ));
        }
        let mut loop_of = vec![None; cable_exit.len()];
        for (k, pair) in loops.iter().enumerate() {
            for &c in pair {
                match loop_of.get_mut(c) {
                    Some(slot) => *slot = Some(k),
                    None => {
                        return Err(format!(
                            "loop {} names cable {} of {}",
                            k + 1,
                            c + 1,
                            cable_exit.len()
                        ))
                    }
                }
            }
        }
        Ok(Arrangement {
            anchors,
            loop_points,
            exits,
            cable_exit,
            cable_anchor,
            loops,
            center,
            loop_of,
        })
    }

    fn cable_color(&self, i: usize) -> RGBColor {
        match self.loop_of[i] {
            Some(k) => LOOP_COLORS[k % LOOP_COLORS.len()],
            None => SINGLE,
        }
    }

    /// World position of cable i's anchor (plate at `center`, R = I).
    fn anchor_world(&self, i: usize) -> [f64; 3] {
        let b = self.anchors[self.cable_anchor[i]];
        [
            self.center[0] + b[0],
            self.center[1] + b[1],
            self.center[2] + b[2],
        ]
    }
}

fn draw(root: &Area, title: &str, a: &Arrangement) -> DrawResult {
    let (w, h) = root.dim_in_pixel();
    let (header, body) = root.split_vertically(56);
    header.draw_text(
        title,
        &text_at(26.0, HPos::Center, VPos::Center),
        (w as i32 / 2, 28),
    )?;
    let (left, right) = body.split_horizontally(660);
    let (plate, table) = left.split_vertically(h as i32 - 56 - 210);
    draw_plate(&plate, a)?;
    draw_table(&table, a)?;
    draw_frame(&right, a)
}

/// Top view of the plate in F1: every candidate, the loop pairs, the anchors in use.
fn draw_plate(area: &Area, a: &Arrangement) -> DrawResult {
    let (pw, ph) = area.dim_in_pixel();
    area.draw_text(
        "Plate, top view (F1): candidate anchor points",
        &text_at(18.0, HPos::Center, VPos::Top),
        (pw as i32 / 2, 4),
    )?;
    let reach = a
        .anchors
        .iter()
        .map(|p| p[0].hypot(p[1]))
        .fold(0.0, f64::max)
        .max(1e-3);
    let plate_r = 1.12 * reach;
    let half = 1.45 * reach;
    let (margin, xl, yl, top) = (10, 40, 58, 34);
    let plot_w = pw as f64 - 2.0 * margin as f64 - yl as f64;
    let plot_h = ph as f64 - 2.0 * margin as f64 - xl as f64 - top as f64;
    let per_px = (2.0 * half / plot_w).max(2.0 * half / plot_h);
    let (hx, hy) = (0.5 * per_px * plot_w, 0.5 * per_px * plot_h);
    let (_, inner) = area.split_vertically(top);
    let mut chart = ChartBuilder::on(&inner)
        .margin(margin)
        .x_label_area_size(xl)
        .y_label_area_size(yl)
        .build_cartesian_2d(-hx..hx, -hy..hy)?;
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .bold_line_style(RGBColor(0xee, 0xee, 0xee))
        .x_labels(7)
        .y_labels(7)
        .x_label_formatter(&fmt_axis)
        .y_label_formatter(&fmt_axis)
        .x_desc("x1 (m)")
        .y_desc("y1 (m)")
        .label_style(text(13.0))
        .axis_desc_style(text(15.0))
        .draw()?;

    // Pixel positions relative to `area`, for markers and labels of fixed pixel size.
    let base = area.get_base_pixel();
    let px = |x: f64, y: f64| {
        let p = chart.plotting_area().map_coordinate(&(x, y));
        (p.0 - base.0, p.1 - base.1)
    };
    let o = px(0.0, 0.0);
    let r_px = (px(plate_r, 0.0).0 - o.0).max(1);
    area.draw(&Circle::new(o, r_px, RGBColor(0xf4, 0xf4, 0xf4).filled()))?;
    area.draw(&Circle::new(o, r_px, FAINT.stroke_width(1)))?;
    area.draw(&Cross::new(o, 5, INK.stroke_width(1)))?;
    area.draw_text("O1", &text_at(13.0, HPos::Left, VPos::Top), (o.0 + 5, o.1 + 4))?;

    for (k, &[p, q]) in a.loop_points.iter().enumerate() {
        let c = LOOP_COLORS[k % LOOP_COLORS.len()];
        let (pp, qq) = (a.anchors[p], a.anchors[q]);
        let (p1, q1) = (px(pp[0], pp[1]), px(qq[0], qq[1]));
        area.draw(&PathElement::new(vec![p1, q1], c.mix(0.35).stroke_width(22)))?;
        // "loop k" inside the pair, towards the plate centre.
        let (mx, my) = (0.5 * (pp[0] + qq[0]), 0.5 * (pp[1] + qq[1]));
        let r = mx.hypot(my).max(1e-9);
        let at = px(mx - 0.32 * reach * mx / r, my - 0.32 * reach * my / r);
        let style = text_at(15.0, HPos::Center, VPos::Center).color(&c);
        area.draw_text(&format!("loop {}", k + 1), &style, at)?;
    }

    let label = text_at(14.0, HPos::Center, VPos::Center);
    for (r, p) in a.anchors.iter().enumerate() {
        let at = px(p[0], p[1]);
        area.draw(&Circle::new(
            at,
            5,
            ShapeStyle::from(&INK.mix(0.6)).stroke_width(1),
        ))?;
        // Label radially outward, clear of the cable-number marker.
        let n = p[0].hypot(p[1]);
        let (ux, uy) = if n > 1e-9 {
            (p[0] / n, -p[1] / n)
        } else {
            (0.0, -1.0)
        };
        let l = (at.0 + (ux * 26.0) as i32, at.1 + (uy * 22.0) as i32);
        // Arrows mark points off the plate plane (the upper and lower faces).
        let face = if p[2] > 1e-9 {
            "\u{2191}"
        } else if p[2] < -1e-9 {
            "\u{2193}"
        } else {
            ""
        };
        halo_text(area, &format!("R{}{face}", r + 1), &label, l)?;
    }
    let num = text_at(13.0, HPos::Center, VPos::Center).color(&WHITE);
    for i in 0..a.cable_anchor.len() {
        let p = a.anchors[a.cable_anchor[i]];
        let at = px(p[0], p[1]);
        area.draw(&Circle::new(at, 10, a.cable_color(i).filled()))?;
        area.draw_text(&format!("{}", i + 1), &num, (at.0, at.1 + 1))?;
    }
    let note = text_at(13.0, HPos::Left, VPos::Bottom);
    let x = yl + margin + 6;
    let y = ph as i32 - xl - margin - 6;
    area.draw_text(
        "filled: anchor in use, with its cable number; shaded pair: a loop's drum points",
        &note,
        (x, y),
    )?;
    if a.anchors.iter().any(|p| p[2].abs() > 1e-9) {
        area.draw_text(
            "\u{2191} / \u{2193}: point above / below the plate plane (z1 > 0 / z1 < 0)",
            &note,
            (x, y - 18),
        )?;
    }
    Ok(())
}

/// One line per cable: its number, exit, anchor and loop, colour-keyed.
fn draw_table(area: &Area, a: &Arrangement) -> DrawResult {
    let (w, _) = area.dim_in_pixel();
    area.draw(&PathElement::new(vec![(20, 2), (w as i32 - 20, 2)], FAINT))?;
    area.draw_text("Cables", &text_at(17.0, HPos::Left, VPos::Top), (30, 12))?;
    let n = a.cable_exit.len();
    let rows = n.div_ceil(2).max(1);
    let t = text_at(15.0, HPos::Left, VPos::Center);
    for i in 0..n {
        let (col, row) = (i / rows, i % rows);
        let (x, y) = (40 + col as i32 * 300, 50 + row as i32 * 26);
        area.draw(&Circle::new((x + 8, y), 9, a.cable_color(i).filled()))?;
        let num = text_at(12.0, HPos::Center, VPos::Center).color(&WHITE);
        area.draw_text(&format!("{}", i + 1), &num, (x + 8, y + 1))?;
        let role = match a.loop_of[i] {
            Some(k) => {
                let [p, q] = a.loops[k];
                format!(
                    "loop {} (with cable {})",
                    k + 1,
                    if p == i { q + 1 } else { p + 1 }
                )
            }
            None => "single cable".into(),
        };
        let s = format!(
            "A{} \u{2192} R{}   {role}",
            a.cable_exit[i] + 1,
            a.cable_anchor[i] + 1
        );
        area.draw_text(&s, &t, (x + 26, y))?;
    }
    Ok(())
}

/// The frame in 3-D with the plate at its centre and every cable drawn.
fn draw_frame(area: &Area, a: &Arrangement) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    let c = a.center;
    let heading = format!(
        "Frame (F0): cables from exit points A_i to the plate at ({}, {}, {}) m, R = I",
        fmt_value(c[0]),
        fmt_value(c[1]),
        fmt_value(c[2])
    );
    area.draw_text(
        &heading,
        &text_at(18.0, HPos::Center, VPos::Top),
        (w as i32 / 2, 4),
    )?;
    let n = a.cable_exit.len();
    let world: Vec<[f64; 3]> = (0..n).map(|i| a.anchor_world(i)).collect();
    let (mut lo, mut hi) = (a.center, a.center);
    for p in a.exits.iter().chain(&world) {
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
    let view = View::fit(
        (-32f64).to_radians(),
        20f64.to_radians(),
        lo,
        hi,
        (95, 60, w as i32 - 50, h as i32 - 80),
    );
    draw_axes(area, &view, lo, hi)?;
    if a.exits.len() >= 2 {
        let (mut flo, mut fhi) = (a.exits[0], a.exits[0]);
        for e in a.exits {
            for k in 0..3 {
                flo[k] = flo[k].min(e[k]);
                fhi[k] = fhi[k].max(e[k]);
            }
        }
        for (p, q) in box_edges(flo, fhi) {
            segment(
                area,
                &view,
                p,
                q,
                ShapeStyle::from(&RGBColor(0xb8, 0xb8, 0xb8)).stroke_width(1),
            )?;
        }
    }

    // The plate: the convex hull of all candidates, seen from the camera.
    let hull_pts: Vec<(i32, i32)> = a
        .anchors
        .iter()
        .map(|b| view.px([a.center[0] + b[0], a.center[1] + b[1], a.center[2] + b[2]]))
        .collect();
    let hull = convex_hull(&hull_pts);
    if hull.len() >= 3 {
        area.draw(&Polygon::new(hull.clone(), RGBColor(0xd8, 0xd8, 0xd8).filled()))?;
        let mut closed = hull.clone();
        closed.push(hull[0]);
        area.draw(&PathElement::new(closed, INK.mix(0.7)))?;
    }

    // Cables far to near, so a cable in front is never hidden by one behind it.
    let mut order: Vec<usize> = (0..n).collect();
    let mid = |i: usize| {
        let (p, q) = (world[i], a.exits[a.cable_exit[i]]);
        view.depth([(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0, (p[2] + q[2]) / 2.0])
    };
    order.sort_by(|&i, &j| mid(j).total_cmp(&mid(i)));
    for &i in &order {
        let width = if a.loop_of[i].is_some() { 3 } else { 2 };
        segment(
            area,
            &view,
            world[i],
            a.exits[a.cable_exit[i]],
            a.cable_color(i).stroke_width(width),
        )?;
    }
    // Cable numbers two thirds of the way out, where the lines have spread apart.
    let num = text_at(13.0, HPos::Center, VPos::Center).color(&WHITE);
    for (i, &p) in world.iter().enumerate() {
        let q = a.exits[a.cable_exit[i]];
        let at = view.px(std::array::from_fn(|k| p[k] + 0.62 * (q[k] - p[k])));
        area.draw(&Circle::new(at, 9, a.cable_color(i).filled()))?;
        area.draw_text(&format!("{}", i + 1), &num, (at.0, at.1 + 1))?;
    }
    let label = text_at(16.0, HPos::Left, VPos::Bottom);
    for (e, p) in a.exits.iter().enumerate() {
        let at = view.px(*p);
        area.draw(&TriangleMarker::new(at, 7, INK.filled()))?;
        halo_text(area, &format!("A{}", e + 1), &label, (at.0 + 8, at.1 - 5))?;
    }
    draw_key(area, a, (16, 34))
}

/// Colour key of the frame view: one row per loop, one for the single cables.
fn draw_key(area: &Area, a: &Arrangement, (x, y): (i32, i32)) -> DrawResult {
    let mut rows: Vec<(RGBColor, String)> = a
        .loops
        .iter()
        .enumerate()
        .map(|(k, [p, q])| {
            (
                LOOP_COLORS[k % LOOP_COLORS.len()],
                format!("loop {}: cables {} and {}", k + 1, p + 1, q + 1),
            )
        })
        .collect();
    let singles: Vec<String> = (0..a.loop_of.len())
        .filter(|&i| a.loop_of[i].is_none())
        .map(|i| (i + 1).to_string())
        .collect();
    if !singles.is_empty() {
        let list = match singles.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("cables {} and {last}", rest.join(", ")),
            _ => format!("cable {}", singles.join("")),
        };
        rows.push((SINGLE, format!("single: {list}")));
    }
    let t = text_at(15.0, HPos::Left, VPos::Center);
    let hgt = 10 + 22 * rows.len() as i32;
    area.draw(&Rectangle::new(
        [(x, y), (x + 250, y + hgt)],
        WHITE.mix(0.85).filled(),
    ))?;
    area.draw(&Rectangle::new([(x, y), (x + 250, y + hgt)], FAINT))?;
    for (r, (c, s)) in rows.iter().enumerate() {
        let cy = y + 16 + 22 * r as i32;
        area.draw(&PathElement::new(
            vec![(x + 10, cy), (x + 36, cy)],
            c.stroke_width(3),
        ))?;
        area.draw_text(s, &t, (x + 46, cy))?;
    }
    Ok(())
}

/// Convex hull of pixel points (Andrew's monotone chain), counter-clockwise.
fn convex_hull(pts: &[(i32, i32)]) -> Vec<(i32, i32)> {
    let mut p = pts.to_vec();
    p.sort_unstable();
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (i32, i32), a: (i32, i32), b: (i32, i32)| {
        (a.0 - o.0) as i64 * (b.1 - o.1) as i64 - (a.1 - o.1) as i64 * (b.0 - o.0) as i64
    };
    let mut hull: Vec<(i32, i32)> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(i32, i32)>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0 {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

#[cfg(test)]
mod tests;
