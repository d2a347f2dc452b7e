//! The loop that the firmware example runs on the emulated Cortex-M4 and that
//! `examples/host.rs` runs on the build machine: one code, so that the two
//! runs can be compared bit for bit.
//!
//! Hover of the Prometheus with the cart running round its ring at 90°/s, at
//! 222 Hz: each tick the [`Controller`] tracks a hover [`FlatOutput`] from the
//! true state, one RK4 step of `quadcart-core`'s model (the command held over
//! the tick) moves the vehicle, and the [`ParameterEkf`] is updated with the
//! noiseless gyro and body-z accelerometer of an ideal IMU, from guesses of
//! `max_thrust_over_mass` and `max_thrust_over_ixx` 10 % low. Deterministic
//! and cheap: no noise, no allocation, no `std`.
//!
//! Like the crates it uses it has no `std` and no `alloc`; its dependencies are
//! built with `default-features = false` on the host too, so that both runs
//! take the same float functions (`libm`).
#![no_std]
#![deny(missing_docs)]

use core::fmt;

use nalgebra::Vector4;
use quadcart_control::{ControlError, Controller, ControllerConfig, Observation};
use quadcart_core::cart::CartProfile;
use quadcart_core::dynamics::{Dynamics, Input, State};
use quadcart_core::flatness::FlatOutput;
use quadcart_core::sensors::{Imu, ImuConfig};
use quadcart_core::{CoreError, Vehicle, integrate};
use quadcart_estimator::{
    EkfConfig, Estimates, EstimatorError, PARAMETER_NAMES, ParameterEkf, WarmStart,
};

/// The control and IMU rate, Hz (the thesis' flight controller).
pub const RATE_HZ: f64 = 222.0;

/// The ticks the firmware runs: 2 s at [`RATE_HZ`].
pub const TICKS: u32 = 444;

/// The cart's rate round its ring, rad/s (90°/s).
pub const CART_RATE: f64 = core::f64::consts::FRAC_PI_2;

/// What failed in a tick.
#[derive(Debug, Clone, Copy)]
pub enum LoopError {
    /// The model or its integration (`quadcart-core`).
    Core(CoreError),
    /// The controller.
    Control(ControlError),
    /// The estimator.
    Estimator(EstimatorError),
}

impl From<CoreError> for LoopError {
    fn from(e: CoreError) -> Self {
        Self::Core(e)
    }
}

impl From<ControlError> for LoopError {
    fn from(e: ControlError) -> Self {
        Self::Control(e)
    }
}

impl From<EstimatorError> for LoopError {
    fn from(e: EstimatorError) -> Self {
        Self::Estimator(e)
    }
}

/// Clock counts spent in each part of the loop, summed over the ticks (zero
/// with a clock that does not run, as on the host).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Timing {
    /// `Controller::track`.
    pub controller: u64,
    /// `ParameterEkf::update`.
    pub ekf: u64,
    /// The simulated vehicle: one RK4 step and the IMU (not onboard work).
    pub plant: u64,
}

/// The results of a run.
#[derive(Debug, Clone, Copy)]
pub struct Summary {
    /// Ticks run.
    pub ticks: u32,
    /// The last motor command `u_in`.
    pub u_in: Vector4<f64>,
    /// The final estimates.
    pub estimates: Estimates,
    /// The final distance of the combined centre of mass from the hover
    /// point, m.
    pub drift: f64,
    /// Where the time went.
    pub timing: Timing,
}

/// Runs `ticks` ticks of the loop. `clock` is read before and after each part
/// of a tick: a monotonic counter (the firmware's SysTick), or `|| 0`.
///
/// # Errors
/// The first error of the model, the controller or the estimator.
pub fn run(ticks: u32, clock: &mut impl FnMut() -> u64) -> Result<Summary, LoopError> {
    let vehicle = Vehicle::prometheus();
    let dynamics = Dynamics::new(vehicle);
    let dt = 1.0 / RATE_HZ;
    let cart = CartProfile::ConstantRate {
        initial_angle: 0.0,
        rate: CART_RATE,
    };
    let mut state = State::hover(&dynamics, 0.0)?;
    let hover = FlatOutput::hover(dynamics.centre_of_mass_world(&state), 0.0);
    let imu = Imu::new(ImuConfig::ideal(RATE_HZ))?;
    let mut controller = Controller::new(&vehicle, ControllerConfig::default())?;
    let truth = quadcart_estimator::Parameters::from_vehicle(&vehicle, 0.0);
    let guess = quadcart_estimator::Parameters {
        max_thrust_over_mass: 0.9 * truth.max_thrust_over_mass,
        max_thrust_over_ixx: 0.9 * truth.max_thrust_over_ixx,
        ..truth
    };
    // No warm start (its fit needs the first 2 s and more): the filter
    // proper updates from the first tick, which is what an onboard loop
    // spends its time on once flying.
    let config = EkfConfig {
        cart_aware: true,
        warm_start: WarmStart {
            duration: 0.0,
            ..WarmStart::default()
        },
        ..EkfConfig::default()
    };
    let mut ekf = ParameterEkf::with_initial(&vehicle, config, &guess)?;

    let mut timing = Timing::default();
    let mut u_in = Vector4::zeros();
    for _ in 0..ticks {
        let t0 = clock();
        let command =
            controller.track(&Observation::from(&state), &hover, &cart.at(state.time), dt)?;
        let t1 = clock();
        integrate::step(&dynamics, &mut state, &Input::new(command.u_in, cart), dt)?;
        let kinematics = cart.at(state.time);
        let (gyro, accel) = imu.truth(&dynamics, &state, &dynamics.frame(&kinematics));
        let t2 = clock();
        ekf.update(&gyro, accel.z, &command.u_in, dt, Some(kinematics))?;
        let t3 = clock();
        timing.controller += t1 - t0;
        timing.plant += t2 - t1;
        timing.ekf += t3 - t2;
        u_in = command.u_in;
    }
    Ok(Summary {
        ticks,
        u_in,
        estimates: ekf.estimate(),
        drift: (dynamics.centre_of_mass_world(&state) - hover.position).norm(),
        timing,
    })
}

/// An f64 as the firmware and the host print it: `{:e}` (shortest exact
/// round trip) and its bits in hex, so that equal lines mean equal bits.
struct Exact(f64);

impl fmt::Display for Exact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:e} ({:#018x})", self.0, self.0.to_bits())
    }
}

/// Writes the results, one `result ` line each (the lines the host and the
/// firmware must print identically): the ticks, the last `u_in`, the drift and
/// every estimate with its standard deviation.
///
/// # Errors
/// As `out`.
pub fn write_results(summary: &Summary, out: &mut impl fmt::Write) -> fmt::Result {
    writeln!(out, "result ticks {}", summary.ticks)?;
    for (i, u) in summary.u_in.iter().enumerate() {
        writeln!(out, "result u_in[{i}] {}", Exact(*u))?;
    }
    writeln!(out, "result drift_m {}", Exact(summary.drift))?;
    for (name, e) in PARAMETER_NAMES.iter().zip(summary.estimates.to_array()) {
        writeln!(out, "result {name} {} std {}", Exact(e.value), Exact(e.std))?;
    }
    Ok(())
}
