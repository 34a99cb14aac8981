//! Compile-time layout pins.
//!
//! A payload's layout is a contract with every other binary that maps the same shared
//! memory, so it must never change by accident. [`pin_layout!`] states a message's size,
//! alignment and every field's offset and type; the build fails if the struct drifts
//! from the statement, and the sum of the field sizes equalling the struct size proves
//! there is no implicit padding (whose bytes would be uninitialised and differ per build).

/// `pin_layout!(Type, size = S, align = A, { field: ty = offset, ... })` asserts, at compile
/// time, `size_of`, `align_of`, each `offset_of!`, and that the listed field sizes add up to
/// `S` (no padding, no unlisted field).
macro_rules! pin_layout {
    ($t:ty, size = $size:expr, align = $align:expr, { $($field:ident : $fty:ty = $off:expr),+ $(,)? }) => {
        const _: () = {
            assert!(core::mem::size_of::<$t>() == $size, "size changed: bump the type_name version");
            assert!(core::mem::align_of::<$t>() == $align, "alignment changed");
            $(
                assert!(core::mem::offset_of!($t, $field) == $off, "field offset changed");
                // Ties the stated type to the field's real type.
                let _: fn(&$t) -> &$fty = |m: &$t| &m.$field;
            )+
            assert!(0 $(+ core::mem::size_of::<$fty>())+ == $size, "padding or unlisted field");
        };
    };
}

pub(crate) use pin_layout;
