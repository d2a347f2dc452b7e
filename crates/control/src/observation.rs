//! What the controller measures: the state of the body-frame origin.
//!
//! The observation is of the **body-frame origin** (the frame's geometric
//! centre), as `quadcart_core`'s [`State`] and as a flight controller's
//! navigation filter report it, not of the centre of mass, which moves with the
//! cart: the controller finds the centre of mass from its model.
//!
//! In the controller's scalar `S` (`f64` by default, `f32` onboard).

use nalgebra::Vector3;
use quadcart_core::dynamics::State;
use quadcart_core::{Quaternion, Real};

use crate::error::{ControlError, bounded_all};

/// The measured state at one instant, world frame, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation<S = f64> {
    /// Position of the body-frame origin, m.
    pub position: Vector3<S>,
    /// Velocity of the body-frame origin, m/s.
    pub velocity: Vector3<S>,
    /// Attitude, body to world (normalised by the controller; must not be zero).
    pub attitude: Quaternion<S>,
    /// Body rates, body axes, rad/s.
    pub omega: Vector3<S>,
}

impl<S: Real> From<&State<S>> for Observation<S> {
    /// The true state as an observation (perfect sensing).
    fn from(state: &State<S>) -> Self {
        Self {
            position: state.position,
            velocity: state.velocity,
            attitude: state.attitude,
            omega: state.omega,
        }
    }
}

impl<S: Real> Observation<S> {
    /// The observation in the scalar `T` (exact from `f64` to `f64`): what
    /// an `f32` controller is given from an `f64` navigation solution.
    #[must_use]
    pub fn cast<T: Real>(&self) -> Observation<T> {
        let cast = |v: &Vector3<S>| v.map(|x| T::lit(x.to_f64()));
        Observation {
            position: cast(&self.position),
            velocity: cast(&self.velocity),
            attitude: self.attitude.cast(),
            omega: cast(&self.omega),
        }
    }

    /// Checks that every component is finite and at most
    /// [`MAX_MAGNITUDE`](crate::config::MAX_MAGNITUDE) in magnitude, and returns the unit attitude.
    ///
    /// # Errors
    /// [`ControlError::NonFinite`] naming the first non-finite field
    /// (`observation.position`, …), [`ControlError::OutOfRange`] for one
    /// beyond [`MAX_MAGNITUDE`](crate::config::MAX_MAGNITUDE), [`ControlError::ZeroQuaternion`] for a zero
    /// attitude.
    pub fn validate(&self) -> Result<Quaternion<S>, ControlError> {
        bounded_all(self.position.iter(), "observation.position")?;
        bounded_all(self.velocity.iter(), "observation.velocity")?;
        bounded_all(self.attitude.to_vector().iter(), "observation.attitude")?;
        bounded_all(self.omega.iter(), "observation.omega")?;
        self.attitude
            .normalize()
            .map_err(|_| ControlError::ZeroQuaternion {
                field: "observation.attitude",
            })
    }
}
