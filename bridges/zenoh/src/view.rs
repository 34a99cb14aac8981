//! What every front-end shows of a telemetry sample, decided once: which plate pose (the
//! estimate, or the command while there is none), which tensions (measured, or commanded),
//! and what a tension means to an operator (slack, taut, near its limit) with its colour.
//! The Foxglove scene and the ROS 2 markers both draw with these, so the same cable has
//! the same colour in every viewer.

use cdpr_model::{Robot, Vector3, N_CABLES};
use cdpr_msgs::Telemetry;

/// Drawing assumption (no dimension in the config): 40 mm square frame posts.
pub const POST_SECTION: f64 = 0.04;
/// Drawing assumption: a pulley drawn as a 60 mm ball at its exit point.
pub const PULLEY_DIAMETER: f64 = 0.06;
/// Drawing assumption: the frame's top is 0.1 m above the highest exit point (the default
/// config puts the upper pulleys 0.1 m below the top).
pub const FRAME_TOP_ABOVE_PULLEYS: f64 = 0.1;
/// Drawing assumption: the plate is at least 10 mm thick (its anchor points' height span,
/// when larger, sets it).
pub const PLATE_MIN_THICKNESS: f64 = 0.01;
/// Drawing assumption: omni-wheels 20 mm wide.
pub const WHEEL_WIDTH: f64 = 0.02;

/// The robot's bodies as every viewer draws them (the Foxglove scene, the ROS 2 URDF),
/// from the config and the drawing assumptions above; none of it enters the model.
#[derive(Debug, Clone, PartialEq)]
pub struct Drawing {
    /// One post per distinct (x, y) of the exit points, in order around their centroid.
    pub post_corners: Vec<(f64, f64)>,
    /// Height of the frame's top, m.
    pub frame_top: f64,
    /// The plate as a disk in F1: through its farthest anchor candidate, spanning their
    /// heights (at least [`PLATE_MIN_THICKNESS`]).
    pub plate_radius: f64,
    pub plate_z: (f64, f64),
    pub plate_thickness: f64,
}

impl Drawing {
    pub fn of(robot: &Robot) -> Self {
        let mut corners: Vec<(f64, f64)> = Vec::new();
        for a in &robot.exit_points {
            if !corners
                .iter()
                .any(|c| (c.0 - a.x).abs() < 1e-6 && (c.1 - a.y).abs() < 1e-6)
            {
                corners.push((a.x, a.y));
            }
        }
        let n = corners.len() as f64;
        let (cx, cy) = corners
            .iter()
            .fold((0.0, 0.0), |s, c| (s.0 + c.0 / n, s.1 + c.1 / n));
        corners.sort_by(|a, b| (a.1 - cy).atan2(a.0 - cx).total_cmp(&(b.1 - cy).atan2(b.0 - cx)));
        let c = &robot.anchor_candidates;
        let (zlo, zhi) = c
            .iter()
            .fold((f64::MAX, f64::MIN), |s, b| (s.0.min(b.z), s.1.max(b.z)));
        Self {
            post_corners: corners,
            frame_top: robot.exit_points.iter().map(|a| a.z).fold(f64::MIN, f64::max)
                + FRAME_TOP_ABOVE_PULLEYS,
            plate_radius: c.iter().map(|b| b.xy().norm()).fold(0.0, f64::max),
            plate_z: (zlo, zhi),
            plate_thickness: (zhi - zlo).max(PLATE_MIN_THICKNESS),
        }
    }

    /// Omni-wheel `k`'s centre (F1) and axle direction (unit).
    pub fn wheel(robot: &Robot, k: usize) -> (Vector3, Vector3) {
        let w = &robot.wrist;
        let centre = w.params.center + w.normals[k] * (w.params.sphere_radius + w.params.omniwheel_radius);
        (centre, w.normals[k].cross(&w.actuation[k]).normalize())
    }
}

/// What a cable's tension means for the operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CableState {
    /// Below the lower bound `t_min`: the cable cannot be relied on to hold (drawn grey).
    Slack,
    /// Within the bounds (drawn on the blue → green → orange scale).
    Taut,
    /// Within the config's tension margin of `t_max`, or above it (drawn red and thick).
    NearLimit,
}

impl CableState {
    pub fn as_str(self) -> &'static str {
        match self {
            CableState::Slack => "slack",
            CableState::Taut => "taut",
            CableState::NearLimit => "near limit",
        }
    }
}

/// The colour scale of cable tensions: `t_min` blue, mid-range green, `t_max` orange;
/// slack grey, near the limit red.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionScale {
    pub t_min: f64,
    pub t_max: f64,
    /// From this tension on a cable is near its limit: `t_max` less the config's tension
    /// margin, or less 10 % of the range if the margin is smaller.
    pub near_limit: f64,
}

impl TensionScale {
    pub fn of(robot: &Robot) -> Self {
        let range = robot.t_max - robot.t_min;
        Self {
            t_min: robot.t_min,
            t_max: robot.t_max,
            near_limit: robot.t_max - robot.t_margin.max(0.1 * range),
        }
    }

    /// The state of a cable at tension `t` (a NaN tension is slack: nothing can be said of it).
    pub fn state(&self, t: f64) -> CableState {
        if t.is_nan() || t < self.t_min {
            CableState::Slack
        } else if t >= self.near_limit {
            CableState::NearLimit
        } else {
            CableState::Taut
        }
    }

    /// The colour of tension `t`, `[r, g, b, a]` in 0..=1.
    pub fn rgba(&self, t: f64) -> [f64; 4] {
        match self.state(t) {
            CableState::Slack => [0.55, 0.55, 0.55, 1.0],
            CableState::NearLimit => [0.95, 0.1, 0.1, 1.0],
            CableState::Taut => {
                let f = ((t - self.t_min) / (self.near_limit - self.t_min)).clamp(0.0, 1.0);
                // blue (0) -> green (0.5) -> orange (1)
                if f < 0.5 {
                    let u = f / 0.5;
                    [0.15 * (1.0 - u), 0.35 + 0.45 * u, 0.95 * (1.0 - u) + 0.2 * u, 1.0]
                } else {
                    let u = (f - 0.5) / 0.5;
                    [0.95 * u, 0.8 - 0.25 * u, 0.2 * (1.0 - u), 1.0]
                }
            }
        }
    }
}

/// The plate pose a sample shows: the estimate when valid, else the commanded pose.
pub fn plate_pose(t: &Telemetry) -> (Vector3, [f64; 4]) {
    if t.has(Telemetry::ESTIMATE_VALID) {
        (Vector3::from(t.estimated_position), t.estimated_orientation)
    } else {
        (Vector3::from(t.commanded_position), t.commanded_orientation)
    }
}

/// The tensions a sample shows: measured when the drive reports them, else commanded.
pub fn shown_tensions(t: &Telemetry) -> (&[f64; N_CABLES], &'static str) {
    if t.has(Telemetry::TENSIONS_MEASURED_VALID) {
        (&t.tensions_measured, "measured")
    } else {
        (&t.tensions, "commanded")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tension_states_and_colours_follow_the_bounds() {
        let s = TensionScale::of(&Robot::default_robot());
        assert!(s.t_min < s.near_limit && s.near_limit < s.t_max);
        assert_eq!(s.state(s.t_min - 0.1), CableState::Slack);
        assert_eq!(s.state(f64::NAN), CableState::Slack);
        assert_eq!(s.state(s.t_min), CableState::Taut);
        assert_eq!(s.state(s.near_limit), CableState::NearLimit);
        assert_eq!(s.state(s.t_max + 5.0), CableState::NearLimit);
        // Along the taut range the colour goes from blue to orange, continuously.
        let lo = s.rgba(s.t_min);
        let hi = s.rgba(s.near_limit - 1e-9);
        assert!(lo[2] > lo[0] && hi[0] > hi[2], "{lo:?} {hi:?}");
        let mut prev = lo;
        for k in 1..=100 {
            let c = s.rgba(s.t_min + (s.near_limit - s.t_min - 1e-9) * k as f64 / 100.0);
            let jump: f64 = (0..3).map(|i| (c[i] - prev[i]).abs()).sum();
            assert!(jump < 0.1, "colour jumps at step {k}: {prev:?} -> {c:?}");
            prev = c;
        }
        // Slack and near-limit are set apart from every taut colour.
        assert_ne!(s.rgba(s.t_min - 1.0), s.rgba(s.t_min));
        assert_eq!(s.rgba(s.t_max), [0.95, 0.1, 0.1, 1.0]);
    }

    #[test]
    fn shows_the_estimate_and_measured_tensions_when_valid() {
        let mut t = Telemetry {
            commanded_position: [1.0, 2.0, 3.0],
            estimated_position: [1.5, 2.0, 3.0],
            tensions: [10.0; N_CABLES],
            tensions_measured: [20.0; N_CABLES],
            ..Telemetry::default()
        };
        assert_eq!(plate_pose(&t).0.x, 1.0);
        assert_eq!(shown_tensions(&t), (&[10.0; N_CABLES], "commanded"));
        t.flags = Telemetry::ESTIMATE_VALID | Telemetry::TENSIONS_MEASURED_VALID;
        assert_eq!(plate_pose(&t).0.x, 1.5);
        assert_eq!(shown_tensions(&t), (&[20.0; N_CABLES], "measured"));
    }
}
