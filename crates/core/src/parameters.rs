//! The parameters a multirotor's identification estimates (thesis (3.8)), in
//! physical units: the thrust and torque at full speed over the mass and the
//! inertias, the centre of mass in the body plane and the motor time constant.
//!
//! They live here, beside [`Vehicle`], because the estimator identifies them and
//! the controller adapts to them: neither needs the other to name them.
//! [`Parameters`] holds any value type: the scalar `S` (`f64` by default, `f32`
//! onboard) or an [`Estimate`].

use crate::{Real, Vehicle};

/// Number of parameters, including `max_thrust_over_izz`.
pub const PARAMETER_COUNT: usize = 8;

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

/// The parameters in physical units: initial guesses, a controller's model, or
/// the values of an identification's estimates (`T = f64`, the default), or
/// one [`Estimate`] of each ([`Estimates`]).
///
/// The thrust and torque at full speed are the rotor averages; with the cart
/// the inertias and the centre of mass are those of the vehicle with its cart
/// at one angle (angle 0 for a cart-aware filter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameters<T = f64> {
    /// `A_F Ω_max² / m`, m/s².
    pub max_thrust_over_mass: T,
    /// `A_F Ω_max² / I_xx`, 1/(m·s²).
    pub max_thrust_over_ixx: T,
    /// `A_F Ω_max² / I_yy`, 1/(m·s²).
    pub max_thrust_over_iyy: T,
    /// `B_F Ω_max² / I_zz`, 1/s².
    pub max_torque_over_izz: T,
    /// Centre of mass x in the body frame, m.
    pub cog_offset_x: T,
    /// Centre of mass y in the body frame, m.
    pub cog_offset_y: T,
    /// Motor time constant `τ`, s.
    pub motor_time_constant: T,
    /// `A_F Ω_max² / I_zz`, 1/(m·s²): the yaw inertia, seen through the
    /// gyroscopic term, the cart's momentum exchange and tilted rotors.
    pub max_thrust_over_izz: T,
}

impl<S: Real> Parameters<S> {
    /// The parameters a vehicle description implies with its cart at
    /// `cart_angle` (rad): mean rotor `max_thrust`, `max_torque` and
    /// `time_constant` over the total mass, the diagonal of the inertia about
    /// the combined centre of mass, and that centre's x and y.
    #[must_use]
    pub fn from_vehicle(vehicle: &Vehicle<S>, cart_angle: S) -> Self {
        let rotors = vehicle.rotors();
        let n = S::lit(rotors.len() as f64);
        // Summed from -0, as `Iterator::sum` sums floats.
        let mean = |value: fn(&crate::vehicle::Rotor<S>) -> S| {
            rotors.iter().map(value).fold(-S::zero(), |a, b| a + b) / n
        };
        let thrust = mean(|r| r.max_thrust);
        let torque = mean(|r| r.max_torque);
        let tau = mean(|r| r.time_constant);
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
}

impl<T: Copy> Parameters<T> {
    /// The values in [`PARAMETER_NAMES`] order.
    #[must_use]
    pub fn to_array(&self) -> [T; PARAMETER_COUNT] {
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
    pub fn from_array(a: [T; PARAMETER_COUNT]) -> Self {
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
    pub fn get(&self, name: &str) -> Option<T> {
        let i = PARAMETER_NAMES.iter().position(|n| *n == name)?;
        Some(self.to_array()[i])
    }

    /// The parameters as `(name, value)` in [`PARAMETER_NAMES`] order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, T)> {
        PARAMETER_NAMES.into_iter().zip(self.to_array())
    }

    /// `f` of every parameter.
    #[must_use]
    pub fn map<U: Copy>(&self, f: impl FnMut(T) -> U) -> Parameters<U> {
        Parameters::from_array(self.to_array().map(f))
    }
}

/// One estimated parameter: its value and standard deviation, physical units,
/// in the filter's scalar (`f64` by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate<S = f64> {
    /// The estimate.
    pub value: S,
    /// Its standard deviation, propagated through the reparametrisation to
    /// first order (delta method): `value · σ_ln` for the positive parameters,
    /// `(L/2)(1 − tanh²(ξ/2)) σ_ξ` for the offsets.
    pub std: S,
}

/// All estimated parameters with their standard deviations (the centre of
/// mass with the cart at angle 0 in cart-aware mode).
pub type Estimates<S = f64> = Parameters<Estimate<S>>;

impl<S: Copy> Estimates<S> {
    /// The estimated values.
    #[must_use]
    pub fn values(&self) -> Parameters<S> {
        self.map(|e| e.value)
    }
}
