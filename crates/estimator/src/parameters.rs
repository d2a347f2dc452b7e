//! The identified parameters (thesis (3.8)) and the augmented state (3.14).
//!
//! The filter's state has [`STATE_DIM`] = 15 components:
//!
//! | index | symbol | meaning | unit |
//! | --- | --- | --- | --- |
//! | 0..3 | `ω` | body rates | rad/s |
//! | 3..7 | `u` | motor states: normalised speed `u` ([`MotorModel::Exact`]) or the lagged `u²` ([`MotorModel::Squared`]) | – |
//! | 7 | `ln β_m` | `max_thrust_over_mass` `A_F Ω_max² / m` | ln(m/s²) |
//! | 8 | `ln β_x` | `max_thrust_over_ixx` `A_F Ω_max² / I_xx` | ln(1/(m·s²)) |
//! | 9 | `ln β_y` | `max_thrust_over_iyy` `A_F Ω_max² / I_yy` | ln(1/(m·s²)) |
//! | 10 | `ln β_ψ` | `max_torque_over_izz` `B_F Ω_max² / I_zz` | ln(1/s²) |
//! | 11 | `ξ_x` | `cog_offset_x = L tanh(ξ_x / 2)` | – |
//! | 12 | `ξ_y` | `cog_offset_y = L tanh(ξ_y / 2)` | – |
//! | 13 | `ln τ` | `motor_time_constant` | ln s |
//! | 14 | `ln β_z` | `max_thrust_over_izz` `A_F Ω_max² / I_zz` (tilted rotors only) | ln(1/(m·s²)) |
//!
//! Positive parameters are estimated through `exp` and the centre-of-mass
//! offsets through the zero-centred logistic `2 / (1 + e^{-ξ}) − 1 = tanh(ξ/2)`
//! (erratum 5 of (3.15)) scaled by `L`, the largest horizontal arm length, so
//! the estimate can never leave the rotor disc. The printed (3.8) lists
//! `A_F/I_zz` as β4; with rotors along `e_z` it does not scale a rotor torque
//! but it still sets the yaw row of the gyroscopic term and of the cart's
//! momentum exchange (`I_zz⁻¹ = β_z / A_F`), and tilted rotors turn thrust
//! into yaw torque, so it is estimated too and comes last.
//!
//! The state is in the filter's scalar `S` (`f64` by default, `f32` onboard).
//!
//! [`MotorModel::Exact`]: crate::MotorModel::Exact
//! [`MotorModel::Squared`]: crate::MotorModel::Squared

use nalgebra::SVector;
use quadcart_core::Real;
pub use quadcart_core::parameters::{
    Estimate, Estimates, PARAMETER_COUNT, PARAMETER_NAMES, Parameters,
};

use crate::error::EstimatorError;

/// Dimension of the augmented state (3.14).
pub const STATE_DIM: usize = 15;

/// The filter state vector, in the scalar `S` (`f64` by default).
pub type StateVector<S = f64> = SVector<S, STATE_DIM>;

/// Indices into the state vector.
pub mod index {
    /// First body rate `ω_x`; `ω` occupies `OMEGA..OMEGA + 3`.
    pub const OMEGA: usize = 0;
    /// First motor state; the motors occupy `MOTOR..MOTOR + 4`.
    pub const MOTOR: usize = 3;
    /// First parameter; the parameters occupy `PARAMETERS..PARAMETERS + 8`.
    pub const PARAMETERS: usize = 7;
    /// `ln max_thrust_over_mass`.
    pub const LN_THRUST_OVER_MASS: usize = 7;
    /// `ln max_thrust_over_ixx`.
    pub const LN_THRUST_OVER_IXX: usize = 8;
    /// `ln max_thrust_over_iyy`.
    pub const LN_THRUST_OVER_IYY: usize = 9;
    /// `ln max_torque_over_izz`.
    pub const LN_TORQUE_OVER_IZZ: usize = 10;
    /// The logistic coordinate of `cog_offset_x`.
    pub const OFFSET_X: usize = 11;
    /// The logistic coordinate of `cog_offset_y`.
    pub const OFFSET_Y: usize = 12;
    /// `ln motor_time_constant`.
    pub const LN_TIME_CONSTANT: usize = 13;
    /// `ln max_thrust_over_izz`.
    pub const LN_THRUST_OVER_IZZ: usize = 14;
}

/// Checks the values and maps them to the filter's coordinates (`ln` of the
/// positive ones, `2 atanh(offset / arm_length)` of the offsets).
///
/// # Errors
/// [`EstimatorError::NonFinite`] or [`EstimatorError::NonPositive`] naming the
/// parameter, [`EstimatorError::OffsetOutOfRange`] for an offset with
/// `|offset| ≥ arm_length`.
pub fn to_coordinates<S: Real>(
    parameters: &Parameters<S>,
    arm_length: S,
) -> Result<[S; PARAMETER_COUNT], EstimatorError> {
    let values = parameters.to_array();
    let mut out = [S::zero(); PARAMETER_COUNT];
    for (i, (value, name)) in values.iter().zip(PARAMETER_NAMES).enumerate() {
        if !value.is_finite() {
            return Err(EstimatorError::NonFinite { argument: name });
        }
        out[i] = if i == 4 || i == 5 {
            if value.abs() >= arm_length {
                return Err(EstimatorError::OffsetOutOfRange {
                    argument: name,
                    value: value.to_f64(),
                    bound: arm_length.to_f64(),
                });
            }
            let r = *value / arm_length;
            ((S::one() + r) / (S::one() - r)).ln()
        } else {
            if *value <= S::zero() {
                return Err(EstimatorError::NonPositive {
                    argument: name,
                    value: value.to_f64(),
                });
            }
            value.ln()
        };
    }
    Ok(out)
}
