//! The embedded font.
//!
//! plotters' `ab_glyph` backend knows no fonts until one is registered, and a CI runner
//! or a robot's controller may have no system fonts at all. Embedding DejaVu Sans
//! (Bitstream Vera licence, `assets/DejaVu-LICENSE`) makes every picture render the
//! same everywhere, for about 0.75 MB of binary.

use plotters::style::{register_font, FontStyle};
use std::sync::OnceLock;

/// The family name every text style in this crate uses; plotters' own defaults
/// (axis labels, legends) also ask for `"sans-serif"`, so one registration covers both.
pub(crate) const FAMILY: &str = "sans-serif";

static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Registers the embedded font once per process. Returns whether it is usable; it can
/// only fail if the embedded file were corrupt, which a test rules out.
pub(crate) fn ensure_registered() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| {
        // Bold and oblique fall back to the normal face inside plotters, so one face
        // is enough: titles are set apart by size, not weight.
        register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS).is_ok()
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn embedded_font_registers() {
        assert!(super::ensure_registered());
        assert!(super::ensure_registered(), "a second call is a no-op");
    }
}
