//! # quadcart-onboard
//!
//! What a flight controller runs at each tick, in one place, so that the
//! simulator's runner and an embedded autopilot run the same code and cannot
//! drift apart:
//! - at each IMU sample, the parameter EKF's update (thesis (3.14)-(3.21)) with
//!   the sample, the command held since the last tick and the cart's
//!   kinematics ([`Onboard::sense`]);
//! - at each control tick, the model's adaptation when it is due, then the
//!   controller's step against the reference with the navigation solution,
//!   and the identification excitation on top ([`Onboard::control`]).
//!
//! Not here: the navigation filter (position, velocity, attitude), the sensor
//! and motor drivers, and the scheduler; `docs/onboard.md` says how they plug in.
//!
//! `no_std`, fixed-size types, no allocation in a tick.
//!
//! ## Modules
//! - [`tick`]: [`Onboard`], the loop's state and its two entry points.
//! - [`adaptation`]: when the controller's model takes the estimates, and which.
//! - [`excitation`]: the doublets that make the parameters observable.
//! - [`recording`]: a recorded input sequence, for a firmware to replay.
//! - [`error`]: the error type, [`OnboardError`].
#![cfg_attr(not(feature = "std"), no_std)]

pub mod adaptation;
pub mod error;
pub mod excitation;
pub mod recording;
pub mod tick;

pub use adaptation::Adaptation;
pub use error::OnboardError;
pub use excitation::Excitation;
pub use tick::{Onboard, OnboardConfig, SIMULTANEOUS, setpoint};
