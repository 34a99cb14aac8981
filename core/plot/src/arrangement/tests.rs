//! Tests of the arrangement picture: files, colours, input errors, degenerate input.

use super::*;
use crate::render::render_rgb;
use crate::testutil::{count_near, png_size, temp_dir};
use cdpr_model::Robot;

struct Input {
    anchors: Vec<[f64; 3]>,
    loop_points: Vec<[usize; 2]>,
    exits: Vec<[f64; 3]>,
    exit: Vec<usize>,
    anchor: Vec<usize>,
    loops: Vec<[usize; 2]>,
}

/// The default robot's arrangement (`configs/creator.toml`).
fn default_input() -> Input {
    let r = Robot::default_robot();
    let v = |p: &cdpr_model::Vector3| [p.x, p.y, p.z];
    Input {
        anchors: r.anchor_candidates.iter().map(v).collect(),
        loop_points: r.loop_points.to_vec(),
        exits: r.exit_points.iter().map(v).collect(),
        exit: r.arrangement.exit.to_vec(),
        anchor: r.arrangement.anchor.to_vec(),
        loops: r.loops.to_vec(),
    }
}

fn write(path: &Path, i: &Input) -> Result<(), PlotError> {
    let c = [2.0, 1.75, 1.8];
    arrangement_png(
        path,
        "test",
        &i.anchors,
        &i.loop_points,
        &i.exits,
        &i.exit,
        &i.anchor,
        &i.loops,
        c,
    )
}

#[test]
fn writes_the_default_arrangement() {
    let dir = temp_dir("arrangement");
    let p = dir.join("default.png");
    write(&p, &default_input()).unwrap();
    assert_eq!(png_size(&p), SIZE);
}

#[test]
fn every_loop_colour_is_drawn() {
    let i = default_input();
    let c = [2.0, 1.75, 1.8];
    let a = Arrangement::new(
        &i.anchors,
        &i.loop_points,
        &i.exits,
        &i.exit,
        &i.anchor,
        &i.loops,
        c,
    )
    .unwrap();
    let buf = render_rgb(SIZE, |root| draw(root, "t", &a)).unwrap();
    for (k, col) in LOOP_COLORS[..3].iter().enumerate() {
        let n = count_near(&buf, (col.0, col.1, col.2), 4);
        assert!(n > 1000, "loop {} colour: {n} pixels", k + 1);
    }
    // Without loops every cable is single: no loop colour on cables, markers or key.
    let b = Arrangement::new(&i.anchors, &[], &i.exits, &i.exit, &i.anchor, &[], c).unwrap();
    let buf = render_rgb(SIZE, |root| draw(root, "t", &b)).unwrap();
    let col = LOOP_COLORS[0];
    assert!(count_near(&buf, (col.0, col.1, col.2), 4) < 50);
}

#[test]
fn bad_indices_are_input_errors() {
    let dir = temp_dir("arrangement_bad");
    let p = dir.join("bad.png");
    let mut i = default_input();
    i.exit[3] = 8;
    let err = write(&p, &i).unwrap_err();
    assert!(
        matches!(err, PlotError::Input { .. }) && err.to_string().contains("cable 4"),
        "{err}"
    );
    let mut i = default_input();
    i.anchor.pop();
    assert!(matches!(write(&p, &i), Err(PlotError::Input { .. })));
    let mut i = default_input();
    i.loops[1] = [2, 9];
    assert!(write(&p, &i).unwrap_err().to_string().contains("loop 2"));
    let mut i = default_input();
    i.loop_points[0] = [2, 15];
    assert!(matches!(write(&p, &i), Err(PlotError::Input { .. })));
    let mut i = default_input();
    i.anchors[0][1] = f64::NAN;
    assert!(matches!(write(&p, &i), Err(PlotError::Input { .. })));
    assert!(!p.exists());
}

#[test]
fn degenerate_inputs_still_render() {
    let dir = temp_dir("arrangement_edges");
    // No cables, no candidates, no exits: an empty but valid picture.
    let empty = Input {
        anchors: vec![],
        loop_points: vec![],
        exits: vec![],
        exit: vec![],
        anchor: vec![],
        loops: vec![],
    };
    let p = dir.join("empty.png");
    write(&p, &empty).unwrap();
    assert_eq!(png_size(&p), SIZE);
    // Every cable on one anchor point.
    let mut one = default_input();
    one.anchor = vec![0; 8];
    let q = dir.join("one.png");
    write(&q, &one).unwrap();
    assert_eq!(png_size(&q), SIZE);
}

#[test]
fn hull_of_a_square_with_an_inner_point() {
    let h = convex_hull(&[(0, 0), (10, 0), (10, 10), (0, 10), (5, 5), (10, 0)]);
    assert_eq!(h.len(), 4);
    assert!(!h.contains(&(5, 5)));
}
