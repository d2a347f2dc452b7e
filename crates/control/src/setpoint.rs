//! Setpoints of the inner modes: an attitude with a collective thrust, or body
//! rates with a collective thrust (what a pilot's sticks or an outer loop
//! command).
//!
//! In the controller's scalar `S` (`f64` by default, `f32` onboard).

use nalgebra::Vector3;
use quadcart_core::{Quaternion, Real};

use crate::error::{ControlError, bounded_all, non_negative};

/// A desired attitude and collective thrust ([`crate::Controller::attitude`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeSetpoint<S = f64> {
    /// Desired attitude, body to world (normalised by the controller).
    pub attitude: Quaternion<S>,
    /// Collective thrust along body z, N (not negative).
    pub thrust: S,
}

impl<S: Real> AttitudeSetpoint<S> {
    /// Level at yaw `yaw` (rad) with collective `thrust` (N).
    #[must_use]
    pub fn level(yaw: S, thrust: S) -> Self {
        Self {
            attitude: Quaternion::from_euler_zyx(S::zero(), S::zero(), yaw),
            thrust,
        }
    }

    /// Checks the numbers and returns the unit attitude.
    ///
    /// # Errors
    /// [`ControlError::NonFinite`], [`ControlError::OutOfRange`] (beyond
    /// [`MAX_MAGNITUDE`](crate::config::MAX_MAGNITUDE)) or [`ControlError::Negative`] naming
    /// `setpoint.attitude` or `setpoint.thrust`, [`ControlError::ZeroQuaternion`]
    /// for a zero attitude.
    pub fn validate(&self) -> Result<Quaternion<S>, ControlError> {
        bounded_all(self.attitude.to_vector().iter(), "setpoint.attitude")?;
        bounded_all([self.thrust].iter(), "setpoint.thrust")?;
        non_negative(self.thrust, "setpoint.thrust")?;
        self.attitude
            .normalize()
            .map_err(|_| ControlError::ZeroQuaternion {
                field: "setpoint.attitude",
            })
    }
}

/// Desired body rates and collective thrust ([`crate::Controller::rate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateSetpoint<S = f64> {
    /// Desired body rates, body axes, rad/s.
    pub omega: Vector3<S>,
    /// Collective thrust along body z, N (not negative).
    pub thrust: S,
}

impl<S: Real> RateSetpoint<S> {
    /// Checks the numbers.
    ///
    /// # Errors
    /// [`ControlError::NonFinite`], [`ControlError::OutOfRange`] (beyond
    /// [`MAX_MAGNITUDE`](crate::config::MAX_MAGNITUDE)) or [`ControlError::Negative`] naming
    /// `setpoint.omega` or `setpoint.thrust`.
    pub fn validate(&self) -> Result<(), ControlError> {
        bounded_all(self.omega.iter(), "setpoint.omega")?;
        bounded_all([self.thrust].iter(), "setpoint.thrust")?;
        non_negative(self.thrust, "setpoint.thrust")
    }
}
