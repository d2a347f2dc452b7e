//! Reading numpy arguments and building numpy results.
//!
//! Every reader names the argument it reads, so that a wrong shape or a
//! non-finite value raises `QuadcartError` with a message such as
//! `` `q`: expected shape (4,) or (N, 4), got (3, 3) ``. Arrays of real
//! numbers are accepted: float and integer arrays of any width, lists and
//! tuples of numbers. Booleans, complex numbers, numeric strings and bytes are
//! refused by name rather than converted.

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{
    AllowTypeChange, Element, IntoPyArray, PyArrayDescrMethods, PyArrayDyn, PyArrayLikeDyn,
    PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt};

use crate::errors::invalid;

/// A float64 numpy array of any shape, as returned to Python.
pub(crate) type NdArray<'py> = Bound<'py, PyArrayDyn<f64>>;

/// Rows of `W` numbers read from an argument of shape `(W,)` or `(N, W)`.
pub(crate) struct Rows<const W: usize> {
    /// The rows, in order.
    pub rows: Vec<[f64; W]>,
    /// Whether the argument was a single row of shape `(W,)`.
    pub single: bool,
}

/// Formats a shape as Python prints a tuple: `()`, `(3,)`, `(3, 3)`.
pub(crate) fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => {
            let dims: Vec<String> = shape.iter().map(ToString::to_string).collect();
            format!("({})", dims.join(", "))
        }
    }
}

/// Formats a number as Python's `repr` does: `1.0`, `nan`, `-inf`.
pub(crate) fn float_text(value: f64) -> String {
    if value.is_nan() {
        "nan".to_owned()
    } else {
        format!("{value:?}")
    }
}

/// Formats numbers as a Python list, for error messages.
pub(crate) fn values_text(values: &[f64]) -> String {
    let parts: Vec<String> = values.iter().map(|v| float_text(*v)).collect();
    format!("[{}]", parts.join(", "))
}

/// numpy's dtype kind of `obj` (`'f'`, `'i'`, `'u'`, `'b'`, `'c'`, `'U'`, ...):
/// its own for arrays and numpy scalars, `'b'` for Python's `bool`, and the
/// kind numpy would give a list or tuple.
fn dtype_kind(obj: &Bound<'_, PyAny>) -> PyResult<char> {
    if obj.is_instance_of::<PyBool>() {
        return Ok('b');
    }
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return Ok('f');
    }
    // An ndarray's kind straight from its descriptor: the common argument,
    // without two attribute lookups through Python.
    if let Ok(array) = obj.cast::<PyUntypedArray>() {
        return Ok(char::from(array.dtype().kind()));
    }
    let dtype = if obj.hasattr("dtype")? {
        obj.getattr("dtype")?
    } else {
        let numpy = obj.py().import("numpy")?;
        numpy.call_method1("asarray", (obj,))?.getattr("dtype")?
    };
    dtype.getattr("kind")?.extract()
}

/// Fails unless `obj` holds real numbers (floats or integers): numeric
/// strings, bytes, booleans and complex numbers would otherwise be converted
/// silently (`"1.5"` to 1.5, `True` to 1, `1+2j` to 1).
pub(crate) fn check_real(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<()> {
    // A value numpy cannot even look at is reported by the conversion itself.
    let Ok(kind) = dtype_kind(obj) else {
        return Ok(());
    };
    let what = match kind {
        'f' | 'i' | 'u' => return Ok(()),
        'b' => "booleans",
        'c' => "complex numbers",
        'U' | 'S' => "strings or bytes",
        _ => "objects that are not numbers",
    };
    Err(invalid(format!(
        "`{name}`: expected real numbers (floats or integers), got {what}"
    )))
}

/// Converts `obj` to a float64 array, or fails naming `name`.
pub(crate) fn float_array<'py>(
    name: &str,
    obj: &Bound<'py, PyAny>,
) -> PyResult<PyArrayLikeDyn<'py, f64, AllowTypeChange>> {
    check_real(name, obj)?;
    obj.extract::<PyArrayLikeDyn<'py, f64, AllowTypeChange>>()
        .map_err(|err| invalid(format!("`{name}`: expected an array of numbers ({err})")))
}

/// Reads an argument of shape `(W,)` or `(N, W)` whose values are all finite.
pub(crate) fn read_rows<const W: usize>(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Rows<W>> {
    let rows = read_rows_any::<W>(name, obj)?;
    for (index, row) in rows.rows.iter().enumerate() {
        if row.iter().any(|v| !v.is_finite()) {
            let place = if rows.single {
                String::new()
            } else {
                format!(" (row {index})")
            };
            return Err(invalid(format!(
                "`{name}`: values must be finite, got {}{place}",
                values_text(row)
            )));
        }
    }
    Ok(rows)
}

/// Reads an argument of shape `(W,)` or `(N, W)`, NaN and infinities included
/// (for callees that report non-finite values themselves).
pub(crate) fn read_rows_any<const W: usize>(
    name: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<Rows<W>> {
    let array = float_array(name, obj)?;
    let view = array.as_array();
    let single = match view.shape() {
        [w] if *w == W => true,
        [_, w] if *w == W => false,
        shape => {
            return Err(invalid(format!(
                "`{name}`: expected shape ({W},) or (N, {W}), got {}",
                shape_text(shape)
            )));
        }
    };
    let chunk = |chunk: &[f64]| core::array::from_fn(|i| chunk[i]);
    let rows = match view.as_slice() {
        // A C-contiguous array is its rows in order.
        Some(flat) => flat.chunks_exact(W).map(chunk).collect(),
        // `iter` walks the logical (row-major) order whatever the strides are.
        None => {
            let flat: Vec<f64> = view.iter().copied().collect();
            flat.chunks_exact(W).map(chunk).collect()
        }
    };
    Ok(Rows { rows, single })
}

/// Reads an argument of shape exactly `(W,)` whose values are all finite.
pub(crate) fn read_vector<const W: usize>(
    name: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<[f64; W]> {
    let array = float_array(name, obj)?;
    let view = array.as_array();
    if view.shape() != [W] {
        return Err(invalid(format!(
            "`{name}`: expected shape ({W},), got {}",
            shape_text(view.shape())
        )));
    }
    let mut out = [0.0; W];
    for (slot, value) in out.iter_mut().zip(view.iter()) {
        *slot = *value;
    }
    if out.iter().any(|v| !v.is_finite()) {
        return Err(invalid(format!(
            "`{name}`: values must be finite, got {}",
            values_text(&out)
        )));
    }
    Ok(out)
}

/// Reads a finite number.
pub(crate) fn read_scalar(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    check_real(name, obj)?;
    let value: f64 = obj
        .extract()
        .map_err(|err| invalid(format!("`{name}`: expected a number ({err})")))?;
    check_finite(name, value)
}

/// Fails unless `value` is finite.
pub(crate) fn check_finite(name: &str, value: f64) -> PyResult<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(invalid(format!(
            "`{name}`: must be finite, got {}",
            float_text(value)
        )))
    }
}

/// An array of the given shape holding `data` in row-major order: float64
/// for numbers, numpy's bool for flags (a mask is a bool array everywhere).
pub(crate) fn to_array<'py, T: Element>(
    py: Python<'py>,
    shape: &[usize],
    data: Vec<T>,
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    let array = ArrayD::from_shape_vec(IxDyn(shape), data)
        .map_err(|err| invalid(format!("internal error: result shape: {err}")))?;
    Ok(array.into_pyarray(py))
}

/// The result of a row-wise function: `(N, *trailing)`, or `trailing` alone
/// when the input was a single row.
pub(crate) fn rows_to_array<'py>(
    py: Python<'py>,
    single: bool,
    rows: usize,
    trailing: &[usize],
    data: Vec<f64>,
) -> PyResult<NdArray<'py>> {
    let mut shape = Vec::with_capacity(trailing.len() + 1);
    if !single {
        shape.push(rows);
    }
    shape.extend_from_slice(trailing);
    to_array(py, &shape, data)
}

/// An instance of the named result `class` of `quadcart._results` (a
/// `typing.NamedTuple`, so a tuple to old code) built from `fields`.
pub(crate) fn named<'py>(
    py: Python<'py>,
    class: &str,
    fields: impl pyo3::call::PyCallArgs<'py>,
) -> PyResult<Bound<'py, PyAny>> {
    py.import("quadcart._results")?
        .getattr(class)?
        .call1(fields)
}
