//! Yaw as the fourth flat output (thesis 4.1-4.2, `k_ψ = 2`).
//!
//! The thesis plans yaw next to position, minimising `∫ (d^{k_ψ} ψ / dt^{k_ψ})² dt`
//! with `k_ψ = 2` and zero yaw rate at both ends (4.2). Two things differ from
//! the position axes:
//!
//! - Angles wrap. Setpoints from an exploration algorithm come in `(−π, π]` or
//!   any other branch, and interpolating `3.0 → −3.0` rad literally would turn
//!   the vehicle almost a full circle the long way. [`unwrap`] first replaces
//!   every step between consecutive setpoints by its representative in
//!   `(−π, π]`, so the planned yaw always takes the short way round.
//! - `k = 2` makes the optimum a cubic spline (`ψ⁽⁴⁾ = 0` on each segment, C² at
//!   the knots), so the degree is 3.
//!
//! The problem is solved by the same banded solver as the positions, one axis
//! ([`hermite::solve_scalar`]).
//!
//! ```
//! use quadcart_planner::yaw;
//!
//! let track = yaw::plan(&[3.0, -3.0], &[1.0])?;
//! let step = 2.0 * std::f64::consts::PI - 6.0; // the short way round, not −6
//! assert!((track.coefficients.iter().sum::<f64>() - (3.0 + step)).abs() < 1e-12);
//! # Ok::<(), quadcart_planner::PlanError>(())
//! ```

use std::f64::consts::PI;

use nalgebra::Vector3;

use crate::{PlanError, YawTrack, hermite};

/// Minimised derivative of yaw, `k_ψ`.
pub const YAW_DERIVATIVE: usize = 2;
/// Degree of the yaw pieces (`2 k_ψ − 1`).
pub const YAW_DEGREE: usize = 3;

/// The step `delta` wrapped into `(−π, π]`.
fn wrap_step(delta: f64) -> f64 {
    let wrapped = delta - 2.0 * PI * ((delta - PI) / (2.0 * PI)).ceil();
    // Rounding can land just outside the interval for steps near ±π.
    if wrapped <= -PI {
        wrapped + 2.0 * PI
    } else if wrapped > PI {
        wrapped - 2.0 * PI
    } else {
        wrapped
    }
}

/// Unwraps `angles` (rad): keeps the first and replaces every step to the next by
/// its representative in `(−π, π]`, so that consecutive angles differ by at most π.
///
/// ```
/// let unwrapped = quadcart_planner::yaw::unwrap(&[3.0, -3.0]);
/// assert!((unwrapped[1] - (3.0 + 2.0 * std::f64::consts::PI - 6.0)).abs() < 1e-15);
/// ```
#[must_use]
pub fn unwrap(angles: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(angles.len());
    let mut previous_raw = 0.0;
    let mut current = 0.0;
    for (i, &angle) in angles.iter().enumerate() {
        current = if i == 0 {
            angle
        } else {
            current + wrap_step(angle - previous_raw)
        };
        previous_raw = angle;
        out.push(current);
    }
    out
}

/// Plans yaw through `angles` (rad, one per waypoint) with segment `durations`
/// (s): unwraps them, then solves the minimum-acceleration problem (cubic pieces,
/// zero yaw rate at both ends). [`YawTrack::cost`] is `∫ ψ̈² dt`.
///
/// # Errors
/// [`PlanError::InvalidInput`] for non-finite angles or mismatched lengths;
/// [`PlanError::Singular`] as for [`hermite::solve`].
pub fn plan(angles: &[f64], durations: &[f64]) -> Result<YawTrack, PlanError> {
    if let Some(i) = angles.iter().position(|a| !a.is_finite()) {
        return Err(PlanError::invalid(format!("yaw[{i}]"), "must be finite"));
    }
    if angles.len() != durations.len() + 1 {
        return Err(PlanError::invalid(
            "yaw",
            format!(
                "need one angle per waypoint ({}), got {}",
                durations.len() + 1,
                angles.len()
            ),
        ));
    }
    let unwrapped = unwrap(angles);
    let rest = [Some(0.0)];
    let (coefficients, cost) = hermite::solve_scalar(
        &unwrapped,
        durations,
        YAW_DERIVATIVE,
        YAW_DEGREE,
        &rest,
        &rest,
    )?;
    Ok(YawTrack {
        degree: YAW_DEGREE,
        coefficients,
        cost,
    })
}

/// Yaw setpoints that follow the path, rad: the heading of each segment's
/// chord at its first waypoint, the last waypoint keeping the last segment's
/// heading; a vertical segment (horizontal extent below 1 µm) keeps the
/// heading before it (0 at the start). A scenario's `yaw = "follow"`.
///
/// ```
/// use nalgebra::Vector3;
/// use quadcart_planner::yaw;
///
/// let path = [Vector3::zeros(), Vector3::new(0.0, 1.0, 0.0), Vector3::new(0.0, 1.0, 2.0)];
/// assert_eq!(yaw::follow(&path), vec![std::f64::consts::FRAC_PI_2; 3]);
/// ```
#[must_use]
pub fn follow(waypoints: &[Vector3<f64>]) -> Vec<f64> {
    let mut yaw = Vec::with_capacity(waypoints.len());
    let mut last = 0.0;
    for pair in waypoints.windows(2) {
        let d = pair[1] - pair[0];
        if d.xy().norm() > 1e-6 {
            last = d.y.atan2(d.x);
        }
        yaw.push(last);
    }
    yaw.push(last);
    yaw
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_wrapped_into_the_half_open_interval() {
        assert!((wrap_step(PI) - PI).abs() < 1e-15);
        assert!((wrap_step(-PI) - PI).abs() < 1e-15);
        assert!((wrap_step(-6.0) - (2.0 * PI - 6.0)).abs() < 1e-15);
        assert!((wrap_step(7.0) - (7.0 - 2.0 * PI)).abs() < 1e-15);
        assert!((wrap_step(0.3) - 0.3).abs() < 1e-15);
    }
}
