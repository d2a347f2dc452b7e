//! Controller settings: the gains, whether the model follows the cart, the
//! motor-lag lead and gravity; the bounds on the step rate and on the inputs.

use quadcart_core::GRAVITY;

use crate::error::{ControlError, positive};
use crate::gains::Gains;

/// The highest controller rate, Hz (`docs/limits.md`). The motor-lag lead
/// multiplies each step's change of a speed command by `τ/Δt` ([`crate::lag`]):
/// 300 at 10 kHz with the Prometheus' 30 ms motors, so rounding in the
/// commands stays far below a motor command's resolution; ESCs take commands
/// at up to 8 kHz (DShot), and the discrete attitude and lag models are exact
/// only for steps a real loop can run. `1e9` Hz was accepted and turned the
/// lead into bang-bang commands.
pub const MAX_RATE: f64 = 10_000.0;

/// The shortest `dt` (s) between two controller calls: half the period at
/// [`MAX_RATE`], so that the jitter of tick times computed in floating point
/// never trips it at exactly [`MAX_RATE`].
pub const MIN_TIME_STEP: f64 = 0.5 / MAX_RATE;

/// The largest magnitude of any component of a reference or an observation, in
/// its SI unit (m, m/s, m/s², m/s³, m/s⁴, rad, rad/s, rad/s²): beyond the
/// Moon's distance and 10⁸ g, so no flight reaches it, while the controller's
/// squares (`1e18`) and products with gains and inertias stay far from
/// overflow. `1e300` overflowed inside the tracking law and was reported as
/// free fall or as a non-finite internal field.
pub const MAX_MAGNITUDE: f64 = 1e9;

/// The controller period `1/rate` (s) for a step rate in Hz, checked against
/// [`MAX_RATE`]: what a caller that steps the controller at a fixed rate (the
/// Python `Controller(rate=...)`, the simulator's `rates.control`) validates
/// its rate with.
///
/// ```
/// use quadcart_control::config::period_of_rate;
/// assert_eq!(period_of_rate(200.0)?, 0.005);
/// assert_eq!(
///     period_of_rate(1e9).unwrap_err().to_string(),
///     "`rate`: must be between 0 and 10000 (docs/limits.md), got 1e9"
/// );
/// # Ok::<(), quadcart_control::ControlError>(())
/// ```
///
/// # Errors
/// [`ControlError::NonFinite`] or [`ControlError::NonPositive`] naming `rate`,
/// [`ControlError::OutOfRange`] above [`MAX_RATE`].
pub fn period_of_rate(rate: f64) -> Result<f64, ControlError> {
    positive(rate, "rate")?;
    if rate > MAX_RATE {
        return Err(ControlError::OutOfRange {
            field: "rate",
            value: rate,
            min: 0.0,
            max: MAX_RATE,
        });
    }
    Ok(1.0 / rate)
}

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
