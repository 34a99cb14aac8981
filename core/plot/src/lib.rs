//! # cdpr-plot
//!
//! PNG pictures of cdpr results for people to look at: static workspaces, cable
//! arrangements and simulation time series. The API is plain data in (slices of
//! `[f64; 3]`, indices, labels) and a PNG file out, so callers never touch plotters and
//! this crate never depends on how the numbers were computed.
//!
//! Three functions, one error type:
//! - [`workspace_png`]: a 3-D view of feasible grid points coloured by a value
//!   (tension margin, tilt, ...) with a colour bar, plus x-y slices at a few heights and
//!   the `R_S` / `N_S` figures of the paper.
//! - [`arrangement_png`]: the plate's 15 candidate anchor points with the loop pairs and
//!   the anchors in use, next to the frame with every cable drawn.
//! - [`time_series_png`]: stacked panels sharing one x axis (desired vs measured rates).
//!
//! Rendering never depends on the machine: the DejaVu Sans font is embedded and
//! registered with plotters' `ab_glyph` support, so a fresh container without system
//! fonts draws the same text. Files are written atomically (a temporary sibling, then a
//! rename), so a failed or interrupted render never leaves a truncated PNG behind.

mod arrangement;
mod colormap;
mod font;
mod render;
mod timeseries;
mod view3d;
mod workspace;

#[cfg(test)]
mod testutil;

use std::path::PathBuf;

pub use arrangement::arrangement_png;
pub use timeseries::time_series_png;
pub use workspace::workspace_png;

/// Why a picture could not be produced. Every variant names the file that was asked
/// for, because a CLI that writes several pictures must say which one failed.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The data cannot be drawn as asked (mismatched lengths, an index out of range,
    /// an empty output path). Nothing was written.
    #[error("{}: cannot plot: {reason}", path.display())]
    Input { path: PathBuf, reason: String },
    /// plotters failed while drawing (a font or backend problem). Nothing was written.
    #[error("{}: drawing failed: {reason}", path.display())]
    Draw { path: PathBuf, reason: String },
    /// The picture was drawn but could not be stored (missing permissions, full disk,
    /// a directory in the way).
    #[error("{}: cannot write PNG: {reason}", path.display())]
    Write { path: PathBuf, reason: String },
}

/// One point of a workspace grid, as the workspace evaluation produced it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkspacePoint {
    /// Plate position O1 in F0 (m).
    pub p: [f64; 3],
    /// Whether the pose passed the feasibility test.
    pub feasible: bool,
    /// What colours a feasible point: tension margin in N, a tilt in degrees, ...
    /// (named by the `value_label` argument). NaN means "not available"; such points
    /// are drawn as feasible but uncoloured and kept out of the colour range.
    pub value: f64,
}

/// One line of a [`time_series_png`] panel. `x` and `y` must have the same length;
/// non-finite samples break the line instead of drawing spikes to the axis.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    pub label: &'a str,
    pub x: &'a [f64],
    pub y: &'a [f64],
}
