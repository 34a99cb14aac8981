//! The committed schemas of the design results (`configs/schemas/design/`) equal the ones
//! generated from the report types, and a real report has every field its schema requires.

use std::path::PathBuf;

const REGENERATE: &str = "UPDATE_SCHEMAS=1 cargo test --workspace --test schemas";

fn dir() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/schemas/design"
    ))
}

fn contents(v: &serde_json::Value) -> String {
    let mut s = serde_json::to_string_pretty(v).unwrap();
    s.push('\n');
    s
}

#[test]
fn design_schemas_match_committed() {
    let update = std::env::var_os("UPDATE_SCHEMAS").is_some_and(|v| v == "1");
    let mut stale = Vec::new();
    let mut names = Vec::new();
    for (name, schema) in cdpr_design::study::schemas() {
        let path = dir().join(format!("{name}.schema.json"));
        names.push(format!("{name}.schema.json"));
        if update {
            std::fs::create_dir_all(dir()).unwrap();
            std::fs::write(&path, contents(&schema)).unwrap();
        } else if std::fs::read_to_string(&path).ok().as_deref() != Some(contents(&schema).as_str()) {
            stale.push(path.display().to_string());
        }
    }
    for entry in std::fs::read_dir(dir()).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if !names.contains(&name) {
            stale.push(format!("{name}: no type generates it"));
        }
    }
    assert!(
        stale.is_empty(),
        "stale design schemas: {stale:?}; regenerate with: {REGENERATE}"
    );
}

/// A real report has exactly the properties the schema lists, every required one among them.
#[test]
fn a_report_has_exactly_the_schema_properties() {
    use cdpr_design::arrange::search::{all_ids, Objective, SearchOptions};
    use cdpr_design::arrange::{Enumeration, SingleSet};
    use cdpr_design::study::{study, ArrangeReport, StudyHeader};
    use cdpr_design::workspace::Grid;
    use cdpr_model::tension::Mode;
    use cdpr_model::{Matrix3, Robot, Vector3};
    use std::sync::atomic::AtomicBool;

    let robot = Robot::default_robot();
    let e = Enumeration::new(&robot, SingleSet::Reduced);
    let ids: Vec<usize> = all_ids(e.len()).into_iter().step_by(20_000).collect();
    let opts = SearchOptions {
        grid: Grid::of(&robot, [1, 1, 1]),
        orientation: Matrix3::identity(),
        mode: Mode::Plate,
        m_ext: Vector3::zeros(),
        objective: Objective::Workspace,
        top_k: 3,
        prune: true,
    };
    let st = study(&robot, &e, &ids, &opts, &AtomicBool::new(false), 1, &|_| {}).unwrap();
    let header = StudyHeader::new(
        &robot,
        SingleSet::Reduced,
        &e,
        ids.len(),
        &opts,
        Mode::Plate,
        180.0,
    );
    let report = serde_json::to_value(ArrangeReport::new(header, &robot, &e, &st)).unwrap();
    has_exactly_the_schema_properties("ArrangeReport", &report);
    assert_eq!(report["searched"], ids.len());
    // One climb from the search's best, and one from the config's own if it is another.
    let climbs = report["refine"].as_array().unwrap().len();
    assert!((1..=2).contains(&climbs), "{climbs} climbs");
}

/// `report` (an object) has exactly the properties of the schema called `name`, every
/// required one among them.
fn has_exactly_the_schema_properties(name: &str, report: &serde_json::Value) {
    let schema = cdpr_design::study::schemas()
        .into_iter()
        .find(|(n, _)| *n == name)
        .unwrap()
        .1;
    let mut properties: Vec<&str> = schema["properties"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    let mut present: Vec<&str> = report.as_object().unwrap().keys().map(String::as_str).collect();
    properties.sort();
    present.sort();
    assert_eq!(present, properties, "{name}");
    for r in schema["required"].as_array().unwrap() {
        assert!(present.contains(&r.as_str().unwrap()), "{name}: {r} missing");
    }
}

/// The workspace summaries (`cdpr workspace`, both modes) against their schemas, on a
/// small grid of the default robot.
#[test]
fn workspace_reports_have_exactly_the_schema_properties() {
    use cdpr_design::report::{EquilibriumWorkspaceReport, WorkspaceReport};
    use cdpr_design::workspace::{evaluate, Grid};
    use cdpr_model::tension::{Method, Mode};
    use cdpr_model::{Matrix3, Robot, Vector3};

    let robot = Robot::default_robot();
    let grid = Grid::of(&robot, [2, 2, 2]);
    let r = Matrix3::identity();
    let s = evaluate(
        &robot,
        &grid,
        &r,
        Mode::Plate,
        Method::MinNorm,
        &Vector3::zeros(),
        |_| {},
    );
    let report = WorkspaceReport::new(&robot, Mode::Plate, Method::MinNorm, &grid, &r, &s, 0.1);
    let v = serde_json::to_value(&report).unwrap();
    has_exactly_the_schema_properties("WorkspaceReport", &v);
    assert_eq!(v["points"], 27);
    assert_eq!(v["n_s"], s.feasible);
    assert_eq!(v["mode"], "plate");

    let mut pts = Vec::new();
    let n_s =
        cdpr_design::equilibrium::workspace::evaluate(&robot, &grid, 20f64.to_radians(), |p| pts.push(*p));
    let report = EquilibriumWorkspaceReport::new(&robot, &grid, 20.0, &pts, n_s, 0.1);
    let v = serde_json::to_value(&report).unwrap();
    has_exactly_the_schema_properties("EquilibriumWorkspaceReport", &v);
    assert_eq!(v["n_s"], n_s);
    assert_eq!(report.points, pts.len());
    assert!(report.stable <= report.balanced && n_s <= report.stable);
}
