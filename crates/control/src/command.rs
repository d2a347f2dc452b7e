//! What one controller step returns: the motor commands and what led to them.
//!
//! In the controller's scalar `S` (`f64` by default, `f32` onboard).

use nalgebra::{Vector3, Vector4};
use quadcart_core::Real;

/// The output of one [`crate::Controller`] step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command<S = f64> {
    /// Motor commands in `[0, 1]` (normalised rotor speeds) to hold until the
    /// next step: `sqrt(T_i / max_thrust_i)` of [`Self::thrusts`], plus the
    /// motor-lag lead when it is enabled.
    pub u_in: Vector4<S>,
    /// Allocated rotor thrusts, N, each in `[0, max_thrust_i]` of the model.
    pub thrusts: Vector4<S>,
    /// The demanded wrench `[collective N along body z, torque N·m about the
    /// current combined centre of mass, body axes]`.
    pub wrench_desired: Vector4<S>,
    /// The wrench the allocated thrusts produce on the model
    /// (`B(γ) thrusts`); equal to [`Self::wrench_desired`] unless saturated.
    pub wrench: Vector4<S>,
    /// Whether the allocation had to reduce the demanded wrench to keep every
    /// rotor in `[0, max_thrust]` (roll/pitch torque, collective or yaw torque).
    pub saturated: bool,
    /// Geodesic angle between the desired and the measured attitude, rad (0 in
    /// rate mode, which has no desired attitude).
    pub attitude_error: S,
    /// The modelled centre of mass's position minus the reference, world
    /// frame, m (zero in attitude and rate modes).
    pub position_error: Vector3<S>,
}

impl<S: Real> Command<S> {
    /// The command in the scalar `T` (exact from `f64` to `f64`, and from
    /// `f32` to `f64`): an `f32` controller's command for an `f64` log or
    /// simulator.
    #[must_use]
    pub fn cast<T: Real>(&self) -> Command<T> {
        let cast = |x: S| T::lit(x.to_f64());
        Command {
            u_in: self.u_in.map(cast),
            thrusts: self.thrusts.map(cast),
            wrench_desired: self.wrench_desired.map(cast),
            wrench: self.wrench.map(cast),
            saturated: self.saturated,
            attitude_error: cast(self.attitude_error),
            position_error: self.position_error.map(cast),
        }
    }
}
