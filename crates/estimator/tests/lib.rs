//! Integration tests of quadcart-estimator: one binary, a module per concept.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod api;
mod bad_input;
mod consistency;
mod covariance;
mod frozen;
mod identification;
mod jacobians;
mod long_run;
mod models;
mod rotorpy;
mod sim;
mod single_precision;
