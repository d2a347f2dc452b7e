//! # quadcart-sim
//!
//! The closed loop of a multirotor carrying a moving cart: plan a trajectory
//! (`quadcart-planner`), fly it with the physics of `quadcart-core` (RK4 at
//! 1 kHz with the cart moving), sense it with a noisy IMU, identify the
//! vehicle's parameters online (`quadcart-estimator`) and track the trajectory
//! with the geometric controller and cart-aware allocation of
//! `quadcart-control`, each at its own rate (222 Hz by default, the thesis'
//! rate).
//!
//! A [`Scenario`] says what to fly (the TOML schema of `docs/scenario.md`,
//! also the Python dict); a [`Simulation`] is a scenario resolved and planned;
//! running it returns the [`Flight`] (a [`Sample`] per controller step) and
//! its [`Summary`]. An [`Observer`] watches a run (logs, progress bars)
//! without touching it.
//!
//! ## Modules
//! - [`scenario`]: the scenario schema, defaults and validation.
//! - [`runner`]: the event loop of the closed loop.
//! - [`flight`]: what a run records.
//! - [`summary`]: tracking, attitude, corridor, saturation, identification, speed.
//! - [`observer`]: the observer interface.
//! - [`onboard`]: a flight's onboard inputs, recorded for a firmware to replay.
//! - [`recorder`]: the observer that writes a run to an MCAP log
//!   (`quadcart-log`) that opens in Foxglove.
//! - [`replay`]: the estimator run again over a log.
//! - [`sweep`]: Monte-Carlo campaigns, one scenario flown with perturbed fields.
//! - [`locate`]: the line of a field in a TOML file, for errors.
//! - [`error`]: the error type, [`SimError`].
//!
//! ## Example
//! A two-second hover of the *Prometheus* with the cart at rest:
//! ```
//! use quadcart_sim::{Scenario, Simulation};
//!
//! let mut scenario = Scenario::hover(2.0);
//! scenario.controller.mode = quadcart_sim::scenario::ControlMode::Nominal;
//! let (flight, summary) = Simulation::new(&scenario)?.run()?;
//! assert_eq!(flight.len(), 2 * 222 + 1);
//! assert!(summary.tracking_rmse_m < 1e-3);
//! # Ok::<(), quadcart_sim::SimError>(())
//! ```

pub mod error;
pub mod flight;
pub mod locate;
pub mod observer;
pub mod onboard;
pub mod recorder;
pub mod replay;
pub mod runner;
pub mod scenario;
pub mod summary;
pub mod sweep;

pub use error::SimError;
pub use flight::{Flight, Sample};
pub use observer::{NoObserver, Observer};
pub use runner::{MAX_DURATION, Simulation, simulate};
pub use scenario::Scenario;
pub use summary::{ParameterSummary, Summary};
pub use sweep::{Campaign, SweepSpec};

/// The README's Rust examples, compiled and run as doctests so that they stay
/// true (its Python examples run in `tests/test_readme.py`).
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct Readme;
