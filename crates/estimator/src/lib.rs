//! # quadcart-estimator
//!
//! Online identification of a multirotor's parameters with an extended Kalman
//! filter (thesis chapter 3, after Fresk, Cotton & Nikolakopoulos 2016): from
//! the gyro, the body-z accelerometer and the motor commands it estimates
//!
//! | name | meaning | unit |
//! | --- | --- | --- |
//! | `max_thrust_over_mass` | `A_F Ω_max² / m` | m/s² |
//! | `max_thrust_over_ixx`, `max_thrust_over_iyy` | `A_F Ω_max² / I` | 1/(m·s²) |
//! | `max_torque_over_izz` | `B_F Ω_max² / I_zz` | 1/s² |
//! | `cog_offset_x`, `cog_offset_y` | centre of mass in the body frame | m |
//! | `motor_time_constant` | first-order motor lag `τ` | s |
//! | `max_thrust_over_izz` | `A_F Ω_max² / I_zz`, only with tilted rotors | 1/(m·s²) |
//!
//! together with the body rates and the motor states (the 15-state augmented
//! state of (3.14)). Parameters the data cannot identify can be frozen
//! ([`EkfConfig::frozen`]): they keep their guesses and initial standard
//! deviations as Schmidt consider states. The rotor geometry (hub positions, axes, reaction
//! directions) and the initial guesses come from a [`quadcart_core::Vehicle`].
//! In cart-aware mode the cart angle is an input and the known change of the
//! centre of mass and of the inertia as the cart moves is applied, so the
//! identification keeps working while the lidar sweeps.
//!
//! Conventions are quadcart-core's: SI units, body frame x forward, y left,
//! z up; motor commands `u_in ∈ [0, 1]` are normalised rotor speeds, held over
//! each step; thrust is `max_thrust · u²`.
//!
//! `no_std` with fixed-size matrices and no allocation in [`ParameterEkf::predict`],
//! [`ParameterEkf::correct`] and [`ParameterEkf::update`]; the `std` feature (on by
//! default) adds std float math and [`identify`] over recorded arrays.
//!
//! The filter, its model and its warm start are generic over the scalar
//! `S` ([`quadcart_core::Real`]): `f64` by default (the host, the simulator,
//! Python), `f32` on a flight controller with a single-precision FPU, built
//! from the same `f64` vehicle description with
//! `ParameterEkf::new(&vehicle.cast::<f32>(), config)`. The configuration
//! ([`EkfConfig`]) stays `f64` (files, serde, Python): the filter converts what
//! it needs once at construction, so an update in `f32` does no `f64`
//! arithmetic. The estimates ([`Estimates`]) are reported in `f64`;
//! [`identify`] runs in `f64`.
//!
//! ## Modules
//! - [`parameters`]: the state layout (3.14), the parameters (3.8) and their estimates.
//! - [`model`]: the model (3.6)-(3.13) for general rotor geometry and its analytic Jacobians.
//! - [`ekf`]: the filter of 3.3 with the Joseph update, gating and divergence checks.
//! - [`config`]: motor model, cart awareness, noise and numerics settings.
//! - [`error`]: the error type, [`EstimatorError`].
//! - `identify` (std): the filter over a recorded flight.
//!
//! `docs/estimator.md` derives the model and its Jacobians, lists where they
//! depart from the printed thesis, and reports the measured accuracy.
//!
//! ## Example
//! Identify `max_thrust_over_ixx` from roll doublets, starting 40 % low. The
//! samples here come from the filter's own model, started at a "truth"; the
//! integration tests fly `quadcart_core`'s simulator with IMU noise instead.
//! ```
//! use nalgebra::{Vector3, Vector4};
//! use quadcart_core::Vehicle;
//! use quadcart_estimator::{CartKinematics, EkfConfig, ParameterEkf, Parameters};
//!
//! let vehicle = Vehicle::prometheus();
//! let truth = Parameters { cog_offset_x: 0.0, ..Parameters::from_vehicle(&vehicle, 0.0) };
//! let guess = Parameters { max_thrust_over_ixx: 0.6 * truth.max_thrust_over_ixx, ..truth };
//! let mut ekf = ParameterEkf::with_initial(&vehicle, EkfConfig::default(), &guess)?;
//! let mut sim = ParameterEkf::with_initial(&vehicle, EkfConfig::default(), &truth)?;
//!
//! let dt = 1.0 / 222.0;
//! let hover = sim.motor()[0];
//! for k in 0..2000 {
//!     // Roll doublets: ±4 % speed between the left (0, 3) and right (1, 2)
//!     // rotors, plus a rate damper.
//!     let doublet = if (k / 40) % 2 == 0 { 0.04 } else { -0.04 };
//!     let roll = doublet - 0.02 * sim.omega().x;
//!     let u = Vector4::new(hover + roll, hover - roll, hover - roll, hover + roll);
//!     sim.predict(&u, dt, None)?;
//!     let still = sim.model().correction(&CartKinematics::default());
//!     let z = sim.model().measurement(sim.state(), &still).predicted;
//!     ekf.update(&Vector3::new(z.x, z.y, z.z), z.w, &u, dt, None)?;
//! }
//! assert!(sim.omega().norm() < 3.0); // a stable, excited flight
//! let est = ekf.estimate().max_thrust_over_ixx;
//! assert!((est.value / truth.max_thrust_over_ixx - 1.0).abs() < 0.01);
//! assert!(est.std < 0.01 * est.value);
//! # Ok::<(), quadcart_estimator::EstimatorError>(())
//! ```
#![no_std]

#[cfg(feature = "std")]
extern crate std;

pub mod config;
pub mod ekf;
pub mod error;
#[cfg(feature = "std")]
mod identify;
mod linalg;
pub mod model;
pub mod parameters;
pub mod warm_start;

pub use config::{
    Bounds, EkfConfig, Gating, InitialStd, LeverArm, MAX_STD, MeasurementNoise, MotorModel,
    ProcessNoise, WarmStart,
};
pub use ekf::{Counts, Covariance, GateDecision, ParameterEkf, Phase, UpdateReport};
pub use error::{Divergence, EstimatorError};
#[cfg(feature = "std")]
pub use identify::{CommandTiming, Identification, IdentifyError, Recording, identify};
pub use parameters::{
    Estimate, Estimates, PARAMETER_COUNT, PARAMETER_NAMES, Parameters, STATE_DIM, StateVector,
};
pub use quadcart_core::cart::CartKinematics;

/// The names of all parameters the filter can estimate, in state order
/// ([`PARAMETER_NAMES`]); [`ParameterEkf::parameter_names`] gives those a given
/// vehicle makes observable.
#[must_use]
pub fn parameter_names() -> &'static [&'static str] {
    &PARAMETER_NAMES
}
