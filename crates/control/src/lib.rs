//! # quadcart-control
//!
//! The flight controller of a multirotor that carries a moving payload (the
//! *Prometheus* and its lidar cart), for the empty chapter 5 of the thesis
//! ("force and torque position controller", its references 16 and 17):
//! geometric tracking of the **combined centre of mass** on SE(3) after Lee,
//! Leok & McClamroch (2010) with the exact differential-flatness feed-forward
//! of Mellinger & Kumar (2011), a tilt-prioritised quaternion attitude error
//! for almost-global recovery, exact inversion of the model about the centre of
//! mass as the cart moves it (the cart's reaction included), priority-saturating
//! control allocation, a lead that cancels the motor lag, and an adaptive mode
//! fed by identified [`quadcart_core::Parameters`] (from `quadcart-estimator`).
//!
//! Conventions are `quadcart-core`'s: Hamilton quaternions, scalar first,
//! body to world; world z up, gravity `[0, 0, −g]`; body x forward, y left,
//! z up, origin at the frame's geometric centre; body rates in body axes; SI
//! units, radians; motor commands `u_in ∈ [0, 1]` are normalised rotor speeds
//! and a rotor's thrust is `max_thrust · u²`. Observations are of the
//! body-frame origin (as `quadcart_core::dynamics::State`); references are flat
//! outputs of the combined centre of mass.
//!
//! `no_std` (the `std` feature, on by default, only selects std float math),
//! fixed-size `nalgebra` types, no allocation in any step.
//!
//! Generic over the scalar `S:` [`quadcart_core::Real`]: `f64` by default
//! (the host, the simulator, Python), `f32` on a flight controller's
//! single-precision FPU (`Controller::new(&vehicle.cast::<f32>(), config)`).
//! The gains and settings stay `f64` configuration; the controller converts
//! what a step needs once when it is built, so an `f32` step does no
//! double-precision arithmetic. Errors carry `f64` values.
//!
//! ## Modules
//! - [`controller`]: [`Controller`]: tracking, attitude and rate modes.
//! - [`attitude`]: the tilt-prioritised attitude error and law.
//! - [`model`]: the centre of mass, its velocity and the drift from the model.
//! - [`allocation`]: wrench to rotor thrusts with priority saturation.
//! - [`shaping`]: the square-root approach for large errors.
//! - [`lag`]: the motor-lag lead.
//! - [`adapt`]: the model rebuilt from identified parameters.
//! - [`gains`], [`config`]: gains in physical terms and the settings.
//! - [`observation`], [`setpoint`], [`command`]: what goes in and out of a step.
//! - [`error`]: the error type, [`ControlError`].
//!
//! `docs/control.md` derives the laws and reports the closed-loop numbers.
//!
//! ## Example
//! Hover with the cart running round its ring at 90°/s: the controller follows
//! the moving centre of mass and cancels the cart's push.
//! ```
//! use nalgebra::Vector3;
//! use quadcart_control::{Controller, ControllerConfig, Observation};
//! use quadcart_core::cart::CartProfile;
//! use quadcart_core::dynamics::{Dynamics, Input, State};
//! use quadcart_core::flatness::FlatOutput;
//! use quadcart_core::{Vehicle, integrate};
//!
//! let vehicle = Vehicle::prometheus();
//! let dynamics = Dynamics::new(vehicle);
//! let cart = CartProfile::ConstantRate { initial_angle: 0.0, rate: core::f64::consts::FRAC_PI_2 };
//! let mut state = State::hover(&dynamics, 0.0)?;
//! let hover = FlatOutput::hover(dynamics.centre_of_mass_world(&state), 0.0);
//! let mut controller = Controller::new(&vehicle, ControllerConfig::default())?;
//! let dt = 1.0 / 222.0;
//! for _ in 0..1110 {
//!     // 5 s at 222 Hz; the command is held over 5 RK4 steps.
//!     let command = controller.track(&Observation::from(&state), &hover, &cart.at(state.time), dt)?;
//!     for _ in 0..5 {
//!         integrate::step(&dynamics, &mut state, &Input::new(command.u_in, cart), dt / 5.0)?;
//!     }
//! }
//! let drift = dynamics.centre_of_mass_world(&state) - hover.position;
//! assert!(drift.norm() < 0.01);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![no_std]

pub mod adapt;
pub mod allocation;
pub mod attitude;
pub mod command;
pub mod config;
pub mod controller;
pub mod error;
pub mod gains;
pub mod lag;
pub mod model;
pub mod observation;
pub mod setpoint;
pub mod shaping;

pub use allocation::{Allocation, Allocator, allocate};
pub use command::Command;
pub use config::ControllerConfig;
pub use controller::Controller;
pub use error::ControlError;
pub use gains::{Gains, SecondOrder};
pub use observation::Observation;
pub use setpoint::{AttitudeSetpoint, RateSetpoint};
