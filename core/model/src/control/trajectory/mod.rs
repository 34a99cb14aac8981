//! Reference trajectories: point-to-point segments on a fifth-order time law, loaded from
//! user-written TOML files (`configs/trajectories/README.md` documents the format).
//!
//! A trajectory is a sequence of segments. Over a segment of duration `T` the progress is
//! `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵` with `τ = t/T`: zero velocity *and* acceleration at both
//! ends, so segments join with continuous position, velocity and acceleration whatever
//! their lengths (the paper: "a fifth-order polynomial is used to obtain continuous
//! velocity and acceleration trajectory profiles"). Along a segment
//! - the plate moves on the straight line from the previous target to this one (or holds);
//! - the sphere turns about a fixed F0 axis by an angle, `ω(t) = axis · θ̇(t)` with
//!   `θ(t) = angle · s(τ)`, or stays still.
//!
//! Because the axis is constant within a segment, `0R2(t) = exp(axis θ(t)) · 0R2(t₀)` is
//! the exact integral of `Ṙ = [ω]× R`; the start orientation of every segment is computed
//! once at load, so [`Trajectory::sample`] is a pure, allocation-free function of `t`.
//!
//! The plate's orientation is not a free target on this under-actuated robot (inverse
//! kinetostatics picks the least-inclined balancing orientation), so a trajectory carries one
//! held reference orientation, the one parasitic inclination is measured against.

mod file;
#[cfg(test)]
mod tests;

pub use file::{PlateMode, RotateEntry, SegmentEntry, SphereEntry, StartEntry, TrajectoryFile};

use crate::geometry::rotation::exp_so3;
use crate::{Matrix3, Vector3};

/// The quintic time law: `(s, ds/dτ, d²s/dτ²)` at `τ ∈ [0, 1]` (clamped outside).
pub fn quintic(tau: f64) -> (f64, f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    let t2 = t * t;
    let t3 = t2 * t;
    let s = t3 * (10.0 + t * (-15.0 + 6.0 * t));
    let ds = 30.0 * t2 * (1.0 - t) * (1.0 - t);
    let dds = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t);
    (s, ds, dds)
}

/// Peak of `ds/dτ` (at τ = 1/2): a segment's peak speed is `1.875 · distance / T`.
pub const QUINTIC_PEAK_RATE: f64 = 1.875;

/// One validated segment, with everything `sample` needs precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Start time of the segment within the trajectory (s).
    pub t0: f64,
    /// Duration (s), > 0.
    pub duration: f64,
    /// Plate position O1 (F0) at the start and at the end of the segment.
    pub p0: Vector3,
    pub p1: Vector3,
    /// Unit rotation axis of the sphere in F0 (zero when the sphere is still).
    pub sphere_axis: Vector3,
    /// Total sphere rotation about `sphere_axis` over the segment (rad, signed).
    pub sphere_angle: f64,
    /// Target sphere orientation `0R2` at the start of the segment.
    pub sphere_r0: Matrix3,
    /// The plate rests on its support during this segment (it cannot move).
    pub on_support: bool,
}

impl Segment {
    /// Whether the sphere turns during this segment.
    pub fn sphere_moves(&self) -> bool {
        self.sphere_angle != 0.0
    }
}

/// What the trajectory asks for at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// Time the setpoint was sampled at, clamped to `[0, duration]` (s).
    pub t: f64,
    /// Index of the segment `t` falls in (the last one after the end).
    pub segment: usize,
    /// Plate position O1 in F0 (m), its velocity (m/s) and acceleration (m/s²).
    pub plate_position: Vector3,
    pub plate_velocity: Vector3,
    pub plate_acceleration: Vector3,
    /// The plate orientation the controller is asked to hold (`0R1`).
    pub plate_orientation: Matrix3,
    /// Desired absolute angular velocity of the sphere in F0 (rad/s) and its derivative.
    pub sphere_omega: Vector3,
    pub sphere_omega_dot: Vector3,
    /// Desired sphere orientation `0R2`: the exact integral of `sphere_omega`.
    pub sphere_orientation_target: Matrix3,
    /// The plate rests on its support (Trajectory 1): only the sphere is driven.
    pub on_support: bool,
}

/// A loaded, validated trajectory (at least one segment, every value checked). Fields are
/// private so that this stays true; loading allocates, sampling never does.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    description: String,
    origin: String,
    segments: Vec<Segment>,
    plate_orientation: Matrix3,
    sphere_start: Matrix3,
    sphere_end: Matrix3,
    duration: f64,
}

impl Trajectory {
    /// Builds a trajectory from validated segments (used by the file loader).
    fn new(
        description: String,
        origin: String,
        plate_orientation: Matrix3,
        sphere_start: Matrix3,
        mut segments: Vec<Segment>,
    ) -> Self {
        let mut t = 0.0;
        let mut r = sphere_start;
        for s in segments.iter_mut() {
            s.t0 = t;
            s.sphere_r0 = r;
            t += s.duration;
            r = exp_so3(&(s.sphere_axis * s.sphere_angle)) * r;
        }
        Self {
            description,
            origin,
            segments,
            plate_orientation,
            sphere_start,
            sphere_end: r,
            duration: t,
        }
    }

    /// Total duration (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Free text from the file's `description`.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// Where the trajectory came from (the path, for messages).
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// The segments in order (never empty).
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Held plate orientation `0R1` (from `start.plate_rpy_deg`).
    pub fn plate_orientation(&self) -> Matrix3 {
        self.plate_orientation
    }

    /// Sphere orientation `0R2` at `t = 0`.
    pub fn sphere_start(&self) -> Matrix3 {
        self.sphere_start
    }

    /// Sphere orientation `0R2` at the end of the last segment.
    pub fn sphere_end(&self) -> Matrix3 {
        self.sphere_end
    }

    /// Start times of the segments followed by the end time: the join instants.
    pub fn joins(&self) -> impl Iterator<Item = f64> + '_ {
        self.segments
            .iter()
            .map(|s| s.t0)
            .chain(std::iter::once(self.duration))
    }

    /// Smallest box containing every plate position of the trajectory. Segments are straight
    /// and `s` is monotonic, so the segment end points bound the path.
    pub fn position_bounds(&self) -> (Vector3, Vector3) {
        let first = self.segments[0].p0;
        self.segments
            .iter()
            .fold((first, first), |(lo, hi), s| (lo.inf(&s.p1), hi.sup(&s.p1)))
    }

    /// The setpoint at time `t` (s). Before 0 (or NaN) it is the start; after the end it
    /// holds the final state with zero rates. Allocation-free: a binary search and a few
    /// fixed-size products.
    pub fn sample(&self, t: f64) -> Setpoint {
        let t = if t > 0.0 { t.min(self.duration) } else { 0.0 };
        // First segment whose end lies beyond t; the last one at (or after) the end.
        let k = self
            .segments
            .partition_point(|s| s.t0 + s.duration <= t)
            .min(self.segments.len() - 1);
        let seg = &self.segments[k];
        let (s, ds, dds) = quintic((t - seg.t0) / seg.duration);
        let (v, a) = (ds / seg.duration, dds / (seg.duration * seg.duration));
        let dp = seg.p1 - seg.p0;
        let w = seg.sphere_axis * seg.sphere_angle;
        Setpoint {
            t,
            segment: k,
            plate_position: seg.p0 + dp * s,
            plate_velocity: dp * v,
            plate_acceleration: dp * a,
            plate_orientation: self.plate_orientation,
            sphere_omega: w * v,
            sphere_omega_dot: w * a,
            sphere_orientation_target: exp_so3(&(w * s)) * seg.sphere_r0,
            on_support: seg.on_support,
        }
    }
}
