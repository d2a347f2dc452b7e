//! What the integration tests of `quadcart-control` and `quadcart-estimator`
//! share (a dev-dependency only, never published):
//!
//! - [`heap`]: a counting global allocator, to show that a step function
//!   does not allocate.
//!
//! It depends on `quadcart-core` alone, so that the crates whose tests use it
//! are not linked twice (a dependency on `quadcart-sim` would bring a second
//! copy of `quadcart-control` and `quadcart-estimator`).

pub mod heap;
