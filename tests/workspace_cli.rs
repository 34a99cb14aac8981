//! `cdpr workspace` and `cdpr arrange` as a user runs them: files written, summaries
//! consistent with the CSV, the written config loading with the best arrangement.

use serde_json::Value;
use std::path::PathBuf;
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

#[test]
fn workspace_writes_csv_json_png_that_agree() {
    let out = tmp("ws");
    let o = cdpr(&[
        "workspace",
        "--grid",
        "4,3,2",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["points"], 5 * 4 * 3);
    let csv = std::fs::read_to_string(out.join("workspace.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 60);
    let feasible = rows.iter().filter(|r| r.split(',').nth(4) == Some("1")).count();
    assert_eq!(j["n_s"].as_u64().unwrap() as usize, feasible);
    assert!((j["r_s"].as_f64().unwrap() - feasible as f64 / 60.0).abs() < 1e-12);
    let png = std::fs::read(out.join("workspace.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let file: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(file, j);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn workspace_refuses_bad_grids_and_modes() {
    for (args, msg) in [
        (
            vec!["workspace", "--grid", "4,0,2"],
            "--grid: every value must be at least 1",
        ),
        (vec!["workspace", "--grid", "4,2"], "--grid: expected 3"),
        (vec!["workspace", "--mode", "sideways"], "sideways"),
    ] {
        let o = cdpr(&args);
        assert!(!o.status.success());
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(msg),
            "{:?}: {}",
            args,
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

#[test]
fn arrange_finds_and_writes_the_best_arrangement() {
    let out = tmp("arr");
    let cfg = out.join("best.toml");
    let o = cdpr(&[
        "arrange",
        "--grid",
        "2,2,2",
        "--top",
        "3",
        "--json",
        "--out",
        out.to_str().unwrap(),
        "--write-config",
        cfg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["arrangements"], 120_960);
    assert_eq!(j["examined"], 120_960);
    let top = j["top"].as_array().unwrap();
    assert_eq!(top.len(), 3);
    assert!(top[0]["n_s"].as_u64() >= top[1]["n_s"].as_u64());
    assert!(
        top[0]["n_s"].as_u64() >= j["current"]["n_s"].as_u64(),
        "the config's own arrangement is one of those searched"
    );
    for f in ["results.json", "best-arrangement.png", "best-workspace.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
    // The written config loads and its workspace is what the search said.
    let w = cdpr(&[
        "workspace",
        "--config",
        cfg.to_str().unwrap(),
        "--grid",
        "2,2,2",
        "--json",
        "--out",
        out.join("ws").to_str().unwrap(),
    ]);
    assert!(w.status.success(), "{}", String::from_utf8_lossy(&w.stderr));
    let wj: Value = serde_json::from_slice(&w.stdout).unwrap();
    assert_eq!(wj["n_s"], top[0]["n_s"]);
    let text = std::fs::read_to_string(&cfg).unwrap();
    assert!(text.contains("Arrangement found by `cdpr arrange"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn equilibrium_workspace_counts_stable_confirmed_points() {
    let out = tmp("eqws");
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/lifting-loops.toml");
    let o = cdpr(&[
        "workspace",
        "--mode",
        "equilibrium",
        "--config",
        cfg,
        "--grid",
        "2,2,2",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["mode"], "equilibrium");
    assert_eq!(j["points"], 27);
    let n_s = j["n_s"].as_u64().unwrap();
    assert!(n_s <= j["stable"].as_u64().unwrap() && j["stable"].as_u64() <= j["balanced"].as_u64());
    let csv = std::fs::read_to_string(out.join("workspace.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 27);
    // feasible = stable and confirmed; feasible rows carry a tilt.
    for r in &rows {
        if r[4] == "1" {
            assert_eq!((r[7], r[8]), ("1", "1"));
            assert!(r[5].parse::<f64>().unwrap() >= 0.0);
        }
    }
    assert_eq!(rows.iter().filter(|r| r[4] == "1").count() as u64, n_s);
    let bad = cdpr(&[
        "workspace",
        "--mode",
        "equilibrium",
        "--max-tilt",
        "0",
        "--grid",
        "1,1,1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--max-tilt"));
    let _ = std::fs::remove_dir_all(&out);
}
