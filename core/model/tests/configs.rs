//! Every robot config in `configs/` loads; every file in `configs/invalid/` fails with the
//! message its first line promises (`# expect: ...`).

use cdpr_model::sim::SimParams;
use cdpr_model::{ConfigError, Robot};
use std::path::{Path, PathBuf};

fn configs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_robot_config_loads() {
    let files = toml_files(&configs_dir());
    assert!(files.iter().any(|p| p.ends_with("creator.toml")));
    for f in files {
        let r = Robot::load(&f).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.a.len(), 8);
        SimParams::load(&f).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn embedded_default_is_creator_toml() {
    let from_file = Robot::load(&configs_dir().join("creator.toml")).unwrap();
    let mut embedded = Robot::default_robot();
    embedded.name.clone_from(&from_file.name);
    assert_eq!(embedded, from_file);
    assert!((embedded.wrist.params.alpha - cdpr_model::geometry::wrist::isotropic_alpha()).abs() < 1e-12);
}

#[test]
fn every_invalid_config_fails_with_its_message() {
    let files = toml_files(&configs_dir().join("invalid"));
    assert!(files.len() >= 20, "the invalid examples are missing");
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: first line must be `# expect: <message>`", f.display()));
        // The robot and its plant's `[sim]` are validated by their own layers; a file is
        // refused by whichever finds the fault.
        let err = Robot::load(&f)
            .and_then(|_| SimParams::load(&f))
            .expect_err(&format!("{} should be refused", f.display()));
        let msg = err.to_string();
        assert!(
            msg.contains(expect),
            "{}:\n  expected: {expect}\n  got:      {msg}",
            f.display()
        );
        // Every message names the file it came from.
        assert!(msg.starts_with(&f.display().to_string()), "{msg}");
    }
}

#[test]
fn missing_file_is_an_io_error() {
    let err = Robot::load(Path::new("/nonexistent/robot.toml")).unwrap_err();
    assert!(matches!(err, ConfigError::Io { .. }));
    assert!(err.to_string().contains("/nonexistent/robot.toml: cannot read"));
}

#[test]
fn arrangement_change_moves_the_loops_with_the_anchors() {
    let r = Robot::default_robot();
    // Work from the loop structure, whatever arrangement the config uses.
    let [i, j] = r.loops[0];
    let single = (0..8)
        .find(|c| !r.loops.iter().flatten().any(|x| x == c))
        .unwrap();
    let mut arr = r.arrangement;
    arr.anchor.swap(i, j); // loop 1's strands trade anchors: the + strand is now cable j
    let r2 = r.with_arrangement(arr).unwrap();
    assert_eq!(r2.loops[0], [j, i]);
    assert_eq!(r2.a[i], r.exit_points[arr.exit[i]]);
    // Loops follow the anchors: the single cable moved onto loop 1's + point joins loop 1.
    let mut moved = r.arrangement;
    moved.anchor.swap(i, single);
    assert_eq!(r.with_arrangement(moved).unwrap().loops[0], [single, j]);
    // A loop point left without a cable is refused.
    let mut bad = r.arrangement;
    let free = (0..15)
        .find(|a| !r.arrangement.anchor.contains(a) && !r.loop_points.iter().flatten().any(|p| p == a));
    bad.anchor[i] = free.unwrap();
    let (field, reason) = r.with_arrangement(bad).unwrap_err();
    assert_eq!(field, "cables");
    let lp = r.loop_points[0];
    assert!(
        reason.contains(&format!(
            "loop 1 needs cables on both R{} and R{}",
            lp[0] + 1,
            lp[1] + 1
        )),
        "{reason}"
    );
}

#[test]
fn creator_sim_section_spells_out_the_defaults() {
    let text = cdpr_model::geometry::config::DEFAULT_CONFIG_TOML;
    let cut = text.find("[sim]").expect("creator.toml has a [sim] section");
    let without = SimParams::from_toml_str(&text[..cut], "creator without [sim]").unwrap();
    assert_eq!(without, SimParams::default_robot());
    assert_eq!(without, SimParams::default());
}
