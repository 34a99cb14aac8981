//! The robot as Foxglove's well-known schemas: frame transforms, the 3-D scene, and the
//! colour scale of the cables. Pure functions of the robot config and one telemetry
//! sample, shared by the live view ([`crate::live`]) and the recorder, so a live session
//! and its recording look the same.
//!
//! Frames: `world` (F0), `plate` (F1, from the estimated pose, or the commanded one while
//! no estimate is valid) and `sphere` (F2, at the wrist centre, oriented by the sphere's
//! IMU when the drive reports one). The plate, the wrist and the sphere are drawn once in
//! their own frames (`frame_locked`), so they move with the transforms; the cables are
//! redrawn in `world` with every sample.
//!
//! Every dimension the config does not give (post section, pulley size, plate thickness
//! floor, omni-wheel width) is an assumption of the drawing only, named where it is used;
//! none of them enters the model.

use cdpr_model::geometry::rotation::{matrix_of, quaternion_of, z_onto};
use cdpr_model::{Matrix3, Robot, Vector3, N_CABLES};
use cdpr_msgs::Telemetry;
pub use cdpr_zenoh::view::{plate_pose, shown_tensions, CableState, TensionScale};
use cdpr_zenoh::view::{Drawing, POST_SECTION, PULLEY_DIAMETER, WHEEL_WIDTH};
use foxglove::schemas::{
    line_primitive, ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform,
    KeyValuePair, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    TextPrimitive, Timestamp,
};

/// Frame names.
pub const WORLD: &str = "world";
pub const PLATE: &str = "plate";
pub const SPHERE: &str = "sphere";

/// Id of cable `i`'s scene entity (0-based `i`; the name shows 1-based).
pub fn cable_id(i: usize) -> String {
    format!("cable-{}", i + 1)
}

/// Cable line width in screen pixels (scale-invariant), and near a limit.
const CABLE_PX: f64 = 3.0;
const CABLE_LIMIT_PX: f64 = 6.0;

/// Foxglove's colour of tension `t` on the shared scale.
fn color(s: &TensionScale, t: f64) -> Color {
    let [r, g, b, a] = s.rgba(t);
    rgba(r, g, b, a)
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

/// A Foxglove timestamp from ns since the Unix epoch (or any epoch: Foxglove only orders).
pub fn timestamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn v3(v: &Vector3) -> foxglove::schemas::Vector3 {
    foxglove::schemas::Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn p3(v: &Vector3) -> Point3 {
    Point3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

/// cdpr's `[w, x, y, z]` as Foxglove's quaternion.
fn quat(q: &[f64; 4]) -> Quaternion {
    Quaternion {
        x: q[1],
        y: q[2],
        z: q[3],
        w: q[0],
    }
}

fn pose(p: &Vector3, r: &Matrix3) -> Pose {
    Pose {
        position: Some(v3(p)),
        orientation: Some(quat(&quaternion_of(r))),
    }
}

fn entity(frame: &str, id: &str, ns: u64, frame_locked: bool) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(ns)),
        frame_id: frame.to_string(),
        id: id.to_string(),
        lifetime: Some(Duration::new(0, 0)),
        frame_locked,
        ..Default::default()
    }
}

fn text(at: &Vector3, s: String, color: Color, px: f64) -> TextPrimitive {
    TextPrimitive {
        pose: Some(pose(at, &Matrix3::identity())),
        billboard: true,
        font_size: px,
        scale_invariant: true,
        color: Some(color),
        text: s,
    }
}

/// Builds the messages of one robot (its geometry is read once).
#[derive(Debug, Clone)]
pub struct SceneBuilder {
    robot: Robot,
    scale: TensionScale,
}

impl SceneBuilder {
    pub fn new(robot: &Robot) -> Self {
        Self {
            robot: robot.clone(),
            scale: TensionScale::of(robot),
        }
    }

    pub fn scale(&self) -> &TensionScale {
        &self.scale
    }

    /// `world → plate` and `plate → sphere` at `ns`. The sphere's orientation is `0R2`
    /// from its IMU (`None`: drawn level with the plate, which the operator sees as the
    /// sphere not turning).
    pub fn transforms(&self, t: &Telemetry, sphere: Option<&[f64; 4]>, ns: u64) -> [FrameTransform; 2] {
        let (p, q) = plate_pose(t);
        let r = matrix_of(&q);
        let rel = match sphere {
            Some(qs) => r.transpose() * matrix_of(qs),
            None => Matrix3::identity(),
        };
        [
            FrameTransform {
                timestamp: Some(timestamp(ns)),
                parent_frame_id: WORLD.into(),
                child_frame_id: PLATE.into(),
                translation: Some(v3(&p)),
                rotation: Some(quat(&q)),
            },
            FrameTransform {
                timestamp: Some(timestamp(ns)),
                parent_frame_id: PLATE.into(),
                child_frame_id: SPHERE.into(),
                translation: Some(v3(&self.robot.wrist.params.center)),
                rotation: Some(quat(&quaternion_of(&rel))),
            },
        ]
    }

    /// The eight cables of one sample, each its own entity ([`cable_id`]), from its exit
    /// point to its anchor on the plate, coloured by tension with a label.
    pub fn cables(&self, t: &Telemetry, ns: u64) -> SceneUpdate {
        let (p, q) = plate_pose(t);
        let r = matrix_of(&q);
        let (tensions, which) = shown_tensions(t);
        let entities = (0..N_CABLES)
            .map(|i| {
                let a = self.robot.a[i];
                let b = p + r * self.robot.b[i];
                let ti = tensions[i];
                let state = self.scale.state(ti);
                let color = color(&self.scale, ti);
                let mut e = entity(WORLD, &cable_id(i), ns, false);
                e.lines.push(LinePrimitive {
                    r#type: line_primitive::Type::LineStrip as i32,
                    pose: Some(pose(&Vector3::zeros(), &Matrix3::identity())),
                    thickness: if state == CableState::NearLimit {
                        CABLE_LIMIT_PX
                    } else {
                        CABLE_PX
                    },
                    scale_invariant: true,
                    points: vec![p3(&a), p3(&b)],
                    color: Some(color),
                    ..Default::default()
                });
                let label = match state {
                    CableState::Taut => format!("C{} {ti:.0} N", i + 1),
                    s => format!("C{} {ti:.0} N {}", i + 1, s.as_str()),
                };
                e.texts.push(text(&((a + b) * 0.5), label, color, 12.0));
                e.metadata = vec![
                    kv("tension_n", format!("{ti:.3}")),
                    kv("tension_source", which.into()),
                    kv("state", state.as_str().into()),
                ];
                e
            })
            .collect();
        SceneUpdate {
            deletions: vec![],
            entities,
        }
    }

    /// What does not move, or moves only with its frame: the frame (posts, top beams,
    /// pulleys), the workspace box, the tension scale's legend, the plate with its anchor
    /// points and the wrist (in `plate`), and the sphere with axes that show its
    /// orientation (in `sphere`). Sent at start and then now and then, for late viewers.
    pub fn fixed(&self, ns: u64) -> SceneUpdate {
        SceneUpdate {
            deletions: vec![],
            entities: vec![
                self.frame(ns),
                self.workspace(ns),
                self.legend(ns),
                self.plate(ns),
                self.sphere(ns),
            ],
        }
    }

    fn frame(&self, ns: u64) -> SceneEntity {
        let mut e = entity(WORLD, "frame", ns, false);
        let d = Drawing::of(&self.robot);
        let (top, corners) = (d.frame_top, d.post_corners);
        let grey = rgba(0.6, 0.6, 0.65, 1.0);
        for &(x, y) in &corners {
            e.cubes.push(CubePrimitive {
                pose: Some(pose(&Vector3::new(x, y, top / 2.0), &Matrix3::identity())),
                size: Some(foxglove::schemas::Vector3 {
                    x: POST_SECTION,
                    y: POST_SECTION,
                    z: top,
                }),
                color: Some(grey),
            });
        }
        if corners.len() > 2 {
            e.lines.push(LinePrimitive {
                r#type: line_primitive::Type::LineLoop as i32,
                pose: Some(pose(&Vector3::zeros(), &Matrix3::identity())),
                thickness: 2.0,
                scale_invariant: true,
                points: corners
                    .iter()
                    .map(|&(x, y)| p3(&Vector3::new(x, y, top)))
                    .collect(),
                color: Some(grey),
                ..Default::default()
            });
        }
        for (j, a) in self.robot.exit_points.iter().enumerate() {
            e.spheres.push(SpherePrimitive {
                pose: Some(pose(a, &Matrix3::identity())),
                size: Some(v3(&Vector3::repeat(PULLEY_DIAMETER))),
                color: Some(rgba(0.85, 0.75, 0.3, 1.0)),
            });
            e.texts
                .push(text(a, format!("A{}", j + 1), rgba(1.0, 1.0, 1.0, 1.0), 11.0));
        }
        e
    }

    fn workspace(&self, ns: u64) -> SceneEntity {
        let mut e = entity(WORLD, "workspace", ns, false);
        let (lo, hi) = (self.robot.workspace_min, self.robot.workspace_max);
        let corner = |k: usize| {
            Vector3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            )
        };
        let mut points = Vec::with_capacity(24);
        for k in 0..8usize {
            for bit in [1usize, 2, 4] {
                if k & bit == 0 {
                    points.push(p3(&corner(k)));
                    points.push(p3(&corner(k | bit)));
                }
            }
        }
        e.lines.push(LinePrimitive {
            r#type: line_primitive::Type::LineList as i32,
            pose: Some(pose(&Vector3::zeros(), &Matrix3::identity())),
            thickness: 1.5,
            scale_invariant: true,
            points,
            color: Some(rgba(0.3, 0.8, 0.9, 0.8)),
            ..Default::default()
        });
        e.metadata = vec![
            kv("min_m", format!("{:.3},{:.3},{:.3}", lo.x, lo.y, lo.z)),
            kv("max_m", format!("{:.3},{:.3},{:.3}", hi.x, hi.y, hi.z)),
        ];
        e
    }

    fn legend(&self, ns: u64) -> SceneEntity {
        let s = &self.scale;
        let mut e = entity(WORLD, "tension-scale", ns, false);
        let at = Vector3::new(self.robot.workspace_min.x, self.robot.workspace_min.y, 0.05);
        let lines = [
            (format!("slack < {:.0} N", s.t_min), color(s, s.t_min - 1.0)),
            (format!("{:.0} N", s.t_min), color(s, s.t_min)),
            (
                format!("{:.0} N", (s.t_min + s.near_limit) / 2.0),
                color(s, (s.t_min + s.near_limit) / 2.0),
            ),
            (
                format!("near limit >= {:.0} N (max {:.0})", s.near_limit, s.t_max),
                color(s, s.t_max),
            ),
        ];
        for (k, (label, color)) in lines.into_iter().enumerate() {
            let p = at + Vector3::new(0.0, 0.0, 0.12 * (3 - k) as f64);
            e.texts.push(text(&p, label, color, 12.0));
        }
        e
    }

    fn plate(&self, ns: u64) -> SceneEntity {
        let mut e = entity(PLATE, "plate", ns, true);
        let d = Drawing::of(&self.robot);
        let (radius, (zlo, zhi), thick) = (d.plate_radius, d.plate_z, d.plate_thickness);
        e.cylinders.push(CylinderPrimitive {
            pose: Some(pose(
                &Vector3::new(0.0, 0.0, (zlo + zhi) / 2.0),
                &Matrix3::identity(),
            )),
            size: Some(v3(&Vector3::new(2.0 * radius, 2.0 * radius, thick))),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(rgba(0.45, 0.55, 0.7, 0.6)),
        });
        for b in &self.robot.b {
            e.spheres.push(SpherePrimitive {
                pose: Some(pose(b, &Matrix3::identity())),
                size: Some(v3(&Vector3::repeat(0.02))),
                color: Some(rgba(0.9, 0.3, 0.2, 1.0)),
            });
        }
        let ro = self.robot.wrist.params.omniwheel_radius;
        for k in 0..3 {
            let (centre, axle) = Drawing::wheel(&self.robot, k);
            e.cylinders.push(CylinderPrimitive {
                pose: Some(pose(&centre, &z_onto(&axle))),
                size: Some(v3(&Vector3::new(2.0 * ro, 2.0 * ro, WHEEL_WIDTH))),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: Some(rgba(0.2, 0.2, 0.25, 1.0)),
            });
            // The wheel's arm, from the plate's underside to the wheel.
            e.lines.push(LinePrimitive {
                r#type: line_primitive::Type::LineStrip as i32,
                pose: Some(pose(&Vector3::zeros(), &Matrix3::identity())),
                thickness: 4.0,
                scale_invariant: true,
                points: vec![p3(&Vector3::new(centre.x, centre.y, zlo)), p3(&centre)],
                color: Some(rgba(0.3, 0.3, 0.35, 1.0)),
                ..Default::default()
            });
        }
        e
    }

    fn sphere(&self, ns: u64) -> SceneEntity {
        let mut e = entity(SPHERE, "sphere", ns, true);
        let rs = self.robot.wrist.params.sphere_radius;
        e.spheres.push(SpherePrimitive {
            pose: Some(pose(&Vector3::zeros(), &Matrix3::identity())),
            size: Some(v3(&Vector3::repeat(2.0 * rs))),
            color: Some(rgba(0.8, 0.9, 1.0, 0.35)),
        });
        // Axes x (red), y (green), z (blue) from the centre through the surface, so that a
        // turning sphere is seen turning.
        let axes = [
            (Matrix3::identity(), rgba(1.0, 0.2, 0.2, 1.0)),
            (
                cdpr_model::geometry::rotation::rot_z(std::f64::consts::FRAC_PI_2),
                rgba(0.2, 1.0, 0.2, 1.0),
            ),
            (
                cdpr_model::geometry::rotation::rot_y(-std::f64::consts::FRAC_PI_2),
                rgba(0.3, 0.5, 1.0, 1.0),
            ),
        ];
        for (r, color) in axes {
            e.arrows.push(ArrowPrimitive {
                pose: Some(pose(&Vector3::zeros(), &r)),
                shaft_length: 1.1 * rs,
                shaft_diameter: 0.08 * rs,
                head_length: 0.25 * rs,
                head_diameter: 0.2 * rs,
                color: Some(color),
            });
        }
        e
    }
}

fn kv(key: &str, value: String) -> KeyValuePair {
    KeyValuePair {
        key: key.into(),
        value,
    }
}

#[cfg(test)]
mod tests;
