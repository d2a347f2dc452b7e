//! Integration tests of quadcart-core: one binary, a module per concept.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod common;
mod dynamics;
mod flatness;
mod onboard_reference;
mod quaternion;
mod reference;
mod sensors;
mod single_precision;
mod vehicle;
