//! Vectorised quaternion helpers on `(N, 4)` arrays, computed by
//! [`quadcart_core::Quaternion`].
//!
//! Quaternions are Hamilton, scalar first `[w, x, y, z]`, and map body to
//! world. Each function also takes a single row (`(4,)` or `(3,)`) and then
//! returns a single result. The GIL is released while the rows are computed.

use pyo3::prelude::*;
use quadcart_core::{CoreError, Quaternion};

use crate::arrays::{NdArray, Rows, read_rows, rows_to_array};
use crate::errors::invalid;

fn quaternion(row: &[f64; 4]) -> Quaternion {
    Quaternion::new(row[0], row[1], row[2], row[3])
}

fn push_quaternion(out: &mut Vec<f64>, q: &Quaternion) {
    out.extend_from_slice(&[q.w, q.x, q.y, q.z]);
}

/// Normalises every row, naming the first one of zero norm.
fn unit_rows(name: &str, rows: &Rows<4>) -> PyResult<Vec<Quaternion>> {
    rows.rows
        .iter()
        .enumerate()
        .map(|(index, row)| {
            quaternion(row).normalize().map_err(|err: CoreError| {
                let place = if rows.single {
                    format!("`{name}`")
                } else {
                    format!("`{name}[{index}]`")
                };
                invalid(format!("{place}: {err}"))
            })
        })
        .collect()
}

/// Hamilton product `p ⊗ q` row by row.
///
/// `p` and `q` are `(4,)` or `(N, 4)`; a single quaternion is broadcast
/// against the rows of the other argument. Large components do not overflow
/// unless the product itself does (beyond `f64::MAX`), which is an error.
#[pyfunction]
pub fn quat_multiply<'py>(
    py: Python<'py>,
    p: &Bound<'py, PyAny>,
    q: &Bound<'py, PyAny>,
) -> PyResult<NdArray<'py>> {
    let p = read_rows::<4>("p", p)?;
    let q = read_rows::<4>("q", q)?;
    let n = match (p.single, q.single) {
        (true, true) => 1,
        (true, false) => q.rows.len(),
        (false, true) => p.rows.len(),
        (false, false) if p.rows.len() == q.rows.len() => p.rows.len(),
        (false, false) => {
            return Err(invalid(format!(
                "`p` and `q`: row counts differ: {} and {}",
                p.rows.len(),
                q.rows.len()
            )));
        }
    };
    let single = p.single && q.single;
    let data = py.detach(|| {
        let mut out = Vec::with_capacity(4 * n);
        for i in 0..n {
            let a = quaternion(&p.rows[if p.single { 0 } else { i }]);
            let b = quaternion(&q.rows[if q.single { 0 } else { i }]);
            let product = a.multiply(&b);
            if !product.is_finite() {
                let row = if single {
                    String::new()
                } else {
                    format!(" (row {i})")
                };
                return Err(format!(
                    "`p` and `q`: the product overflows: its norm |p| |q| exceeds the largest float{row}"
                ));
            }
            push_quaternion(&mut out, &product);
        }
        Ok(out)
    });
    rows_to_array(py, single, n, &[4], data.map_err(invalid)?)
}

/// `f` of every quaternion of the argument `q` (`(4,)` or `(N, 4)`, each
/// normalised first, a zero one an error), `W` numbers each of shape
/// `trailing`; computed without the GIL.
fn map_unit<'py, const W: usize>(
    py: Python<'py>,
    q: &Bound<'py, PyAny>,
    trailing: &[usize],
    f: impl Fn(&Quaternion) -> [f64; W] + Send + Sync,
) -> PyResult<NdArray<'py>> {
    let rows = read_rows::<4>("q", q)?;
    let unit = unit_rows("q", &rows)?;
    let data = py.detach(|| unit.iter().flat_map(&f).collect());
    rows_to_array(py, rows.single, unit.len(), trailing, data)
}

/// Body-to-world rotation matrices `R(q)`, `(N, 3, 3)`: `v_world = R v_body`.
///
/// Each quaternion is normalised first; a zero quaternion is an error.
#[pyfunction]
pub fn quat_to_rotation_matrix<'py>(
    py: Python<'py>,
    q: &Bound<'py, PyAny>,
) -> PyResult<NdArray<'py>> {
    map_unit::<9>(py, q, &[3, 3], |q| {
        let r = q.rotation_matrix();
        core::array::from_fn(|k| r[(k / 3, k % 3)])
    })
}

/// Quaternions from ZYX Euler angles `[roll, pitch, yaw]` (radians), `(N, 4)`.
#[pyfunction]
pub fn euler_to_quat<'py>(py: Python<'py>, euler: &Bound<'py, PyAny>) -> PyResult<NdArray<'py>> {
    let rows = read_rows::<3>("euler", euler)?;
    let data = py.detach(|| {
        let mut out = Vec::with_capacity(4 * rows.rows.len());
        for [roll, pitch, yaw] in &rows.rows {
            push_quaternion(&mut out, &Quaternion::from_euler_zyx(*roll, *pitch, *yaw));
        }
        out
    });
    rows_to_array(py, rows.single, rows.rows.len(), &[4], data)
}

/// ZYX Euler angles `[roll, pitch, yaw]` (radians), `(N, 3)`, of quaternions.
///
/// Each quaternion is normalised first; a zero quaternion is an error.
#[pyfunction]
pub fn quat_to_euler<'py>(py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<NdArray<'py>> {
    map_unit(py, q, &[3], |q| {
        let e = q.to_euler_zyx();
        [e[0], e[1], e[2]]
    })
}

/// Adds the quaternion helpers to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(quat_multiply, m)?)?;
    m.add_function(wrap_pyfunction!(quat_to_rotation_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(euler_to_quat, m)?)?;
    m.add_function(wrap_pyfunction!(quat_to_euler, m)?)?;
    Ok(())
}
