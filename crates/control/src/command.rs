//! What one controller step returns: the motor commands and what led to them.

use nalgebra::{Vector3, Vector4};

/// The output of one [`crate::Controller`] step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Motor commands in `[0, 1]` (normalised rotor speeds) to hold until the
    /// next step: `sqrt(T_i / max_thrust_i)` of [`Self::thrusts`], plus the
    /// motor-lag lead when it is enabled.
    pub u_in: Vector4<f64>,
    /// Allocated rotor thrusts, N, each in `[0, max_thrust_i]` of the model.
    pub thrusts: Vector4<f64>,
    /// The demanded wrench `[collective N along body z, torque N·m about the
    /// current combined centre of mass, body axes]`.
    pub wrench_desired: Vector4<f64>,
    /// The wrench the allocated thrusts produce on the model
    /// (`B(γ) thrusts`); equal to [`Self::wrench_desired`] unless saturated.
    pub wrench: Vector4<f64>,
    /// Whether the allocation had to reduce the demanded wrench to keep every
    /// rotor in `[0, max_thrust]` (roll/pitch torque, collective or yaw torque).
    pub saturated: bool,
    /// Geodesic angle between the desired and the measured attitude, rad (0 in
    /// rate mode, which has no desired attitude).
    pub attitude_error: f64,
    /// The modelled centre of mass's position minus the reference, world
    /// frame, m (zero in attitude and rate modes).
    pub position_error: Vector3<f64>,
}
