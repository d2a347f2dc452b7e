//! # quadcart-core
//!
//! The physics of a multirotor that carries a moving payload: the *Prometheus*
//! quadrotor, whose 2D lidar rides a cart around a ring fixed to the frame, so
//! that the centre of mass and the inertia change as the cart moves
//! (thesis chapter 2).
//!
//! ## Conventions (one set, for the whole project)
//! - **Quaternions** are Hamilton, scalar first `[w, x, y, z]`, and `q` maps the
//!   body frame to the world frame: `v_world = q ⊗ [0, v_body] ⊗ q*`.
//! - **Frames**: world is z up (gravity `[0, 0, -g]`); body is x forward, y left,
//!   z up along the nominal thrust. Body rates `ω` are in the body frame, so
//!   `q̇ = ½ q ⊗ [0, ω]`.
//! - **Units**: SI throughout (m, s, kg, N, N·m, rad). Angles are radians.
//! - **Motors**: the command `u_in ∈ [0, 1]` is the normalised rotor speed
//!   `Ω / Ω_max`; the motor state `u` follows it through a first-order lag and a
//!   rotor's thrust is `max_thrust · u²` (thesis (2.21)-(2.22)).
//!
//! The printed thesis mixes two quaternion conventions; where this crate departs
//! from a printed equation, the item's documentation says so and why.
//!
//! ## The scalar
//! The model is generic over its float type `S` ([`Real`]): `f64` by default,
//! so host code never names it, and `f32` on a flight controller, whose FPU is
//! single precision. Descriptions stay `f64` ([`Vehicle::prometheus`], the
//! TOML files, scenario profiles); `cast::<f32>()` rounds them once, so that
//! stepping the `f32` model does no double-precision arithmetic. Only the
//! simulator's IMU model ([`sensors`]) is `f64` alone.
//!
//! ## Modules
//! - [`quaternion`]: the algebra of (2.1)-(2.19).
//! - [`vehicle`]: validated vehicle parameters and the [`Vehicle::prometheus`] preset.
//! - [`cart`]: the cart on its ring: combined centre of mass (2.32) and inertia.
//! - [`dynamics`]: the nonlinear model (2.20)-(2.31) with the moving cart.
//! - [`flatness`]: flat outputs to attitude, rates, thrust and torques.
//! - [`integrate`]: fixed-step RK4 that keeps the attitude on the unit sphere.
//! - [`sensors`]: an IMU model with noise from a seeded RNG.
//! - [`parameters`]: the identified parameters (3.8), shared by estimator and controller.
//! - [`polynomial`]: evaluating polynomials and their derivatives (the planner's evaluator).
//! - [`reference`](mod@reference): the onboard reference, a planned trajectory in fixed storage.
//! - [`math`]: float functions that work with and without `std`.
//! - [`real`]: the float type ([`Real`]: `f64` by default, `f32` onboard) the onboard crates are generic over.
//!
//! ## Example
//! ```
//! use quadcart_core::{Vehicle, dynamics::{Dynamics, Input, State}, integrate};
//!
//! let vehicle = Vehicle::prometheus();
//! let dynamics = Dynamics::new(vehicle);
//! let u_hover = dynamics.hover_command(0.0)?;
//! let mut state = State::hover(&dynamics, 0.0)?;
//! let input = Input::held(u_hover);
//! for _ in 0..1000 {
//!     integrate::step(&dynamics, &mut state, &input, 1e-3)?;
//! }
//! assert!(state.position.norm() < 1e-9);
//! # Ok::<(), quadcart_core::CoreError>(())
//! ```
#![cfg_attr(not(feature = "std"), no_std)]

pub mod cart;
pub mod dynamics;
pub mod error;
pub mod flatness;
pub mod integrate;
pub mod math;
pub mod parameters;
pub mod polynomial;
pub mod quaternion;
pub mod real;
pub mod reference;
pub mod sensors;
pub mod singular;
pub mod vehicle;

pub use error::CoreError;
pub use parameters::Parameters;
pub use quaternion::Quaternion;
pub use real::Real;
pub use vehicle::Vehicle;

/// Standard gravity used throughout, m/s².
pub const GRAVITY: f64 = 9.81;

/// Number of rotors of the vehicles this crate models.
pub const ROTOR_COUNT: usize = 4;
