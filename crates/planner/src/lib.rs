//! # quadcart-planner
//!
//! Minimum-snap trajectories through waypoints and corridors (thesis chapter 4,
//! after Mellinger & Kumar and Richter, Bry & Roy).
//!
//! Each axis is a piecewise polynomial of degree `n` (7) through `m + 1`
//! waypoints; the plan minimises `Σ_axes ∫ ‖dᵏp/dtᵏ‖² dt` (`k = 4`, snap) with
//! positions fixed at the waypoints, derivatives `1..k−1` continuous and the end
//! derivatives fixed or free (4.2). Yaw is a fourth output minimising `∫ ψ̈² dt`.
//!
//! - Without corridors the optimum is found by a direct, block-tridiagonal solve
//!   of the optimality conditions in the derivatives at the waypoints: `O(m)`.
//! - With corridors (4.23)-(4.28) all three axes become one sparse QP, solved
//!   by Clarabel; its status is checked and anything but `Solved` is an error.
//! - Both work in nondimensional time and length (4.4) ([`scaling`]), so the
//!   answer does not depend on the units of the problem.
//!
//! Conventions: metres, seconds, radians; coefficients ascending in local
//! seconds `s = t − tᵢ`.
//!
//! ```
//! use nalgebra::Vector3;
//! use quadcart_planner::{plan, PlanRequest};
//!
//! let waypoints = vec![Vector3::zeros(), Vector3::new(1.0, 2.0, 0.5), Vector3::new(3.0, 1.0, 1.0)];
//! let trajectory = plan(&PlanRequest::new(waypoints, vec![1.0, 2.0]))?;
//! assert!((trajectory.evaluate(1.0, 0)? - Vector3::new(1.0, 2.0, 0.5)).norm() < 1e-12);
//! assert!(trajectory.evaluate(3.0, 1)?.norm() < 1e-12); // ends at rest
//! # Ok::<(), quadcart_planner::PlanError>(())
//! ```

use std::borrow::Cow;
use std::cell::RefCell;

pub mod corridor;
pub mod error;
pub mod feasibility;
pub mod hermite;
pub mod polynomial;
pub mod request;
pub mod scaling;
pub mod stop;
pub mod timing;
pub mod trajectory;
pub mod yaw;

pub use error::{Inaccuracy, PlanError, SolverStatus};
pub use request::{
    CorridorMode, EndConditions, MAX_COORDINATE, MAX_CORRIDOR_POINTS, MAX_CORRIDOR_SAMPLES,
    MAX_REFINED_CORRIDOR_WORK, MAX_SEGMENT_DURATION, MAX_SEGMENTS, MIN_CORRIDOR_WIDTH,
    MIN_SEGMENT_DURATION, PlanRequest,
};
pub use stop::Stop;
pub use trajectory::{Trajectory, YawTrack};

/// Which solver to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// The banded direct solve without corridors, Clarabel with them.
    #[default]
    Auto,
    /// Always the QP (for cross-checking the direct solve).
    Qp,
}

/// Plans a trajectory.
///
/// Corridor problems are solved by a [`corridor::CorridorPlanner`] of this call's
/// own, which the solves of a duration refinement share; to share Clarabel's setup
/// between calls when replanning, keep a [`corridor::CorridorPlanner`].
///
/// # Errors
/// [`PlanError::InvalidInput`] for malformed requests, [`PlanError::Infeasible`]
/// when the corridors and end conditions admit no trajectory,
/// [`PlanError::Inaccurate`] when the QP solver stops short.
pub fn plan(request: &PlanRequest) -> Result<Trajectory, PlanError> {
    plan_with(request, Method::Auto)
}

/// Plans a trajectory with a chosen [`Method`].
///
/// # Errors
/// As [`plan`].
pub fn plan_with(request: &PlanRequest, method: Method) -> Result<Trajectory, PlanError> {
    plan_stoppable(request, method, None)
}

/// Plans a trajectory, asking `stop` between the QP solver's iterations and
/// before each solve whether to give up (see [`stop`]).
///
/// # Errors
/// As [`plan`], and [`PlanError::Interrupted`] as soon as `stop` is requested.
pub fn plan_until(
    request: &PlanRequest,
    method: Method,
    stop: &Stop,
) -> Result<Trajectory, PlanError> {
    plan_stoppable(request, method, Some(stop))
}

fn plan_stoppable(
    request: &PlanRequest,
    method: Method,
    stop: Option<&Stop>,
) -> Result<Trajectory, PlanError> {
    request.validate()?;
    let durations = match &request.durations {
        Some(d) => Cow::Borrowed(d.as_slice()),
        None => Cow::Owned(timing::allocate(request)?),
    };
    // One corridor planner for every solve of this call (refinement repeats the shape).
    let planner = RefCell::new(corridor::CorridorPlanner::new());
    let solve = |durations: &[f64]| {
        if stop.is_some_and(Stop::requested) {
            return Err(PlanError::Interrupted);
        }
        match (method, request.has_corridor()) {
            (Method::Auto, false) => hermite::solve(request, durations),
            _ => planner.borrow_mut().plan(request, durations, stop),
        }
    };
    let durations = match (request.durations.is_none(), request.time_penalty) {
        (true, Some(penalty)) => Cow::Owned(timing::refine(&durations, penalty, &solve)?),
        _ => durations,
    };
    let trajectory = solve(&durations)?;
    match &request.yaw {
        None => Ok(trajectory),
        Some(angles) => trajectory.with_yaw(yaw::plan(angles, &durations)?),
    }
}
