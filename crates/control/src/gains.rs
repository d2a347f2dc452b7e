//! Feedback gains in physical terms: natural frequencies, damping ratios and
//! bounds, independent of the vehicle's mass and inertia.
//!
//! The controller inverts the model exactly (thrust `M a`, torque `I α` plus
//! the drift), so each loop it closes is, to the model's accuracy, a chain of
//! integrators driven by an acceleration. A [`SecondOrder`] places the poles of
//! that chain: an error `e` obeys `ë + 2ζωₙ ė + ωₙ² e = 0`. The same gains then
//! fit any vehicle; what changes from one vehicle to another is what the rotors
//! can deliver, which the bounds and the allocation's priority saturation
//! handle.
//!
//! The position loop adds an integral on the centre-of-mass position error in
//! the form of a PI corner frequency `ω_i` (see [`Gains::position_integral`]):
//! the closed loop is then `s³ + kᵥ s² + kₓ s + kₓ ω_i`, stable (Routh) while
//! `ω_i < kᵥ = 2ζωₙ`, which [`Gains::validate`] enforces.
//!
//! The gains are configuration (the scenario file, Python dicts) and stay
//! `f64`; the controller works out once, when it is built, the products and
//! ratios a step uses, rounded to its scalar `S` (`f64` by default, `f32`
//! onboard), so that a step does no `f64` arithmetic.

use nalgebra::Vector3;
use quadcart_core::{Real, math};

use crate::error::{ControlError, non_negative, positive};

/// A second-order error dynamics `ë + 2ζωₙ ė + ωₙ² e = 0`.
///
/// With the `serde` feature both fields are required (`natural_frequency`,
/// `damping`), as in the scenario file's `controller.gains.position`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct SecondOrder {
    /// `ωₙ`, rad/s.
    pub natural_frequency: f64,
    /// `ζ`, dimensionless (1 is critical damping).
    pub damping: f64,
}

impl SecondOrder {
    /// `ωₙ` (rad/s) and `ζ`.
    #[must_use]
    pub const fn new(natural_frequency: f64, damping: f64) -> Self {
        Self {
            natural_frequency,
            damping,
        }
    }

    /// The proportional gain `ωₙ²` (1/s²): acceleration per unit error.
    #[must_use]
    pub fn stiffness(&self) -> f64 {
        self.natural_frequency * self.natural_frequency
    }

    /// The derivative gain `2ζωₙ` (1/s): acceleration per unit error rate.
    #[must_use]
    pub fn damping_gain(&self) -> f64 {
        2.0 * self.damping * self.natural_frequency
    }

    /// Checks that both numbers are finite and positive and within
    /// [`NATURAL_FREQUENCY_RANGE`] and [`DAMPING_RANGE`]; `fields` name them.
    fn validate(&self, fields: [&'static str; 2]) -> Result<(), ControlError> {
        positive(self.natural_frequency, fields[0])?;
        positive(self.damping, fields[1])?;
        for (field, value, (min, max)) in [
            (fields[0], self.natural_frequency, NATURAL_FREQUENCY_RANGE),
            (fields[1], self.damping, DAMPING_RANGE),
        ] {
            if !(min..=max).contains(&value) {
                return Err(ControlError::OutOfRange {
                    field,
                    value,
                    min,
                    max,
                });
            }
        }
        Ok(())
    }
}

/// The natural frequencies a loop may have, rad/s: from a loop that takes
/// about an hour to act to one at the controller's largest rate
/// ([`crate::config::MAX_RATE`]); outside, the gains `ωₙ²` and `2ζωₙ` leave
/// the range where the other bounds (the integral corner below `2ζωₙ`) mean
/// anything (`1e-300` was reported as an integral corner above `2e-300`).
pub const NATURAL_FREQUENCY_RANGE: (f64, f64) = (1e-3, 1e4);

/// The dampings a loop may have: from a thousandth to a thousand times
/// critical damping.
pub const DAMPING_RANGE: (f64, f64) = (1e-3, 1e3);

/// The controller's gains and bounds.
///
/// ```
/// use quadcart_control::Gains;
/// let gains = Gains::default();
/// assert!(gains.validate().is_ok());
/// // kx = ωn², kv = 2ζωn on the position error:
/// assert_eq!(gains.position.stiffness(), 25.0);
/// let bad = Gains { max_tilt: 2.0, ..gains };
/// assert_eq!(
///     bad.validate().unwrap_err().to_string(),
///     "`gains.max_tilt`: must be less than 1.5708, got 2"
/// );
/// ```
///
/// With the `serde` feature, absent entries keep [`Gains::default`] (the
/// scenario file's `controller.gains` and the `gains` dict of Python's
/// `Controller`), and unknown ones are errors.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct Gains {
    /// The centre-of-mass position loop: `kₓ = ωₙ²` (1/s²) on the position
    /// error, `kᵥ = 2ζωₙ` (1/s) on the velocity error, giving an acceleration.
    pub position: SecondOrder,
    /// The integral's corner frequency `ω_i`, rad/s: the integral adds
    /// `kₓ ω_i ∫e dt` (so `kᵢ = kₓ ω_i`, 1/s³), i.e. after `1/ω_i` seconds a
    /// constant error has built up as much integral action as its proportional
    /// action. 0 disables it; it must stay below `kᵥ` for stability.
    pub position_integral: f64,
    /// Anti-windup: bound on the norm of the integral's acceleration, m/s². It
    /// must cover the largest model bias to be rejected (a thrust-to-mass ratio
    /// a third too low needs `g/2`).
    pub integral_limit: f64,
    /// Bound on the norm of the proportional-derivative feedback acceleration,
    /// m/s²: a large position error gives a bounded push, not an absurd tilt.
    /// Half of it is the deceleration of the braking curve for large errors
    /// ([`crate::shaping`]).
    pub max_acceleration: f64,
    /// Bound on the tilt of the commanded thrust direction in tracking mode,
    /// rad, in `(0, π/2)`. Past it the horizontal acceleration is cut and the
    /// vertical one kept.
    pub max_tilt: f64,
    /// Roll and pitch: `k_R = ωₐ²` (1/s²) on the attitude error, `k_Ω = 2ζωₐ`
    /// (1/s) on the rate error, giving an angular acceleration.
    pub attitude: SecondOrder,
    /// Yaw, as [`Self::attitude`].
    pub yaw: SecondOrder,
}

impl Default for Gains {
    /// Tuned on the simulated *Prometheus* at 222 Hz with 40 ms motors (the
    /// measured numbers are in `docs/control.md`):
    ///
    /// - position `ωₙ = 5 rad/s`, `ζ = 1` (`kₓ = 25/s²`, `kᵥ = 10/s`): a third
    ///   of the attitude bandwidth, so the attitude loop follows the thrust
    ///   direction it is given;
    /// - integral corner `ω_i = 4 rad/s`: it must stay below the velocity gain
    ///   times the smallest thrust-to-mass gain the model may be off by (Routh:
    ///   `ω_i < G kᵥ`; a model 20 % heavy with rotors 20 % weak has `G = 0.67`),
    ///   and as high as that allows, since a model bias decays with it;
    /// - integral up to 6 m/s² (a thrust-to-mass ratio 33 % low needs `g/2`);
    /// - feedback bounded at 4 m/s² (`1.4 g` of thrust: the front rotors,
    ///   loaded most with the cart forward, keep 20 % for torques), tilt at 40°;
    /// - roll and pitch `ωₐ = 14 rad/s`, `ζ = 0.8`: without the lag lead a
    ///   40 ms motor caps `ωₐ` at `2ζ/τ = 40 rad/s` (Routh on
    ///   `τs³ + s² + k_Ω s + k_R`), so this keeps a margin of about 3 for a
    ///   motor model 20 % off;
    /// - yaw `ω_ψ = 4 rad/s`, critically damped: the rotors' reaction torque
    ///   gives only about 3.3 rad/s² of yaw acceleration, so larger yaw errors
    ///   run on the bounded braking curve anyway.
    fn default() -> Self {
        Self {
            position: SecondOrder::new(5.0, 1.0),
            position_integral: 4.0,
            integral_limit: 6.0,
            max_acceleration: 4.0,
            max_tilt: 40.0_f64.to_radians(),
            attitude: SecondOrder::new(14.0, 0.8),
            yaw: SecondOrder::new(4.0, 1.0),
        }
    }
}

impl Gains {
    /// Checks every gain: frequencies and dampings finite and positive, the
    /// integral corner and its limit finite and not negative, the integral
    /// corner below the velocity gain `2ζωₙ` (else the integral destabilises
    /// the loop), the acceleration bound positive, the tilt bound in `(0, π/2)`.
    ///
    /// # Errors
    /// The first invalid field, e.g. `` `gains.position.damping`: must be positive, got -1 ``.
    pub fn validate(&self) -> Result<(), ControlError> {
        self.position
            .validate(["gains.position.natural_frequency", "gains.position.damping"])?;
        non_negative(self.position_integral, "gains.position_integral")?;
        let kv = self.position.damping_gain();
        if self.position_integral >= kv {
            return Err(ControlError::TooLarge {
                field: "gains.position_integral",
                value: self.position_integral,
                bound: kv,
            });
        }
        non_negative(self.integral_limit, "gains.integral_limit")?;
        positive(self.max_acceleration, "gains.max_acceleration")?;
        positive(self.max_tilt, "gains.max_tilt")?;
        if self.max_tilt >= core::f64::consts::FRAC_PI_2 {
            return Err(ControlError::TooLarge {
                field: "gains.max_tilt",
                value: self.max_tilt,
                bound: core::f64::consts::FRAC_PI_2,
            });
        }
        self.attitude
            .validate(["gains.attitude.natural_frequency", "gains.attitude.damping"])?;
        self.yaw
            .validate(["gains.yaw.natural_frequency", "gains.yaw.damping"])
    }
}

/// The gains as a controller step uses them, in the scalar `S`: worked out
/// in `f64` from [`Gains`] once and rounded (exact for `f64`, whose steps
/// compute the same numbers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LoopGains<S> {
    /// The position loop's `kᵥ = 2ζωₙ`, 1/s.
    pub velocity: S,
    /// The position loop's linear approach gain `kₓ/kᵥ`, 1/s ([`crate::shaping`]).
    pub position_approach: S,
    /// The integral gain `kₓ ω_i`, 1/s³.
    pub integral: S,
    /// [`Gains::integral_limit`], m/s².
    pub integral_limit: S,
    /// [`Gains::max_acceleration`], m/s².
    pub max_acceleration: S,
    /// The braking deceleration of large position errors, half of
    /// [`Gains::max_acceleration`], m/s².
    pub braking: S,
    /// `tan` of [`Gains::max_tilt`].
    pub tan_max_tilt: S,
    /// `cos` of [`Gains::max_tilt`].
    pub cos_max_tilt: S,
    /// `k_Ω = [2ζₐωₐ, 2ζₐωₐ, 2ζ_ψω_ψ]`, 1/s.
    pub attitude_damping: Vector3<S>,
    /// The attitude loops' linear approach gains `k_R/k_Ω` with
    /// `k_R = [ωₐ², ωₐ², ω_ψ²]`, 1/s.
    pub attitude_approach: Vector3<S>,
}

impl<S: Real> LoopGains<S> {
    /// The gains of a step from `gains`.
    pub(crate) fn new(gains: &Gains) -> Self {
        let (kx, kv) = (gains.position.stiffness(), gains.position.damping_gain());
        let (a, y) = (gains.attitude.stiffness(), gains.yaw.stiffness());
        let stiffness = Vector3::new(a, a, y);
        let (a, y) = (gains.attitude.damping_gain(), gains.yaw.damping_gain());
        let damping = Vector3::new(a, a, y);
        Self {
            velocity: S::lit(kv),
            position_approach: S::lit(kx / kv),
            integral: S::lit(kx * gains.position_integral),
            integral_limit: S::lit(gains.integral_limit),
            max_acceleration: S::lit(gains.max_acceleration),
            braking: S::lit(0.5 * gains.max_acceleration),
            tan_max_tilt: S::lit(math::tan(gains.max_tilt)),
            cos_max_tilt: S::lit(math::cos(gains.max_tilt)),
            attitude_damping: damping.map(S::lit),
            attitude_approach: stiffness.component_div(&damping).map(S::lit),
        }
    }
}
