//! `cdpr simulate` as a user runs it: every shipped trajectory with both controllers, the
//! files it writes and what must hold in them whatever the physics does (row counts, finite
//! values, the desired rates being the trajectory's), and clear errors for bad input.

use cdpr_model::control::trajectory::Trajectory;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn cdpr(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args(args)
        .output()
        .expect("run cdpr")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cdpr-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn trajectories() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/trajectories")
}

const KEYS: [&str; 24] = [
    "robot",
    "trajectory",
    "controller",
    "rate_hz",
    "seed",
    "duration",
    "ticks",
    "rate_error_max_deg_s",
    "rate_error_rms_deg_s",
    "theta_e_max_deg",
    "theta_e_cmd_max_deg",
    "tension_margin_min",
    "slack_ticks",
    "slack_events",
    "forward_solves",
    "forward_warm_failures",
    "forward_failures",
    "unstable_ticks",
    "unstable_command_ticks",
    "held_commands",
    "invalid_commands",
    "slip_ticks",
    "wall_time_s",
    "realtime_factor",
];

/// Parses the CSV into its header and rows of numbers (`NaN` included).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().unwrap())
                .collect::<Vec<_>>()
        })
        .collect();
    (header, rows)
}

#[test]
fn simulate_every_trajectory_with_every_controller() {
    let rate = 200.0;
    for n in 1..=3 {
        let file = trajectories().join(format!("trajectory{n}.toml"));
        let tr = Trajectory::load(&file).unwrap();
        for controller in ["plain", "kinetostatic", "task"] {
            let out = tmp(&format!("sim{n}-{controller}"));
            let o = cdpr(&[
                "simulate",
                "--trajectory",
                file.to_str().unwrap(),
                "--controller",
                controller,
                "--rate",
                "200",
                "--json",
                "--out",
                out.to_str().unwrap(),
            ]);
            let what = format!("trajectory {n}, {controller}");
            assert!(
                o.status.success(),
                "{what}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let j: Value = serde_json::from_slice(&o.stdout).unwrap();
            for k in KEYS {
                assert!(j.get(k).is_some(), "{what}: summary lacks `{k}`");
            }
            assert_eq!(j["controller"], controller);
            let file_doc: Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
            assert_eq!(file_doc, j, "{what}: --json prints summary.json");
            for k in ["rate_error_max_deg_s", "rate_error_rms_deg_s"] {
                let v = j[k].as_array().unwrap();
                assert_eq!(v.len(), 3);
                assert!(
                    v.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)),
                    "{what}: {k} {v:?}"
                );
            }
            assert!(j["theta_e_max_deg"].as_f64().unwrap().is_finite());
            for k in ["center_error_max_mm", "orientation_error_max_deg"] {
                assert!(j[k].as_f64().is_some_and(f64::is_finite), "{what}: {k}");
            }
            for png in ["sphere_rates.png", "plate.png", "sphere.png"] {
                let b = std::fs::read(out.join(png)).unwrap();
                assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{what}: {png}");
            }

            let (header, rows) = read_csv(&out.join("signals.csv"));
            let ticks = (tr.duration() * rate).round() as usize + 1;
            assert_eq!(rows.len(), ticks, "{what}: one row per tick, t = 0 included");
            assert_eq!(j["ticks"].as_u64().unwrap() as usize, ticks);
            let col = |name: &str| header.iter().position(|h| h == name).unwrap();
            let (t, des) = (col("t"), col("omega_des_x"));
            let meas = col("omega_meas_x");
            let q = col("q_cmd_1");
            for (k, r) in rows.iter().enumerate() {
                assert_eq!(r.len(), header.len());
                assert_eq!(r[t], k as f64 / rate);
                let sp = tr.sample(r[t]);
                for a in 0..3 {
                    // Printed shortest-round-trip, so equal to the bit.
                    assert_eq!(r[des + a], sp.sphere_omega[a], "{what}: row {k}");
                    assert!(r[meas + a].is_finite(), "{what}: row {k}");
                }
                assert!(r[q..q + 8].iter().all(|x| x.is_finite()), "{what}: row {k}");
            }
            assert_eq!(rows.last().unwrap()[t], tr.duration());
            let _ = std::fs::remove_dir_all(&out);
        }
    }
}

#[test]
fn simulate_human_output_and_relative_paths() {
    let out = tmp("sim-human");
    let o = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "simulate",
            "--trajectory",
            "configs/trajectories/trajectory1.toml",
            "--rate",
            "100",
            "--no-noise",
            "--no-slip",
            "--seed",
            "3",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    for line in [
        "sphere rate error (deg/s)",
        "max theta_e",
        "min tension margin",
        "real time",
    ] {
        assert!(text.contains(line), "missing `{line}` in:\n{text}");
    }
    let j: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(j["seed"], 3);
    assert_eq!(j["noise"], false);
    assert_eq!(j["slip"], false);
    assert_eq!(j["slip_ticks"], 0);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn simulate_refuses_bad_input_naming_the_file() {
    let dir = tmp("sim-bad");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[start]\nplate_position = [2.0, 1.75, 1.2]\n[[segments]]\nduration = -1.0\n",
    )
    .unwrap();
    let missing = dir.join("missing.toml");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    for (args, msg) in [
        (
            vec!["simulate", "--trajectory", bad.to_str().unwrap(), "--out", out],
            format!("{}: segments[0].duration", bad.display()),
        ),
        (
            vec![
                "simulate",
                "--trajectory",
                missing.to_str().unwrap(),
                "--out",
                out,
            ],
            format!("{}: cannot read", missing.display()),
        ),
        (
            vec![
                "simulate",
                "--trajectory",
                bad.to_str().unwrap(),
                "--controller",
                "pid",
                "--out",
                out,
            ],
            "pid".to_string(),
        ),
    ] {
        let o = cdpr(&args);
        assert!(!o.status.success(), "{args:?} must fail");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&msg), "{args:?}: `{msg}` not in {err}");
    }
    let good = trajectories().join("trajectory1.toml");
    let o = cdpr(&[
        "simulate",
        "--trajectory",
        good.to_str().unwrap(),
        "--rate",
        "0",
        "--out",
        out,
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("rate must be a positive number"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_sequential_and_pipelined_write_the_same_results() {
    // The default run pipelines the controller on a second thread; `--sequential` does not.
    // The signals (printed shortest-round-trip, so to the bit) and every figure but the wall
    // time must agree.
    for (n, controller) in [(2, "kinetostatic"), (3, "plain")] {
        let file = trajectories().join(format!("trajectory{n}.toml"));
        let mut docs = Vec::new();
        let mut csvs = Vec::new();
        for mode in [None, Some("--sequential")] {
            let out = tmp(&format!("sim-mode{n}-{}", mode.is_some()));
            let mut args = vec![
                "simulate",
                "--trajectory",
                file.to_str().unwrap(),
                "--controller",
                controller,
                "--rate",
                "250",
                "--json",
                "--out",
                out.to_str().unwrap(),
            ];
            args.extend(mode);
            let o = cdpr(&args);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let mut j: Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(j["pipelined"], mode.is_none());
            let m = j.as_object_mut().unwrap();
            for k in ["pipelined", "wall_time_s", "realtime_factor", "files"] {
                m.remove(k);
            }
            docs.push(j);
            csvs.push(std::fs::read_to_string(out.join("signals.csv")).unwrap());
            let _ = std::fs::remove_dir_all(&out);
        }
        assert_eq!(docs[0], docs[1], "trajectory {n}, {controller}");
        assert!(csvs[0] == csvs[1], "trajectory {n}, {controller}: signals differ");
    }
}
