//! Stacked time-series panels sharing one x axis (desired vs measured sphere rates,
//! plate tilt, tensions...).
//!
//! Panels share the x range so a glance down a column compares the same instant; only
//! the bottom panel carries x numbers and the x label, which leaves the height to the
//! data. Non-finite samples split a line instead of dropping to the axis, because a
//! solver that failed at one tick must look like a gap, not a spike.

use crate::render::{fmt_axis, input_error, text, text_at, write_png, Area, DrawResult, FAINT};
use crate::{PlotError, Series};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use std::path::Path;

/// Okabe-Ito order: the first two (desired, measured) are blue and vermillion, which
/// stay distinct in greyscale and for red-green colour vision deficiency.
const COLORS: [RGBColor; 7] = [
    RGBColor(0x00, 0x72, 0xb2),
    RGBColor(0xd5, 0x5e, 0x00),
    RGBColor(0x00, 0x9e, 0x73),
    RGBColor(0xcc, 0x79, 0xa7),
    RGBColor(0xe6, 0x9f, 0x00),
    RGBColor(0x56, 0xb4, 0xe9),
    RGBColor(0x20, 0x20, 0x20),
];

const HEADER: i32 = 56;
const PANEL: i32 = 240;
const X_AXIS: i32 = 56;
/// The legend lives right of the plot, where it can never cover a line.
const LEGEND_W: i32 = 220;

/// Picture size for `n` panels: a fixed panel height, so many panels make a taller
/// picture rather than squashed ones.
pub(crate) fn size(n: usize) -> (u32, u32) {
    let h = HEADER + PANEL * n.max(1) as i32 + X_AXIS;
    (1600, h.clamp(400, 6000) as u32)
}

/// Draws `panels` (each a y-axis label and its lines) stacked over a shared x axis
/// named `x_label`, as `path`.
///
/// A series whose `x` and `y` lengths differ is an input error naming it; an empty
/// panel list or a panel without finite samples still gives a picture that says so.
pub fn time_series_png(
    path: &Path,
    title: &str,
    x_label: &str,
    panels: &[(&str, Vec<Series>)],
) -> Result<(), PlotError> {
    for (ylabel, series) in panels {
        for s in series {
            if s.x.len() != s.y.len() {
                return Err(input_error(
                    path,
                    format!(
                        "series '{}' in panel '{ylabel}' has {} x values but {} y values",
                        s.label,
                        s.x.len(),
                        s.y.len()
                    ),
                ));
            }
        }
    }
    write_png(path, size(panels.len()), |root| {
        draw(root, title, x_label, panels)
    })
}

/// The finite span of some values, padded by `pad` of its width; a constant gets a
/// band around it so the axis is not zero-wide.
fn span(values: impl Iterator<Item = f64>, pad: f64) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo > hi {
        return None;
    }
    if hi - lo <= 1e-12 * lo.abs().max(hi.abs()).max(1.0) {
        let d = (0.05 * lo.abs()).max(0.5);
        return Some((lo - d, hi + d));
    }
    let d = pad * (hi - lo);
    Some((lo - d, hi + d))
}

/// Maximal runs of samples where both coordinates are finite.
pub(crate) fn finite_runs(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for (&a, &b) in x.iter().zip(y) {
        if a.is_finite() && b.is_finite() {
            cur.push((a, b));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

fn draw(root: &Area, title: &str, x_label: &str, panels: &[(&str, Vec<Series>)]) -> DrawResult {
    let (w, h) = root.dim_in_pixel();
    let (header, body) = root.split_vertically(HEADER);
    header.draw_text(
        title,
        &text_at(26.0, HPos::Center, VPos::Center),
        (w as i32 / 2, HEADER / 2),
    )?;
    if panels.is_empty() {
        return body.draw_text(
            "no data",
            &text_at(20.0, HPos::Center, VPos::Center),
            (w as i32 / 2, (h as i32 - HEADER) / 2),
        );
    }
    let all_x = panels
        .iter()
        .flat_map(|(_, s)| s.iter().flat_map(|s| s.x.iter().copied()));
    let (x0, x1) = span(all_x, 0.0).unwrap_or((0.0, 1.0));
    let n = panels.len() as i32;
    let panel_h = (h as i32 - HEADER - X_AXIS) / n;
    let mut rest = body;
    for (k, (ylabel, series)) in panels.iter().enumerate() {
        let last = k + 1 == panels.len();
        let (panel, below) = if last {
            (rest.clone(), rest.clone())
        } else {
            rest.split_vertically(panel_h)
        };
        draw_panel(&panel, ylabel, series, (x0, x1), last.then_some(x_label))?;
        rest = below;
    }
    Ok(())
}

fn draw_panel(
    area: &Area,
    ylabel: &str,
    series: &[Series],
    (x0, x1): (f64, f64),
    x_label: Option<&str>,
) -> DrawResult {
    let all_y = series.iter().flat_map(|s| {
        s.x.iter()
            .zip(s.y)
            .filter(|(x, _)| x.is_finite())
            .map(|(_, &y)| y)
    });
    let yr = span(all_y, 0.06);
    let (y0, y1) = yr.unwrap_or((0.0, 1.0));
    let mut chart = ChartBuilder::on(area)
        .margin_left(12)
        .margin_right(LEGEND_W)
        .margin_top(10)
        .margin_bottom(if x_label.is_some() { 6 } else { 4 })
        .x_label_area_size(if x_label.is_some() { X_AXIS } else { 0 })
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let mut mesh = chart.configure_mesh();
    mesh.light_line_style(TRANSPARENT)
        .bold_line_style(RGBColor(0xe6, 0xe6, 0xe6))
        .x_labels(12)
        .y_labels(6)
        .x_label_formatter(&fmt_axis)
        .y_label_formatter(&fmt_axis)
        .y_desc(ylabel)
        .label_style(text(14.0))
        .axis_desc_style(text(16.0));
    if let Some(xl) = x_label {
        mesh.x_desc(xl);
    }
    mesh.draw()?;

    if yr.is_none() {
        let (w, h) = area.dim_in_pixel();
        area.draw_text(
            "no data",
            &text_at(18.0, HPos::Center, VPos::Center).color(&FAINT.mix(1.0)),
            (w as i32 / 2, h as i32 / 2),
        )?;
    }
    for (i, s) in series.iter().enumerate() {
        let style = COLORS[i % COLORS.len()].stroke_width(2);
        for run in finite_runs(s.x, s.y) {
            chart.draw_series(LineSeries::new(run, style))?;
        }
    }
    // Legend: one row per labelled series, top-aligned with the plot, including
    // series that had no finite sample (the legend lists what was asked for).
    let (w, _) = area.dim_in_pixel();
    let x = w as i32 - LEGEND_W + 22;
    let t = text_at(15.0, HPos::Left, VPos::Center);
    let mut y = 22;
    for (i, s) in series.iter().enumerate().filter(|(_, s)| !s.label.is_empty()) {
        let c = COLORS[i % COLORS.len()];
        area.draw(&PathElement::new(vec![(x, y), (x + 26, y)], c.stroke_width(3)))?;
        let label = fit_text(area, s.label, &t, LEGEND_W - 60)?;
        area.draw_text(&label, &t, (x + 34, y))?;
        y += 24;
    }
    Ok(())
}

/// `s`, shortened with an ellipsis until it fits in `max_w` pixels, so a long label
/// never runs off the picture.
fn fit_text(area: &Area, s: &str, style: &TextStyle, max_w: i32) -> DrawResult<String> {
    let mut chars: Vec<char> = s.chars().collect();
    let mut out = s.to_string();
    while !chars.is_empty() && area.estimate_text_size(&out, style)?.0 as i32 > max_w {
        chars.pop();
        out = chars.iter().collect::<String>() + "\u{2026}";
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{png_size, temp_dir};

    #[test]
    fn runs_split_at_non_finite_samples() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0, f64::NAN, 6.0];
        let y = [1.0, f64::NAN, 2.0, 3.0, f64::INFINITY, 5.0, 6.0];
        let r = finite_runs(&x, &y);
        assert_eq!(
            r,
            vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)], vec![(6.0, 6.0)]]
        );
        assert!(finite_runs(&[], &[]).is_empty());
    }

    #[test]
    fn spans_pad_and_widen_constants() {
        assert_eq!(span([0.0, 10.0].into_iter(), 0.1), Some((-1.0, 11.0)));
        let (a, b) = span([3.0, 3.0, f64::NAN].into_iter(), 0.1).unwrap();
        assert!(a < 3.0 && b > 3.0);
        assert_eq!(span([f64::NAN].into_iter(), 0.1), None);
    }

    #[test]
    fn writes_stacked_panels_of_the_expected_size() {
        let dir = temp_dir("timeseries");
        let t: Vec<f64> = (0..500).map(|k| k as f64 * 0.01).collect();
        let a: Vec<f64> = t.iter().map(|t| t.sin()).collect();
        let mut b: Vec<f64> = t.iter().map(|t| 0.9 * t.sin()).collect();
        b[100] = f64::NAN;
        let flat = vec![2.0; t.len()];
        let panels = vec![
            (
                "rate (rad/s)",
                vec![
                    Series {
                        label: "desired",
                        x: &t,
                        y: &a,
                    },
                    Series {
                        label: "measured",
                        x: &t,
                        y: &b,
                    },
                ],
            ),
            (
                "flat",
                vec![Series {
                    label: "",
                    x: &t,
                    y: &flat,
                }],
            ),
            ("empty", vec![]),
        ];
        let p = dir.join("ts.png");
        time_series_png(&p, "test", "t (s)", &panels).unwrap();
        assert_eq!(png_size(&p), size(3));
        // Without data lines the file differs.
        let bare = vec![("rate (rad/s)", vec![]), ("flat", vec![]), ("empty", vec![])];
        let q = dir.join("bare.png");
        time_series_png(&q, "test", "t (s)", &bare).unwrap();
        assert_eq!(png_size(&q), size(3));
        assert_ne!(std::fs::read(&p).unwrap(), std::fs::read(&q).unwrap());
        // No panels at all.
        let e = dir.join("none.png");
        time_series_png(&e, "nothing", "t (s)", &[]).unwrap();
        assert_eq!(png_size(&e), size(0));
    }

    #[test]
    fn mismatched_lengths_are_an_input_error() {
        let dir = temp_dir("timeseries_bad");
        let path = dir.join("bad.png");
        let (x, y) = ([0.0, 1.0], [0.0]);
        let panels = vec![(
            "y",
            vec![Series {
                label: "short",
                x: &x,
                y: &y,
            }],
        )];
        let err = time_series_png(&path, "t", "x", &panels).unwrap_err();
        assert!(matches!(err, PlotError::Input { .. }));
        let msg = err.to_string();
        assert!(msg.contains("bad.png") && msg.contains("short"), "{msg}");
        assert!(!path.exists());
    }
}
