//! Allocation-free checks shared by the inbound messages' `validate` methods.
//!
//! A rejection names the field (`"plate_linear_velocity[1]"`, `"duration_s"`) so that the
//! operator's screen, the event stream and the log can say exactly what was wrong. Names are
//! `&'static str` built at compile time, so validating never formats or allocates.

use crate::Reason;

/// Why an inbound message was refused: the field and the reason code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct Rejection {
    /// The offending field, with an index for array elements (`"tensions[3]"`).
    pub field: &'static str,
    /// The reason code (also published in the [`crate::Event`] that reports it).
    pub reason: Reason,
}

impl Rejection {
    /// A rejection of `field` for `reason`.
    pub const fn new(field: &'static str, reason: Reason) -> Self {
        Self { field, reason }
    }
}

/// `["name[0]", "name[1]", ...]`, built at compile time.
macro_rules! indexed_names {
    ($name:literal; $($i:literal),+) => {
        [$(concat!($name, "[", $i, "]")),+]
    };
}
pub(crate) use indexed_names;

/// Field names for an `[f64; 3]`, `[f64; 4]` or `[f64; 8]` field.
macro_rules! names3 {
    ($name:literal) => {
        $crate::validate::indexed_names!($name; 0, 1, 2)
    };
}
macro_rules! names4 {
    ($name:literal) => {
        $crate::validate::indexed_names!($name; 0, 1, 2, 3)
    };
}
macro_rules! names8 {
    ($name:literal) => {
        $crate::validate::indexed_names!($name; 0, 1, 2, 3, 4, 5, 6, 7)
    };
}
pub(crate) use {names3, names4, names8};

/// Every element of `values` is finite, or the rejection names the first one that is not.
pub(crate) fn finite<const N: usize>(
    values: &[f64; N],
    names: &[&'static str; N],
    reason: Reason,
) -> Result<(), Rejection> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(Rejection::new(names[i], reason)),
        None => Ok(()),
    }
}

/// A scalar is finite.
pub(crate) fn finite1(value: f64, name: &'static str, reason: Reason) -> Result<(), Rejection> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Rejection::new(name, reason))
    }
}

/// The Euclidean norm of `v` is at most `max` (`v` already known finite).
pub(crate) fn norm_at_most(
    v: &[f64; 3],
    max: f64,
    name: &'static str,
    reason: Reason,
) -> Result<(), Rejection> {
    let n2: f64 = v.iter().map(|x| x * x).sum();
    // Written so that a NaN limit refuses: a broken limit must not let everything through.
    if n2.sqrt() <= max {
        Ok(())
    } else {
        Err(Rejection::new(name, reason))
    }
}

/// `q` is a unit quaternion within `tol` (`q` already known finite).
pub(crate) fn unit_quaternion(
    q: &[f64; 4],
    tol: f64,
    name: &'static str,
    reason: Reason,
) -> Result<(), Rejection> {
    let n2: f64 = q.iter().map(|x| x * x).sum();
    if (n2.sqrt() - 1.0).abs() <= tol {
        Ok(())
    } else {
        Err(Rejection::new(name, reason))
    }
}

/// Each `values[i]` lies in `[min[i], max[i]]`.
pub(crate) fn within<const N: usize>(
    values: &[f64; N],
    min: &[f64; N],
    max: &[f64; N],
    names: &[&'static str; N],
    reason: Reason,
) -> Result<(), Rejection> {
    let inside = |i: usize| min[i] <= values[i] && values[i] <= max[i];
    match (0..N).find(|&i| !inside(i)) {
        Some(i) => Err(Rejection::new(names[i], reason)),
        None => Ok(()),
    }
}

/// Each `|values[i]|` is at most `max`.
pub(crate) fn abs_at_most<const N: usize>(
    values: &[f64; N],
    max: f64,
    names: &[&'static str; N],
    reason: Reason,
) -> Result<(), Rejection> {
    let ok = |v: &f64| v.abs() <= max;
    match values.iter().position(|v| !ok(v)) {
        Some(i) => Err(Rejection::new(names[i], reason)),
        None => Ok(()),
    }
}

/// `mask` has no bits outside `known`.
pub(crate) fn known_bits(mask: u32, known: u32, name: &'static str) -> Result<(), Rejection> {
    if mask & !known != 0 {
        return Err(Rejection::new(name, Reason::UnknownFlags));
    }
    Ok(())
}
