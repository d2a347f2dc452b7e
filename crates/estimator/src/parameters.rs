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
//! [`MotorModel::Exact`]: crate::MotorModel::Exact
//! [`MotorModel::Squared`]: crate::MotorModel::Squared

use nalgebra::SVector;
use quadcart_core::{Vehicle, math};

use crate::error::EstimatorError;

/// Dimension of the augmented state (3.14).
pub const STATE_DIM: usize = 15;

/// Number of parameters, including `max_thrust_over_izz`.
pub const PARAMETER_COUNT: usize = 8;

/// The filter state vector.
pub type StateVector = SVector<f64, STATE_DIM>;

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

/// The parameter names in state order.
pub const PARAMETER_NAMES: [&str; PARAMETER_COUNT] = [
    "max_thrust_over_mass",
    "max_thrust_over_ixx",
    "max_thrust_over_iyy",
    "max_torque_over_izz",
    "cog_offset_x",
    "cog_offset_y",
    "motor_time_constant",
    "max_thrust_over_izz",
];

/// The parameters in physical units: initial guesses, or the values behind an
/// [`Estimates`].
///
/// The thrust and torque at full speed are the rotor averages; with the cart
/// the inertias and the centre of mass are those of the vehicle with its cart
/// at one angle (angle 0 for a cart-aware filter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameters {
    /// `A_F Ω_max² / m`, m/s².
    pub max_thrust_over_mass: f64,
    /// `A_F Ω_max² / I_xx`, 1/(m·s²).
    pub max_thrust_over_ixx: f64,
    /// `A_F Ω_max² / I_yy`, 1/(m·s²).
    pub max_thrust_over_iyy: f64,
    /// `B_F Ω_max² / I_zz`, 1/s².
    pub max_torque_over_izz: f64,
    /// Centre of mass x in the body frame, m.
    pub cog_offset_x: f64,
    /// Centre of mass y in the body frame, m.
    pub cog_offset_y: f64,
    /// Motor time constant `τ`, s.
    pub motor_time_constant: f64,
    /// `A_F Ω_max² / I_zz`, 1/(m·s²): the yaw inertia, seen through the
    /// gyroscopic term, the cart's momentum exchange and tilted rotors.
    pub max_thrust_over_izz: f64,
}

impl Parameters {
    /// The parameters a vehicle description implies with its cart at
    /// `cart_angle` (rad): mean rotor `max_thrust`, `max_torque` and
    /// `time_constant` over the total mass, the diagonal of the inertia about
    /// the combined centre of mass, and that centre's x and y.
    #[must_use]
    pub fn from_vehicle(vehicle: &Vehicle, cart_angle: f64) -> Self {
        let rotors = vehicle.rotors();
        let n = rotors.len() as f64;
        let thrust = rotors.iter().map(|r| r.max_thrust).sum::<f64>() / n;
        let torque = rotors.iter().map(|r| r.max_torque).sum::<f64>() / n;
        let tau = rotors.iter().map(|r| r.time_constant).sum::<f64>() / n;
        let mp = vehicle.mass_properties(cart_angle);
        Self {
            max_thrust_over_mass: thrust / mp.mass,
            max_thrust_over_ixx: thrust / mp.inertia[(0, 0)],
            max_thrust_over_iyy: thrust / mp.inertia[(1, 1)],
            max_torque_over_izz: torque / mp.inertia[(2, 2)],
            cog_offset_x: mp.centre_of_mass.x,
            cog_offset_y: mp.centre_of_mass.y,
            motor_time_constant: tau,
            max_thrust_over_izz: thrust / mp.inertia[(2, 2)],
        }
    }

    /// The values in [`PARAMETER_NAMES`] order.
    #[must_use]
    pub fn to_array(&self) -> [f64; PARAMETER_COUNT] {
        [
            self.max_thrust_over_mass,
            self.max_thrust_over_ixx,
            self.max_thrust_over_iyy,
            self.max_torque_over_izz,
            self.cog_offset_x,
            self.cog_offset_y,
            self.motor_time_constant,
            self.max_thrust_over_izz,
        ]
    }

    /// The parameters from values in [`PARAMETER_NAMES`] order.
    #[must_use]
    pub fn from_array(a: [f64; PARAMETER_COUNT]) -> Self {
        Self {
            max_thrust_over_mass: a[0],
            max_thrust_over_ixx: a[1],
            max_thrust_over_iyy: a[2],
            max_torque_over_izz: a[3],
            cog_offset_x: a[4],
            cog_offset_y: a[5],
            motor_time_constant: a[6],
            max_thrust_over_izz: a[7],
        }
    }

    /// The value of the parameter called `name` (one of [`PARAMETER_NAMES`]).
    #[must_use]
    pub fn get(&self, name: &str) -> Option<f64> {
        let i = PARAMETER_NAMES.iter().position(|n| *n == name)?;
        Some(self.to_array()[i])
    }

    /// Checks the values and maps them to the filter's coordinates (`ln` of the
    /// positive ones, `2 atanh(offset / arm_length)` of the offsets).
    ///
    /// # Errors
    /// [`EstimatorError::NonFinite`] or [`EstimatorError::NonPositive`] naming the
    /// parameter, [`EstimatorError::OffsetOutOfRange`] for an offset with
    /// `|offset| ≥ arm_length`.
    pub fn to_coordinates(
        &self,
        arm_length: f64,
    ) -> Result<[f64; PARAMETER_COUNT], EstimatorError> {
        let values = self.to_array();
        let mut out = [0.0; PARAMETER_COUNT];
        for (i, (value, name)) in values.iter().zip(PARAMETER_NAMES).enumerate() {
            if !value.is_finite() {
                return Err(EstimatorError::NonFinite { argument: name });
            }
            out[i] = if i == 4 || i == 5 {
                if value.abs() >= arm_length {
                    return Err(EstimatorError::OffsetOutOfRange {
                        argument: name,
                        value: *value,
                        bound: arm_length,
                    });
                }
                let r = value / arm_length;
                math::ln((1.0 + r) / (1.0 - r))
            } else {
                if *value <= 0.0 {
                    return Err(EstimatorError::NonPositive {
                        argument: name,
                        value: *value,
                    });
                }
                math::ln(*value)
            };
        }
        Ok(out)
    }
}

/// One estimated parameter: its value and standard deviation, physical units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The estimate.
    pub value: f64,
    /// Its standard deviation, propagated through the reparametrisation to
    /// first order (delta method): `value · σ_ln` for the positive parameters,
    /// `(L/2)(1 − tanh²(ξ/2)) σ_ξ` for the offsets.
    pub std: f64,
}

/// All estimated parameters with their standard deviations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimates {
    /// `A_F Ω_max² / m`, m/s².
    pub max_thrust_over_mass: Estimate,
    /// `A_F Ω_max² / I_xx`, 1/(m·s²).
    pub max_thrust_over_ixx: Estimate,
    /// `A_F Ω_max² / I_yy`, 1/(m·s²).
    pub max_thrust_over_iyy: Estimate,
    /// `B_F Ω_max² / I_zz`, 1/s².
    pub max_torque_over_izz: Estimate,
    /// Centre of mass x, body frame, m (with the cart at angle 0 in cart-aware mode).
    pub cog_offset_x: Estimate,
    /// Centre of mass y, body frame, m (with the cart at angle 0 in cart-aware mode).
    pub cog_offset_y: Estimate,
    /// Motor time constant, s.
    pub motor_time_constant: Estimate,
    /// `A_F Ω_max² / I_zz`, 1/(m·s²).
    pub max_thrust_over_izz: Estimate,
}

impl Estimates {
    /// The estimated values.
    #[must_use]
    pub fn values(&self) -> Parameters {
        Parameters {
            max_thrust_over_mass: self.max_thrust_over_mass.value,
            max_thrust_over_ixx: self.max_thrust_over_ixx.value,
            max_thrust_over_iyy: self.max_thrust_over_iyy.value,
            max_torque_over_izz: self.max_torque_over_izz.value,
            cog_offset_x: self.cog_offset_x.value,
            cog_offset_y: self.cog_offset_y.value,
            motor_time_constant: self.motor_time_constant.value,
            max_thrust_over_izz: self.max_thrust_over_izz.value,
        }
    }

    /// The estimated parameters as `(name, estimate)` in [`PARAMETER_NAMES`]
    /// order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, Estimate)> + '_ {
        let all = [
            self.max_thrust_over_mass,
            self.max_thrust_over_ixx,
            self.max_thrust_over_iyy,
            self.max_torque_over_izz,
            self.cog_offset_x,
            self.cog_offset_y,
            self.motor_time_constant,
            self.max_thrust_over_izz,
        ];
        PARAMETER_NAMES.into_iter().zip(all)
    }

    /// The estimate of the parameter called `name`, if it is estimated.
    #[must_use]
    pub fn get(&self, name: &str) -> Option<Estimate> {
        self.iter().find(|(n, _)| *n == name).map(|(_, e)| e)
    }
}
