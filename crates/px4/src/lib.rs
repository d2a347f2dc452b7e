//! PX4 flight logs (ULog) for quadcart.
//!
//! Users bring logs of their own vehicles. This crate reads them without any
//! Python ([`ulog`]), maps every PX4 parameter scheme ([`outputs`]) and topic
//! set ([`commands`]) of PX4 1.11 to 1.15+ onto quadcart's motor commands and
//! body frame ([`load`], [`geometry`]), measures what the log can support
//! before identifying anything ([`identifiability`]), identifies that with
//! the EKF of `quadcart-estimator` ([`mod@identify`]), checks the result
//! ([`plausibility`], [`crosscheck`]) and says plainly what it cannot
//! ([`report`]). [`writer`] writes ULog files, for tests and for flights
//! simulated by quadcart.
//!
//! ```no_run
//! use quadcart_px4::{IdentifyOptions, identify};
//! let result = identify("flight.ulg".as_ref(), &IdentifyOptions::default())?;
//! println!("{result}");
//! # Ok::<(), quadcart_px4::Px4Error>(())
//! ```

pub mod commands;
pub mod crosscheck;
pub mod error;
pub mod geometry;
pub mod identifiability;
pub mod identify;
pub mod load;
pub mod outputs;
pub mod plausibility;
pub mod report;
pub mod ulog;
pub mod window;
pub mod writer;

pub use commands::{CommandSource, Commands, SourceChoice};
pub use error::Px4Error;
pub use geometry::{Frame, Geometry};
pub use identifiability::Assessment;
pub use identify::{IdentifyOptions, Px4Identification, WindowChoice, identify};
pub use load::{LoadOptions, PX4_QUAD_X, Px4Log};
pub use ulog::{InfoValue, Topic, Ulog};
pub use window::{WindowOptions, airborne_rows, airborne_window};
pub use writer::{FieldKind, TopicId, UlogWriter};
