//! Foxglove well-known schemas (`foxglove.FrameTransform`, `foxglove.SceneUpdate`) written
//! at a decimated rate so Foxglove shows the robot moving: the plate and sphere frames, and
//! the eight cables as lines from their exit points to the plate's anchor points (from the
//! estimated pose: `a_i` to `p + R b_i`).
//!
//! The schemas are hand-written JSON Schemas after Foxglove's published definitions
//! (<https://docs.foxglove.dev/docs/visualization/message-schemas>), limited to the fields
//! written here. Times are `{sec, nsec}`; quaternions `{x, y, z, w}`.

use cdpr_model::geometry::rotation::matrix_of;
use cdpr_model::{Matrix3, Robot, Vector3, N_CABLES};
use cdpr_msgs::{DriveFeedback, Telemetry};
use serde_json::{json, Value};

/// Schema name of the frame transforms.
pub const FRAME_TRANSFORM: &str = "foxglove.FrameTransform";
/// Schema name of the scene.
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";

fn time_schema() -> Value {
    json!({"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
           "required": ["sec", "nsec"]})
}

fn vec3_schema() -> Value {
    json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
           "required": ["x", "y", "z"]})
}

fn quat_schema() -> Value {
    json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"},
           "z": {"type": "number"}, "w": {"type": "number"}}, "required": ["x", "y", "z", "w"]})
}

fn color_schema() -> Value {
    json!({"type": "object", "properties": {"r": {"type": "number"}, "g": {"type": "number"},
           "b": {"type": "number"}, "a": {"type": "number"}}, "required": ["r", "g", "b", "a"]})
}

fn pose_schema() -> Value {
    json!({"type": "object", "properties": {"position": vec3_schema(), "orientation": quat_schema()},
           "required": ["position", "orientation"]})
}

/// `foxglove.FrameTransform` (JSON Schema).
pub fn frame_transform_schema() -> String {
    json!({
        "title": FRAME_TRANSFORM,
        "description": "A transform between two reference frames in 3D space",
        "type": "object",
        "properties": {
            "timestamp": time_schema(),
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": vec3_schema(),
            "rotation": quat_schema()
        },
        "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]
    })
    .to_string()
}

/// `foxglove.SceneUpdate` with `SceneEntity` holding `lines` and `spheres` only (JSON Schema).
pub fn scene_update_schema() -> String {
    let line = json!({
        "type": "object",
        "properties": {
            "type": {"type": "integer", "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},
            "pose": pose_schema(),
            "thickness": {"type": "number"},
            "scale_invariant": {"type": "boolean"},
            "points": {"type": "array", "items": vec3_schema()},
            "color": color_schema(),
            "colors": {"type": "array", "items": color_schema()},
            "indices": {"type": "array", "items": {"type": "integer"}}
        },
        "required": ["type", "pose", "thickness", "scale_invariant", "points", "color", "colors", "indices"]
    });
    let sphere = json!({
        "type": "object",
        "properties": {"pose": pose_schema(), "size": vec3_schema(), "color": color_schema()},
        "required": ["pose", "size", "color"]
    });
    let empty = json!({"type": "array", "items": {"type": "object"}});
    json!({
        "title": SCENE_UPDATE,
        "description": "An update to the entities displayed in a 3D scene",
        "type": "object",
        "properties": {
            "deletions": {"type": "array", "items": {"type": "object"}},
            "entities": {"type": "array", "items": {
                "type": "object",
                "properties": {
                    "timestamp": time_schema(),
                    "frame_id": {"type": "string"},
                    "id": {"type": "string"},
                    "lifetime": time_schema(),
                    "frame_locked": {"type": "boolean"},
                    "metadata": {"type": "array", "items": {"type": "object"}},
                    "arrows": empty, "cubes": empty, "cylinders": empty, "triangles": empty,
                    "texts": empty, "models": empty,
                    "spheres": {"type": "array", "items": sphere},
                    "lines": {"type": "array", "items": line}
                },
                "required": ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "lines", "spheres"]
            }}
        },
        "required": ["deletions", "entities"]
    })
    .to_string()
}

fn time(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn v3(v: &Vector3) -> Value {
    json!({"x": v.x, "y": v.y, "z": v.z})
}

/// `[w, x, y, z]` as Foxglove's `{x, y, z, w}`.
fn q4(q: &[f64; 4]) -> Value {
    json!({"x": q[1], "y": q[2], "z": q[3], "w": q[0]})
}

const IDENTITY: [f64; 4] = [1.0, 0.0, 0.0, 0.0];

/// The frame transforms of one telemetry sample: `world → plate` (estimated pose, or the
/// commanded one while no estimate is valid) and `world → sphere` (centre from the wrist
/// geometry, orientation from the IMU when the newest feedback has it).
pub fn frame_transforms(robot: &Robot, t: &Telemetry, fb: Option<&DriveFeedback>, ns: u64) -> [Value; 2] {
    let (p, q) = plate_pose(t);
    let r: Matrix3 = matrix_of(&q);
    let centre = p + r * robot.wrist.params.center;
    let qs = fb.and_then(|f| f.imu_orientation().copied()).unwrap_or(IDENTITY);
    [
        json!({"timestamp": time(ns), "parent_frame_id": "world", "child_frame_id": "plate",
               "translation": v3(&p), "rotation": q4(&q)}),
        json!({"timestamp": time(ns), "parent_frame_id": "world", "child_frame_id": "sphere",
               "translation": v3(&centre), "rotation": q4(&qs)}),
    ]
}

fn plate_pose(t: &Telemetry) -> (Vector3, [f64; 4]) {
    if t.has(Telemetry::ESTIMATE_VALID) {
        (Vector3::from(t.estimated_position), t.estimated_orientation)
    } else {
        (Vector3::from(t.commanded_position), t.commanded_orientation)
    }
}

/// The cable endpoints at the telemetry's plate pose: `(a_i, p + R b_i)` in F0.
pub fn cable_endpoints(robot: &Robot, t: &Telemetry) -> [(Vector3, Vector3); N_CABLES] {
    let (p, q) = plate_pose(t);
    let r = matrix_of(&q);
    core::array::from_fn(|i| (robot.a[i], p + r * robot.b[i]))
}

/// A scene update: one entity `cables` in `world` with the eight cables as a line list
/// (slack-looking cables, below the minimum tension, drawn red), and the sphere.
pub fn scene_update(robot: &Robot, t: &Telemetry, ns: u64) -> Value {
    let ends = cable_endpoints(robot, t);
    let mut points = Vec::with_capacity(2 * N_CABLES);
    let mut colors = Vec::with_capacity(2 * N_CABLES);
    for (i, (a, b)) in ends.iter().enumerate() {
        points.push(v3(a));
        points.push(v3(b));
        let slack = t.tensions[i] < robot.t_min;
        let c = if slack {
            json!({"r": 1.0, "g": 0.2, "b": 0.2, "a": 1.0})
        } else {
            json!({"r": 0.9, "g": 0.9, "b": 0.3, "a": 1.0})
        };
        colors.push(c.clone());
        colors.push(c);
    }
    let (p, q) = plate_pose(t);
    let centre = p + matrix_of(&q) * robot.wrist.params.center;
    let d = 2.0 * robot.wrist.params.sphere_radius;
    let origin = json!({"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": q4(&IDENTITY)});
    json!({
        "deletions": [],
        "entities": [{
            "timestamp": time(ns),
            "frame_id": "world",
            "id": "cdpr",
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": false,
            "metadata": [],
            "arrows": [], "cubes": [], "cylinders": [], "triangles": [], "texts": [], "models": [],
            "spheres": [{"pose": {"position": v3(&centre), "orientation": q4(&IDENTITY)},
                         "size": {"x": d, "y": d, "z": d},
                         "color": {"r": 0.3, "g": 0.6, "b": 1.0, "a": 0.8}}],
            "lines": [{
                "type": 2,
                "pose": origin,
                "thickness": 0.01,
                "scale_invariant": false,
                "points": points,
                "color": {"r": 0.9, "g": 0.9, "b": 0.3, "a": 1.0},
                "colors": colors,
                "indices": []
            }]
        }]
    })
}
