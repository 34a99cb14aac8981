//! Trajectory tests: the time law, every shipped file's invariants (continuity at joins,
//! velocity = derivative of position, ω integrates to the stated angles, exact orientation
//! target) and every invalid example's message.

use super::*;
use crate::geometry::rotation::{exp_so3, theta_e};
use std::path::{Path, PathBuf};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/trajectories")
}

fn toml_files(d: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

fn all() -> Vec<Trajectory> {
    let files = toml_files(&dir());
    assert!(files.len() >= 3, "the trajectory files are missing");
    files
        .iter()
        .map(|f| Trajectory::load(f).unwrap_or_else(|e| panic!("{e}")))
        .collect()
}

fn load(name: &str) -> Trajectory {
    Trajectory::load(&dir().join(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// Rotation vector of a rotation matrix (angle < pi): for comparing orientations.
fn log_angle(r: &Matrix3) -> f64 {
    theta_e(r)
}

#[test]
fn quintic_boundary_values_and_derivatives() {
    assert_eq!(quintic(0.0), (0.0, 0.0, 0.0));
    let (s, ds, dds) = quintic(1.0);
    assert_eq!((s, ds, dds), (1.0, 0.0, 0.0));
    let (s, ds, dds) = quintic(0.5);
    assert!((s - 0.5).abs() < 1e-15 && (ds - QUINTIC_PEAK_RATE).abs() < 1e-15 && dds.abs() < 1e-15);
    // Derivatives agree with central differences.
    let h = 1e-6;
    for i in 1..100 {
        let t = i as f64 / 100.0;
        let (_, ds, dds) = quintic(t);
        let fd1 = (quintic(t + h).0 - quintic(t - h).0) / (2.0 * h);
        let fd2 = (quintic(t + h).1 - quintic(t - h).1) / (2.0 * h);
        assert!((fd1 - ds).abs() < 1e-8 && (fd2 - dds).abs() < 1e-7, "tau {t}");
        // Monotone progress: the plate never leaves its straight segment.
        assert!(ds >= 0.0);
    }
    // Clamped outside [0, 1].
    assert_eq!(quintic(-1.0), (0.0, 0.0, 0.0));
    assert_eq!(quintic(2.0).0, 1.0);
}

#[test]
fn every_file_is_continuous_at_the_joins() {
    for tr in all() {
        let eps = 1e-9;
        for tj in tr.joins() {
            let (a, b) = (tr.sample(tj - eps), tr.sample(tj + eps));
            let o = &tr.origin;
            assert!((a.plate_position - b.plate_position).norm() < 1e-8, "{o} t={tj}");
            assert!((a.plate_velocity - b.plate_velocity).norm() < 1e-8, "{o} t={tj}");
            assert!((a.sphere_omega - b.sphere_omega).norm() < 1e-8, "{o} t={tj}");
            // Zero rates at every join (the quintic law rests at both ends).
            let s = tr.sample(tj);
            assert!(
                s.plate_velocity.norm() < 1e-15 && s.sphere_omega.norm() < 1e-15,
                "{o} t={tj}"
            );
            assert!(s.plate_acceleration.norm() < 1e-15 && s.sphere_omega_dot.norm() < 1e-15);
            let dr = a.sphere_orientation_target.transpose() * b.sphere_orientation_target;
            assert!(log_angle(&dr) < 1e-7, "{o} t={tj}");
        }
    }
}

#[test]
fn every_file_velocity_is_the_derivative_of_position() {
    for tr in all() {
        let h = 1e-5;
        let n = 2000;
        for i in 1..n {
            let t = tr.duration() * i as f64 / n as f64;
            let s = tr.sample(t);
            let (a, b) = (tr.sample(t - h), tr.sample(t + h));
            let v = (b.plate_position - a.plate_position) / (2.0 * h);
            let acc = (b.plate_velocity - a.plate_velocity) / (2.0 * h);
            let wd = (b.sphere_omega - a.sphere_omega) / (2.0 * h);
            let o = &tr.origin;
            assert!((v - s.plate_velocity).norm() < 1e-6, "{o} t={t}");
            // The jerk jumps at joins (the quintic law only makes acceleration continuous), so
            // a central difference of a rate straddling a join is off by ~jerk·h/4.
            assert!((acc - s.plate_acceleration).norm() < 1e-4, "{o} t={t}");
            assert!((wd - s.sphere_omega_dot).norm() < 1e-4, "{o} t={t}");
            // ω is the derivative of the orientation target: R(t+h) R(t-h)^T = exp(2h ω).
            let dr = b.sphere_orientation_target * a.sphere_orientation_target.transpose();
            let pred = exp_so3(&(s.sphere_omega * 2.0 * h));
            assert!((dr - pred).norm() < 1e-9, "{o} t={t}");
        }
    }
}

#[test]
fn every_file_omega_integrates_to_the_stated_angles() {
    for tr in all() {
        for (k, seg) in tr.segments.iter().enumerate() {
            // Simpson's rule on ω over the segment (a quartic in t): with 1000 panels the
            // quadrature error is ~1e-11 rad.
            let n = 1000;
            let h = seg.duration / n as f64;
            let mut int = Vector3::zeros();
            for i in 0..=n {
                // Sample strictly inside the segment so the join goes to this segment.
                let t = seg.t0 + (i as f64 * h).clamp(1e-12, seg.duration - 1e-12);
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                int += tr.sample(t).sphere_omega * w;
            }
            int *= h / 3.0;
            let want = seg.sphere_axis * seg.sphere_angle;
            assert!(
                (int - want).norm() < 1e-9,
                "{} segment {k}: {int} vs {want}",
                tr.origin
            );
            // Orientation target at the end equals exp(axis angle) times the start.
            let end = tr
                .sample(seg.t0 + seg.duration * (1.0 - 1e-15))
                .sphere_orientation_target;
            let pred = exp_so3(&want) * seg.sphere_r0;
            assert!((end - pred).norm() < 1e-9, "{} segment {k}", tr.origin);
        }
        let last = tr.sample(tr.duration() + 5.0);
        assert!((last.sphere_orientation_target - tr.sphere_end).norm() < 1e-12);
        assert_eq!(last.segment, tr.segments.len() - 1);
        assert_eq!(last.sphere_omega, Vector3::zeros());
    }
}

#[test]
fn every_file_stays_inside_the_default_workspace() {
    let robot = crate::Robot::default_robot();
    for tr in all() {
        let (lo, hi) = tr.position_bounds();
        for k in 0..3 {
            assert!(
                lo[k] >= robot.workspace_min[k] && hi[k] <= robot.workspace_max[k],
                "{}",
                tr.origin
            );
        }
    }
}

#[test]
fn trajectory1_is_sphere_rotations_about_each_axis_on_the_support() {
    let tr = load("trajectory1.toml");
    assert!(tr.segments.iter().all(|s| s.on_support));
    let (lo, hi) = tr.position_bounds();
    assert_eq!(lo, hi, "the plate never moves");
    // Rotations about x0, y0 and z0 appear, each +90 then -90: the sphere ends where it began.
    for axis in [Vector3::x(), Vector3::y(), Vector3::z()] {
        let net: f64 = tr
            .segments
            .iter()
            .filter(|s| s.sphere_axis == axis)
            .map(|s| s.sphere_angle)
            .sum();
        let moves = tr.segments.iter().filter(|s| s.sphere_axis == axis).count();
        assert_eq!(moves, 2);
        assert!(net.abs() < 1e-15);
    }
    assert!(log_angle(&tr.sphere_end) < 1e-12);
    let s = tr.sample(1.5);
    assert!(s.on_support && s.plate_velocity == Vector3::zeros());
    assert!(s.sphere_omega.x > 0.5 && s.sphere_omega.y == 0.0 && s.sphere_omega.z == 0.0);
}

#[test]
fn trajectory2_is_four_straight_legs_with_a_still_sphere() {
    let tr = load("trajectory2.toml");
    assert_eq!(tr.segments.len(), 4);
    for s in &tr.segments {
        assert!(!s.sphere_moves() && !s.on_support);
        let d = s.p1 - s.p0;
        assert!(d.norm() >= 0.5 && d.norm() <= 0.8);
        assert_eq!(d.z, 0.0);
    }
    assert_eq!(tr.segments[3].p1, tr.segments[0].p0, "the square closes");
    for i in 0..=400 {
        assert_eq!(tr.sample(i as f64 * 0.04).sphere_omega, Vector3::zeros());
    }
}

#[test]
fn trajectory3_is_vertical_with_a_rotating_sphere() {
    let tr = load("trajectory3.toml");
    for s in &tr.segments {
        let d = s.p1 - s.p0;
        assert!(d.x == 0.0 && d.y == 0.0 && d.z.abs() > 0.1);
        assert!(s.sphere_moves());
    }
    // Half a turn about z0 at mid-stroke of the first segment: position and angle both at half.
    let s = tr.sample(2.5);
    assert!((s.plate_position.z - 1.65).abs() < 1e-12);
    let half = exp_so3(&(Vector3::z() * std::f64::consts::FRAC_PI_2));
    assert!((s.sphere_orientation_target - half).norm() < 1e-12);
}

#[test]
fn every_invalid_file_fails_with_its_message() {
    let files = toml_files(&dir().join("invalid"));
    assert!(files.len() >= 6, "the invalid examples are missing");
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: first line must be `# expect: <message>`", f.display()));
        let err = Trajectory::load(&f).expect_err(&format!("{} should be refused", f.display()));
        let msg = err.to_string();
        assert!(
            msg.contains(expect),
            "{}:\n  expected: {expect}\n  got:      {msg}",
            f.display()
        );
        assert!(msg.starts_with(&f.display().to_string()), "{msg}");
    }
}

#[test]
fn sampling_is_clamped_and_tolerates_nan() {
    let tr = load("trajectory2.toml");
    let a = tr.sample(-3.0);
    let b = tr.sample(f64::NAN);
    assert_eq!(a, b);
    assert_eq!(a.t, 0.0);
    assert_eq!(a.plate_position, tr.segments[0].p0);
    assert_eq!(tr.sample(1e9).t, tr.duration());
    assert!((tr.duration() - 16.0).abs() < 1e-12);
}

#[test]
fn hold_and_zero_angle_segments() {
    let text = r#"
        [start]
        plate_position = [1.0, 1.0, 1.0]
        sphere_rpy_deg = [0.0, 0.0, 90.0]
        [[segments]]
        duration = 1.0
        [[segments]]
        duration = 2.0
        sphere = { axis = [0.0, 0.0, 2.0], angle_deg = 0.0 }
    "#;
    let tr = Trajectory::from_toml_str(text, "inline").unwrap();
    assert!(tr.segments.iter().all(|s| !s.sphere_moves() && s.p0 == s.p1));
    let s = tr.sample(2.0);
    assert_eq!(s.segment, 1);
    assert_eq!(s.plate_position, Vector3::new(1.0, 1.0, 1.0));
    let want = crate::geometry::rotation::rot_z(std::f64::consts::FRAC_PI_2);
    assert!((s.sphere_orientation_target - want).norm() < 1e-15);
}

#[test]
fn missing_file_is_an_io_error() {
    let err = Trajectory::load(Path::new("/nonexistent/t.toml")).unwrap_err();
    assert!(matches!(err, crate::ConfigError::Io { .. }));
}

#[test]
fn readme_example_loads() {
    let text = std::fs::read_to_string(dir().join("README.md")).unwrap();
    let block = text
        .split("```toml\n")
        .nth(1)
        .and_then(|s| s.split("```").next())
        .expect("README has a toml example");
    let tr = Trajectory::from_toml_str(block, "README.md").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(tr.segments.len(), 2);
    assert!((tr.duration() - 5.0).abs() < 1e-12);
    assert!((tr.sample(5.0).plate_position.z - 1.8).abs() < 1e-12);
}
