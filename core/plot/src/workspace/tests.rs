//! Tests of the workspace picture: files, colours, edge cases, slicing helpers.

use super::*;
use crate::render::render_rgb;
use crate::testutil::{count_near, png_size, temp_dir};

/// An 11×11×11 grid over the default workspace box with a feasible ellipsoid whose
/// value falls off from the centre.
pub(crate) fn grid(feasible: bool) -> Vec<WorkspacePoint> {
    let (lo, hi) = ([0.3, 0.3, 0.3], [3.7, 3.2, 3.6]);
    let mut out = Vec::new();
    for i in 0..=10 {
        for j in 0..=10 {
            for k in 0..=10 {
                let p: [f64; 3] = std::array::from_fn(|a| {
                    let n = [i, j, k][a] as f64 / 10.0;
                    lo[a] + n * (hi[a] - lo[a])
                });
                let d = ((p[0] - 2.0) / 1.3).powi(2)
                    + ((p[1] - 1.75) / 1.1).powi(2)
                    + ((p[2] - 1.8) / 1.2).powi(2);
                out.push(WorkspacePoint {
                    p,
                    feasible: feasible && d < 1.0,
                    value: 40.0 * (1.0 - d),
                });
            }
        }
    }
    out
}

fn exits() -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    for z in [3.9, 0.1] {
        v.extend([[0.0, 0.0, z], [4.0, 0.0, z], [4.0, 3.5, z], [0.0, 3.5, z]]);
    }
    v
}

fn render(points: &[WorkspacePoint]) -> Vec<u8> {
    let pts: Vec<_> = points.to_vec();
    let scene = Scene::new(pts, [0.3, 0.3, 0.3], [3.7, 3.2, 3.6], exits());
    render_rgb(SIZE, |root| draw(root, "test", &scene, "margin (N)")).unwrap()
}

#[test]
fn writes_a_png_of_the_expected_size() {
    let dir = temp_dir("workspace");
    let with = dir.join("with.png");
    let without = dir.join("without.png");
    let ex = exits();
    workspace_png(
        &with,
        "blob",
        &grid(true),
        [0.3; 3],
        [3.7, 3.2, 3.6],
        &ex,
        "margin (N)",
    )
    .unwrap();
    workspace_png(
        &without,
        "none",
        &grid(false),
        [0.3; 3],
        [3.7, 3.2, 3.6],
        &ex,
        "margin (N)",
    )
    .unwrap();
    assert_eq!(png_size(&with), SIZE);
    assert_eq!(png_size(&without), SIZE);
    assert_ne!(std::fs::read(&with).unwrap(), std::fs::read(&without).unwrap());
    // No temporary file is left behind.
    let names: Vec<_> = std::fs::read_dir(&*dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

#[test]
fn feasible_points_are_drawn_in_map_colours() {
    let blob = render(&grid(true));
    let none = render(&grid(false));
    // A mid-map colour (a value inside the blob) appears only when there are
    // feasible points; the colour bar alone is a few hundred pixels.
    let mid = crate::colormap::viridis(0.5);
    let (a, b) = (
        count_near(&blob, (mid.0, mid.1, mid.2), 12),
        count_near(&none, (mid.0, mid.1, mid.2), 12),
    );
    assert!(a > b + 500, "with {a}, without {b}");
}

#[test]
fn edge_cases_render() {
    let dir = temp_dir("workspace_edges");
    let ex = exits();
    let b = ([0.3; 3], [3.7, 3.2, 3.6]);
    // Empty, constant value, NaN values and coordinates, a single point, no exits.
    let mut constant = grid(true);
    constant.iter_mut().for_each(|p| p.value = 7.0);
    let mut nan = grid(true);
    nan.iter_mut().step_by(3).for_each(|p| p.value = f64::NAN);
    nan[5].p[0] = f64::NAN;
    let single = vec![WorkspacePoint {
        p: [1.0, 1.0, 1.0],
        feasible: true,
        value: 1.0,
    }];
    type Case<'c> = (&'c str, &'c [WorkspacePoint], &'c [[f64; 3]]);
    let cases: [Case; 5] = [
        ("empty", &[], &ex),
        ("constant", &constant, &ex),
        ("nan", &nan, &ex),
        ("single", &single, &[]),
        (
            "all_nan",
            &grid(true)
                .iter()
                .map(|p| WorkspacePoint {
                    value: f64::NAN,
                    ..*p
                })
                .collect::<Vec<_>>(),
            &ex,
        ),
    ];
    for (name, pts, exits) in cases {
        let path = dir.join(format!("{name}.png"));
        workspace_png(&path, name, pts, b.0, b.1, exits, "tilt (deg)").unwrap();
        assert_eq!(png_size(&path), SIZE, "{name}");
    }
    // A degenerate box (a single plane) is still a valid box.
    workspace_png(
        &dir.join("flat.png"),
        "flat",
        &single,
        [0.0, 0.0, 1.0],
        [2.0, 2.0, 1.0],
        &[],
        "v",
    )
    .unwrap();
}

#[test]
fn bad_bounds_are_an_input_error_naming_the_file() {
    let dir = temp_dir("workspace_bad");
    let path = dir.join("bad.png");
    let err = workspace_png(&path, "t", &[], [0.0, f64::NAN, 0.0], [1.0; 3], &[], "v").unwrap_err();
    assert!(matches!(err, PlotError::Input { .. }));
    assert!(err.to_string().contains("bad.png"), "{err}");
    let err = workspace_png(&path, "t", &[], [2.0; 3], [1.0; 3], &[], "v").unwrap_err();
    assert!(matches!(err, PlotError::Input { .. }));
    assert!(!path.exists());
}

#[test]
fn grid_levels_and_slice_heights() {
    let z = levels([0.3, 0.6000000001, 0.6, 0.9, f64::NAN].into_iter(), 3.0);
    assert_eq!(z.len(), 3);
    let lv: Vec<f64> = (0..=10).map(|k| 0.3 + 0.33 * k as f64).collect();
    let s = slice_heights(&lv, 0.3, 3.6, 4);
    assert_eq!(s.len(), 4);
    assert!(s.windows(2).all(|w| w[0] < w[1]));
    assert!(s[0] > 0.3 && s[3] < 3.6, "{s:?}");
    assert_eq!(slice_heights(&lv[..2], 0.3, 3.6, 4), lv[..2].to_vec());
}
