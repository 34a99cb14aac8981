//! The perceptual colour map and the value range it spans.
//!
//! Viridis, because it is perceptually uniform (equal value steps look like equal
//! colour steps), ordered in lightness (it still reads in greyscale print) and safe for
//! the common colour-vision deficiencies; a rainbow map would invent boundaries in a
//! smooth tension-margin field. plotters' own `colormaps` feature is not enabled in the
//! workspace, and eleven stops interpolated linearly are indistinguishable from the
//! full 256-entry table at the sizes drawn here.

use plotters::style::RGBColor;

/// matplotlib's viridis sampled at 0, 0.1, ..., 1.
const VIRIDIS: [(u8, u8, u8); 11] = [
    (0x44, 0x01, 0x54),
    (0x48, 0x24, 0x75),
    (0x41, 0x44, 0x87),
    (0x35, 0x5f, 0x8d),
    (0x2a, 0x78, 0x8e),
    (0x21, 0x91, 0x8c),
    (0x22, 0xa8, 0x84),
    (0x44, 0xbf, 0x70),
    (0x7a, 0xd1, 0x51),
    (0xbd, 0xdf, 0x26),
    (0xfd, 0xe7, 0x25),
];

/// Viridis at `t` in [0, 1] (clamped; NaN maps to the low end rather than panicking).
pub(crate) fn viridis(t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let lerp = |p: u8, q: u8| (p as f64 + (q as f64 - p as f64) * f).round() as u8;
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

/// The span of the colour map in data units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ValueRange {
    pub lo: f64,
    pub hi: f64,
    /// False when no finite value was seen: the colour bar then says so instead of
    /// showing a made-up scale.
    pub has_data: bool,
}

impl ValueRange {
    /// The range of the finite values. A constant field is widened so the map never
    /// divides by zero and the single colour lands mid-scale (honest: "all the same").
    pub fn from_values(values: impl IntoIterator<Item = f64>) -> Self {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.into_iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if lo > hi {
            return Self {
                lo: 0.0,
                hi: 1.0,
                has_data: false,
            };
        }
        let scale = lo.abs().max(hi.abs()).max(1.0);
        if hi - lo <= 1e-9 * scale {
            let pad = 0.05 * lo.abs().max(1.0);
            return Self {
                lo: lo - pad,
                hi: hi + pad,
                has_data: true,
            };
        }
        Self {
            lo,
            hi,
            has_data: true,
        }
    }

    /// Position of `v` on the map, in [0, 1].
    pub fn normalize(&self, v: f64) -> f64 {
        ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
    }

    pub fn color(&self, v: f64) -> RGBColor {
        viridis(self.normalize(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_clamping() {
        assert_eq!(viridis(0.0), RGBColor(0x44, 0x01, 0x54));
        assert_eq!(viridis(1.0), RGBColor(0xfd, 0xe7, 0x25));
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_eq!(viridis(0.5), RGBColor(0x21, 0x91, 0x8c));
    }

    #[test]
    fn viridis_lightness_increases() {
        // Perceptual order: luma rises monotonically along the map.
        let luma = |c: RGBColor| 0.299 * c.0 as f64 + 0.587 * c.1 as f64 + 0.114 * c.2 as f64;
        let mut prev = -1.0;
        for k in 0..=100 {
            let l = luma(viridis(k as f64 / 100.0));
            assert!(l >= prev - 1e-9, "luma fell at {k}");
            prev = l;
        }
    }

    #[test]
    fn range_skips_nan_and_widens_constants() {
        let r = ValueRange::from_values([f64::NAN, 2.0, f64::INFINITY, 5.0]);
        assert_eq!((r.lo, r.hi, r.has_data), (2.0, 5.0, true));
        let c = ValueRange::from_values([3.0, 3.0]);
        assert!(c.hi > c.lo && c.lo < 3.0 && c.hi > 3.0);
        assert!((c.normalize(3.0) - 0.5).abs() < 1e-12);
        let z = ValueRange::from_values([0.0]);
        assert!(z.hi > z.lo);
        let e = ValueRange::from_values(std::iter::empty());
        assert!(!e.has_data && e.hi > e.lo);
    }
}
