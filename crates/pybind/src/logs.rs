//! `quadcart.read_log`: every topic of a quadcart MCAP log as numpy arrays,
//! through the Rust reader of `quadcart-sim` (no Python MCAP dependency).
//!
//! Each topic becomes a dict with `t` (log time, s) and one array per field
//! of its JSON messages: numbers give float64 `(N,)` and booleans bool
//! `(N,)` (as `FlightResult.saturated`), number lists
//! `(N, k)`, `{x, y, z}` objects `(N, 3)`, quaternions `{x, y, z, w}` `(N, 4)`
//! in quadcart's `[w, x, y, z]` order, `{roll, pitch, yaw}` `(N, 3)`; other
//! objects and lists of objects are flattened with dotted keys
//! (`parameters.max_thrust_over_mass`, `transforms[1].translation`). The
//! message timestamps are left out (they equal `t`), and so are fields whose
//! shape changes between messages (a scene's primitives) and strings.

use std::collections::BTreeMap;
use std::path::PathBuf;

use pyo3::exceptions::PyUserWarning;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::Value;

use crate::arrays::to_array;
use crate::errors::{ResultExt, invalid, not_a_quadcart_log};

/// One field's values so far: the width of each row and the numbers.
struct Column {
    width: usize,
    data: Vec<f64>,
    rows: usize,
    consistent: bool,
    /// Every value so far was a JSON boolean: the column is a bool array.
    flags: bool,
}

/// The numbers of `value` if it is a vector-like leaf, in quadcart's order.
fn leaf(value: &Value) -> Option<Vec<f64>> {
    let number = |v: &Value| v.as_f64().or_else(|| v.is_null().then_some(f64::NAN));
    match value {
        Value::Number(_) => value.as_f64().map(|x| vec![x]),
        Value::Bool(b) => Some(vec![f64::from(u8::from(*b))]),
        Value::Array(items) if items.iter().all(|v| v.is_number() || v.is_null()) => {
            items.iter().map(number).collect()
        }
        Value::Object(map) => {
            let keys: Vec<&str> = map.keys().map(String::as_str).collect();
            let order: &[&str] = match keys.len() {
                4 if ["w", "x", "y", "z"].iter().all(|k| map.contains_key(*k)) => {
                    &["w", "x", "y", "z"]
                }
                3 if ["x", "y", "z"].iter().all(|k| map.contains_key(*k)) => &["x", "y", "z"],
                3 if ["roll", "pitch", "yaw"]
                    .iter()
                    .all(|k| map.contains_key(*k)) =>
                {
                    &["roll", "pitch", "yaw"]
                }
                _ => return None,
            };
            order.iter().map(|k| map.get(*k).and_then(number)).collect()
        }
        _ => None,
    }
}

/// Adds the fields of `value` under `prefix` to `out`.
fn flatten(prefix: &str, value: &Value, out: &mut Vec<(String, Vec<f64>, bool)>) {
    if let Some(numbers) = leaf(value) {
        out.push((prefix.to_owned(), numbers, value.is_boolean()));
        return;
    }
    let join = |key: &str| {
        if prefix.is_empty() {
            key.to_owned()
        } else {
            format!("{prefix}.{key}")
        }
    };
    match value {
        Value::Object(map) => {
            for (key, v) in map {
                if prefix.is_empty() && key == "timestamp" {
                    continue;
                }
                flatten(&join(key), v, out);
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                flatten(&format!("{prefix}[{i}]"), v, out);
            }
        }
        _ => {}
    }
}

/// Every topic of the quadcart MCAP log `path` as numpy arrays:
/// `{topic: {"t": (N,), field: (N,) or (N, k), ...}}`. A truncated or damaged
/// log gives everything up to the damage, with a `UserWarning` saying where
/// it stopped.
#[pyfunction]
fn read_log<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::scalars::path::path)] path: PathBuf,
) -> PyResult<Bound<'py, PyDict>> {
    let (messages, damage) = py
        .detach(|| {
            // An empty, foreign or unreadable file is an error, not an empty result.
            let info = quadcart_log::inspect(&path)?;
            if info.metadata("scenario").is_none() {
                return Ok(Err(info.library));
            }
            quadcart_log::read_messages(&path).map(Ok)
        })
        .py()?
        .map_err(|library| not_a_quadcart_log(&path, &library))?;
    if let Some(warning) = damage {
        PyErr::warn(
            py,
            &py.get_type::<PyUserWarning>(),
            &std::ffi::CString::new(warning).map_err(|e| invalid(e.to_string()))?,
            1,
        )?;
    }
    let mut topics: BTreeMap<String, (Vec<f64>, BTreeMap<String, Column>)> = BTreeMap::new();
    for m in &messages {
        let json = m.json().py()?;
        let (times, columns) = topics.entry(m.topic.clone()).or_default();
        let row = times.len();
        times.push(m.time_s());
        let mut fields = Vec::new();
        flatten("", &json, &mut fields);
        for (name, numbers, flag) in fields {
            let column = columns.entry(name).or_insert_with(|| Column {
                width: numbers.len(),
                data: Vec::new(),
                rows: row,
                consistent: row == 0,
                flags: true,
            });
            column.flags &= flag;
            if column.rows != row || column.width != numbers.len() {
                column.consistent = false;
            }
            column.data.extend_from_slice(&numbers);
            column.rows += 1;
        }
    }
    let out = PyDict::new(py);
    for (topic, (times, columns)) in topics {
        let n = times.len();
        let d = PyDict::new(py);
        d.set_item("t", to_array(py, &[n], times)?)?;
        for (name, c) in columns {
            if !c.consistent || c.rows != n {
                continue;
            }
            let shape: Vec<usize> = if c.width == 1 {
                vec![n]
            } else {
                vec![n, c.width]
            };
            if c.flags {
                let flags = c.data.iter().map(|x| *x != 0.0).collect();
                d.set_item(name, to_array::<bool>(py, &shape, flags)?)?;
            } else {
                d.set_item(name, to_array(py, &shape, c.data)?)?;
            }
        }
        out.set_item(topic, d)?;
    }
    Ok(out)
}

/// Adds `read_log` to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_log, m)?)
}
