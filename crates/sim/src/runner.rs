//! The closed loop: plan, fly, sense, estimate, control.
//!
//! Every subsystem runs on its own clock and sees only what it would see
//! onboard. The physics ([`quadcart_core::integrate::step`], RK4) integrates
//! from event to event (every IMU and controller tick, 222 Hz by default) in
//! equal steps of at most `1/physics` (1 ms by default: five steps of 0.90 ms
//! between 222 Hz ticks), so the commands are held exactly between controller
//! ticks (zero order hold) whatever the rates. At an IMU tick the IMU samples the true
//! state with noise and the estimator updates with the gyro, the body-z
//! accelerometer, the command held over the interval that just ended and the
//! cart encoder's angle. At a controller tick the controller reads the
//! navigation solution (position, velocity and attitude of the body frame,
//! taken as exact, as from motion capture), the latest gyro sample for the
//! body rates, the cart encoder (angle) with the cart's commanded rate and
//! acceleration, and the reference from the trajectory; in adaptive mode it
//! first takes every parameter the estimator knows well enough. Event times
//! are integer tick counts over the rate, so a run is deterministic: the same
//! scenario and seed give bit-identical flights.

use std::path::Path;
use std::time::Instant;

use nalgebra::{Vector3, Vector4};
use quadcart_control::{Command, Controller, Observation};
use quadcart_core::Real;
use quadcart_core::cart::CartProfile;
use quadcart_core::dynamics::{CartFrame, Dynamics, Input, State};
use quadcart_core::error::Sig;
use quadcart_core::flatness::FlatOutput;
use quadcart_core::integrate;
use quadcart_core::sensors::{Imu, ImuConfig, ImuSample};
use quadcart_core::vehicle::Vehicle;
use quadcart_estimator::{EkfConfig, PARAMETER_COUNT, ParameterEkf, Parameters};
use quadcart_onboard::recording::Setup;
use quadcart_onboard::{Onboard, OnboardError, SIMULTANEOUS};
use quadcart_planner::Trajectory;
use quadcart_planner::feasibility::{FeasibilityLimits, FeasibilityReport};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use crate::error::SimError;
use crate::flight::{Flight, Sample};
use crate::observer::{NoObserver, Observer};
use crate::scenario::{ControlMode, Scenario};
use crate::summary::{ParameterSummary, Summary};

/// The longest flight a [`Simulation`] runs, s (one hour: about 800 000
/// control steps at 222 Hz, whose samples the flight keeps, about 0.6 GB).
pub const MAX_DURATION: f64 = 3600.0;

/// A scenario made ready to run: the vehicle resolved, the trajectory planned,
/// every setting checked.
#[derive(Debug, Clone)]
pub struct Simulation {
    scenario: Scenario,
    truth: Vehicle,
    dynamics: Dynamics,
    trajectory: Trajectory,
    profile: CartProfile,
    imu: ImuConfig,
    estimator: Option<(EkfConfig, Parameters)>,
    model: Vehicle,
    duration: f64,
}

impl Simulation {
    /// Resolves and plans `scenario`; a relative vehicle path is resolved
    /// against the working directory.
    ///
    /// # Errors
    /// [`SimError::Scenario`] naming the first invalid field, or
    /// [`SimError::Plan`] when the trajectory cannot be planned.
    pub fn new(scenario: &Scenario) -> Result<Self, SimError> {
        Self::with_base_dir(scenario, None)
    }

    /// As [`Simulation::new`], resolving a relative vehicle path against `base`
    /// (the scenario file's directory).
    ///
    /// # Errors
    /// As [`Simulation::new`].
    pub fn with_base_dir(scenario: &Scenario, base: Option<&Path>) -> Result<Self, SimError> {
        scenario.validate()?;
        let request = scenario.trajectory.request()?;
        let truth = scenario.vehicle.resolve(base)?;
        let trajectory = quadcart_planner::plan(&request)?;
        Self::assemble(scenario, truth, trajectory)
    }

    /// Flies a trajectory planned elsewhere instead of the scenario's
    /// (whose `trajectory` section is then ignored).
    ///
    /// # Errors
    /// As [`Simulation::new`].
    pub fn with_trajectory(
        scenario: &Scenario,
        trajectory: Trajectory,
        base: Option<&Path>,
    ) -> Result<Self, SimError> {
        scenario.validate()?;
        let truth = scenario.vehicle.resolve(base)?;
        Self::assemble(scenario, truth, trajectory)
    }

    fn assemble(
        scenario: &Scenario,
        truth: Vehicle,
        trajectory: Trajectory,
    ) -> Result<Self, SimError> {
        let profile = crate::scenario::cart_profile(&scenario.cart)?;
        let imu = crate::scenario::imu_config(&scenario.imu, scenario.rates.imu)?;
        let model = scenario.controller.model_error.apply(&truth)?;
        // Checks the gains and the model once, with the field names.
        Controller::new(&model, scenario.controller.config())
            .map_err(|e| SimError::scenario_control(&e))?;
        let estimator = if scenario.estimator.enabled {
            // The filter knows where the IMU sits (its lever arm to the centre of mass).
            let config = EkfConfig {
                imu_position: imu.position,
                ..scenario.estimator.filter
            };
            let initial = scenario
                .estimator
                .initial(&Parameters::from_vehicle(&model, 0.0))?;
            ParameterEkf::with_initial(&model, config, &initial)
                .map_err(|e| SimError::scenario("estimator", e.to_string()))?;
            Some((config, initial))
        } else {
            None
        };
        if scenario.controller.mode == ControlMode::Adaptive {
            match &estimator {
                None => {
                    return Err(SimError::scenario(
                        "controller.mode",
                        "\"adaptive\" needs the estimator (estimator.enabled = true)",
                    ));
                }
                Some((config, _)) if truth.cart().is_some() && !config.cart_aware => {
                    return Err(SimError::scenario(
                        "controller.mode",
                        "\"adaptive\" needs estimator.cart_aware = true on a vehicle with a cart \
                         (the controller takes the parameters of the cart at angle 0)",
                    ));
                }
                Some(_) => {}
            }
        }
        let duration = scenario
            .duration
            .unwrap_or(trajectory.duration() + scenario.settle);
        if duration.is_nan() || duration > MAX_DURATION {
            let field = match scenario.duration {
                Some(_) => "duration",
                None if scenario.settle > MAX_DURATION => "settle",
                None => "trajectory",
            };
            return Err(SimError::scenario(
                field,
                format!(
                    "the flight would last {} s, more than the {MAX_DURATION} s a simulation may \
                     run (it keeps every control step's sample, about 0.7 kB each)",
                    Sig(duration)
                ),
            ));
        }
        let dynamics = Dynamics::new(truth).with_coupling(scenario.physics.coupling.into());
        Ok(Self {
            scenario: scenario.clone(),
            truth,
            dynamics,
            trajectory,
            profile,
            imu,
            estimator,
            model,
            duration,
        })
    }

    /// The scenario.
    #[must_use]
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The simulated vehicle (the truth).
    #[must_use]
    pub fn vehicle(&self) -> &Vehicle {
        &self.truth
    }

    /// The controller's initial model of the vehicle.
    #[must_use]
    pub fn model(&self) -> &Vehicle {
        &self.model
    }

    /// The planned trajectory.
    #[must_use]
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// The estimator's configuration and initial guesses, `None` when it is off.
    #[must_use]
    pub fn estimator_setup(&self) -> Option<(EkfConfig, Parameters)> {
        self.estimator
    }

    /// The IMU's configuration (its rate and noise, where it sits).
    #[must_use]
    pub fn imu_config(&self) -> &ImuConfig {
        &self.imu
    }

    /// The cart's profile.
    #[must_use]
    pub fn cart_profile(&self) -> &CartProfile {
        &self.profile
    }

    /// Whether the true vehicle can fly the planned trajectory with the cart's
    /// profile: rotor thrusts and body rates within the default
    /// [`FeasibilityLimits`] (the check of `quadcart plan`). A flight of an
    /// infeasible plan saturates its rotors; the command refuses it unless
    /// asked, Python warns.
    ///
    /// # Errors
    /// [`SimError::Plan`] when the flatness map fails on the trajectory.
    pub fn feasibility(&self) -> Result<FeasibilityReport, SimError> {
        Ok(self.trajectory.check_feasibility(
            &self.truth,
            &self.profile,
            &FeasibilityLimits::default(),
        )?)
    }

    /// Names of the parameters the estimator reports (empty when it is off).
    #[must_use]
    pub fn parameter_names(&self) -> Vec<&'static str> {
        self.estimator
            .as_ref()
            .and_then(|(config, initial)| {
                ParameterEkf::with_initial(&self.model, *config, initial).ok()
            })
            .map_or_else(Vec::new, |e| e.parameter_names().to_vec())
    }

    /// The simulated duration, s.
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The reference of the centre of mass at `t` (s): the trajectory, then
    /// hovering at its end.
    ///
    /// # Errors
    /// [`SimError::Plan`] if the trajectory cannot be evaluated.
    pub fn reference(&self, t: f64) -> Result<FlatOutput, SimError> {
        let traj = &self.trajectory;
        let end = traj.duration();
        if t >= end {
            let [yaw] = traj.yaw_derivatives::<1>(end)?;
            return Ok(FlatOutput::hover(traj.evaluate(end, 0)?, yaw));
        }
        let t = t.max(0.0);
        Ok(FlatOutput::from_derivatives(
            traj.derivatives::<5>(t)?,
            traj.yaw_derivatives::<3>(t)?,
        ))
    }

    /// The initial state: hovering with the centre of mass at the reference's
    /// start, at its yaw, the cart where its profile starts and the motors at
    /// the hover command.
    ///
    /// # Errors
    /// [`SimError::Physics`] if the vehicle cannot hover there.
    pub fn initial_state(&self) -> Result<State, SimError> {
        let reference = self.reference(0.0)?;
        let cart_angle = self.profile.angle(0.0);
        let physics = |error| SimError::Physics { time: 0.0, error };
        let attitude = quadcart_core::flatness::flat_attitude(self.dynamics.gravity, &reference)
            .map_err(physics)?
            .attitude;
        let mut state = State::hover(&self.dynamics, cart_angle).map_err(physics)?;
        state.attitude = attitude;
        let com = self.truth.mass_properties(cart_angle).centre_of_mass;
        state.position = reference.position - attitude.rotate(&com);
        Ok(state)
    }

    /// Runs without observing.
    ///
    /// # Errors
    /// As [`Simulation::run_observed`].
    pub fn run(&self) -> Result<(Flight, Summary), SimError> {
        self.run_observed(&mut NoObserver)
    }

    /// Runs the closed loop and writes it to the MCAP log at `path`
    /// ([`Recorder`](crate::recorder::Recorder), at the scenario's logging
    /// rates). The file is finished also when the run fails, so what was
    /// written stays readable.
    ///
    /// ```
    /// use quadcart_sim::{Scenario, Simulation};
    ///
    /// let path = std::env::temp_dir().join(format!("quadcart-run-logged-{}.mcap", std::process::id()));
    /// let sim = Simulation::new(&Scenario::hover(1.0))?;
    /// let (flight, _summary) = sim.run_logged(&path)?;
    /// let info = quadcart_log::inspect(&path)?;
    /// assert_eq!(info.topic("/imu").map(|t| t.message_count), Some(flight.len() as u64));
    /// # std::fs::remove_file(&path).ok();
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// As [`Simulation::run_observed`]; [`SimError::Log`] when the file cannot
    /// be created, written or finished.
    pub fn run_logged(&self, path: &std::path::Path) -> Result<(Flight, Summary), SimError> {
        let names = self.parameter_names();
        let mut recorder = crate::recorder::Recorder::create(
            path,
            self.vehicle(),
            &self.scenario().logging,
            &names,
        )?;
        let run = self.run_observed(&mut recorder);
        recorder.finish_after(run)
    }

    /// Runs the closed loop, telling `observer` about every controller step.
    ///
    /// # Errors
    /// [`SimError::Physics`], [`SimError::Control`], [`SimError::Estimator`]
    /// when a subsystem fails, or the observer's error.
    pub fn run_observed(&self, observer: &mut dyn Observer) -> Result<(Flight, Summary), SimError> {
        self.run_from(self.initial_state()?, observer)
    }

    /// Runs the closed loop from `initial` instead of [`Simulation::initial_state`]
    /// (its time is taken as 0 and its cart angle from the profile).
    ///
    /// # Errors
    /// As [`Simulation::run_observed`]; [`SimError::Physics`] for a non-finite
    /// initial state.
    pub fn run_from(
        &self,
        initial: State,
        observer: &mut dyn Observer,
    ) -> Result<(Flight, Summary), SimError> {
        if !initial.is_finite() {
            return Err(SimError::scenario(
                "initial_state",
                "every component must be finite",
            ));
        }
        let started = Instant::now();
        observer.start(&self.scenario, &self.trajectory, self.duration)?;
        let mut run = Run::new(self, initial)?;
        let rates = self.scenario.rates;
        let mut next = [0_u64; 2]; // imu, control tick counts
        let rate = [rates.imu, rates.control];
        let tick_time = |i: usize, k: u64| k as f64 / rate[i];
        let mut now = 0.0_f64;
        loop {
            // Handle every event due now, in the onboard order: sense, then control.
            let mut due = [false; 2];
            for i in 0..2 {
                if tick_time(i, next[i]) <= now + SIMULTANEOUS {
                    due[i] = true;
                    next[i] += 1;
                }
            }
            if due[0] {
                run.sense(self, now)?;
                observer.imu(&run.last_imu, &run.frame.kinematics)?;
            }
            if due[1] {
                let sample = run.control(self, now, 1.0 / rates.control)?;
                observer.sample(&sample)?;
                run.flight.samples.push(sample);
                if observer.interrupted() {
                    break;
                }
            }
            let target = tick_time(0, next[0])
                .min(tick_time(1, next[1]))
                .min(self.duration);
            if target <= now + SIMULTANEOUS {
                break;
            }
            // Equal RK4 steps of at most 1/physics up to the next event (the
            // 1e-9 keeps a gap of exactly k/physics, up to rounding, at k steps).
            let steps = ((target - now) * rates.physics * (1.0 - 1e-9))
                .ceil()
                .max(1.0) as u32;
            for k in 1..=steps {
                let t = if k == steps {
                    target
                } else {
                    now + (target - now) * f64::from(k) / f64::from(steps)
                };
                run.advance(self, t)?;
            }
            now = target;
        }
        let summary = run.summary(self, started.elapsed().as_secs_f64());
        observer.finish(&summary)?;
        Ok((run.flight, summary))
    }
}

/// Runs `scenario` without observing: plan, then fly.
///
/// # Errors
/// As [`Simulation::new`] and [`Simulation::run`].
pub fn simulate(scenario: &Scenario) -> Result<(Flight, Summary), SimError> {
    Simulation::new(scenario)?.run()
}

/// The mutable state of one run: the plant and its sensors here, the
/// onboard loop in [`Onboard`].
struct Run {
    state: State,
    imu: Imu,
    rng: ChaCha8Rng,
    last_imu: ImuSample,
    frame: CartFrame,
    onboard: Onboard,
    flight: Flight,
    saturated_s: f64,
}

impl Run {
    fn new(sim: &Simulation, initial: State) -> Result<Self, SimError> {
        let state = State {
            time: 0.0,
            cart_angle: sim.profile.angle(0.0),
            ..initial
        };
        let imu = Imu::new(sim.imu).map_err(|error| SimError::Physics { time: 0.0, error })?;
        let onboard = sim.onboard(state.motor)?;
        let parameter_names = onboard
            .ekf()
            .map_or_else(Vec::new, |e| e.parameter_names().to_vec());
        // Reserved up front for the flight's first minute at most; it grows after.
        let expected = ((sim.duration.min(60.0) * sim.scenario.rates.control).ceil() as usize)
            .min(1 << 16)
            + 2;
        Ok(Self {
            state,
            imu,
            rng: ChaCha8Rng::seed_from_u64(sim.scenario.seed),
            last_imu: ImuSample {
                time: 0.0,
                gyro: state.omega,
                accel: Vector3::zeros(),
            },
            frame: sim.dynamics.frame(&sim.profile.at(0.0)),
            onboard,
            flight: Flight {
                samples: Vec::with_capacity(expected),
                parameter_names,
                rejected_adaptations: 0,
            },
            saturated_s: 0.0,
        })
    }

    /// Integrates the physics to `target` (s) with the held commands.
    fn advance(&mut self, sim: &Simulation, target: f64) -> Result<(), SimError> {
        let dt = target - self.state.time;
        let input = Input::new(*self.onboard.held_command(), sim.profile);
        integrate::step_from(&sim.dynamics, &mut self.state, &input, dt, &mut self.frame).map_err(
            |error| SimError::Physics {
                time: self.state.time,
                error,
            },
        )?;
        self.state.time = target;
        Ok(())
    }

    /// An IMU tick: sample, then the onboard loop's estimator update.
    fn sense(&mut self, sim: &Simulation, now: f64) -> Result<(), SimError> {
        // The frame at the end of the last step is the cart's frame now.
        let kin = self.frame.kinematics;
        self.last_imu = self
            .imu
            .sample(&sim.dynamics, &self.state, &self.frame, &mut self.rng);
        self.last_imu.time = now;
        self.onboard
            .sense(now, &self.last_imu.gyro, self.last_imu.accel.z, &kin)
            .map_err(|error| onboard_error(now, error))?;
        Ok(())
    }

    /// A controller tick: the onboard loop's step, then the record.
    fn control(&mut self, sim: &Simulation, now: f64, period: f64) -> Result<Sample, SimError> {
        let kin = self.frame.kinematics;
        let reference = sim.reference(now)?;
        let observation = Observation {
            omega: self.last_imu.gyro,
            ..Observation::from(&self.state)
        };
        let command = self
            .onboard
            .control(now, &observation, &reference, &kin)
            .map_err(|error| onboard_error(now, error))?;
        self.flight.rejected_adaptations = self.onboard.rejected_adaptations() as usize;
        if command.saturated {
            self.saturated_s += period;
        }
        Ok(self.record(sim, now, reference, command))
    }

    fn record(
        &self,
        sim: &Simulation,
        now: f64,
        reference: FlatOutput,
        command: Command,
    ) -> Sample {
        let frame = &self.frame;
        let mut state = self.state;
        state.time = now;
        state.cart_angle = frame.kinematics.angle;
        let centre_of_mass =
            state.position + state.attitude.rotate(&frame.mass_properties.centre_of_mass);
        let (estimate, estimate_std) = self
            .onboard
            .ekf()
            .map_or(([0.0; PARAMETER_COUNT], [0.0; PARAMETER_COUNT]), |e| {
                e.estimate_arrays()
            });
        Sample {
            state,
            centre_of_mass,
            cart: frame.kinematics,
            reference,
            imu: self.last_imu,
            command,
            controller_u_in: *self.onboard.controller_command(),
            adapted: self.onboard.adopted().copied(),
            estimate,
            estimate_std,
            nis: self.onboard.nis(),
            tracking_error: (centre_of_mass - reference.position).norm(),
            corridor_violation: sim.corridor_violation(now, &centre_of_mass),
        }
    }

    fn summary(&self, sim: &Simulation, wall_s: f64) -> Summary {
        let samples = &self.flight.samples;
        let n = samples.len().max(1) as f64;
        let sum_sq: f64 = samples.iter().map(|s| s.tracking_error.powi(2)).sum();
        let max = |f: &dyn Fn(&Sample) -> f64| samples.iter().map(f).fold(0.0_f64, f64::max);
        let sim_s = samples.last().map_or(0.0, |s| s.state.time);
        let mut parameters = std::collections::BTreeMap::new();
        if let Some(ekf) = self.onboard.ekf() {
            let truth_angle = if ekf.model().cart_aware() {
                0.0
            } else {
                self.state.cart_angle
            };
            let truth = Parameters::from_vehicle(&sim.truth, truth_angle);
            let arm = ekf.model().arm_length();
            for (name, est) in ekf.estimate().iter() {
                let true_value = truth.get(name).unwrap_or(f64::NAN);
                let scale = if true_value.abs() > 1e-9 {
                    true_value.abs()
                } else {
                    arm
                };
                parameters.insert(
                    name.to_owned(),
                    ParameterSummary {
                        estimate: est.value,
                        std: est.std,
                        truth: true_value,
                        error_pct: 100.0 * (est.value - true_value) / scale,
                    },
                );
            }
        }
        Summary {
            tracking_rmse_m: (sum_sq / n).sqrt(),
            tracking_max_m: max(&|s| s.tracking_error),
            attitude_error_max_deg: max(&|s| s.command.attitude_error).to_degrees(),
            corridor_violation_max_m: max(&|s| s.corridor_violation),
            saturation_s: self.saturated_s,
            parameters,
            wall_s,
            sim_s,
            real_time_factor: if wall_s > 0.0 {
                sim_s / wall_s
            } else {
                f64::INFINITY
            },
        }
    }
}

impl Simulation {
    /// The onboard loop a run starts with, the motors settled at `u_in`
    /// (normalised rotor speeds): [`Self::onboard_in`] `f64` with
    /// [`Self::onboard_setup_at`] `u_in`.
    ///
    /// # Errors
    /// As [`Self::onboard_in`].
    pub fn onboard(&self, u_in: Vector4<f64>) -> Result<Onboard, SimError> {
        self.onboard_in(&self.onboard_setup_at(u_in)?)
    }

    /// The onboard loop in the scalar `S` as `setup` says: the controller on
    /// the model (rounded to `S` once), the estimator if enabled with the
    /// scenario's filter settings and `setup`'s initial parameters, the
    /// adaptive mode and the excitation (mixed by the true rotors' geometry).
    ///
    /// # Errors
    /// [`SimError::Estimator`] or [`SimError::Control`] (at time 0) if the
    /// estimator or the controller refuse their set-up.
    pub fn onboard_in<S: Real>(&self, setup: &Setup<S>) -> Result<Onboard<S>, SimError> {
        let model = self.model.cast::<S>();
        let ekf = match &self.estimator {
            Some((config, _)) => Some(
                ParameterEkf::with_initial(&model, *config, &Parameters::from_array(setup.initial))
                    .map_err(|error| SimError::Estimator { time: 0.0, error })?,
            ),
            None => None,
        };
        let controller = Controller::new(&model, self.scenario.controller.config())
            .map_err(|error| SimError::Control { time: 0.0, error })?;
        let setting = |error| onboard_error(0.0, error);
        let config = setup
            .config(self.truth.cast::<S>().rotors())
            .map_err(setting)?;
        Onboard::new(
            controller,
            &model,
            ekf,
            config,
            Vector4::from(setup.initial_command),
        )
        .map_err(setting)
    }

    /// How far `point` is outside the corridor of the segment the trajectory
    /// is on at `t`, m (0 inside, without a corridor, or after the end).
    fn corridor_violation(&self, t: f64, point: &Vector3<f64>) -> f64 {
        if t > self.trajectory.duration() {
            return 0.0;
        }
        self.trajectory.locate(t).map_or(0.0, |(segment, _)| {
            self.trajectory.corridor_violation(segment, point)
        })
    }
}

/// The onboard loop's error at `time` (s) as the simulator's.
fn onboard_error(time: f64, error: OnboardError) -> SimError {
    match error {
        OnboardError::Estimator(error) => SimError::Estimator { time, error },
        OnboardError::Control(error) => SimError::Control { time, error },
        other => SimError::scenario("onboard", other.to_string()),
    }
}
