//! Integration tests of quadcart-control: one binary, a module per behaviour.
//! Flight tests fly `quadcart_core`'s simulator through [`sim`].
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod adapt;
mod allocation;
mod bad_input;
mod hover;
mod modes;
mod recovery;
mod robustness;
mod sim;
mod single_precision;
mod tracking;
