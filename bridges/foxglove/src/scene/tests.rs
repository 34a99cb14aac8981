use super::*;
use cdpr_model::geometry::kinematics::Pose as ModelPose;
use cdpr_model::geometry::rotation::rot_rpy;
use proptest::prelude::*;

fn robot() -> Robot {
    Robot::default_robot()
}

fn sample(p: Vector3, r: &Matrix3, tensions: [f64; N_CABLES]) -> Telemetry {
    Telemetry {
        flags: Telemetry::ESTIMATE_VALID | Telemetry::TENSIONS_MEASURED_VALID,
        estimated_position: p.into(),
        estimated_orientation: quaternion_of(r),
        tensions_measured: tensions,
        ..Telemetry::default()
    }
}

fn q_matrix(q: &Quaternion) -> Matrix3 {
    matrix_of(&[q.w, q.x, q.y, q.z])
}

fn vec_of(v: &foxglove::schemas::Vector3) -> Vector3 {
    Vector3::new(v.x, v.y, v.z)
}

fn point(p: &Point3) -> Vector3 {
    Vector3::new(p.x, p.y, p.z)
}

proptest! {
    /// Composing the two transforms gives the plate pose, the sphere centre `p + R c` and
    /// the IMU's `0R2`, whatever the poses.
    #[test]
    fn transforms_compose_to_the_plate_pose_and_the_imu_orientation(
        x in 0.5f64..3.5, y in 0.5f64..3.0, z in 0.5f64..3.5,
        rp in prop::array::uniform3(-0.5f64..0.5), rs in prop::array::uniform3(-3.0f64..3.0),
    ) {
        let robot = robot();
        let b = SceneBuilder::new(&robot);
        let (p, r) = (Vector3::new(x, y, z), rot_rpy(rp[0], rp[1], rp[2]));
        let qs = quaternion_of(&rot_rpy(rs[0], rs[1], rs[2]));
        let [wp, ps] = b.transforms(&sample(p, &r, [50.0; N_CABLES]), Some(&qs), 1);
        prop_assert_eq!((wp.parent_frame_id.as_str(), wp.child_frame_id.as_str()), (WORLD, PLATE));
        prop_assert_eq!((ps.parent_frame_id.as_str(), ps.child_frame_id.as_str()), (PLATE, SPHERE));
        let r_wp = q_matrix(wp.rotation.as_ref().unwrap());
        prop_assert!((r_wp - r).norm() < 1e-9);
        prop_assert!((vec_of(wp.translation.as_ref().unwrap()) - p).norm() < 1e-12);
        let centre = p + r_wp * vec_of(ps.translation.as_ref().unwrap());
        prop_assert!((centre - (p + r * robot.wrist.params.center)).norm() < 1e-9);
        let r_ws = r_wp * q_matrix(ps.rotation.as_ref().unwrap());
        prop_assert!((r_ws - matrix_of(&qs)).norm() < 1e-9);
    }

    /// Each cable is drawn from its exit point to its anchor: its drawn length is the
    /// model's cable length at that pose.
    #[test]
    fn cables_run_from_exit_point_to_anchor_with_the_models_length(
        x in 0.5f64..3.5, y in 0.5f64..3.0, z in 0.5f64..3.5,
        rp in prop::array::uniform3(-0.5f64..0.5),
    ) {
        let robot = robot();
        let b = SceneBuilder::new(&robot);
        let (p, r) = (Vector3::new(x, y, z), rot_rpy(rp[0], rp[1], rp[2]));
        let model = robot.cables(&ModelPose { p, r }).unwrap();
        let scene = b.cables(&sample(p, &r, [50.0; N_CABLES]), 1);
        prop_assert_eq!(scene.entities.len(), N_CABLES);
        for (i, e) in scene.entities.iter().enumerate() {
            prop_assert_eq!(&e.id, &cable_id(i));
            let pts = &e.lines[0].points;
            prop_assert!((point(&pts[0]) - robot.a[i]).norm() < 1e-12);
            prop_assert!(((point(&pts[1]) - point(&pts[0])).norm() - model.lengths[i]).abs() < 1e-9);
        }
    }
}

#[test]
fn a_cable_label_says_its_tension_and_when_it_is_slack_or_near_its_limit() {
    let robot = robot();
    let b = SceneBuilder::new(&robot);
    let s = *b.scale();
    let mut t = [100.0; N_CABLES];
    t[2] = s.t_min - 5.0;
    t[5] = s.t_max;
    let scene = b.cables(&sample(Vector3::new(2.0, 1.75, 1.6), &Matrix3::identity(), t), 1);
    let label = |i: usize| scene.entities[i].texts[0].text.clone();
    assert_eq!(label(0), "C1 100 N");
    assert!(
        label(2).starts_with("C3 ") && label(2).ends_with(" N slack"),
        "{}",
        label(2)
    );
    assert!(label(5).ends_with("near limit"), "{}", label(5));
    assert!(scene.entities[5].lines[0].thickness > scene.entities[0].lines[0].thickness);
    let meta = |i: usize, k: &str| {
        scene.entities[i]
            .metadata
            .iter()
            .find(|m| m.key == k)
            .map(|m| m.value.clone())
    };
    assert_eq!(meta(2, "state").as_deref(), Some("slack"));
    assert_eq!(meta(0, "tension_source").as_deref(), Some("measured"));
}

#[test]
fn without_measured_tensions_the_commanded_ones_are_shown() {
    let mut t = sample(
        Vector3::new(2.0, 1.75, 1.6),
        &Matrix3::identity(),
        [0.0; N_CABLES],
    );
    t.flags &= !Telemetry::TENSIONS_MEASURED_VALID;
    t.tensions = [77.0; N_CABLES];
    let scene = SceneBuilder::new(&robot()).cables(&t, 1);
    assert_eq!(scene.entities[0].texts[0].text, "C1 77 N");
}

#[test]
fn the_plate_is_a_solid_holding_every_anchor_and_the_wheels_touch_the_sphere() {
    let robot = robot();
    let fixed = SceneBuilder::new(&robot).fixed(1);
    let plate = fixed.entities.iter().find(|e| e.id == "plate").unwrap();
    assert_eq!(plate.frame_id, PLATE);
    assert!(plate.frame_locked);
    let disk = &plate.cylinders[0];
    let size = vec_of(disk.size.as_ref().unwrap());
    let centre = vec_of(disk.pose.as_ref().unwrap().position.as_ref().unwrap());
    for b in &robot.anchor_candidates {
        assert!(b.xy().norm() <= size.x / 2.0 + 1e-12);
        assert!((b.z - centre.z).abs() <= size.z / 2.0 + 1e-12);
    }
    assert_eq!(plate.spheres.len(), N_CABLES, "one marker per used anchor");
    let w = &robot.wrist.params;
    let wheels = &plate.cylinders[1..];
    assert_eq!(wheels.len(), 3);
    for c in wheels {
        let pose = c.pose.as_ref().unwrap();
        let at = vec_of(pose.position.as_ref().unwrap());
        let radius = c.size.as_ref().unwrap().x / 2.0;
        // The wheel's rim touches the sphere: centre distance r_s + r_o, and the wheel's
        // axle (its z) is tangent to the sphere there.
        assert!(((at - w.center).norm() - (w.sphere_radius + radius)).abs() < 1e-12);
        let axle = q_matrix(pose.orientation.as_ref().unwrap())
            .column(2)
            .into_owned();
        assert!(axle.dot(&(at - w.center).normalize()).abs() < 1e-9);
    }
    let sphere = fixed.entities.iter().find(|e| e.id == "sphere").unwrap();
    assert_eq!(sphere.frame_id, SPHERE);
    assert_eq!(sphere.spheres[0].size.as_ref().unwrap().x, 2.0 * w.sphere_radius);
    assert_eq!(sphere.arrows.len(), 3, "three axes show the sphere's orientation");
}

#[test]
fn the_fixed_scene_has_the_frame_pulleys_and_the_workspace_box() {
    let robot = robot();
    let fixed = SceneBuilder::new(&robot).fixed(1);
    let ids: Vec<&str> = fixed.entities.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(ids, ["frame", "workspace", "tension-scale", "plate", "sphere"]);
    let frame = &fixed.entities[0];
    assert_eq!(frame.cubes.len(), 4, "one post per corner of the default frame");
    assert_eq!(frame.spheres.len(), 8, "one pulley per exit point");
    let ws = &fixed.entities[1].lines[0];
    assert_eq!(ws.points.len(), 24, "twelve edges");
    for p in &ws.points {
        let p = point(p);
        for k in 0..3 {
            assert!(p[k] == robot.workspace_min[k] || p[k] == robot.workspace_max[k]);
        }
    }
}
