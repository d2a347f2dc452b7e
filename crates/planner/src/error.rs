//! The planner's error type: every way a plan can fail, with what to fix.

use quadcart_core::error::Sig;

use crate::request::CorridorMode;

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
    /// The corridors together with the fixed end derivatives admit no trajectory
    /// (Clarabel found the QP primal infeasible).
    #[error("infeasible: {}", constraints(.segments, *.mode, *.points))]
    Infeasible {
        /// The segments that carry a corridor (0-based indices into
        /// [`PlanRequest::corridor`](crate::PlanRequest::corridor)), ascending;
        /// empty if none does.
        segments: Vec<usize>,
        /// How the corridors were imposed.
        mode: CorridorMode,
        /// Corridor points per segment: the `n_c` samples of
        /// [`CorridorMode::Sampled`], the `n − 1` interior Bernstein control
        /// points of [`CorridorMode::Guaranteed`].
        points: usize,
    },
    /// The QP solver stopped without the accuracy asked for, also after the
    /// retries the corridor solver makes; no trajectory is returned.
    #[error(
        "the QP solver stopped with status {status} after {iterations} iterations: {}; no trajectory is returned",
        shortfall(*.status, .reason)
    )]
    Inaccurate {
        /// The solver's status (`Solved` when its solution failed the planner's
        /// own check, see `reason`).
        status: SolverStatus,
        /// Interior-point iterations taken.
        iterations: u32,
        /// What falls short.
        reason: Inaccuracy,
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
    /// The trajectory does not fit an onboard
    /// [`Reference`](quadcart_core::reference::Reference): more segments than
    /// its capacity, a degree above its maximum.
    #[error("the trajectory does not fit the onboard reference: {error}")]
    Onboard {
        /// What the reference reported.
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

/// How the QP solver (Clarabel) ended, as the planner reports it: one variant
/// per status of Clarabel's, so that callers need not depend on Clarabel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverStatus {
    /// The solver has not run.
    Unsolved,
    /// Converged to the requested accuracy.
    Solved,
    /// The constraints admit no solution (a certificate was found).
    PrimalInfeasible,
    /// The objective is unbounded below (a certificate was found).
    DualInfeasible,
    /// Converged to Clarabel's reduced accuracy only.
    AlmostSolved,
    /// Primal infeasible, to reduced accuracy.
    AlmostPrimalInfeasible,
    /// Dual infeasible, to reduced accuracy.
    AlmostDualInfeasible,
    /// The iteration limit was reached.
    MaxIterations,
    /// The time limit was reached.
    MaxTime,
    /// A numerical error, such as a failed KKT factorisation.
    NumericalError,
    /// The iterations stopped making progress.
    InsufficientProgress,
    /// The caller's [`Stop`](crate::Stop) ended the iterations.
    CallbackTerminated,
}

impl SolverStatus {
    /// What the status means for the plan.
    #[must_use]
    pub fn meaning(self) -> &'static str {
        match self {
            Self::Unsolved => "the solver did not run",
            Self::Solved => "the solution reached the requested accuracy",
            Self::PrimalInfeasible | Self::AlmostPrimalInfeasible => {
                "the constraints admit no solution"
            }
            Self::AlmostSolved => "the solution only reached Clarabel's reduced accuracy",
            Self::MaxIterations => "the iteration limit was reached before convergence",
            Self::MaxTime => "the time limit was reached before convergence",
            Self::DualInfeasible | Self::AlmostDualInfeasible => {
                "the QP looked unbounded, which a nonnegative cost cannot be: numerical trouble"
            }
            Self::NumericalError => "the KKT factorisation failed",
            Self::InsufficientProgress => "the interior-point iterations stalled",
            Self::CallbackTerminated => "the caller asked to stop",
        }
    }
}

impl std::fmt::Display for SolverStatus {
    /// The variant's name, as Clarabel prints its status.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Debug::fmt(self, f)
    }
}

/// What falls short in a [`PlanError::Inaccurate`] solve.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Inaccuracy {
    /// The status itself is short of `Solved` ([`SolverStatus::meaning`]).
    Status,
    /// Clarabel reported `Solved` but returned a non-finite solution.
    NonFinite,
    /// Clarabel reported `Solved`, but its solution violates a corridor row by
    /// more than `1e-6` of the width, also with equilibration and tolerances of
    /// `1e-12`: the problem is too badly scaled.
    CorridorViolated {
        /// The segment (0-based index into `corridor`).
        segment: usize,
        /// The violation, m.
        metres: f64,
        /// The violation as a fraction of the segment's width.
        fraction: f64,
    },
    /// Clarabel rejected the problem data before iterating.
    Rejected {
        /// Clarabel's message.
        message: String,
    },
}

/// "corridor constraints (sampled, n_c = 10 per segment, on segments 1-2 (…)) together with the fixed end derivatives".
fn constraints(segments: &[usize], mode: CorridorMode, points: usize) -> String {
    let mode = match mode {
        CorridorMode::Sampled => format!("sampled, n_c = {points} per segment"),
        CorridorMode::Guaranteed => {
            format!("guaranteed, all {points} interior Bernstein control points of the offset")
        }
    };
    let mut ranges: Vec<String> = Vec::new();
    let mut iter = segments.iter().copied().peekable();
    while let Some(first) = iter.next() {
        let mut last = first;
        while iter.peek() == Some(&(last + 1)) {
            last += 1;
            iter.next();
        }
        ranges.push(if first == last {
            first.to_string()
        } else {
            format!("{first}-{last}")
        });
    }
    if ranges.is_empty() {
        return "the waypoint, continuity and end conditions".to_string();
    }
    format!(
        "corridor constraints ({mode}, on segments {} (0-based indices into `corridor`)) together with the fixed end derivatives",
        ranges.join(", ")
    )
}

/// What falls short, in words.
fn shortfall(status: SolverStatus, reason: &Inaccuracy) -> String {
    match reason {
        Inaccuracy::Status => status.meaning().to_string(),
        Inaccuracy::NonFinite => {
            "Clarabel reported success but returned a non-finite solution".to_string()
        }
        Inaccuracy::CorridorViolated {
            segment,
            metres,
            fraction,
        } => format!(
            "Clarabel reported success, but the corridor of segment {segment} is violated by \
             {metres:.3e} m ({fraction:.1e} of its width), also with equilibration and tolerances of 1e-12: \
             the problem is too badly scaled (segment lengths, durations or widths spanning \
             too many orders of magnitude)"
        ),
        Inaccuracy::Rejected { message } => {
            format!("Clarabel rejected the problem data: {message}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn infeasible_names_the_segments_as_ranges_and_the_mode() {
        let error = PlanError::Infeasible {
            segments: vec![0, 2, 3, 4, 7],
            mode: CorridorMode::Sampled,
            points: 10,
        };
        assert_eq!(
            error.to_string(),
            "infeasible: corridor constraints (sampled, n_c = 10 per segment, on segments 0, 2-4, 7 \
             (0-based indices into `corridor`)) together with the fixed end derivatives"
        );
        let error = PlanError::Infeasible {
            segments: vec![1],
            mode: CorridorMode::Guaranteed,
            points: 6,
        };
        assert!(error.to_string().contains(
            "(guaranteed, all 6 interior Bernstein control points of the offset, on segments 1 "
        ));
    }

    #[test]
    fn inaccurate_says_the_status_the_iterations_and_what_falls_short() {
        let error = PlanError::Inaccurate {
            status: SolverStatus::MaxIterations,
            iterations: 200,
            reason: Inaccuracy::Status,
        };
        assert_eq!(
            error.to_string(),
            "the QP solver stopped with status MaxIterations after 200 iterations: the iteration \
             limit was reached before convergence; no trajectory is returned"
        );
        let error = PlanError::Inaccurate {
            status: SolverStatus::Solved,
            iterations: 9,
            reason: Inaccuracy::CorridorViolated {
                segment: 3,
                metres: 1.25e-5,
                fraction: 1.2e-4,
            },
        };
        assert!(error.to_string().starts_with(
            "the QP solver stopped with status Solved after 9 iterations: Clarabel reported \
             success, but the corridor of segment 3 is violated by 1.250e-5 m (1.2e-4 of its width)"
        ));
    }
}
