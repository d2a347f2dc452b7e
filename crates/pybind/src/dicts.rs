//! Dicts in a serde schema (the vehicle and scenario files' schemas) to and
//! from Rust values, with errors naming the offending key path.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList, PyTuple};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::errors::{invalid, invalid_field};

/// How deep a dict argument may nest. The deepest schema (a scenario's
/// controller gains) is 4 levels; a deeper argument, or one that contains
/// itself, is refused before anything recurses further (Python's own
/// recursion would otherwise overflow the native stack).
pub(crate) const MAX_DEPTH: usize = 32;

/// A copy of `obj` with numpy arrays and scalars turned into Python lists and
/// numbers (through their `tolist`), so that serde sees plain sequences.
/// `path` names `obj` in the error for containers nested deeper than
/// [`MAX_DEPTH`].
fn plain<'py>(
    obj: &Bound<'py, PyAny>,
    arg: &str,
    path: &mut Vec<String>,
) -> PyResult<Bound<'py, PyAny>> {
    let py = obj.py();
    let is_dict = obj.is_instance_of::<PyDict>();
    let is_sequence = obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>();
    if (is_dict || is_sequence) && path.len() >= MAX_DEPTH {
        return Err(invalid(format!(
            "`{arg}`: nested deeper than {MAX_DEPTH} levels at `{}` (a dict or list that contains itself?)",
            path.join(".")
        )));
    }
    if let Ok(dict) = obj.cast::<PyDict>() {
        let out = PyDict::new(py);
        for (key, value) in dict.iter() {
            path.push(key.str().map_or_else(|_| "?".to_owned(), |k| k.to_string()));
            let item = plain(&value, arg, path);
            path.pop();
            out.set_item(key, item?)?;
        }
        return Ok(out.into_any());
    }
    if is_sequence {
        let mut items = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            path.push(i.to_string());
            let item = plain(&item?, arg, path);
            path.pop();
            items.push(item?);
        }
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
pub(crate) fn from_dict<T: DeserializeOwned + Serialize>(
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
    let plain = plain(d, arg, &mut Vec::new())?;
    let mut de = pythonize::Depythonizer::from_object(&plain);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|err| {
        let path = err.path().to_string();
        let inner = err.into_inner();
        if path == "." {
            invalid(format!("{what} dict: {inner}"))
        } else {
            invalid_field(&path, format!("{what} dict: `{path}`: {inner}"))
        }
    })?;
    // The deserializer reads `True` as 1.0 for a number field and any truthy
    // value ("yes", 2) as `True` for a flag: a boolean must come back where
    // one was given, and only there.
    let read = to_dict(d.py(), &value)?;
    match boolean_mismatch(&plain, &read, &mut Vec::new())? {
        Some((path, Mismatch::BooleanForNumber)) => Err(invalid_field(
            &path,
            format!("{what} dict: `{path}`: expected a number, got a boolean"),
        )),
        Some((path, Mismatch::OtherForBoolean(got))) => Err(invalid_field(
            &path,
            format!("{what} dict: `{path}`: expected True or False, got {got}"),
        )),
        None => Ok(value),
    }
}

/// How a value given for a schema field and the value read from it differ.
enum Mismatch {
    /// A boolean was read as a number.
    BooleanForNumber,
    /// A value of this type was read as a boolean.
    OtherForBoolean(String),
}

/// The dotted path of the first value of `given` that is a boolean where its
/// counterpart in `read` (the same value read into the schema and written
/// back) is not, or the other way round; `None` if there is none.
fn boolean_mismatch(
    given: &Bound<'_, PyAny>,
    read: &Bound<'_, PyAny>,
    path: &mut Vec<String>,
) -> PyResult<Option<(String, Mismatch)>> {
    match (
        given.is_instance_of::<PyBool>(),
        read.is_instance_of::<PyBool>(),
    ) {
        (true, true) => return Ok(None),
        (true, false) => return Ok(Some((path.join("."), Mismatch::BooleanForNumber))),
        (false, true) => {
            let got = given.get_type().name()?.to_string();
            return Ok(Some((path.join("."), Mismatch::OtherForBoolean(got))));
        }
        (false, false) => {}
    }
    if let (Ok(given), Ok(read)) = (given.cast::<PyDict>(), read.cast::<PyDict>()) {
        for (key, value) in given.iter() {
            if let Some(other) = read.get_item(&key)? {
                path.push(key.str()?.to_string());
                let found = boolean_mismatch(&value, &other, path)?;
                path.pop();
                if found.is_some() {
                    return Ok(found);
                }
            }
        }
        return Ok(None);
    }
    if let (Ok(given), Ok(read)) = (given.cast::<PyList>(), read.cast::<PyList>()) {
        for (i, (value, other)) in given.iter().zip(read.iter()).enumerate() {
            path.push(i.to_string());
            let found = boolean_mismatch(&value, &other, path)?;
            path.pop();
            if found.is_some() {
                return Ok(found);
            }
        }
    }
    Ok(None)
}

/// `value` as plain Python dicts, lists and numbers.
pub(crate) fn to_dict<'py, T: Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let obj =
        pythonize::pythonize(py, value).map_err(|err| invalid(format!("internal error: {err}")))?;
    plain(&obj, "value", &mut Vec::new())
}
