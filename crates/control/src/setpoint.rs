//! Setpoints of the inner modes: an attitude with a collective thrust, or body
//! rates with a collective thrust (what a pilot's sticks or an outer loop
//! command).

use nalgebra::Vector3;
use quadcart_core::Quaternion;

use crate::config::MAX_MAGNITUDE;
use crate::error::{ControlError, bounded_all, non_negative};

/// A desired attitude and collective thrust ([`crate::Controller::attitude`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeSetpoint {
    /// Desired attitude, body to world (normalised by the controller).
    pub attitude: Quaternion,
    /// Collective thrust along body z, N (not negative).
    pub thrust: f64,
}

impl AttitudeSetpoint {
    /// Level at yaw `yaw` (rad) with collective `thrust` (N).
    #[must_use]
    pub fn level(yaw: f64, thrust: f64) -> Self {
        Self {
            attitude: Quaternion::from_euler_zyx(0.0, 0.0, yaw),
            thrust,
        }
    }

    /// Checks the numbers and returns the unit attitude.
    ///
    /// # Errors
    /// [`ControlError::NonFinite`], [`ControlError::OutOfRange`] (beyond
    /// [`MAX_MAGNITUDE`]) or [`ControlError::Negative`] naming
    /// `setpoint.attitude` or `setpoint.thrust`, [`ControlError::ZeroQuaternion`]
    /// for a zero attitude.
    pub fn validate(&self) -> Result<Quaternion, ControlError> {
        bounded_all(
            self.attitude.to_vector().iter(),
            "setpoint.attitude",
            MAX_MAGNITUDE,
        )?;
        bounded_all([self.thrust].iter(), "setpoint.thrust", MAX_MAGNITUDE)?;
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
pub struct RateSetpoint {
    /// Desired body rates, body axes, rad/s.
    pub omega: Vector3<f64>,
    /// Collective thrust along body z, N (not negative).
    pub thrust: f64,
}

impl RateSetpoint {
    /// Checks the numbers.
    ///
    /// # Errors
    /// [`ControlError::NonFinite`], [`ControlError::OutOfRange`] (beyond
    /// [`MAX_MAGNITUDE`]) or [`ControlError::Negative`] naming
    /// `setpoint.omega` or `setpoint.thrust`.
    pub fn validate(&self) -> Result<(), ControlError> {
        bounded_all(self.omega.iter(), "setpoint.omega", MAX_MAGNITUDE)?;
        bounded_all([self.thrust].iter(), "setpoint.thrust", MAX_MAGNITUDE)?;
        non_negative(self.thrust, "setpoint.thrust")
    }
}
