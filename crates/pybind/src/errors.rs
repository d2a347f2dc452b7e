//! The one place where Rust errors become Python exceptions.
//!
//! Every exception of the module derives from [`QuadcartError`], itself a
//! `ValueError`, and carries the Rust error's `Display` text as its message
//! and its typed parts as attributes: `.field` (the argument or field the
//! message names, e.g. `body.mass`), `.path` (the file, as a string) and
//! `.segments` (the trajectory segments a plan failed on), each `None` where it
//! does not apply. A file that cannot be read or written is the `OSError`
//! subclass Python raises for its `errno` (`FileNotFoundError` for a missing
//! file), with `.filename` and `.path`. The one warning,
//! [`InfeasibleWarning`], is a `UserWarning`.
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
//! classes first: an I/O failure as its `OSError`, and a failure of the
//! filter inside a PX4 identification an `EstimatorError`, as
//! `quadcart.identify` raises it. [`Details`] gives each error type's
//! attributes.

use std::path::Path;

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

        /// Adds every exception class to the module, and the attributes
        /// every quadcart error has (`None` unless an error sets them).
        pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
            let py = m.py();
            $(m.add(stringify!($name), py.get_type::<$name>())?;)+
            let base = py.get_type::<QuadcartError>();
            for attribute in ATTRIBUTES {
                base.setattr(attribute, py.None())?;
            }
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
    LogError(QuadcartError) = "An MCAP flight log is not a quadcart log, is damaged beyond its first chunk, or a message does not decode; .path names the file. A subclass of QuadcartError.",
}

/// The attributes of every quadcart exception.
const ATTRIBUTES: [&str; 3] = ["field", "path", "segments"];

/// What an exception carries besides its message, set as its attributes.
#[derive(Debug, Default)]
pub(crate) struct Details {
    /// `.field`: the argument or field the message names.
    pub(crate) field: Option<String>,
    /// `.path`: the file.
    pub(crate) path: Option<String>,
    /// `.segments`: the trajectory segments (from 0) a plan failed on.
    pub(crate) segments: Option<Vec<usize>>,
}

impl Details {
    fn field(field: Option<impl ToString>) -> Self {
        Self {
            field: field.map(|f| f.to_string()),
            ..Self::default()
        }
    }

    fn path(path: &Path) -> Self {
        Self {
            path: Some(path.display().to_string()),
            ..Self::default()
        }
    }

    /// Sets the attributes on the exception `err`.
    fn attach(self, err: PyErr) -> PyErr {
        Python::attach(|py| {
            let value = err.value(py);
            let set = || -> PyResult<()> {
                value.setattr("field", self.field)?;
                value.setattr("path", self.path)?;
                value.setattr("segments", self.segments)?;
                Ok(())
            };
            // Setting attributes on a fresh exception instance cannot fail
            // short of memory exhaustion; the message is what matters then.
            set().map_or_else(|e| e, |()| err)
        })
    }
}

/// An error type's [`Details`].
pub(crate) trait Detailed {
    /// The attributes of its exception.
    fn details(&self) -> Details;
}

impl Detailed for CoreError {
    fn details(&self) -> Details {
        Details::field(self.field())
    }
}

impl Detailed for VehicleFileError {
    fn details(&self) -> Details {
        let (origin, field) = match self {
            Self::Io { path, .. } => (path, None),
            Self::Parse { origin, .. } => (origin, None),
            Self::Invalid { origin, error } => (origin, error.field()),
        };
        Details {
            path: file_origin(origin),
            ..Details::field(field)
        }
    }
}

impl Detailed for quadcart_planner::PlanError {
    fn details(&self) -> Details {
        match self {
            Self::InvalidInput { field, .. } => Details::field(Some(field)),
            Self::Infeasible { segments, .. } => Details {
                segments: Some(segments.clone()),
                ..Details::default()
            },
            Self::TimeOutOfRange { .. } => Details::field(Some("t")),
            Self::DerivativeOutOfRange { .. } => Details::field(Some("derivative")),
            Self::Flatness { error, .. } => error.details(),
            _ => Details::default(),
        }
    }
}

impl Detailed for quadcart_estimator::EstimatorError {
    fn details(&self) -> Details {
        Details::field(self.field())
    }
}

impl Detailed for quadcart_estimator::IdentifyError {
    fn details(&self) -> Details {
        self.error.details()
    }
}

impl Detailed for quadcart_control::ControlError {
    fn details(&self) -> Details {
        match self {
            Self::Core(e) => e.details(),
            _ => Details::field(self.field()),
        }
    }
}

impl Detailed for quadcart_sim::SimError {
    fn details(&self) -> Details {
        match self {
            Self::Parse { origin, .. } => Details {
                path: file_origin(origin),
                ..Details::default()
            },
            Self::Scenario { field, .. } => Details::field(Some(field)),
            Self::Io { path, .. } => Details::path(path),
            Self::Plan(e) => e.details(),
            Self::Physics { error, .. } => error.details(),
            Self::Control { error, .. } => error.details(),
            Self::Estimator { error, .. } => error.details(),
            Self::Log(e) => e.details(),
            Self::Observer(_) => Details::default(),
        }
    }
}

impl Detailed for quadcart_px4::Px4Error {
    fn details(&self) -> Details {
        match self {
            Self::Io { path, .. } | Self::NotUlog { path, .. } => Details::path(path),
            Self::Argument { argument, .. } => Details::field(Some(argument)),
            Self::Identify(e) => e.details(),
            _ => Details::default(),
        }
    }
}

impl Detailed for quadcart_log::LogError {
    fn details(&self) -> Details {
        match self {
            Self::Io { path, .. }
            | Self::Mcap { path, .. }
            | Self::NotMcap { path }
            | Self::Encode { path, .. }
            | Self::WrongMessage { path, .. }
            | Self::BadTime { path, .. } => Details::path(path),
            _ => Details::default(),
        }
    }
}

/// A parse error's origin as a path: `None` for text that came from no file
/// (`<string>`, `<default>`).
fn file_origin(origin: &str) -> Option<String> {
    (!origin.starts_with('<')).then(|| origin.to_owned())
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
                error.details().attach(<$exception>::new_err(error.to_string()))
            }
        }
    )+};
}

raises! {
    CoreError => QuadcartError,
    VehicleFileError => QuadcartError | vehicle_special,
    quadcart_planner::PlanError => PlanError,
    quadcart_estimator::EstimatorError => EstimatorError,
    quadcart_estimator::IdentifyError => EstimatorError,
    quadcart_control::ControlError => ControlError,
    quadcart_sim::SimError => SimError | sim_special,
    quadcart_px4::Px4Error => Px4Error | px4_special,
    quadcart_log::LogError => LogError | log_special,
}

/// A file that cannot be read or written raises `OSError(errno, strerror,
/// filename)`, which Python turns into the subclass of its `errno`
/// (`FileNotFoundError`, `PermissionError`, `IsADirectoryError`), with `.path`
/// also set.
fn os_error(path: &Path, source: &std::io::Error) -> PyErr {
    let filename = path.display().to_string();
    let err = match source.raw_os_error() {
        Some(code) => {
            // io::Error's text ends in " (os error N)"; strerror does not.
            let text = source.to_string();
            let suffix = format!(" (os error {code})");
            let strerror = text.strip_suffix(&suffix).unwrap_or(&text).to_owned();
            PyOSError::new_err((code, strerror, filename))
        }
        None => PyOSError::new_err(format!("{filename}: {source}")),
    };
    Details::path(path).attach(err)
}

/// A PX4 log that cannot be read is its `OSError`; the filter's failure is an
/// `EstimatorError`.
fn px4_special(error: quadcart_px4::Px4Error) -> Result<PyErr, quadcart_px4::Px4Error> {
    match error {
        quadcart_px4::Px4Error::Io { path, source } => Ok(os_error(&path, &source)),
        quadcart_px4::Px4Error::Identify(inner) => Ok(inner.into_py_err()),
        other => Err(other),
    }
}

/// A log that cannot be read or written is its `OSError`.
fn log_special(error: quadcart_log::LogError) -> Result<PyErr, quadcart_log::LogError> {
    match error {
        quadcart_log::LogError::Io { path, source, .. } => Ok(os_error(&path, &source)),
        other => Err(other),
    }
}

/// A scenario or log file that cannot be read or written is its `OSError`.
fn sim_special(error: quadcart_sim::SimError) -> Result<PyErr, quadcart_sim::SimError> {
    match error {
        quadcart_sim::SimError::Io { path, source } => Ok(os_error(&path, &source)),
        quadcart_sim::SimError::Log(inner) => {
            log_special(inner).map_err(quadcart_sim::SimError::Log)
        }
        other => Err(other),
    }
}

/// A vehicle file that cannot be read is its `OSError`.
fn vehicle_special(error: VehicleFileError) -> Result<PyErr, VehicleFileError> {
    match error {
        VehicleFileError::Io { path, source } => Ok(os_error(Path::new(&path), &source)),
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

/// The [`LogError`] for an MCAP file that another program wrote (it has no
/// `scenario` metadata), naming the file and that program (`library`).
pub(crate) fn not_a_quadcart_log(path: &Path, library: &str) -> PyErr {
    let message = format!(
        "{}: not a quadcart log (no `scenario` metadata; written by {library:?})",
        path.display()
    );
    Details::path(path).attach(LogError::new_err(message))
}

/// A [`QuadcartError`] for a problem found in the bindings themselves (a
/// wrong shape, an unknown key); `message` names the offending argument.
pub(crate) fn invalid(message: impl Into<String>) -> PyErr {
    QuadcartError::new_err(message.into())
}

/// As [`invalid`], with `.field` set to the dotted `field` the message names
/// (`controller.gains.position`).
pub(crate) fn invalid_field(field: &str, message: impl Into<String>) -> PyErr {
    Details::field(Some(field)).attach(invalid(message))
}

/// Re-raises a plain [`QuadcartError`] (an argument the bindings rejected) as
/// the subclass `T` of the function that raised it, message unchanged, so that
/// every error of `plan` is a `PlanError` and every error of the estimator an
/// `EstimatorError`.
pub(crate) fn narrow<T: pyo3::PyTypeInfo>(py: Python<'_>, err: PyErr) -> PyErr {
    if err.get_type(py).is(py.get_type::<QuadcartError>()) {
        let value = err.value(py);
        let attribute = |name: &str| value.getattr(name).ok().and_then(|v| v.extract().ok());
        let details = Details {
            field: attribute("field"),
            path: attribute("path"),
            segments: value
                .getattr("segments")
                .ok()
                .and_then(|v| v.extract().ok()),
        };
        details.attach(PyErr::from_type(py.get_type::<T>(), value.to_string()))
    } else {
        err
    }
}
