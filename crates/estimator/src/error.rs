//! The one error type of `quadcart-estimator`.
//!
//! A small `Copy` enum, so it works without an allocator. Every variant that
//! rejects an input names the argument or configuration field as the public
//! API spells it, and its `Display` text is the message users see (from Python
//! it becomes `quadcart.EstimatorError`). A call that returns an error leaves
//! the filter exactly as it was before the call.

use core::fmt;

use quadcart_core::error::Sig;

use crate::parameters::PARAMETER_NAMES;

/// Why the covariance was declared diverged, see [`EstimatorError::Diverged`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Divergence {
    /// The state or the covariance holds a NaN or an infinity.
    NonFinite,
    /// A diagonal element of the covariance is not positive.
    NonPositiveVariance,
    /// A correlation coefficient has magnitude above one (a 2×2 minor is negative).
    Correlation,
    /// The Cholesky factorisation of the innovation covariance `S` failed.
    InnovationCovariance,
    /// The Cholesky factorisation of the state covariance `P` failed.
    Covariance,
}

impl fmt::Display for Divergence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "the state or covariance is not finite",
            Self::NonPositiveVariance => "a variance is not positive",
            Self::Correlation => "a correlation exceeds one in magnitude",
            Self::InnovationCovariance => "the innovation covariance is not positive definite",
            Self::Covariance => "the covariance is not positive definite",
        })
    }
}

/// Everything that can go wrong in `quadcart-estimator`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum EstimatorError {
    /// An input or setting that must be finite holds a NaN or an infinity.
    NonFinite {
        /// The argument or field, e.g. `gyro` or `process_noise.omega`.
        argument: &'static str,
    },
    /// A time step is not finite and positive.
    InvalidTimeStep {
        /// The rejected step, s.
        dt: f64,
    },
    /// A setting that must be strictly positive is not.
    NonPositive {
        /// The field, e.g. `measurement_noise.gyro_std`.
        argument: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A setting that must not be negative is.
    Negative {
        /// The field, e.g. `process_noise.motor`.
        argument: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A centre-of-mass offset at or beyond the bound of the logistic, the
    /// largest horizontal arm length.
    OffsetOutOfRange {
        /// The field, e.g. `cog_offset_x`.
        argument: &'static str,
        /// The rejected value, m.
        value: f64,
        /// The bound, m.
        bound: f64,
    },
    /// A setting that must be greater than a bound is not.
    NotAbove {
        /// The field, e.g. `warm_start.span`.
        argument: &'static str,
        /// The rejected value.
        value: f64,
        /// The bound it must exceed.
        bound: f64,
    },
    /// A setting not greater than another one that it must exceed.
    NotAboveField {
        /// The field, e.g. `bounds.max_time_constant`.
        argument: &'static str,
        /// The rejected value.
        value: f64,
        /// The field it must exceed, e.g. `bounds.min_time_constant`.
        other: &'static str,
        /// That field's value.
        bound: f64,
    },
    /// A setting above its largest meaningful value.
    AboveMaximum {
        /// The field, e.g. `initial_std.motor_time_constant`.
        argument: &'static str,
        /// The rejected value.
        value: f64,
        /// The largest value allowed.
        bound: f64,
    },
    /// A name that is not one of [`PARAMETER_NAMES`], in a list of
    /// parameter names.
    UnknownParameter {
        /// The setting, e.g. `frozen`.
        argument: &'static str,
        /// The position of the name in the list.
        position: usize,
    },
    /// Cart-aware mode on a vehicle with a cart needs the cart angle.
    MissingCartAngle,
    /// Recorded arrays of different lengths (the `identify` helper).
    LengthMismatch {
        /// The argument whose length differs from `t`.
        argument: &'static str,
        /// The length of `t`.
        expected: usize,
        /// Its length.
        got: usize,
    },
    /// Fewer samples than an operation needs (the `identify` helper needs one).
    NoSamples,
    /// Sample times that do not increase strictly (the `identify` helper).
    NotIncreasing,
    /// The filter's covariance lost positive definiteness or became non-finite.
    /// The update that caused it was undone: the filter holds its previous state.
    Diverged {
        /// What the check found.
        reason: Divergence,
    },
}

impl EstimatorError {
    /// The argument or setting this error names (`gyro`,
    /// `process_noise.omega`, `dt`, `cart_angle`, `t`); `None` when the
    /// filter itself diverged.
    #[must_use]
    pub const fn field(&self) -> Option<&'static str> {
        match *self {
            Self::NonFinite { argument }
            | Self::NonPositive { argument, .. }
            | Self::Negative { argument, .. }
            | Self::OffsetOutOfRange { argument, .. }
            | Self::NotAbove { argument, .. }
            | Self::AboveMaximum { argument, .. }
            | Self::NotAboveField { argument, .. }
            | Self::UnknownParameter { argument, .. }
            | Self::LengthMismatch { argument, .. } => Some(argument),
            Self::InvalidTimeStep { .. } => Some("dt"),
            Self::MissingCartAngle => Some("cart_angle"),
            Self::NoSamples | Self::NotIncreasing => Some("t"),
            Self::Diverged { .. } => None,
        }
    }

    /// What is wrong with [`EstimatorError::field`], without naming it
    /// (`must be positive, got -1`): for callers that name the field in
    /// their own terms (the scenario's `estimator.process_noise.omega`).
    #[must_use]
    pub const fn reason(&self) -> Reason<'_> {
        Reason(self)
    }
}

/// What is wrong, without the field: the second half of the message
/// ([`EstimatorError::reason`]).
#[derive(Debug, Clone, Copy)]
pub struct Reason<'a>(&'a EstimatorError);

impl fmt::Display for EstimatorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.field() {
            Some(field) => write!(f, "`{field}`: {}", self.reason()),
            None => write!(f, "{}", self.reason()),
        }
    }
}

impl fmt::Display for Reason<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self.0 {
            EstimatorError::NonFinite { .. } => write!(f, "must be finite"),
            EstimatorError::InvalidTimeStep { dt } => {
                write!(f, "must be finite and positive, got {}", Sig(dt))
            }
            EstimatorError::NonPositive { value, .. } => {
                write!(f, "must be positive, got {}", Sig(value))
            }
            EstimatorError::Negative { value, .. } => {
                write!(f, "must not be negative, got {}", Sig(value))
            }
            EstimatorError::OffsetOutOfRange { value, bound, .. } => write!(
                f,
                "must lie strictly within ±{} m (the largest arm length), got {}",
                Sig(bound),
                Sig(value)
            ),
            EstimatorError::NotAbove { value, bound, .. } => {
                write!(f, "must be greater than {}, got {}", Sig(bound), Sig(value))
            }
            EstimatorError::NotAboveField {
                value,
                other,
                bound,
                ..
            } => write!(
                f,
                "must be greater than `{other}` ({}), got {}",
                Sig(bound),
                Sig(value)
            ),
            EstimatorError::AboveMaximum { value, bound, .. } => write!(
                f,
                "must be at most {} (docs/limits.md), got {}",
                Sig(bound),
                Sig(value)
            ),
            EstimatorError::UnknownParameter { position, .. } => {
                write!(
                    f,
                    "entry {position} is not a parameter name, expected one of "
                )?;
                for (k, name) in PARAMETER_NAMES.iter().enumerate() {
                    let separator = if k == 0 { "" } else { ", " };
                    write!(f, "{separator}\"{name}\"")?;
                }
                Ok(())
            }
            EstimatorError::MissingCartAngle => {
                write!(f, "required in cart-aware mode for a vehicle with a cart")
            }
            EstimatorError::LengthMismatch { expected, got, .. } => write!(
                f,
                "expected {expected} samples (the length of `t`), got {got}"
            ),
            EstimatorError::NoSamples => write!(f, "needs at least one sample"),
            EstimatorError::NotIncreasing => write!(f, "sample times must increase strictly"),
            EstimatorError::Diverged { reason } => {
                write!(f, "the filter diverged ({reason}); the update was undone")
            }
        }
    }
}

impl core::error::Error for EstimatorError {}
