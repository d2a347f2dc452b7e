//! [`Onboard`]: the state of the onboard loop and its two entry points, one
//! per interrupt of a flight controller.
//!
//! - [`Onboard::sense`], at each IMU sample: the EKF's first correction on the
//!   first sample (the motors settled at the held command), then a prediction
//!   over the time since the last sample with the command held over it, and a
//!   correction, with the cart's kinematics from its encoder.
//! - [`Onboard::control`] (or [`Onboard::control_along`] with the uploaded
//!   [`Reference`]), at each control tick: the adaptation when due,
//!   then [`Controller::track`] against the reference's setpoint with the
//!   navigation solution, the excitation on top, and the result held until
//!   the next tick.
//!
//! An IMU sample and a control tick due at the same time are handled in that
//! order, sense then control, as the simulator does.

use nalgebra::{Vector3, Vector4};
use quadcart_control::{Command, Controller, Observation};
use quadcart_core::cart::CartKinematics;
use quadcart_core::flatness::FlatOutput;
use quadcart_core::reference::Reference;
use quadcart_core::{Parameters, Real, Vehicle};
use quadcart_estimator::{ParameterEkf, UpdateReport};

use crate::adaptation::Adaptation;
use crate::error::{OnboardError, positive};
use crate::excitation::Excitation;
use crate::recording::{Event, Input};

/// Two events closer than this (s) are simultaneous (in `f32`, whose times
/// are coarser, only equal times are); the simulator schedules its events
/// with the same figure.
pub const SIMULTANEOUS: f64 = 1e-12;

/// The setpoint of `reference` at `t` (s): the trajectory, then hovering at
/// its end (position and yaw of the end, every derivative zero). Before the
/// start it is the start.
///
/// # Errors
/// As [`Reference::evaluate`]: an empty reference or a non-finite time.
pub fn setpoint<S: Real, const N: usize, const C: usize>(
    reference: &Reference<N, S, C>,
    t: S,
) -> Result<FlatOutput<S>, quadcart_core::CoreError> {
    let end = reference.duration();
    if t >= end {
        let last = reference.evaluate(end)?;
        return Ok(FlatOutput::hover(last.position, last.yaw));
    }
    reference.evaluate(t)
}

/// The loop's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnboardConfig<S = f64> {
    /// The control rate, Hz: the time step of the first control tick.
    pub control_rate: S,
    /// The adaptive mode, or `None` for a controller that keeps its model.
    pub adaptation: Option<Adaptation<S>>,
    /// The identification excitation, or `None`.
    pub excitation: Option<Excitation<S>>,
}

/// The onboard loop: estimator, controller and what they share between
/// ticks (module docs).
#[derive(Debug, Clone)]
pub struct Onboard<S: Real = f64> {
    controller: Controller<S>,
    ekf: Option<ParameterEkf<S>>,
    /// The controller's own model's parameters, cart at angle 0: the values
    /// it keeps where an estimate is not certain enough.
    base: Parameters<S>,
    config: OnboardConfig<S>,
    u_in: Vector4<S>,
    last_imu_time: Option<S>,
    last_control_time: Option<S>,
    next_adaptation: S,
    nis: Option<S>,
    rejected_adaptations: u32,
    /// What the last control tick offered the controller, if it adapted.
    adopted: Option<Parameters<S>>,
    /// The last controller command before the excitation.
    controller_u_in: Vector4<S>,
}

impl<S: Real> Onboard<S> {
    /// The loop of `controller` (built on the model `model`) and, for
    /// identification or adaptation, `ekf`, with the motors settled at
    /// `u_in` (normalised rotor speeds).
    ///
    /// # Errors
    /// [`OnboardError::Setting`] for a control rate that is not finite and
    /// positive, or for an adaptation without an estimator
    /// (`adaptation`, value 0).
    pub fn new(
        controller: Controller<S>,
        model: &Vehicle<S>,
        ekf: Option<ParameterEkf<S>>,
        config: OnboardConfig<S>,
        u_in: Vector4<S>,
    ) -> Result<Self, OnboardError> {
        positive("control_rate", config.control_rate)?;
        if config.adaptation.is_some() && ekf.is_none() {
            return Err(OnboardError::Setting {
                field: "adaptation",
                reason: "needs an estimator",
                value: 0.0,
            });
        }
        Ok(Self {
            controller,
            ekf,
            base: Parameters::from_vehicle(model, S::zero()),
            config,
            u_in,
            last_imu_time: None,
            last_control_time: None,
            next_adaptation: S::zero(),
            nis: None,
            rejected_adaptations: 0,
            adopted: None,
            controller_u_in: u_in,
        })
    }

    /// An IMU sample at `now` (s): body rates `gyro` (rad/s), specific force
    /// along body z `accel_z` (m/s²), the cart at `cart`. Returns the
    /// estimator's report, or `None` without an estimator.
    ///
    /// # Errors
    /// [`OnboardError::Estimator`] as [`ParameterEkf::start`] and
    /// [`ParameterEkf::update`]; the filter is then unchanged.
    pub fn sense(
        &mut self,
        now: S,
        gyro: &Vector3<S>,
        accel_z: S,
        cart: &CartKinematics<S>,
    ) -> Result<Option<UpdateReport<S>>, OnboardError> {
        let report = match &mut self.ekf {
            Some(ekf) => Some(match self.last_imu_time {
                // The first sample: the motors have settled at the held command.
                None => ekf.start(gyro, accel_z, &self.u_in, Some(*cart))?,
                Some(previous) => {
                    ekf.update(gyro, accel_z, &self.u_in, now - previous, Some(*cart))?
                }
            }),
            None => None,
        };
        if let Some(report) = &report {
            self.nis = Some(report.nis);
        }
        self.last_imu_time = Some(now);
        Ok(report)
    }

    /// A control tick at `now` (s): adapt if due, then track `reference` (the
    /// setpoint at `now`) from the navigation solution `observation` with the
    /// cart at `cart`, add the excitation, and hold the result.
    ///
    /// # Errors
    /// [`OnboardError::Control`] as [`Controller::track`]; the held command
    /// and the controller are then unchanged (an adaptation due this tick has
    /// happened).
    pub fn control(
        &mut self,
        now: S,
        observation: &Observation<S>,
        reference: &FlatOutput<S>,
        cart: &CartKinematics<S>,
    ) -> Result<Command<S>, OnboardError> {
        self.adopted = None;
        self.adapt(now);
        let dt = self
            .last_control_time
            .map_or(S::one() / self.config.control_rate, |t| now - t);
        let mut command = self.controller.track(observation, reference, cart, dt)?;
        self.last_control_time = Some(now);
        self.controller_u_in = command.u_in;
        if let Some(excitation) = &self.config.excitation {
            command.u_in = excitation.apply(now, &command.u_in);
        }
        self.u_in = command.u_in;
        Ok(command)
    }

    /// [`Self::control`] against the onboard reference's [`setpoint`] at `now`.
    ///
    /// # Errors
    /// [`OnboardError::Reference`] for an empty reference, else as
    /// [`Self::control`].
    pub fn control_along<const N: usize, const C: usize>(
        &mut self,
        now: S,
        observation: &Observation<S>,
        reference: &Reference<N, S, C>,
        cart: &CartKinematics<S>,
    ) -> Result<Command<S>, OnboardError> {
        let setpoint = setpoint(reference, now).map_err(OnboardError::Reference)?;
        self.control(now, observation, &setpoint, cart)
    }

    /// One recorded input ([`crate::recording`]): an IMU sample to
    /// [`Self::sense`], a control tick to [`Self::control_along`] `reference`,
    /// whose command it returns, then [`Self::hold`] of the command the
    /// recorded motors got.
    ///
    /// # Errors
    /// As [`Self::sense`], [`Self::control_along`] and [`Self::hold`].
    pub fn feed<const N: usize, const C: usize>(
        &mut self,
        event: &Event<S>,
        reference: &Reference<N, S, C>,
    ) -> Result<Option<Command<S>>, OnboardError> {
        let (time, cart) = (event.time(), event.cart());
        match event.input() {
            Input::Imu { gyro, accel_z } => {
                self.sense(time, &gyro, accel_z, &cart)?;
                Ok(None)
            }
            Input::Control {
                observation,
                applied,
            } => {
                let command = self.control_along(time, &observation, reference, &cart)?;
                self.hold(&applied)?;
                Ok(Some(command))
            }
        }
    }

    /// Holds `u_in` (normalised rotor speeds) until the next control tick in
    /// place of the loop's own command: what the motors got when something
    /// other than this loop commanded them (a failsafe, a manual mode, or the
    /// recorded flight a replay follows), so that the estimator predicts with
    /// the command the vehicle flew.
    ///
    /// # Errors
    /// [`OnboardError::Setting`] (`u_in`) for a component that is not in
    /// `[0, 1]` (NaN included); the held command is then unchanged.
    pub fn hold(&mut self, u_in: &Vector4<S>) -> Result<(), OnboardError> {
        if let Some(u) = u_in.iter().find(|u| !(**u >= S::zero() && **u <= S::one())) {
            return Err(OnboardError::Setting {
                field: "u_in",
                reason: "must be in [0, 1]",
                value: u.to_f64(),
            });
        }
        self.u_in = *u_in;
        Ok(())
    }

    /// The adaptation, if one is due at `now` (s): the controller's model
    /// takes the estimates that are certain enough ([`Adaptation`]); a
    /// combination that gives no physical vehicle is counted and refused.
    /// Returns whether one was due.
    ///
    /// [`Self::control`] calls it first. It rebuilds the controller's model
    /// and takes several control steps' time, so a flight controller may run
    /// it in a lower-priority task instead, before the control tick it
    /// precedes (the firmware example times it apart this way).
    pub fn adapt(&mut self, now: S) -> bool {
        let (Some(adaptation), Some(ekf)) = (&self.config.adaptation, &self.ekf) else {
            return false;
        };
        if now + S::lit(SIMULTANEOUS) < self.next_adaptation {
            return false;
        }
        self.next_adaptation = now + adaptation.period();
        let adopted = adaptation.adopted(&self.base, ekf);
        if self.controller.adapt(&adopted).is_err() {
            self.rejected_adaptations += 1;
        }
        self.adopted = Some(adopted);
        true
    }

    /// The parameters the last control tick offered the controller's model,
    /// if an adaptation was due (whether the controller took them or not).
    #[must_use]
    pub fn adopted(&self) -> Option<&Parameters<S>> {
        self.adopted.as_ref()
    }

    /// The controller's command of the last control tick, before the
    /// excitation (the held command is this plus the excitation).
    #[must_use]
    pub fn controller_command(&self) -> &Vector4<S> {
        &self.controller_u_in
    }

    /// The command held since the last control tick.
    #[must_use]
    pub fn held_command(&self) -> &Vector4<S> {
        &self.u_in
    }

    /// The estimator, if the loop has one.
    #[must_use]
    pub fn ekf(&self) -> Option<&ParameterEkf<S>> {
        self.ekf.as_ref()
    }

    /// The controller.
    #[must_use]
    pub fn controller(&self) -> &Controller<S> {
        &self.controller
    }

    /// The normalised innovation squared of the last estimator update.
    #[must_use]
    pub fn nis(&self) -> Option<S> {
        self.nis
    }

    /// How many adaptations the controller refused (module docs of
    /// [`crate::adaptation`]).
    #[must_use]
    pub fn rejected_adaptations(&self) -> u32 {
        self.rejected_adaptations
    }
}
