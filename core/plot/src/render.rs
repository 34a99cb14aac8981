//! Rendering plumbing shared by the three pictures: an in-memory canvas, the atomic
//! write to disk, text styles, tick placement and the colour bar.
//!
//! Pictures are drawn into an RGB buffer first and only then encoded to a file. That
//! keeps the drawing code testable on pixels (the tests inspect the buffer without
//! decoding a PNG) and lets the write go to a temporary sibling that is renamed into
//! place, so a reader never sees half a file.

use crate::colormap::ValueRange;
use crate::font::{ensure_registered, FAMILY};
use crate::PlotError;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// The bitmap backend's error type (plotters does not re-export its name).
type BackendError = <BitMapBackend<'static> as DrawingBackend>::ErrorType;
pub(crate) type DrawResult<T = ()> = Result<T, DrawingAreaErrorKind<BackendError>>;

/// Dark grey for text and axes: softer than black, still well above 7:1 contrast.
pub(crate) const INK: RGBColor = RGBColor(0x30, 0x30, 0x30);
/// Light grey for infeasible cells and faint context.
pub(crate) const FAINT: RGBColor = RGBColor(0xc8, 0xc8, 0xc8);

/// A text style in the embedded family.
pub(crate) fn text(size: f64) -> TextStyle<'static> {
    TextStyle::from((FAMILY, size).into_font()).color(&INK)
}

/// `text` anchored at the given horizontal and vertical position.
pub(crate) fn text_at(size: f64, h: HPos, v: VPos) -> TextStyle<'static> {
    text(size).pos(Pos::new(h, v))
}

/// Text on a translucent white box, for labels that may land on data (an exit point
/// behind the workspace blob, an anchor beside a cable): dark ink alone vanishes on
/// the dark end of the colour map.
pub(crate) fn halo_text(area: &Area, s: &str, style: &TextStyle, at: (i32, i32)) -> DrawResult {
    let (w, h) = area.estimate_text_size(s, style)?;
    let (w, h) = (w as i32, h as i32);
    let x0 = match style.pos.h_pos {
        HPos::Left => at.0,
        HPos::Center => at.0 - w / 2,
        HPos::Right => at.0 - w,
    };
    let y0 = match style.pos.v_pos {
        VPos::Top => at.1,
        VPos::Center => at.1 - h / 2,
        VPos::Bottom => at.1 - h,
    };
    area.draw(&Rectangle::new(
        [(x0 - 2, y0 - 1), (x0 + w + 2, y0 + h + 2)],
        WHITE.mix(0.8).filled(),
    ))?;
    area.draw_text(s, style, at)
}

/// Draws a picture of `size` pixels into an RGB buffer (3 bytes per pixel, row major).
pub(crate) fn render_rgb(
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> DrawResult,
) -> Result<Vec<u8>, String> {
    if !ensure_registered() {
        return Err("the embedded font could not be loaded".into());
    }
    let mut buf = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        draw(&root).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

/// Draws a picture and stores it as a PNG at `path`, creating missing parent folders.
pub(crate) fn write_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> DrawResult,
) -> Result<(), PlotError> {
    let file_name = match path.file_name() {
        Some(n) => n.to_string_lossy().into_owned(),
        None => return Err(input_error(path, "the output path names no file")),
    };
    let buf = render_rgb(size, draw).map_err(|reason| PlotError::Draw {
        path: path.to_path_buf(),
        reason,
    })?;
    let write_err = |reason: String| PlotError::Write {
        path: path.to_path_buf(),
        reason,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(|e| write_err(format!("cannot create {}: {e}", dir.display())))?;
    // The encoder picks the format from the extension, so the temporary name must end
    // in `.png` whatever the final name is. Hidden, and unique per process and call,
    // so parallel renders into one folder never collide.
    static SEQ: AtomicU64 = AtomicU64::new(0);
    let tmp = dir.join(format!(
        ".{file_name}.{}-{}.tmp.png",
        std::process::id(),
        SEQ.fetch_add(1, Ordering::Relaxed)
    ));
    let encoded = encode_png(&tmp, size, &buf);
    let result = encoded.and_then(|()| {
        std::fs::rename(&tmp, path).map_err(|e| format!("cannot move the new file into place: {e}"))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(write_err)
}

/// Encodes an RGB buffer through plotters' bitmap backend (which owns the `image`
/// encoder): one blit, one present.
fn encode_png(tmp: &Path, size: (u32, u32), buf: &[u8]) -> Result<(), String> {
    let mut backend = BitMapBackend::new(tmp, size);
    backend
        .blit_bitmap((0, 0), size, buf)
        .map_err(|e| e.to_string())?;
    backend.present().map_err(|e| e.to_string())
}

pub(crate) fn input_error(path: &Path, reason: impl Into<String>) -> PlotError {
    PlotError::Input {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// Up to about `max_n` round tick values (steps of 1, 2 or 5 × 10^k) inside [lo, hi].
pub(crate) fn nice_ticks(lo: f64, hi: f64, max_n: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo || max_n == 0 {
        return Vec::new();
    }
    let step = nice_step((hi - lo) / max_n.max(1) as f64);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last)
        .map(|k| k as f64 * step)
        .map(|v| if v.abs() < step * 1e-9 { 0.0 } else { v })
        .collect()
}

/// The smallest 1, 2 or 5 × 10^k at or above `raw`.
pub(crate) fn nice_step(raw: f64) -> f64 {
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let m = if f <= 1.0 {
        1.0
    } else if f <= 2.0 {
        2.0
    } else if f <= 5.0 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// Formats a tick value with just the decimals the tick spacing needs.
pub(crate) fn fmt_tick(v: f64, step: f64) -> String {
    let decimals = if step > 0.0 && step.is_finite() {
        (-step.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        2
    };
    let s = format!("{v:.decimals$}");
    // "-0" and "-0.0" read as a sign error.
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// A number for a caption: three significant figures (no scientific notation for the
/// magnitudes a robot produces), trailing zeros dropped.
pub(crate) fn fmt_value(v: f64) -> String {
    if !v.is_finite() {
        return "n/a".into();
    }
    let a = v.abs();
    let decimals = if a >= 100.0 {
        0
    } else if a >= 10.0 {
        1
    } else if a >= 1.0 {
        2
    } else {
        3
    };
    trim_zeros(format!("{v:.decimals$}"))
}

/// An axis number whose tick spacing plotters chose: as many decimals as the value
/// needs (up to 6), so 2.5 and 80 read as such and not as 2.500000 or 80.0.
pub(crate) fn fmt_axis(v: &f64) -> String {
    let r = (v * 1e6).round() / 1e6;
    trim_zeros(format!("{r:.6}"))
}

fn trim_zeros(s: String) -> String {
    let t = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        &s
    };
    if t == "-0" {
        "0".into()
    } else {
        t.to_string()
    }
}

/// A vertical colour bar filling `area`: the gradient on the left, ticks and numbers on
/// its right, and `label` rotated along the far side, the way a reader expects it
/// beside a heat map.
pub(crate) fn draw_colorbar(area: &Area, range: &ValueRange, label: &str) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    let bar_w = 22.min(w / 3).max(8);
    let (top, bottom) = (12, h - 12);
    if bottom - top < 20 {
        return Ok(());
    }
    let lbl = text(17.0)
        .transform(FontTransform::Rotate270)
        .pos(Pos::new(HPos::Center, VPos::Top));
    area.draw_text(label, &lbl, (w - 24, (top + bottom) / 2))?;
    if !range.has_data {
        let t = text_at(15.0, HPos::Left, VPos::Center).transform(FontTransform::Rotate270);
        area.draw(&Rectangle::new([(0, top), (bar_w, bottom)], FAINT.filled()))?;
        return area.draw_text("no values", &t, (bar_w / 2 - 8, (top + bottom) / 2 + 35));
    }
    let span = (bottom - top) as f64;
    for y in top..bottom {
        let t = 1.0 - (y - top) as f64 / span;
        let c = crate::colormap::viridis(t);
        area.draw(&Rectangle::new([(0, y), (bar_w, y + 1)], c.filled()))?;
    }
    area.draw(&Rectangle::new([(0, top), (bar_w, bottom)], INK.stroke_width(1)))?;
    let ticks = nice_ticks(range.lo, range.hi, 6);
    let step = if ticks.len() > 1 {
        ticks[1] - ticks[0]
    } else {
        range.hi - range.lo
    };
    let tick_style = text_at(15.0, HPos::Left, VPos::Center);
    for v in ticks {
        let y = bottom - (range.normalize(v) * span).round() as i32;
        area.draw(&PathElement::new(vec![(bar_w, y), (bar_w + 6, y)], INK))?;
        area.draw_text(&fmt_tick(v, step), &tick_style, (bar_w + 9, y))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_inside() {
        let t = nice_ticks(0.3, 3.7, 8);
        assert_eq!(t, vec![0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5]);
        // At most about `max_n`: a 0.57 raw step rounds up to 1.
        assert_eq!(nice_ticks(0.3, 3.7, 6), vec![1.0, 2.0, 3.0]);
        assert!(nice_ticks(1.0, 1.0, 5).is_empty());
        assert!(nice_ticks(f64::NAN, 1.0, 5).is_empty());
        let n = nice_ticks(-12.0, 87.0, 5);
        assert_eq!(n, vec![0.0, 20.0, 40.0, 60.0, 80.0]);
    }

    #[test]
    fn tick_labels_use_needed_decimals() {
        assert_eq!(fmt_tick(1.5, 0.5), "1.5");
        assert_eq!(fmt_tick(20.0, 20.0), "20");
        assert_eq!(fmt_tick(-0.0, 0.1), "0.0");
        assert_eq!(fmt_tick(0.25, 0.05), "0.25");
        assert_eq!(fmt_value(0.6512), "0.651");
        assert_eq!(fmt_value(0.0), "0");
        assert_eq!(fmt_value(38.04), "38");
        assert_eq!(fmt_axis(&80.0), "80");
        assert_eq!(fmt_axis(&2.5), "2.5");
        assert_eq!(fmt_axis(&-0.0), "0");
        assert_eq!(fmt_axis(&0.30000000000000004), "0.3");
        assert_eq!(fmt_value(f64::NAN), "n/a");
    }

    #[test]
    fn write_rejects_a_path_without_file_name() {
        let err = write_png(Path::new("/"), (10, 10), |_| Ok(())).unwrap_err();
        assert!(matches!(err, PlotError::Input { .. }), "{err}");
    }

    #[test]
    fn write_error_names_the_path() {
        // A regular file where a folder should be: creating the parent must fail.
        let dir = crate::testutil::temp_dir("write_error");
        let blocker = dir.join("blocker");
        std::fs::write(&blocker, b"x").unwrap();
        let target = blocker.join("out.png");
        let err = write_png(&target, (10, 10), |_| Ok(())).unwrap_err();
        assert!(matches!(err, PlotError::Write { .. }), "{err}");
        assert!(err.to_string().contains("out.png"), "{err}");
    }
}
