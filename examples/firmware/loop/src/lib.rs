//! The loop that the firmware example runs on the emulated Cortex-M4 and that
//! `examples/host.rs` runs on the build machine: one code, so that the two
//! runs can be compared bit for bit.
//!
//! It replays a recording of the default mission (`quadcart-onboard`'s
//! [`recording`] format, written by `quadcart-sim`'s `onboard_recording`
//! example) through [`Onboard`]: the loop is set up from the recording's
//! [`Setup`] and what a flight controller compiles in (the Prometheus model,
//! the default controller and a cart-aware filter), the uploaded reference is
//! read into fixed storage, and every IMU sample and control tick is fed in
//! order. It prints every command and the final estimates.
//!
//! Like the crates it uses it has no `std` and no `alloc`; its dependencies are
//! built with `default-features = false` on the host too, so that both runs
//! take the same float functions (`libm`).
#![no_std]
#![deny(missing_docs)]

use core::fmt;

use nalgebra::{Vector3, Vector4};
use quadcart_control::{ControlError, Controller, ControllerConfig};
use quadcart_core::reference::Reference;
use quadcart_core::{CoreError, Parameters, Vehicle};
use quadcart_estimator::{EkfConfig, EstimatorError, ParameterEkf};
use quadcart_onboard::recording::{Event, Input, Recording, Setup, Wire};
use quadcart_onboard::{Onboard, OnboardError};

/// Segments the uploaded reference may have.
pub const SEGMENTS: usize = 16;

/// The uploaded reference.
pub type UploadedReference<S> = Reference<SEGMENTS, S>;

/// A scalar the loop runs in: `f64` or `f32`, printed as its bits.
pub trait Scalar: Wire {
    /// `self`'s bits in hex, `f64` as 16 digits, `f32` as 8.
    ///
    /// # Errors
    /// As `out`.
    fn write_bits(self, out: &mut impl fmt::Write) -> fmt::Result;
}

impl Scalar for f64 {
    fn write_bits(self, out: &mut impl fmt::Write) -> fmt::Result {
        write!(out, "{:016x}", self.to_bits())
    }
}

impl Scalar for f32 {
    fn write_bits(self, out: &mut impl fmt::Write) -> fmt::Result {
        write!(out, "{:08x}", self.to_bits())
    }
}

/// What failed.
#[derive(Debug, Clone, Copy)]
pub enum LoopError {
    /// The model (`quadcart-core`).
    Core(CoreError),
    /// The controller's set-up.
    Control(ControlError),
    /// The estimator's set-up.
    Estimator(EstimatorError),
    /// The onboard loop or the recording.
    Onboard(OnboardError),
    /// The output could not be written.
    Output,
}

impl LoopError {
    /// Which crate refused, and for the loop's own errors what was wrong,
    /// without formatting a float: a firmware image then links no float
    /// formatting code (about 15 kB). The host twin, given the same
    /// recording, prints the whole error.
    #[must_use]
    pub fn summary(&self) -> (&'static str, &'static str) {
        match self {
            Self::Core(_) => ("quadcart-core", "the model"),
            Self::Control(_) => ("quadcart-control", "the controller"),
            Self::Estimator(_) => ("quadcart-estimator", "the estimator"),
            Self::Onboard(OnboardError::Recording { reason }) => ("the recording", reason),
            Self::Onboard(OnboardError::Setting { field, .. }) => ("a setting", field),
            Self::Onboard(_) => ("quadcart-onboard", "the loop"),
            Self::Output => ("the output", "a write failed"),
        }
    }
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

impl From<OnboardError> for LoopError {
    fn from(e: OnboardError) -> Self {
        Self::Onboard(e)
    }
}

/// Clock counts spent in each part of the loop, summed over the events (zero
/// with a clock that does not run, as on the host).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Timing {
    /// IMU samples fed to [`Onboard::sense`].
    pub imu_events: u64,
    /// Control ticks fed to [`Onboard::control`].
    pub control_events: u64,
    /// [`Onboard::sense`]: the EKF update.
    pub sense: u64,
    /// Evaluating the uploaded reference.
    pub reference: u64,
    /// [`Onboard::control`]: the controller step (and the check that no
    /// adaptation is due).
    pub control: u64,
    /// Control ticks that adapted first.
    pub adaptations: u64,
    /// [`Onboard::adapt`] when it adapted.
    pub adaptation: u64,
}

/// The onboard loop as the recording's setup and the compiled-in defaults
/// make it.
///
/// Never inlined: the set-up runs once, and inlined into the firmware's
/// `main` it took 3 kB more flash.
///
/// # Errors
/// The first error of the set-up.
#[inline(never)]
pub fn onboard<S: Scalar>(setup: &Setup<S>) -> Result<Onboard<S>, LoopError> {
    let vehicle = Vehicle::prometheus().cast::<S>();
    let controller = Controller::new(&vehicle, ControllerConfig::default())?;
    let config = EkfConfig {
        cart_aware: true,
        imu_position: Vector3::from(setup.imu_position.map(S::to_f64)),
        ..EkfConfig::default()
    };
    let initial = Parameters::from_array(setup.initial);
    let ekf = ParameterEkf::with_initial(&vehicle, config, &initial)?;
    let config = setup.config(vehicle.rotors())?;
    Ok(Onboard::new(
        controller,
        &vehicle,
        Some(ekf),
        config,
        Vector4::from(setup.initial_command),
    )?)
}

/// The recording in `bytes` and its uploaded reference.
///
/// # Errors
/// As [`Recording::parse`] and [`Recording::reference`].
pub fn load<S: Scalar>(
    bytes: &[u8],
) -> Result<(Recording<'_, S>, UploadedReference<S>), LoopError> {
    let recording = Recording::<S>::parse(bytes)?;
    let reference = recording.reference()?;
    Ok((recording, reference))
}

/// Replays `recording` with its uploaded `reference` through the loop in
/// the scalar `T`, writing a `command` line per control tick and an
/// `estimate` line per parameter at the end to `out`. `T` is the
/// recording's scalar `S` on the firmware; on the host an `f32` recording
/// replayed in `f64` gives the `f64` loop on the very inputs of the `f32`
/// one (widening is exact). `clock` is read before and after each part: a
/// monotonic counter (the firmware's SysTick), or `|| 0`.
///
/// # Errors
/// The first error of the recording, the set-up or the loop;
/// [`LoopError::Output`] if `out` fails.
pub fn replay<S: Scalar, T: Scalar>(
    recording: &Recording<'_, S>,
    reference: &UploadedReference<T>,
    clock: &mut impl FnMut() -> u64,
    out: &mut impl fmt::Write,
) -> Result<Timing, LoopError> {
    let mut onboard = onboard(&recording.setup().cast::<T>())?;
    let mut timing = Timing::default();
    for event in recording.events() {
        let event = event?.cast::<T>();
        step(&mut onboard, reference, &event, clock, &mut timing, out)?;
    }
    finish(&onboard, out)?;
    Ok(timing)
}

/// Feeds one event to `onboard`: an IMU sample to [`Onboard::sense`], a
/// control tick to [`Onboard::adapt`] (timed apart) and [`Onboard::control`]
/// against `reference`'s setpoint, whose command goes to `out` as a `command`
/// line, then [`Onboard::hold`] of the command the recorded motors got (as
/// [`Onboard::feed`]). The clock counts go to `timing`.
///
/// # Errors
/// The loop's error, [`LoopError::Output`] if `out` fails.
pub fn step<S: Scalar>(
    onboard: &mut Onboard<S>,
    reference: &UploadedReference<S>,
    event: &Event<S>,
    clock: &mut impl FnMut() -> u64,
    timing: &mut Timing,
    out: &mut impl fmt::Write,
) -> Result<(), LoopError> {
    let (time, cart) = (event.time(), event.cart());
    match event.input() {
        Input::Imu { gyro, accel_z } => {
            let t0 = clock();
            onboard.sense(time, &gyro, accel_z, &cart)?;
            timing.sense += clock() - t0;
            timing.imu_events += 1;
        }
        Input::Control {
            observation,
            applied,
        } => {
            let t0 = clock();
            let setpoint =
                quadcart_onboard::setpoint(reference, time).map_err(OnboardError::Reference)?;
            let t1 = clock();
            let adapted = onboard.adapt(time);
            let t2 = clock();
            let command = onboard.control(time, &observation, &setpoint, &cart)?;
            let t3 = clock();
            onboard.hold(&applied)?;
            timing.reference += t1 - t0;
            timing.control += t3 - t2;
            if adapted {
                timing.adaptation += t2 - t1;
                timing.adaptations += 1;
            } else {
                timing.control += t2 - t1;
            }
            write_command(out, timing.control_events, &command.u_in)
                .map_err(|_| LoopError::Output)?;
            timing.control_events += 1;
        }
    }
    Ok(())
}

/// Writes the final estimates, an `estimate` line per parameter.
///
/// # Errors
/// [`LoopError::Output`] if `out` fails.
pub fn finish<S: Scalar>(onboard: &Onboard<S>, out: &mut impl fmt::Write) -> Result<(), LoopError> {
    match onboard.ekf() {
        Some(ekf) => write_estimates(out, ekf).map_err(|_| LoopError::Output),
        None => Ok(()),
    }
}

/// `command <tick> <u_in bits in hex, 4 times>`.
fn write_command<S: Scalar>(
    out: &mut impl fmt::Write,
    tick: u64,
    u_in: &Vector4<S>,
) -> fmt::Result {
    write!(out, "command {tick}")?;
    for u in u_in.iter() {
        out.write_char(' ')?;
        u.write_bits(out)?;
    }
    writeln!(out)
}

/// `estimate <name> <value bits> <std bits>` per parameter.
fn write_estimates<S: Scalar>(out: &mut impl fmt::Write, ekf: &ParameterEkf<S>) -> fmt::Result {
    for (name, e) in ekf.estimate().iter() {
        write!(out, "estimate {name} ")?;
        e.value.write_bits(out)?;
        out.write_char(' ')?;
        e.std.write_bits(out)?;
        writeln!(out)?;
    }
    Ok(())
}
