//! Integration tests of quadcart-planner: one binary, a module per concept.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]
mod bad_input;
mod corridor;
mod feasibility;
mod limits;
mod onboard;
mod problems;
mod properties;
mod timing;
mod unconstrained;
mod yaw;
