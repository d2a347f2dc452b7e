//! The one place where Rust errors become Python exceptions.
//!
//! Every exception of the module derives from [`QuadcartError`], itself a
//! `ValueError`, and carries the Rust error's `Display` text as its message;
//! the one warning, [`InfeasibleWarning`], is a `UserWarning`.
//! Two tables below say everything: `exceptions!` declares each Python class
//! with its base (and adds it to the module), `raises!` maps each Rust error
//! type to its class. A crate that brings an error type, such as the planner's
//! `PlanError`, adds one row to each:
//!
//! ```text
//! exceptions! { ..., PlanError(QuadcartError) = "..." }
//! raises! { ..., quadcart_planner::PlanError => PlanError }
//! ```
//!
//! A row may name a function after `|` that raises some variants as other
//! classes first: a PX4 log that cannot be opened is the `OSError` subclass
//! Python raises for its `errno` (`FileNotFoundError` for a missing file),
//! and a failure of the filter inside a PX4 identification an
//! `EstimatorError`, as `quadcart.identify` raises it.

use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyUserWarning, PyValueError};
use pyo3::prelude::*;
use quadcart_core::CoreError;
use quadcart_core::vehicle::VehicleFileError;

/// Declares the exception classes (`Name(Base) = "doc"`) and [`register`],
/// which adds them all to the module.
macro_rules! exceptions {
    ($($name:ident($base:ty) = $doc:literal),+ $(,)?) => {
        $(create_exception!(quadcart, $name, $base, $doc);)+

        /// Adds every exception class to the module.
        pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
            let py = m.py();
            $(m.add(stringify!($name), py.get_type::<$name>())?;)+
            Ok(())
        }
    };
}

exceptions! {
    QuadcartError(PyValueError) = "Base class of every quadcart error: invalid parameters, shapes, values or states. A subclass of ValueError.",
    EstimatorError(QuadcartError) = "The estimator rejected an input or setting, or its covariance diverged. A subclass of QuadcartError.",
    PlanError(QuadcartError) = "A trajectory could not be planned: invalid request, infeasible corridors or an inaccurate solve. A subclass of QuadcartError.",
    ControlError(QuadcartError) = "The controller rejected its gains, model or inputs. A subclass of QuadcartError.",
    SimError(QuadcartError) = "A scenario is invalid or a simulation failed; the message names the field. A subclass of QuadcartError.",
    InfeasibleWarning(PyUserWarning) = "simulate flies a plan the vehicle cannot fly (rotor thrust or body rate beyond its limits): the flight saturates. Not an error: turn it into one with warnings.simplefilter('error', InfeasibleWarning).",
    Px4Error(QuadcartError) = "A PX4 log (ULog) could not be read, lacks what was asked of it, or an argument is invalid; the message names the topic, parameter or argument. A subclass of QuadcartError.",
}

/// A Rust error that is raised in Python as one particular exception class.
pub(crate) trait RaisePy {
    /// The Python exception carrying this error's `Display` text.
    fn into_py_err(self) -> PyErr;
}

/// One row per Rust error type: `ErrorType => ExceptionClass`, or
/// `ErrorType => ExceptionClass | special` where `special(error)` returns
/// `Ok(exception)` for the variants raised as another class and gives the
/// others back.
macro_rules! raises {
    ($($error:ty => $exception:ty $(| $special:path)?),+ $(,)?) => {$(
        impl RaisePy for $error {
            fn into_py_err(self) -> PyErr {
                let error = self;
                $(
                    let error = match $special(error) {
                        Ok(raised) => return raised,
                        Err(error) => error,
                    };
                )?
                <$exception>::new_err(error.to_string())
            }
        }
    )+};
}

raises! {
    CoreError => QuadcartError,
    VehicleFileError => QuadcartError,
    quadcart_planner::PlanError => PlanError,
    quadcart_estimator::EstimatorError => EstimatorError,
    quadcart_estimator::IdentifyError => EstimatorError,
    quadcart_control::ControlError => ControlError,
    quadcart_sim::SimError => SimError,
    quadcart_px4::Px4Error => Px4Error | px4_special,
}

/// A PX4 log that cannot be read raises `OSError(errno, strerror, filename)`,
/// which Python turns into the subclass of its `errno`
/// (`FileNotFoundError`, `PermissionError`, `IsADirectoryError`); the filter's
/// failure is an `EstimatorError`.
fn px4_special(error: quadcart_px4::Px4Error) -> Result<PyErr, quadcart_px4::Px4Error> {
    match error {
        quadcart_px4::Px4Error::Io { path, source } => {
            let filename = path.display().to_string();
            Ok(match source.raw_os_error() {
                Some(code) => {
                    // io::Error's text ends in " (os error N)"; strerror does not.
                    let text = source.to_string();
                    let suffix = format!(" (os error {code})");
                    let strerror = text.strip_suffix(&suffix).unwrap_or(&text).to_owned();
                    PyOSError::new_err((code, strerror, filename))
                }
                None => PyOSError::new_err(format!("{filename}: {source}")),
            })
        }
        quadcart_px4::Px4Error::Identify(inner) => Ok(inner.into_py_err()),
        other => Err(other),
    }
}

/// `result.py()?` turns any mapped Rust error into its Python exception.
pub(crate) trait ResultExt<T> {
    /// Maps the error with [`RaisePy::into_py_err`].
    fn py(self) -> PyResult<T>;
}

impl<T, E: RaisePy> ResultExt<T> for Result<T, E> {
    fn py(self) -> PyResult<T> {
        self.map_err(RaisePy::into_py_err)
    }
}

/// A [`QuadcartError`] for a problem found in the bindings themselves (a
/// wrong shape, an unknown key); `message` names the offending argument.
pub(crate) fn invalid(message: impl Into<String>) -> PyErr {
    QuadcartError::new_err(message.into())
}

/// Re-raises a plain [`QuadcartError`] (an argument the bindings rejected) as
/// the subclass `T` of the function that raised it, message unchanged, so that
/// every error of `plan` is a `PlanError` and every error of the estimator an
/// `EstimatorError`.
pub(crate) fn narrow<T: pyo3::PyTypeInfo>(py: Python<'_>, err: PyErr) -> PyErr {
    if err.get_type(py).is(py.get_type::<QuadcartError>()) {
        PyErr::from_type(py.get_type::<T>(), err.value(py).to_string())
    } else {
        err
    }
}
