//! `cdpr arrange --objective equilibrium`, `--refine` and `--plate-scale` as a user runs them, and
//! their refusals of bad flag values.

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

/// `N_S` that `cdpr workspace` reports for the config `cfg` with `args` (output under `out`).
fn workspace_n_s(cfg: &std::path::Path, out: &std::path::Path, args: &[&str]) -> Value {
    let ws = out.join("ws");
    let base = [
        "workspace",
        "--config",
        cfg.to_str().unwrap(),
        "--json",
        "--out",
        ws.to_str().unwrap(),
    ];
    let w = cdpr(&[&base[..], args].concat());
    assert!(w.status.success(), "{}", String::from_utf8_lossy(&w.stderr));
    let wj: Value = serde_json::from_slice(&w.stdout).unwrap();
    wj["n_s"].clone()
}

const LIFTING: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/lifting-loops.toml");

/// The equilibrium objective on a tiny grid and a fixed subset: ranked results, pictures,
/// and a written config whose equilibrium workspace is the count the search reported.
#[test]
fn equilibrium_objective_ranks_and_the_written_config_agrees() {
    let out = tmp("arr-eq");
    let cfg = out.join("best.toml");
    let o = cdpr(&[
        "arrange",
        "--config",
        LIFTING,
        "--objective",
        "equilibrium",
        "--max-tilt",
        "60",
        "--grid",
        "1,1,1",
        "--sample",
        "16",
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
    assert_eq!(j["objective"], "equilibrium");
    assert_eq!(j["max_tilt_deg"], 60.0);
    assert_eq!(
        (j["searched"].as_u64(), j["examined"].as_u64()),
        (Some(16), Some(16))
    );
    assert_eq!(j["points"], 8);
    let top = j["top"].as_array().unwrap();
    assert_eq!(top.len(), 3);
    assert!(top[0]["n_s"].as_u64() >= top[1]["n_s"].as_u64());
    assert!(top[1]["n_s"].as_u64() >= top[2]["n_s"].as_u64());
    assert_eq!(j["best"]["n_s"], top[0]["n_s"]);
    if j["best"]["n_s"].as_u64().unwrap() > 0 {
        assert!(j["best"]["tilt_deg_max"].as_f64().unwrap() <= 60.0);
    }
    for f in ["results.json", "best-arrangement.png", "best-workspace.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let n_s = workspace_n_s(
        &cfg,
        &out,
        &["--mode", "equilibrium", "--max-tilt", "60", "--grid", "1,1,1"],
    );
    assert_eq!(n_s, top[0]["n_s"]);
    let text = std::fs::read_to_string(&cfg).unwrap();
    assert!(text.contains("--objective equilibrium --max-tilt 60"));
    let _ = std::fs::remove_dir_all(&out);
}

/// `--refine`: climbs from the search's best and from the config's own arrangement; each
/// ends no lower than it started, at a local optimum; the overall best is what the pictures
/// and the written config use, and the written config's workspace is that count.
#[test]
fn refine_climbs_and_the_written_config_has_the_count_reported() {
    let out = tmp("arr-refine");
    let cfg = out.join("best.toml");
    let o = cdpr(&[
        "arrange",
        "--grid",
        "2,2,2",
        "--sample",
        "8",
        "--top",
        "2",
        "--refine",
        "1",
        "--json",
        "--out",
        out.to_str().unwrap(),
        "--write-config",
        cfg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    let climbs = j["refine"].as_array().unwrap();
    assert_eq!(climbs.len(), 2, "the search's best and the config's own");
    assert_eq!(climbs[0]["start"]["id"], j["top"][0]["id"]);
    assert_eq!(climbs[1]["start"]["id"], j["current"]["id"]);
    let mut best = j["top"][0]["n_s"].as_u64().unwrap();
    for c in climbs {
        assert_eq!(c["local_optimum"], true);
        assert!(c["best"]["n_s"].as_u64() >= c["start"]["n_s"].as_u64());
        best = best.max(c["best"]["n_s"].as_u64().unwrap());
    }
    assert_eq!(j["best"]["n_s"].as_u64(), Some(best));
    assert_eq!(
        workspace_n_s(&cfg, &out, &["--grid", "2,2,2"]).as_u64(),
        Some(best)
    );
    let text = std::fs::read_to_string(&cfg).unwrap();
    assert!(text.contains("--sample 8 --refine 1"), "{text}");
    let _ = std::fs::remove_dir_all(&out);
}

/// `--plate-scale`: one study per factor, JSON and table; the unscaled plate's row agrees
/// with the default.
#[test]
fn plate_scale_reports_every_factor() {
    let out = tmp("arr-scale");
    let args = [
        "arrange",
        "--plate-scale",
        "1,1.5",
        "--grid",
        "2,2,2",
        "--sample",
        "40",
        "--top",
        "2",
        "--out",
        out.to_str().unwrap(),
    ];
    let o = cdpr(&[&args[..], &["--json"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = j["scales"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(
        (rows[0]["scale"].as_f64(), rows[1]["scale"].as_f64()),
        (Some(1.0), Some(1.5))
    );
    let r0 = rows[0]["anchor_radius_max"].as_f64().unwrap();
    let r1 = rows[1]["anchor_radius_max"].as_f64().unwrap();
    assert!((r1 - 1.5 * r0).abs() < 1e-9);
    assert_eq!(rows[0]["current"]["n_s"], j["default"]["n_s"]);
    for r in rows {
        assert!(r["best"]["n_s"].as_u64() >= r["top"][1]["n_s"].as_u64());
        assert_eq!(r["best"]["n_s"], r["top"][0]["n_s"]);
        assert_eq!(r["best"]["cables"].as_array().unwrap().len(), 8);
        assert!(std::path::Path::new(r["picture"].as_str().unwrap()).exists());
    }
    let h = cdpr(&args);
    assert!(h.status.success());
    let text = String::from_utf8_lossy(&h.stdout);
    assert!(text.contains("scale") && text.contains("default"), "{text}");
    assert_eq!(
        text.lines().filter(|l| l.trim_start().starts_with("x1")).count(),
        2,
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn arrange_refuses_bad_flag_values() {
    for (args, msg) in [
        (
            vec!["--objective", "tilt"],
            "unknown objective `tilt` (expected `workspace` or `equilibrium`)",
        ),
        (
            vec!["--max-tilt", "10"],
            "--max-tilt: only with --objective equilibrium",
        ),
        (
            vec!["--objective", "equilibrium", "--max-tilt", "0"],
            "--max-tilt: must be a number of degrees in (0, 180]",
        ),
        (
            vec!["--objective", "equilibrium", "--max-tilt", "200"],
            "--max-tilt: must be a number of degrees in (0, 180]",
        ),
        (
            vec!["--plate-scale", "1,0"],
            "--plate-scale: every factor must be a positive number, got `0`",
        ),
        (
            vec!["--plate-scale", "1,wide"],
            "--plate-scale: `wide` is not a number",
        ),
        (
            vec!["--plate-scale", "2", "--write-config", "x.toml"],
            "--write-config: not with --plate-scale",
        ),
        (vec!["--sample", "0"], "--sample: must be at least 1"),
        (
            vec!["--objective", "equilibrium", "--mode", "full"],
            "--mode: only with --objective workspace",
        ),
    ] {
        let o = cdpr(&[&["arrange", "--grid", "1,1,1"][..], &args[..]].concat());
        assert!(!o.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(msg), "{args:?}: {err}");
    }
}
