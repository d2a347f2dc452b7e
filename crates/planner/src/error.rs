//! The planner's error type: every way a plan can fail, with what to fix.

use quadcart_core::error::Sig;

/// Why a trajectory could not be planned or evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// An input is malformed: wrong length, non-finite, out of range.
    #[error("`{field}`: {reason}")]
    InvalidInput {
        /// The argument or field, e.g. `waypoints[3]` or `durations`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The constraints admit no trajectory.
    #[error("infeasible: {constraint}")]
    Infeasible {
        /// Which constraint set, e.g. "corridor constraints (sampled, 5 per segment) with the fixed end derivatives".
        constraint: String,
    },
    /// The solver stopped without the accuracy asked for.
    #[error("the QP solver stopped with status {status}: {detail}")]
    Inaccurate {
        /// The solver status.
        status: String,
        /// What it means for the result.
        detail: String,
    },
    /// The caller's [`Stop`](crate::Stop) asked to stop before the plan was done.
    #[error("interrupted: planning was stopped before it finished")]
    Interrupted,
    /// The optimality conditions are singular (degenerate durations or scales).
    #[error("singular optimality conditions: {detail}")]
    Singular {
        /// Where it happened.
        detail: String,
    },
    /// A time outside the trajectory.
    #[error("`t`: {} s is outside the trajectory's [0, {}] s", Sig(*t), Sig(*duration))]
    TimeOutOfRange {
        /// The requested time, s.
        t: f64,
        /// The trajectory's duration, s.
        duration: f64,
    },
    /// The flatness map failed at a sample of the trajectory (free fall, the
    /// thrust perpendicular to the heading, or non-finite values), so no attitude
    /// or rotor thrusts exist there: the trajectory cannot be flown as planned.
    #[error("the flatness map fails at t = {} s: {error}", Sig(*t))]
    Flatness {
        /// Time of the sample, s.
        t: f64,
        /// What the map reported.
        error: quadcart_core::CoreError,
    },
    /// A derivative order the trajectory does not have.
    #[error("`derivative`: {order} is above the trajectory's maximum of {max}")]
    DerivativeOutOfRange {
        /// Requested order.
        order: usize,
        /// Highest available order.
        max: usize,
    },
}

impl PlanError {
    /// Shorthand for [`PlanError::InvalidInput`].
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::InvalidInput {
            field: field.into(),
            reason: reason.into(),
        }
    }
}
