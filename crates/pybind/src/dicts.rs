//! Dicts in a serde schema (the vehicle and scenario files' schemas) to and
//! from Rust values, with errors naming the offending key path.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::errors::invalid;

/// A copy of `obj` with numpy arrays and scalars turned into Python lists and
/// numbers (through their `tolist`), so that serde sees plain sequences.
fn plain<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let py = obj.py();
    if let Ok(dict) = obj.cast::<PyDict>() {
        let out = PyDict::new(py);
        for (key, value) in dict.iter() {
            out.set_item(key, plain(&value)?)?;
        }
        return Ok(out.into_any());
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items = obj
            .try_iter()?
            .map(|item| plain(&item?))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(PyList::new(py, items)?.into_any());
    }
    let numpy_like = obj.hasattr("tolist")? && obj.hasattr("dtype")?;
    if numpy_like {
        return obj.call_method0("tolist");
    }
    Ok(obj.clone())
}

/// Reads the dict argument `arg` as a `T`; errors read
/// `` {what} dict: `path.to.key`: reason ``.
pub(crate) fn from_dict<T: DeserializeOwned>(
    arg: &str,
    what: &str,
    d: &Bound<'_, PyAny>,
) -> PyResult<T> {
    if !d.is_instance_of::<PyDict>() {
        return Err(invalid(format!(
            "`{arg}`: expected a dict, got {}",
            d.get_type().name()?
        )));
    }
    let plain = plain(d)?;
    let mut de = pythonize::Depythonizer::from_object(&plain);
    serde_path_to_error::deserialize(&mut de).map_err(|err| {
        let path = err.path().to_string();
        let inner = err.into_inner();
        if path == "." {
            invalid(format!("{what} dict: {inner}"))
        } else {
            invalid(format!("{what} dict: `{path}`: {inner}"))
        }
    })
}

/// `value` as plain Python dicts, lists and numbers.
pub(crate) fn to_dict<'py, T: Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let obj =
        pythonize::pythonize(py, value).map_err(|err| invalid(format!("internal error: {err}")))?;
    plain(&obj)
}
