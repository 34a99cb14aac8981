//! `cdpr pose` as a user runs it: JSON keys and their consistency, tables, bad input.

use serde_json::Value;
use std::process::Command;

fn cdpr(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args(args)
        .output()
        .expect("run cdpr")
}

fn json(args: &[&str]) -> Value {
    let out = cdpr(args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

fn v3(v: &Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

#[test]
fn json_has_every_key_and_is_self_consistent() {
    let j = json(&["pose", "--position", "1.5,2,1.2", "--rpy", "10,-5,30", "--json"]);
    for k in [
        "position",
        "rotation",
        "exit_points",
        "anchor_points",
        "loops",
        "wrist",
        "mass",
        "center_of_mass",
        "gravity",
        "tension_limits",
        "lengths",
        "unit_vectors",
        "wrench_matrix",
        "gravity_wrench",
        "wrist_jacobian",
        "motor_coordinates",
        "theta_e",
    ] {
        assert!(j.get(k).is_some(), "missing key {k}");
    }
    for k in [
        "sphere_radius",
        "omniwheel_radius",
        "drum_radius",
        "alpha",
        "beta",
        "gamma",
    ] {
        assert!(j["wrist"].get(k).is_some(), "missing wrist.{k}");
    }
    // Recompute the lengths from the printed geometry: l_i = a_i - p - R b_i.
    let p = v3(&j["position"]);
    let r: Vec<[f64; 3]> = j["rotation"].as_array().unwrap().iter().map(v3).collect();
    for i in 0..8 {
        let a = v3(&j["exit_points"][i]);
        let b = v3(&j["anchor_points"][i]);
        let mut l = [0.0; 3];
        for row in 0..3 {
            l[row] = a[row] - p[row] - (0..3).map(|c| r[row][c] * b[c]).sum::<f64>();
        }
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        assert!((n - j["lengths"][i].as_f64().unwrap()).abs() < 1e-9);
        // Force rows of W are the unit vectors.
        for row in 0..3 {
            let w = j["wrench_matrix"][row][i].as_f64().unwrap();
            assert!((w - l[row] / n).abs() < 1e-9);
        }
    }
    // Wheel angles 0: motor coordinates are the lengths.
    assert_eq!(j["motor_coordinates"], j["lengths"]);
    // The gravity wrench's force is the weight, pointing down.
    let weight = j["mass"].as_f64().unwrap() * j["gravity"].as_f64().unwrap();
    assert!((j["gravity_wrench"][2].as_f64().unwrap() + weight).abs() < 1e-9);
    assert_eq!(j["wrench_matrix"].as_array().unwrap().len(), 9);
    assert_eq!(j["loops"].as_array().unwrap().len(), 3);
    // theta_e of roll 10, pitch -5, yaw 30 deg is the rotation angle: non-zero, radians.
    let th = j["theta_e"].as_f64().unwrap();
    assert!(th > 0.1 && th < 1.0);
}

#[test]
fn human_output_has_the_tables() {
    let out = cdpr(&["pose", "--position", "2,1.75,2"]);
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "cable  exit  anchor",
        "wrench matrix W",
        "wrist Jacobian J_w",
        "condition numbers",
        "theta_e",
    ] {
        assert!(s.contains(needle), "missing {needle} in\n{s}");
    }
}

#[test]
fn bad_input_exits_non_zero_with_a_clear_message() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["pose", "--position", "1,2"],
            "--position: expected 3 comma-separated numbers",
        ),
        (
            &["pose", "--position", "1,abc,2"],
            "--position: `abc` is not a number",
        ),
        (
            &["pose", "--position", "1,NaN,2"],
            "--position: `NaN` is not a finite number",
        ),
        (
            &["pose", "--position", "1,2,3", "--rpy", "0,0,inf"],
            "--rpy: `inf` is not a finite number",
        ),
        (
            &["pose", "--position", "1,1,1", "--config", "/nonexistent.toml"],
            "/nonexistent.toml: cannot read",
        ),
    ];
    for (args, msg) in cases {
        let out = cdpr(args);
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(msg), "{args:?}: expected `{msg}` in `{err}`");
        assert!(out.stdout.is_empty(), "nothing on stdout when refused");
    }
}

#[test]
fn a_pose_with_a_zero_length_cable_is_refused() {
    // Put anchor 1 exactly on exit point 1 (R = I): p = a_1 - b_1.
    let j = json(&["pose", "--position", "2,1.75,2", "--json"]);
    let (a, b) = (v3(&j["exit_points"][0]), v3(&j["anchor_points"][0]));
    let p = format!("{},{},{}", a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    let out = cdpr(&["pose", "--position", &p]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cable 1: zero length"), "{err}");
}

#[test]
fn invalid_config_is_refused_by_the_binary_too() {
    let f = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/invalid/singular_wrist.toml");
    let out = cdpr(&["pose", "--position", "1,1,1", "--config", f]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("singular wrist"));
}

/// `--equilibrium`: the settled pose really has the commanded cable lengths (taut cables),
/// and the weight is carried with no cable pushing.
#[test]
fn equilibrium_settled_pose_meets_the_commanded_lengths() {
    let j = json(&["pose", "--position", "2,1.75,2", "--equilibrium", "--json"]);
    let e = &j["equilibrium"];
    let s = &e["settled"];
    assert!(s["converged"].as_bool().unwrap(), "{s}");
    let q: Vec<f64> = e["q_identity"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    // q at R = I is the plain length vector at the position.
    assert_eq!(e["q_identity"], j["lengths"]);
    let p = v3(&s["position"]);
    let rpy = v3(&s["rpy"]);
    let at = json(&[
        "pose",
        "--position",
        &format!("{},{},{}", p[0], p[1], p[2]),
        "--rpy",
        &format!(
            "{},{},{}",
            rpy[0].to_degrees(),
            rpy[1].to_degrees(),
            rpy[2].to_degrees()
        ),
        "--json",
    ]);
    let l: Vec<f64> = at["lengths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let slack: Vec<bool> = s["slack"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_bool().unwrap())
        .collect();
    let t: Vec<f64> = s["tensions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let loops: Vec<[usize; 2]> = j["loops"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_u64().unwrap() as usize, p[1].as_u64().unwrap() as usize])
        .collect();
    let in_loop = |c: usize| loops.iter().any(|p| p.contains(&c));
    for c in 0..8 {
        assert!(t[c] >= 0.0, "cable {c} pushes");
        if slack[c] {
            assert_eq!(t[c], 0.0);
            continue;
        }
        if !in_loop(c) {
            assert!(
                (l[c] - q[c]).abs() < 1e-6,
                "single cable {c}: {} vs {}",
                l[c],
                q[c]
            );
        }
    }
    // A loop whose strands are both taut keeps its total length (the drum only moves cable
    // from one strand to the other).
    for [a, b] in loops {
        if !slack[a] && !slack[b] {
            assert!((l[a] + l[b] - q[a] - q[b]).abs() < 1e-6);
        }
    }
    assert!(e["inverse"]["theta_e"].as_f64().unwrap() >= 0.0);
}

/// A position outside the frame, or outside the config's workspace box, is answered (the
/// model is defined there) but with a warning that it is no place for the plate.
#[test]
fn a_position_outside_the_frame_or_the_workspace_box_is_warned_about() {
    let err = |p: &str| String::from_utf8_lossy(&cdpr(&["pose", "--position", p]).stderr).into_owned();
    let e = err("100,1,1");
    assert!(
        e.contains("warning: position [100.000, 1.000, 1.000] is outside the frame"),
        "{e}"
    );
    let e = err("0.1,1.75,1.6");
    assert!(e.contains("is outside the workspace box"), "{e}");
    let e = err("2,1.75,1.6");
    assert!(!e.contains("is outside"), "{e}");
}
