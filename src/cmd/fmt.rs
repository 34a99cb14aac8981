//! Small helpers that turn nalgebra values into JSON arrays and aligned text tables.

use nalgebra::{Dim, Matrix, RawStorage};
use serde_json::Value;

/// Rows of a matrix as nested JSON arrays.
pub fn rows<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(m: &Matrix<f64, R, C, S>) -> Value {
    Value::from(
        (0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<f64>>())
            .collect::<Vec<_>>(),
    )
}

/// A vector (any column matrix) as a flat JSON array.
pub fn vec<R: Dim, S: RawStorage<f64, R, nalgebra::U1>>(v: &Matrix<f64, R, nalgebra::U1, S>) -> Value {
    Value::from(v.iter().copied().collect::<Vec<f64>>())
}

/// A list of 3-vectors as an N×3 JSON array.
pub fn points(ps: &[cdpr_model::Vector3]) -> Value {
    Value::from(ps.iter().map(|p| vec![p.x, p.y, p.z]).collect::<Vec<_>>())
}

/// A matrix printed with row labels and fixed-width columns.
pub fn matrix_table<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    row_labels: &[&str],
    col_header: &str,
) -> String {
    let mut s = String::new();
    s.push_str(&format!("{:>8}", ""));
    for j in 0..m.ncols() {
        s.push_str(&format!("{:>10}", format!("{col_header}{}", j + 1)));
    }
    s.push('\n');
    for i in 0..m.nrows() {
        let label = row_labels.get(i).copied().unwrap_or("");
        s.push_str(&format!("{label:>8}"));
        for j in 0..m.ncols() {
            s.push_str(&format!("{:>10.4}", m[(i, j)]));
        }
        s.push('\n');
    }
    s
}

/// `(x, y, z)` with 4 decimals.
pub fn v3(v: &cdpr_model::Vector3) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
}
