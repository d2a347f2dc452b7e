//! What a run records: one [`Sample`] per controller step, and the
//! [`Flight`] that collects them.

use nalgebra::{Vector3, Vector4};
use quadcart_control::Command;
use quadcart_core::cart::CartKinematics;
use quadcart_core::dynamics::State;
use quadcart_core::flatness::FlatOutput;
use quadcart_core::sensors::ImuSample;
use quadcart_estimator::{PARAMETER_COUNT, Parameters};

/// Everything known at one controller step (simulated time `state.time`).
///
/// It holds every input of the controller's step, so the controller can be run
/// again over a flight: in adaptive mode `adapt` with [`Self::adapted`] when
/// given, then `track` with the observation `state` (its position, velocity
/// and attitude) with [`Self::imu`]'s gyro as the body rates, the
/// [`Self::reference`], the [`Self::cart`] and the time since the previous
/// sample (the control period for the first); that gives
/// [`Self::command`] with [`Self::controller_u_in`] as its `u_in`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The true state (body-frame origin, world frame) at the step.
    pub state: State,
    /// The true combined centre of mass, world frame, m.
    pub centre_of_mass: Vector3<f64>,
    /// The cart's angle, rate and acceleration.
    pub cart: CartKinematics,
    /// The reference of the centre of mass (from the trajectory, or the last
    /// waypoint after it ends).
    pub reference: FlatOutput,
    /// The most recent IMU sample.
    pub imu: ImuSample,
    /// The controller's output for the next control period, its `u_in` with
    /// the identification excitation (what the motors are sent).
    pub command: Command,
    /// The controller's own motor commands, before the excitation (equal to
    /// `command.u_in` without excitation).
    pub controller_u_in: Vector4<f64>,
    /// The parameters adaptive mode gave the controller just before this step
    /// (at `controller.adapt_rate`; it keeps its last model when they describe
    /// no physical vehicle), `None` at the other steps and in nominal mode.
    pub adapted: Option<Parameters>,
    /// The estimator's parameters, in the order of [`Flight::parameter_names`]
    /// (unused entries are zero).
    pub estimate: [f64; PARAMETER_COUNT],
    /// Their standard deviations.
    pub estimate_std: [f64; PARAMETER_COUNT],
    /// The estimator's last normalised innovation squared (`None` before the
    /// first update or without an estimator).
    pub nis: Option<f64>,
    /// `|centre_of_mass − reference.position|`, m.
    pub tracking_error: f64,
    /// How far the centre of mass is outside the corridor of the segment the
    /// reference is on, m (0 inside or without a corridor).
    pub corridor_violation: f64,
}

/// The recorded flight: one sample per controller step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Flight {
    /// The samples, in time order.
    pub samples: Vec<Sample>,
    /// Names of the estimated parameters (empty without an estimator).
    pub parameter_names: Vec<&'static str>,
    /// Controller steps in adaptive mode at which the adopted estimates
    /// described no physical vehicle, so the controller kept its last model.
    pub rejected_adaptations: usize,
}

impl Flight {
    /// Number of samples.
    #[must_use]
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether nothing was recorded.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The sample times, s.
    #[must_use]
    pub fn times(&self) -> Vec<f64> {
        self.samples.iter().map(|s| s.state.time).collect()
    }
}
