//! A flight's onboard inputs, recorded for a firmware to replay
//! ([`quadcart_onboard::recording`]): every IMU sample and control tick that
//! the runner gave [`quadcart_onboard::Onboard`], in order, with the
//! trajectory as the uploaded reference.
//!
//! Replaying them through the same loop gives the same commands bit for bit
//! in `f64`; `tests/onboard.rs` checks that, and the firmware example runs
//! the replay on an emulated flight controller.

use nalgebra::Vector4;
use quadcart_control::Observation;
use quadcart_core::Parameters;
use quadcart_core::cart::CartKinematics;
use quadcart_core::sensors::ImuSample;
use quadcart_onboard::recording::{Event, Setup, Wire, encode};

use crate::error::SimError;
use crate::flight::{Flight, Sample};
use crate::observer::Observer;
use crate::runner::Simulation;
use crate::scenario::ControlMode;
use crate::summary::Summary;

/// The observer that collects the onboard inputs.
#[derive(Debug, Default)]
struct Recorder {
    events: Vec<Event<f64>>,
}

fn cart_array(cart: &CartKinematics) -> [f64; 3] {
    [cart.angle, cart.rate, cart.acceleration]
}

impl Observer for Recorder {
    fn imu(&mut self, sample: &ImuSample, cart: &CartKinematics) -> Result<(), SimError> {
        self.events.push(Event::Imu {
            time: sample.time,
            gyro: sample.gyro.into(),
            accel_z: sample.accel.z,
            cart: cart_array(cart),
        });
        Ok(())
    }

    fn sample(&mut self, sample: &Sample) -> Result<(), SimError> {
        let observation = Observation {
            omega: sample.imu.gyro,
            ..Observation::from(&sample.state)
        };
        self.events.push(Event::Control {
            time: sample.state.time,
            position: observation.position.into(),
            velocity: observation.velocity.into(),
            attitude: observation.attitude.to_vector().into(),
            omega: observation.omega.into(),
            cart: cart_array(&sample.cart),
            applied: sample.command.u_in.into(),
        });
        Ok(())
    }
}

/// A flight and its onboard inputs.
#[derive(Debug)]
pub struct OnboardRecording {
    /// The flight, as [`Simulation::run`] returns it.
    pub flight: Flight,
    /// Its summary.
    pub summary: Summary,
    /// What the onboard loop was given, in order.
    pub events: Vec<Event<f64>>,
}

impl Simulation {
    /// Flies and records the onboard loop's inputs.
    ///
    /// # Errors
    /// As [`Simulation::run`].
    pub fn record_onboard(&self) -> Result<OnboardRecording, SimError> {
        let mut recorder = Recorder::default();
        let (flight, summary) = self.run_observed(&mut recorder)?;
        Ok(OnboardRecording {
            flight,
            summary,
            events: recorder.events,
        })
    }

    /// How the onboard loop is set up, as a recording states it:
    /// [`Self::onboard_setup_at`] the initial state's motors.
    ///
    /// # Errors
    /// As [`Simulation::initial_state`].
    pub fn onboard_setup(&self) -> Result<Setup<f64>, SimError> {
        self.onboard_setup_at(self.initial_state()?.motor)
    }

    /// How the onboard loop is set up with the motors settled at `u_in`: the
    /// estimator's initial parameters (the model's without an estimator),
    /// the control rate, the adaptive mode's rate and threshold (0 in
    /// nominal mode), the excitation (0 without) and the IMU's position.
    ///
    /// # Errors
    /// [`SimError::Scenario`] (`onboard`) for a rate or an excitation the
    /// loop refuses.
    pub fn onboard_setup_at(&self, u_in: Vector4<f64>) -> Result<Setup<f64>, SimError> {
        let scenario = self.scenario();
        let (controller, estimator) = (&scenario.controller, &scenario.estimator);
        let initial = self
            .estimator_setup()
            .map_or_else(|| Parameters::from_vehicle(self.model(), 0.0), |(_, p)| p);
        let (adaptation_rate, adaptation_threshold) = match controller.mode {
            ControlMode::Adaptive => (controller.adapt_rate, controller.adapt_std),
            ControlMode::Nominal => (0.0, 0.0),
        };
        let (excitation_amplitude, excitation_period) =
            if estimator.enabled && estimator.excitation > 0.0 {
                (estimator.excitation, estimator.excitation_period)
            } else {
                (0.0, 0.0)
            };
        Ok(Setup {
            initial: initial.to_array(),
            initial_command: u_in.into(),
            control_rate: scenario.rates.control,
            adaptation_rate,
            adaptation_threshold,
            excitation_amplitude,
            excitation_period,
            imu_position: self.imu_config().position.into(),
        })
    }

    /// `setup` and `events` with this simulation's trajectory as the
    /// reference, in the recording format of [`quadcart_onboard::recording`]
    /// with scalar `S`.
    #[must_use]
    pub fn encode_onboard<S: Wire>(&self, setup: &Setup<f64>, events: &[Event<f64>]) -> Vec<u8> {
        let trajectory = self.trajectory();
        let (yaw_degree, yaw): (_, &[f64]) = match trajectory.yaw_track() {
            Some(track) => (Some(track.degree), &track.coefficients),
            None => (None, &[]),
        };
        encode::<S>(
            setup,
            trajectory.degree(),
            yaw_degree,
            trajectory.durations(),
            trajectory.coefficients(),
            yaw,
            events,
        )
    }
}
