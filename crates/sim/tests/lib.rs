//! Integration tests of quadcart-sim: one binary, a module per concept.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod closed_loop;
mod common;
mod determinism;
mod f32_controller;
mod f32_estimator;
mod identification;
mod onboard;
mod px4;
mod robustness;
mod scenario;
mod sweep;
