//! What the controller measures: the state of the body-frame origin.
//!
//! The observation is of the **body-frame origin** (the frame's geometric
//! centre), as `quadcart_core`'s [`State`] and as a flight controller's
//! navigation filter report it, not of the centre of mass, which moves with the
//! cart: the controller finds the centre of mass from its model.

use nalgebra::Vector3;
use quadcart_core::Quaternion;
use quadcart_core::dynamics::State;

use crate::config::MAX_MAGNITUDE;
use crate::error::{ControlError, bounded_all};

/// The measured state at one instant, world frame, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Position of the body-frame origin, m.
    pub position: Vector3<f64>,
    /// Velocity of the body-frame origin, m/s.
    pub velocity: Vector3<f64>,
    /// Attitude, body to world (normalised by the controller; must not be zero).
    pub attitude: Quaternion,
    /// Body rates, body axes, rad/s.
    pub omega: Vector3<f64>,
}

impl From<&State> for Observation {
    /// The true state as an observation (perfect sensing).
    fn from(state: &State) -> Self {
        Self {
            position: state.position,
            velocity: state.velocity,
            attitude: state.attitude,
            omega: state.omega,
        }
    }
}

impl Observation {
    /// Checks that every component is finite and at most
    /// [`MAX_MAGNITUDE`] in magnitude, and returns the unit attitude.
    ///
    /// # Errors
    /// [`ControlError::NonFinite`] naming the first non-finite field
    /// (`observation.position`, …), [`ControlError::OutOfRange`] for one
    /// beyond [`MAX_MAGNITUDE`], [`ControlError::ZeroQuaternion`] for a zero
    /// attitude.
    pub fn validate(&self) -> Result<Quaternion, ControlError> {
        bounded_all(self.position.iter(), "observation.position", MAX_MAGNITUDE)?;
        bounded_all(self.velocity.iter(), "observation.velocity", MAX_MAGNITUDE)?;
        bounded_all(
            self.attitude.to_vector().iter(),
            "observation.attitude",
            MAX_MAGNITUDE,
        )?;
        bounded_all(self.omega.iter(), "observation.omega", MAX_MAGNITUDE)?;
        self.attitude
            .normalize()
            .map_err(|_| ControlError::ZeroQuaternion {
                field: "observation.attitude",
            })
    }
}
