//! The identification excitation: doublets on roll, pitch and yaw in turn,
//! added to the controller's rotor speeds so that the estimator sees the
//! parameters move the vehicle (thesis section 3.3, persistence of
//! excitation).
//!
//! Each axis gets a doublet, `+amplitude` for one half-period and
//! `−amplitude` for the next, mixed onto the rotors by the signs of their
//! position (roll: `y`, pitch: `−x`) and spin direction (yaw); the result is
//! kept in `[0, 1]`.

use nalgebra::Vector4;
use quadcart_core::ROTOR_COUNT;
use quadcart_core::vehicle::Rotor;

use crate::error::{OnboardError, positive};

/// Doublets of `amplitude` (of the normalised rotor speed) with half-periods
/// of `period` (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Excitation {
    amplitude: f64,
    period: f64,
    /// Per rotor, the sign on the roll, pitch and yaw doublets.
    mix: [[f64; 3]; ROTOR_COUNT],
}

impl Excitation {
    /// Doublets of `amplitude` and half-period `period` (s), mixed onto
    /// `rotors`.
    ///
    /// # Errors
    /// [`OnboardError::Setting`] naming `excitation.amplitude` or
    /// `excitation.period` unless both are finite and positive.
    pub fn new(
        amplitude: f64,
        period: f64,
        rotors: &[Rotor; ROTOR_COUNT],
    ) -> Result<Self, OnboardError> {
        Ok(Self {
            amplitude: positive("excitation.amplitude", amplitude)?,
            period: positive("excitation.period", period)?,
            mix: core::array::from_fn(|i| {
                let r = &rotors[i];
                [
                    r.position.y.signum(),
                    -r.position.x.signum(),
                    r.direction.signum(),
                ]
            }),
        })
    }

    /// The amplitude, of the normalised rotor speed.
    #[must_use]
    pub fn amplitude(&self) -> f64 {
        self.amplitude
    }

    /// The half-period, s.
    #[must_use]
    pub fn period(&self) -> f64 {
        self.period
    }

    /// `u_in` with the doublet due at `t` (s) added, kept in `[0, 1]`.
    #[must_use]
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "the half-period index of a finite, non-negative time"
    )]
    pub fn apply(&self, t: f64, u_in: &Vector4<f64>) -> Vector4<f64> {
        let half = quadcart_core::math::floor(t / self.period) as u64;
        let sign = if half.is_multiple_of(2) { 1.0 } else { -1.0 };
        let axis = ((half / 2) % 3) as usize;
        Vector4::from_fn(|i, _| {
            (u_in[i] + self.amplitude * sign * self.mix[i][axis]).clamp(0.0, 1.0)
        })
    }
}
