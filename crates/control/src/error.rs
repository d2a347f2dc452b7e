//! The one error type of `quadcart-control`.
//!
//! A small `Copy` enum, so it works without an allocator. Every variant that
//! rejects an input names the argument or configuration field as the public
//! API spells it (`gains.position.damping`, `observation.attitude`,
//! `estimate.max_thrust_over_mass`, `dt`) and carries the rejected value; its
//! `Display` text is the message users see. A call that returns an error
//! leaves the controller exactly as it was before the call.

use core::fmt;

use quadcart_core::{CoreError, Real};

use crate::config::MAX_MAGNITUDE;
use quadcart_core::error::Sig;

/// Everything that can go wrong in `quadcart-control`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum ControlError {
    /// A number that must be finite is NaN or infinite.
    NonFinite {
        /// The field, e.g. `observation.velocity` or `gains.max_tilt`.
        field: &'static str,
    },
    /// A number that must be strictly positive is not.
    NonPositive {
        /// The field.
        field: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A number that must not be negative is.
    Negative {
        /// The field.
        field: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A number that must lie below a bound does not.
    TooLarge {
        /// The field.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// The (exclusive) upper bound.
        bound: f64,
    },
    /// A number outside the documented range `[min, max]` (`docs/limits.md`).
    OutOfRange {
        /// The field, e.g. `reference.acceleration` or `rate`.
        field: &'static str,
        /// The rejected value (the first component out of range of a vector).
        value: f64,
        /// The smallest accepted value.
        min: f64,
        /// The largest accepted value (infinite when there is none).
        max: f64,
    },
    /// The time since the previous call is not finite and positive.
    InvalidTimeStep {
        /// The rejected step, s.
        dt: f64,
    },
    /// A quaternion of zero norm where an attitude is expected.
    ZeroQuaternion {
        /// The field, e.g. `observation.attitude`.
        field: &'static str,
    },
    /// The estimated parameters describe no physical vehicle (for example a
    /// moment of inertia smaller than what the cart alone contributes, or
    /// principal moments that violate the triangle inequality); the core error
    /// names the offending vehicle field.
    NonPhysicalEstimate {
        /// Why the rebuilt vehicle was rejected.
        reason: CoreError,
    },
    /// An error from `quadcart-core`: an invalid vehicle, a rotor layout
    /// whose effectiveness matrix cannot be inverted, a flatness singularity.
    Core(CoreError),
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(field) = self.field() {
            write!(f, "`{field}`: ")?;
        }
        self.reason().fmt(f)
    }
}

/// The reason of a [`ControlError`], without its field
/// ([`ControlError::reason`]).
#[derive(Debug, Clone, Copy)]
pub struct Reason<'a>(&'a ControlError);

impl fmt::Display for Reason<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self.0 {
            ControlError::NonFinite { .. } => write!(f, "must be finite"),
            ControlError::NonPositive { value, .. } => {
                write!(f, "must be positive, got {}", Sig(value))
            }
            ControlError::Negative { value, .. } => {
                write!(f, "must not be negative, got {}", Sig(value))
            }
            ControlError::TooLarge { value, bound, .. } => {
                write!(f, "must be less than {}, got {}", Sig(bound), Sig(value))
            }
            ControlError::OutOfRange {
                value, min, max, ..
            } if max.is_infinite() => write!(
                f,
                "must be at least {} (docs/limits.md), got {}",
                Sig(min),
                Sig(value)
            ),
            ControlError::OutOfRange {
                value, min, max, ..
            } => write!(
                f,
                "must be between {} and {} (docs/limits.md), got {}",
                Sig(min),
                Sig(max),
                Sig(value)
            ),
            ControlError::InvalidTimeStep { dt } => {
                write!(f, "must be finite and positive, got {}", Sig(dt))
            }
            ControlError::ZeroQuaternion { .. } => {
                write!(f, "quaternion must not be zero")
            }
            ControlError::NonPhysicalEstimate { reason } => {
                write!(f, "the parameters give no physical vehicle: {reason}")
            }
            ControlError::Core(error) => fmt::Display::fmt(&error, f),
        }
    }
}

impl ControlError {
    /// The argument or configuration field this error names
    /// (`gains.position.damping`, `observation.attitude`, `dt`, `estimate`);
    /// `None` for [`Self::Core`], whose source names its own field.
    #[must_use]
    pub const fn field(&self) -> Option<&'static str> {
        match *self {
            Self::NonFinite { field }
            | Self::NonPositive { field, .. }
            | Self::Negative { field, .. }
            | Self::TooLarge { field, .. }
            | Self::OutOfRange { field, .. }
            | Self::ZeroQuaternion { field } => Some(field),
            Self::InvalidTimeStep { .. } => Some("dt"),
            Self::NonPhysicalEstimate { .. } => Some("estimate"),
            Self::Core(_) => None,
        }
    }

    /// What is wrong, without the field: the message reads
    /// `` `field`: reason `` where [`Self::field`] names one.
    #[must_use]
    pub const fn reason(&self) -> Reason<'_> {
        Reason(self)
    }
}

impl core::error::Error for ControlError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::NonPhysicalEstimate { reason } | Self::Core(reason) => Some(reason),
            _ => None,
        }
    }
}

impl From<CoreError> for ControlError {
    fn from(error: CoreError) -> Self {
        Self::Core(error)
    }
}

/// `Ok` if `x` is finite.
pub(crate) fn finite<S: Real>(x: S, field: &'static str) -> Result<(), ControlError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(ControlError::NonFinite { field })
    }
}

/// `Ok` if every component of `v` is finite.
pub(crate) fn finite_all<'a, S: Real>(
    v: impl IntoIterator<Item = &'a S>,
    field: &'static str,
) -> Result<(), ControlError> {
    if v.into_iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NonFinite { field })
    }
}

/// `Ok` if `x` is finite and strictly positive.
pub(crate) fn positive<S: Real>(x: S, field: &'static str) -> Result<(), ControlError> {
    finite(x, field)?;
    if x > S::zero() {
        Ok(())
    } else {
        Err(ControlError::NonPositive {
            field,
            value: x.to_f64(),
        })
    }
}

/// `Ok` if `x` is finite and not negative.
pub(crate) fn non_negative<S: Real>(x: S, field: &'static str) -> Result<(), ControlError> {
    finite(x, field)?;
    if x >= S::zero() {
        Ok(())
    } else {
        Err(ControlError::Negative {
            field,
            value: x.to_f64(),
        })
    }
}

/// `Ok` if every component of `v` is finite and at most
/// [`MAX_MAGNITUDE`] in magnitude.
pub(crate) fn bounded_all<'a, S: Real>(
    v: impl IntoIterator<Item = &'a S>,
    field: &'static str,
) -> Result<(), ControlError> {
    for x in v {
        finite(*x, field)?;
        if x.abs() > S::lit(MAX_MAGNITUDE) {
            return Err(ControlError::OutOfRange {
                field,
                value: x.to_f64(),
                min: -MAX_MAGNITUDE,
                max: MAX_MAGNITUDE,
            });
        }
    }
    Ok(())
}

/// `Ok` if `dt` is finite and at least [`crate::config::MIN_TIME_STEP`].
pub(crate) fn time_step<S: Real>(dt: S) -> Result<(), ControlError> {
    if !(dt.is_finite() && dt > S::zero()) {
        return Err(ControlError::InvalidTimeStep { dt: dt.to_f64() });
    }
    if dt < S::lit(crate::config::MIN_TIME_STEP) {
        return Err(ControlError::OutOfRange {
            field: "dt",
            value: dt.to_f64(),
            min: crate::config::MIN_TIME_STEP,
            max: f64::INFINITY,
        });
    }
    Ok(())
}
