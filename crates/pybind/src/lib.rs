//! # quadcart-pybind
//!
//! The Python extension module `quadcart._core`, re-exported by the pure-Python
//! package `quadcart` (`python/quadcart/`) and built into a wheel by maturin
//! (`pyproject.toml`). Hand-written stubs in `python/quadcart/_core.pyi` are
//! checked against this module by `mypy.stubtest`.
//!
//! The conventions are `quadcart-core`'s: Hamilton quaternions, scalar first
//! `[w, x, y, z]`, body to world, world z up, SI units, radians. Arrays cross
//! the boundary as float64 numpy arrays; every error is a
//! `quadcart.QuadcartError` (a `ValueError`) raised in `errors`, the one place
//! that maps Rust errors to Python exceptions.
//!
//! - `quaternion`: vectorised quaternion helpers on `(N, 4)` arrays.
//! - `vehicle`: `Vehicle`, `Rotor`, `Cart`.
//! - `estimator`: `ParameterEkf` and `identify` (the GIL is released while identifying).
//! - `planner`: `plan` and `Trajectory` (the GIL is released while solving, but for a
//!   single banded solve).
//! - `simulate`: `hover_command` and `simulate_open_loop` (the GIL is released
//!   while integrating).
//! - `control`: `Controller`, one tracking step per call.
//! - `sim`: `Scenario`, `simulate` and `FlightResult`, the closed loop (the GIL
//!   is released while flying).
//! - `sweep`: `Campaign`, a Monte-Carlo campaign of `quadcart-sim`: its runs
//!   flown on threads (the GIL released), its runs' scenarios, one run flown
//!   again with its log, pickled as JSON for other processes; the description
//!   of a campaign's table as `quadcart sweep` gives it. Wrapped by the
//!   pure-Python `quadcart.sweep`.
//! - `logs`: `read_log`, an MCAP flight log as numpy arrays.
//! - `px4`: PX4 flight logs (ULog) through `quadcart-px4`: read, find the
//!   airborne window, identify with the report, write synthetic logs (the
//!   GIL is released while reading, identifying and writing); wrapped by the
//!   pure-Python `quadcart.px4`.
//! - `dicts`: dicts in a serde schema (vehicle, scenario) to and from Rust.

use pyo3::prelude::*;

mod arrays;
mod control;
mod dicts;
mod errors;
mod estimator;
mod logs;
mod planner;
mod px4;
mod quaternion;
mod scalars;
mod signals;
mod sim;
mod simulate;
mod sweep;
mod vehicle;

/// The extension module `quadcart._core`.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    quaternion::register(m)?;
    vehicle::register(m)?;
    simulate::register(m)?;
    planner::register(m)?;
    estimator::register(m)?;
    control::register(m)?;
    sim::register(m)?;
    sweep::register(m)?;
    logs::register(m)?;
    px4::register(m)?;
    Ok(())
}
