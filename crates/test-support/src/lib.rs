//! What the integration tests (and benches) of the workspace share (a
//! dev-dependency only, never published):
//!
//! - [`reference()`]: a file of the reference data beside the checkout.
//! - [`fuzz`]: the configuration of the fuzz tests (fixed seed, no failure
//!   files).
//! - [`heap`]: a counting global allocator, to show that a step function
//!   does not allocate.
//! - [`plant`]: the closed-loop plant: `quadcart_core`'s RK4 with the full
//!   cart coupling, each command held over [`plant::SUBSTEPS`] steps of a
//!   222 Hz controller period (zero-order hold).
//!
//! It depends on `quadcart-core` alone, so that the crates whose tests use it
//! are not linked twice (a dependency on `quadcart-sim` would bring a second
//! copy of `quadcart-control` and `quadcart-estimator`).
//!
//! ```
//! use nalgebra::Vector4;
//! use quadcart_core::Vehicle;
//! use quadcart_core::cart::CartProfile;
//! use quadcart_core::dynamics::State;
//! use quadcart_test_support::plant::{DT, Plant};
//!
//! // The Prometheus at hover stays where it is for a controller period.
//! let mut plant = Plant::hover(&Vehicle::prometheus(), CartProfile::default());
//! let u_in = plant.state.motor;
//! plant.hold(&u_in);
//! assert!((plant.state.time - DT).abs() < 1e-15);
//! assert!(plant.state.position.norm() < 1e-12);
//! ```

use std::path::PathBuf;

pub mod fuzz;
pub mod heap;
pub mod plant;

/// `../shared/reference/<name>` beside the checkout (or
/// `$QUADCART_REFERENCE/<name>` where that is set).
#[must_use]
pub fn reference(name: &str) -> PathBuf {
    std::env::var_os("QUADCART_REFERENCE")
        .map_or_else(
            || {
                PathBuf::from(concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/../../../shared/reference"
                ))
            },
            PathBuf::from,
        )
        .join(name)
}
