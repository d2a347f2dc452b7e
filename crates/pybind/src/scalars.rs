//! Reading scalar arguments (numbers, counts, flags, names, paths, the
//! vehicle) so that an error names them.
//!
//! pyo3 reads an `f64` or an integer from `True` as 1 (a `bool` is an `int`
//! in Python), and its own conversion errors name the argument only in an
//! exception note, not in the message. Every scalar argument is therefore
//! declared with `#[pyo3(from_py_with = scalars::real::rate)]` (or
//! `optional_real`, `integer`, `unsigned`, `text`, `flag`, `path`, [`vehicle`]): one
//! reader per argument name, generated below, that refuses what is not of its
//! type with a `QuadcartError` such as `` `rate`: expected a real number
//! (float or int), got bool ``. Ranges (finite, positive, ...) stay with the
//! Rust crates, which check every value whatever its origin.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt, PyString};

use crate::errors::invalid;
use crate::vehicle::PyVehicle;

/// The type name of `obj` as Python prints it (`bool`, `str`, `numpy.bool`).
fn type_name(obj: &Bound<'_, PyAny>) -> String {
    let ty = obj.get_type();
    let name = ty
        .name()
        .map_or_else(|_| "object".to_owned(), |n| n.to_string());
    match ty.module().map(|m| m.to_string()) {
        Ok(module) if module != "builtins" => format!("{module}.{name}"),
        _ => name,
    }
}

/// Whether numpy's dtype of `obj`, if it has one, is of this kind.
fn has_dtype_kind(obj: &Bound<'_, PyAny>, kinds: &[char]) -> bool {
    obj.getattr("dtype")
        .and_then(|dtype| dtype.getattr("kind"))
        .and_then(|kind| kind.extract::<char>())
        .is_ok_and(|kind| kinds.contains(&kind))
}

/// `Ok` if `accepted`, else a `QuadcartError` `` `name`: expected {what}, got {type} ``.
fn expect(accepted: bool, name: &str, what: &str, obj: &Bound<'_, PyAny>) -> PyResult<()> {
    if accepted {
        return Ok(());
    }
    Err(invalid(format!(
        "`{name}`: expected {what}, got {}",
        type_name(obj)
    )))
}

/// Reads a real number: a Python `float` or `int`, or a numpy float or
/// integer scalar. Booleans and everything else are a `QuadcartError` naming
/// `name`.
pub(crate) fn real(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    let numeric = obj.is_instance_of::<PyFloat>()
        || (obj.is_instance_of::<PyInt>() && !obj.is_instance_of::<PyBool>())
        || has_dtype_kind(obj, &['f', 'i', 'u']);
    expect(numeric, name, "a real number (float or int)", obj)?;
    obj.extract::<f64>()
        .map_err(|err| invalid(format!("`{name}`: expected a real number ({err})")))
}

/// Reads an integer: a Python `int` or a numpy integer scalar, never a
/// `bool` or a float. Its range is the caller's to check (a negative count
/// is an error of the crate that counts).
pub(crate) fn integer(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<i64> {
    let integral = (obj.is_instance_of::<PyInt>() && !obj.is_instance_of::<PyBool>())
        || has_dtype_kind(obj, &['i', 'u']);
    expect(integral, name, "an integer", obj)?;
    obj.extract::<i64>()
        .map_err(|_| invalid(format!("`{name}`: {obj} does not fit in 64 bits")))
}

/// Reads a count or a seed: an integer as [`integer`] reads it, from 0 to
/// 2⁶⁴ − 1.
pub(crate) fn unsigned(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<u64> {
    let integral = (obj.is_instance_of::<PyInt>() && !obj.is_instance_of::<PyBool>())
        || has_dtype_kind(obj, &['i', 'u']);
    expect(integral, name, "an integer", obj)?;
    obj.extract::<u64>().map_err(|_| {
        invalid(format!(
            "`{name}`: must be 0 to 2^64 - 1 (a whole number, not negative), got {obj}"
        ))
    })
}

/// Reads a string (a Python `str`; bytes are refused, not decoded).
pub(crate) fn text(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<String> {
    expect(obj.is_instance_of::<PyString>(), name, "a string", obj)?;
    obj.extract::<String>()
}

/// Reads a flag: `True` or `False` (or a numpy boolean), never 0, 1 or a string.
pub(crate) fn flag(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    let boolean = obj.is_instance_of::<PyBool>() || has_dtype_kind(obj, &['b']);
    expect(boolean, name, "True or False", obj)?;
    obj.extract::<bool>()
}

/// Reads a file path: a `str` or an `os.PathLike` (`pathlib.Path`).
pub(crate) fn path(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<PathBuf> {
    let path_like = obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__")?;
    expect(path_like, name, "a path (str or os.PathLike)", obj)?;
    obj.extract::<PathBuf>()
}

/// Reads the argument `vehicle`: a `quadcart.Vehicle`.
pub(crate) fn vehicle<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyVehicle>> {
    obj.cast::<PyVehicle>().cloned().map_err(|_| {
        invalid(format!(
            "`vehicle`: expected a quadcart.Vehicle, got {}",
            type_name(obj)
        ))
    })
}

/// [`vehicle`], or `None` for Python's `None`.
pub(crate) fn optional_vehicle<'py>(
    obj: &Bound<'py, PyAny>,
) -> PyResult<Option<Bound<'py, PyVehicle>>> {
    optional(obj, vehicle)
}

/// `read` of `obj`, or `None` for Python's `None`.
fn optional<'py, T>(
    obj: &Bound<'py, PyAny>,
    read: impl FnOnce(&Bound<'py, PyAny>) -> PyResult<T>,
) -> PyResult<Option<T>> {
    if obj.is_none() {
        return Ok(None);
    }
    read(obj).map(Some)
}

/// One reader per argument name, for `#[pyo3(from_py_with = ...)]`, which
/// passes no name; `optional` readers also take Python's `None`.
macro_rules! readers {
    ($read:ident -> $ty:ty: $($name:ident),+ $(,)?) => {$(
        #[doc = concat!("Reads the argument `", stringify!($name), "` with [`", stringify!($read), "`](super::", stringify!($read), ").")]
        pub(crate) fn $name(obj: &pyo3::Bound<'_, pyo3::PyAny>) -> pyo3::PyResult<$ty> {
            super::$read(stringify!($name), obj)
        }
    )+};
    (optional $read:ident -> $ty:ty: $($name:ident),+ $(,)?) => {$(
        #[doc = concat!("Reads the argument `", stringify!($name), "` with [`", stringify!($read), "`](super::", stringify!($read), "), or `None`.")]
        pub(crate) fn $name(obj: &pyo3::Bound<'_, pyo3::PyAny>) -> pyo3::PyResult<Option<$ty>> {
            super::optional(obj, |obj| super::$read(stringify!($name), obj))
        }
    )+};
}

/// Readers of the real-number arguments.
pub(crate) mod real {
    readers!(real -> f64:
        rate, cart_angle, cart_rate, cart_acceleration, accel_z, dt, duration,
        max_body_rate, command_delay, min_command, hover_fraction, angle,
    );
}

/// Readers of the real-number arguments that may be `None`.
pub(crate) mod optional_real {
    readers!(optional real -> f64:
        max_speed, max_acceleration, time_penalty, cart_angle, mass, time_constant,
    );
}

/// Readers of the integer arguments.
pub(crate) mod integer {
    readers!(integer -> i64:
        derivative, degree, corridor_samples, samples_per_segment, start_timestamp_us,
    );
}

/// Readers of the counts and seeds that may be `None`.
pub(crate) mod optional_unsigned {
    readers!(optional unsigned -> u64: runs, seed);
}

/// Readers of the counts and seeds.
pub(crate) mod unsigned {
    readers!(unsigned -> u64: workers, index);
}

/// Readers of the string arguments.
pub(crate) mod text {
    readers!(text -> String:
        commands, corridor_mode, coupling, source, text,
    );
}

/// Readers of the string arguments that may be `None`.
pub(crate) mod optional_text {
    readers!(optional text -> String: frame);
}

/// Readers of the flags.
pub(crate) mod flag {
    readers!(flag -> bool: cart_aware, estimate_all);
}

/// Readers of the flags that may be `None`.
pub(crate) mod optional_flag {
    readers!(optional flag -> bool: motor_lag_compensation);
}

/// Readers of the file paths.
pub(crate) mod path {
    use std::path::PathBuf;
    readers!(path -> PathBuf: path);
}

/// Readers of the file paths that may be `None`.
pub(crate) mod optional_path {
    use std::path::PathBuf;
    readers!(optional path -> PathBuf: log);
}
