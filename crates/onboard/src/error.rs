//! The one error type of `quadcart-onboard`: the estimator's or the
//! controller's, with which of the two said it, or a bad setting.

use core::fmt;

use quadcart_control::ControlError;
use quadcart_core::Real;
use quadcart_estimator::EstimatorError;

/// Everything that can go wrong in a tick or in setting up the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum OnboardError {
    /// The estimator refused the sample (the filter is unchanged).
    Estimator(EstimatorError),
    /// The controller refused the step (it is unchanged; the held command too).
    Control(ControlError),
    /// The onboard reference cannot be evaluated (it is empty, or the time is
    /// not finite).
    Reference(quadcart_core::CoreError),
    /// A recording ([`crate::recording`]) is malformed.
    Recording {
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A setting of the loop is out of its range.
    Setting {
        /// The field, e.g. `adaptation.rate`.
        field: &'static str,
        /// What it must be.
        reason: &'static str,
        /// The rejected value.
        value: f64,
    },
}

impl fmt::Display for OnboardError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Estimator(error) => error.fmt(f),
            Self::Control(error) => error.fmt(f),
            Self::Reference(error) => write!(f, "reference: {error}"),
            Self::Recording { reason } => write!(f, "recording: {reason}"),
            Self::Setting {
                field,
                reason,
                value,
            } => write!(f, "`{field}`: {reason}, got {value}"),
        }
    }
}

impl core::error::Error for OnboardError {}

impl From<EstimatorError> for OnboardError {
    fn from(error: EstimatorError) -> Self {
        Self::Estimator(error)
    }
}

impl From<ControlError> for OnboardError {
    fn from(error: ControlError) -> Self {
        Self::Control(error)
    }
}

/// `value` if it is finite and positive, else [`OnboardError::Setting`].
pub(crate) fn positive<S: Real>(field: &'static str, value: S) -> Result<S, OnboardError> {
    if value.is_finite() && value > S::zero() {
        Ok(value)
    } else {
        Err(OnboardError::Setting {
            field,
            reason: "must be finite and positive",
            value: value.to_f64(),
        })
    }
}
