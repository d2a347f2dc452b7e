//! Controller settings: the gains, whether the model follows the cart, the
//! motor-lag lead and gravity.

use quadcart_core::GRAVITY;

use crate::error::{ControlError, positive};
use crate::gains::Gains;

/// Everything a [`crate::Controller`] is configured with besides its model.
///
/// ```
/// use quadcart_control::ControllerConfig;
/// let config = ControllerConfig::default();
/// assert!(config.cart_aware);
/// let bad = ControllerConfig { gravity: f64::NAN, ..config };
/// assert_eq!(bad.validate().unwrap_err().to_string(), "`gravity`: must be finite");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig {
    /// The feedback gains and bounds.
    pub gains: Gains,
    /// Whether the model follows the cart: its angle for the centre of mass,
    /// the inertia and the effectiveness matrix, its rate and acceleration for
    /// the centre of mass's velocity and the cart's reaction torque. `false`
    /// models the cart as fixed at angle 0 (the ablation baseline). Default
    /// `true`.
    pub cart_aware: bool,
    /// Whether the motor commands carry a lead that cancels the model's
    /// first-order motor lag, `u_in = u + (τ/Δt)(u − u_prev)`
    /// ([`crate::lag`]). Default `true`: on the figure-eight of
    /// `docs/control.md` it cuts the position RMSE from 1.2 mm to 0.06 mm and
    /// the attitude error from 0.47° to 0.02° (a perfect model), and it keeps
    /// the tracking within 4.3 cm with a model 20 % off.
    pub motor_lag_compensation: bool,
    /// Gravity, m/s² (world `[0, 0, −g]`). Default 9.81.
    pub gravity: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            gains: Gains::default(),
            cart_aware: true,
            motor_lag_compensation: true,
            gravity: GRAVITY,
        }
    }
}

impl ControllerConfig {
    /// Checks the gains and gravity.
    ///
    /// # Errors
    /// As [`Gains::validate`]; `gravity` must be finite and positive.
    pub fn validate(&self) -> Result<(), ControlError> {
        self.gains.validate()?;
        positive(self.gravity, "gravity")
    }
}
