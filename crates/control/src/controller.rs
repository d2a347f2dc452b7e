//! The controller: geometric tracking of the centre of mass on SE(3), with
//! attitude and rate modes, model inversion about the moving centre of mass,
//! priority-saturating allocation and the motor-lag lead.
//!
//! # Tracking (after Lee, Leok & McClamroch 2010; Mellinger & Kumar 2011)
//! With the modelled centre of mass `p_c`, `v_c` ([`crate::model`]) and the
//! reference's flat outputs (`p_r`, derivatives up to snap, yaw up to `ψ̈`):
//!
//! ```text
//! e_p = p_c − p_r,   e_v = v_c − v_r
//! a_fb = sat(−kᵥ (e_v − v_sp(e_p)), max_acceleration)    v_sp = −(kₓ/kᵥ) e_p for small errors
//! a_I  ← sat(a_I + kₓ ω_i e_p Δt, integral_limit)         (conditional, below)
//! a    = a_r + a_fb − a_I
//! f    = tilt(a + g e₃, max_tilt)                         (horizontal cut, vertical kept)
//! ```
//!
//! For small errors `a_fb = −kₓ e_p − kᵥ e_v`, Lee's law; for errors beyond
//! `d = (max_acceleration/2)(kᵥ/kₓ)²` (about 0.3 m with the defaults) the
//! velocity setpoint follows the square-root braking curve of
//! [`crate::shaping`], so a vehicle far from its reference (after a fall)
//! closes at up to 4 m/s and stops without the overshoot of a saturated PD
//! law. The integral only integrates while the error is in the linear region,
//! the error is not already closing (`e_p · e_v ≥ 0`), and the previous step
//! neither saturated the allocation nor cut the tilt: conditional integration,
//! so it learns a steady bias (a thrust model 50 % off) without winding up
//! during recoveries.
//!
//! The desired attitude, body rates and angular acceleration are the exact
//! flatness map ([`flat_attitude`]) of the flat outputs with `f − g e₃` as the
//! acceleration and the reference's jerk, snap and yaw derivatives: the body x
//! axis in the heading's vertical plane, so the yaw is the ZYX yaw of the
//! project, and attitude and feed-forward belong to the same convention. The
//! collective is `T = M f · R e₃` (not negative), the projection of Lee's law,
//! and the angular acceleration follows [`crate::attitude`].
//!
//! # Torque and allocation
//! `τ = I(γ) (α − α₀)` about the current combined centre of mass
//! ([`crate::model`]), then `[T, τ]` goes through the priority-saturating
//! [`crate::allocation::Allocator`] at the modelled cart angle, rebuilt each
//! step, and the thrusts become speeds `u = √(T_i / max_thrust_i)`, with the
//! lead of [`crate::lag`] when enabled.
//!
//! # Attitude and rate modes
//! [`Controller::attitude`] flies a given attitude and collective with the same
//! attitude law and zero feed-forward; [`Controller::rate`] flies given body
//! rates and collective with `α = −k_Ω (Ω − Ω_d)`. Both compensate the drift.
//!
//! # Scalar
//! [`Controller<S>`] computes in `S` (`f64` by default, `f32` onboard) from a
//! `Vehicle<S>`; its configuration stays `f64` and is converted once in
//! [`Controller::new`] ([`crate::gains`]). The law depends on positions only
//! through `p_c − p_r`: in `f32`, positions far from the origin are rounded
//! (0.5 µm at 10 m), so onboard they are best given relative to a nearby
//! origin (`quadcart-sim`'s `f32_controller` test measures both).

use nalgebra::{Vector3, Vector4};
use quadcart_core::cart::CartKinematics;
use quadcart_core::dynamics::Dynamics;
use quadcart_core::flatness::{FlatOutput, flat_attitude};
use quadcart_core::{Parameters, Quaternion, Real, Vehicle};

use crate::adapt::adapted_vehicle;
use crate::allocation::Allocator;
use crate::attitude::{AttitudeTarget, angular_acceleration, rate_acceleration};
use crate::command::Command;
use crate::config::ControllerConfig;
use crate::error::{ControlError, bounded_all, time_step};
use crate::gains::LoopGains;
use crate::lag;
use crate::model::{self, ModelPoint, modelled_cart};
use crate::observation::Observation;
use crate::setpoint::{AttitudeSetpoint, RateSetpoint};
use crate::shaping::approach_speed;

/// The smallest vertical specific thrust the tracking law commands, as a
/// fraction of `g`: a reference asking for free fall (or more) keeps the thrust
/// direction defined and the collective near zero.
const MIN_VERTICAL: f64 = 1e-3;

/// The flight controller of one vehicle.
///
/// ```
/// use quadcart_control::{Controller, ControllerConfig, Observation};
/// use quadcart_core::cart::CartKinematics;
/// use quadcart_core::dynamics::{Dynamics, State};
/// use quadcart_core::flatness::FlatOutput;
/// use quadcart_core::Vehicle;
///
/// let vehicle = Vehicle::prometheus();
/// let dynamics = Dynamics::new(vehicle);
/// let mut controller = Controller::new(&vehicle, ControllerConfig::default())?;
///
/// // Hovering with the cart held at 0.5 rad: the controller holds the hover.
/// let cart = CartKinematics { angle: 0.5, ..CartKinematics::default() };
/// let state = State::hover(&dynamics, cart.angle)?;
/// let com = dynamics.centre_of_mass_world(&state);
/// let command = controller.track(
///     &Observation::from(&state),
///     &FlatOutput::hover(com, 0.0),
///     &cart,
///     1.0 / 222.0,
/// )?;
/// assert!((command.u_in - dynamics.hover_command(cart.angle)?).norm() < 1e-9);
/// assert!(!command.saturated);
///
/// // The same in f32, as on a flight controller's single-precision FPU: the
/// // model is the vehicle cast to f32, every input and output is f32.
/// let mut onboard = Controller::new(&vehicle.cast::<f32>(), ControllerConfig::default())?;
/// let single = onboard.track(
///     &Observation::from(&state).cast(),
///     &FlatOutput::hover(com, 0.0).cast(),
///     &cart.cast(),
///     1.0_f32 / 222.0,
/// )?;
/// assert!((single.cast::<f64>().u_in - command.u_in).norm() < 1e-5);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Controller<S: Real = f64> {
    config: ControllerConfig,
    /// The gains of a step, from `config` in `S`.
    gains: LoopGains<S>,
    /// The description given to [`Controller::new`] or [`Controller::set_model`]:
    /// the geometry and thrust scale [`Controller::adapt`] starts from.
    nominal: Vehicle<S>,
    /// The model in use (its vehicle is [`Controller::model`]; its gravity
    /// the configuration's).
    dynamics: Dynamics<S>,
    /// The integral's acceleration `a_I`, world frame, m/s².
    integral: Vector3<S>,
    /// Whether the last step saturated or hit a bound (freezes the integral).
    limited: bool,
    /// The last desired rotor speeds, for the lag lead.
    previous_speeds: Option<Vector4<S>>,
}

impl<S: Real> Controller<S> {
    /// A controller for `vehicle` (its model, until [`Self::adapt`] or
    /// [`Self::set_model`]) with `config`.
    ///
    /// # Errors
    /// As [`ControllerConfig::validate`]; `ControlError::Core` if the
    /// vehicle's effectiveness matrix at cart angle 0 cannot be inverted.
    pub fn new(vehicle: &Vehicle<S>, config: ControllerConfig) -> Result<Self, ControlError> {
        config.validate()?;
        Allocator::new(vehicle, S::zero())?;
        Ok(Self {
            config,
            gains: LoopGains::new(&config.gains),
            nominal: *vehicle,
            dynamics: model::dynamics(vehicle, S::lit(config.gravity)),
            integral: Vector3::zeros(),
            limited: false,
            previous_speeds: None,
        })
    }

    /// Tracks the flat outputs `reference` (the combined centre of mass and
    /// yaw with their derivatives) from the observation `obs`, with the cart
    /// at `cart` and `dt` seconds since the previous call (module docs).
    ///
    /// # Errors
    /// [`ControlError::InvalidTimeStep`] for a bad `dt`,
    /// [`ControlError::OutOfRange`] for a `dt` below
    /// [`crate::config::MIN_TIME_STEP`],
    /// [`ControlError::NonFinite`] naming the first non-finite field of the
    /// observation (`observation.*`), the reference (`reference.*`) or the
    /// cart (`cart.*`), [`ControlError::OutOfRange`] for a component beyond
    /// [`MAX_MAGNITUDE`](crate::config::MAX_MAGNITUDE), [`ControlError::ZeroQuaternion`] for a zero attitude.
    /// On error the controller is unchanged.
    pub fn track(
        &mut self,
        obs: &Observation<S>,
        reference: &FlatOutput<S>,
        cart: &CartKinematics<S>,
        dt: S,
    ) -> Result<Command<S>, ControlError> {
        time_step(dt)?;
        let q = obs.validate()?;
        validate_reference(reference)?;
        validate_cart(cart)?;
        let point = self.evaluate(obs, &q, cart)?;
        let gains = &self.gains;
        let g = self.dynamics.gravity;

        let e_p = (obs.position - reference.position) + point.com_offset;
        let e_v = point.com_velocity - reference.velocity;
        let (approach, shaped) = approach_velocity(&e_p, gains.position_approach, gains.braking);
        let (feedback, _) = clamp_norm(-(e_v - approach) * gains.velocity, gains.max_acceleration);
        // Conditional integration: not while the last step was limited, not on
        // large errors (the braking curve's region), not while the error closes.
        let closing = e_p.dot(&e_v) < S::zero();
        let integral = if self.limited || shaped || closing {
            self.integral
        } else {
            clamp_norm(
                self.integral + e_p * (gains.integral * dt),
                gains.integral_limit,
            )
            .0
        };
        let acceleration = reference.acceleration + feedback - integral;
        let (thrust_vector, tilt_limited) =
            tilt_limit(acceleration + Vector3::z() * g, gains.tan_max_tilt, g);

        // A tilt-limited command no longer follows the reference, so its jerk
        // and snap would feed forward rates of a manoeuvre not being flown.
        let (jerk, snap) = if tilt_limited {
            (Vector3::zeros(), Vector3::zeros())
        } else {
            (reference.jerk, reference.snap)
        };
        let flat = FlatOutput {
            acceleration: thrust_vector - Vector3::z() * g,
            jerk,
            snap,
            ..*reference
        };
        let desired = flat_attitude(g, &flat)?;
        let collective = point.mass * thrust_vector.dot(&q.rotate(&Vector3::z())).max(S::zero());
        let target = AttitudeTarget {
            attitude: desired.attitude,
            omega: desired.omega,
            omega_dot: desired.omega_dot,
        };
        let limits = point.limits(collective);
        let alpha = angular_acceleration(gains, &q, &obs.omega, &target, &limits);
        let (mut command, speeds) = self.output(&point, collective, &alpha, dt)?;
        command.attitude_error = q.angle_to(&desired.attitude);
        command.position_error = e_p;

        self.integral = integral;
        self.limited = command.saturated || tilt_limited;
        self.previous_speeds = Some(speeds);
        Ok(command)
    }

    /// Flies the attitude and collective thrust of `setpoint` (zero
    /// feed-forward) from `obs`, with the cart at `cart` and `dt` seconds since
    /// the previous call. The position loop's integral is left as it is.
    ///
    /// # Errors
    /// As [`Self::track`], with `setpoint.*` for the setpoint (its thrust must
    /// not be negative).
    ///
    /// ```
    /// use quadcart_control::{AttitudeSetpoint, Controller, ControllerConfig, Observation};
    /// use quadcart_core::cart::CartKinematics;
    /// use quadcart_core::dynamics::{Dynamics, State};
    /// use quadcart_core::{GRAVITY, Quaternion, Vehicle};
    ///
    /// let vehicle = Vehicle::prometheus();
    /// let mut controller = Controller::new(&vehicle, ControllerConfig::default())?;
    /// // Rolled 90°: the full roll authority at hover (2.2 N·m) back towards
    /// // level, the collective kept, nothing saturated.
    /// let mut state = State::hover(&Dynamics::new(vehicle), 0.0)?;
    /// state.attitude = Quaternion::from_euler_zyx(1.5708, 0.0, 0.0);
    /// let setpoint = AttitudeSetpoint::level(0.0, vehicle.total_mass() * GRAVITY);
    /// let command = controller.attitude(
    ///     &Observation::from(&state), &setpoint, &CartKinematics::default(), 1.0 / 222.0)?;
    /// assert!((command.wrench[1] + 2.178).abs() < 1e-3 && !command.saturated);
    /// assert!((command.wrench[0] - vehicle.total_mass() * GRAVITY).abs() < 1e-9);
    /// assert!((command.attitude_error - 1.5708).abs() < 1e-12);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn attitude(
        &mut self,
        obs: &Observation<S>,
        setpoint: &AttitudeSetpoint<S>,
        cart: &CartKinematics<S>,
        dt: S,
    ) -> Result<Command<S>, ControlError> {
        time_step(dt)?;
        let q = obs.validate()?;
        let q_d = setpoint.validate()?;
        validate_cart(cart)?;
        let point = self.evaluate(obs, &q, cart)?;
        let target = AttitudeTarget {
            attitude: q_d,
            omega: Vector3::zeros(),
            omega_dot: Vector3::zeros(),
        };
        let alpha = angular_acceleration(
            &self.gains,
            &q,
            &obs.omega,
            &target,
            &point.limits(setpoint.thrust),
        );
        let (mut command, speeds) = self.output(&point, setpoint.thrust, &alpha, dt)?;
        command.attitude_error = q.angle_to(&q_d);
        self.previous_speeds = Some(speeds);
        Ok(command)
    }

    /// Flies the body rates and collective thrust of `setpoint` from `obs`,
    /// with the cart at `cart` and `dt` seconds since the previous call. The
    /// position loop's integral is left as it is.
    ///
    /// # Errors
    /// As [`Self::attitude`].
    pub fn rate(
        &mut self,
        obs: &Observation<S>,
        setpoint: &RateSetpoint<S>,
        cart: &CartKinematics<S>,
        dt: S,
    ) -> Result<Command<S>, ControlError> {
        time_step(dt)?;
        let q = obs.validate()?;
        setpoint.validate()?;
        validate_cart(cart)?;
        let point = self.evaluate(obs, &q, cart)?;
        let alpha = rate_acceleration(
            &self.gains,
            &obs.omega,
            &setpoint.omega,
            &point.limits(setpoint.thrust).acceleration,
        );
        let (command, speeds) = self.output(&point, setpoint.thrust, &alpha, dt)?;
        self.previous_speeds = Some(speeds);
        Ok(command)
    }

    /// Adaptive mode: replaces the model's parameters by `estimate` (from
    /// `quadcart-estimator`, cart at angle 0), keeping the geometry and the
    /// mean rotor thrust of the description given to [`Self::new`] or
    /// [`Self::set_model`] (see [`crate::adapt`]). Each call
    /// starts from that description, so estimates do not compound.
    ///
    /// # Errors
    /// [`ControlError::NonFinite`] or [`ControlError::NonPositive`] naming the
    /// parameter (`estimate.max_thrust_over_mass`, …),
    /// [`ControlError::NonPhysicalEstimate`] if the parameters describe no
    /// valid vehicle. On error the model is unchanged.
    ///
    /// ```
    /// use quadcart_control::{Controller, ControllerConfig};
    /// use quadcart_core::{Parameters, Vehicle};
    ///
    /// let vehicle = Vehicle::prometheus();
    /// let mut controller = Controller::new(&vehicle, ControllerConfig::default())?;
    /// let heavier = Parameters {
    ///     max_thrust_over_mass: 0.9 * Parameters::from_vehicle(&vehicle, 0.0).max_thrust_over_mass,
    ///     ..Parameters::from_vehicle(&vehicle, 0.0)
    /// };
    /// controller.adapt(&heavier)?;
    /// assert!((controller.model().total_mass() - vehicle.total_mass() / 0.9).abs() < 1e-12);
    /// let bad = Parameters { motor_time_constant: -0.04, ..heavier };
    /// assert_eq!(
    ///     controller.adapt(&bad).unwrap_err().to_string(),
    ///     "`estimate.motor_time_constant`: must be positive, got -0.04"
    /// );
    /// # Ok::<(), quadcart_control::ControlError>(())
    /// ```
    pub fn adapt(&mut self, estimate: &Parameters<S>) -> Result<(), ControlError> {
        let vehicle = adapted_vehicle(&self.nominal, estimate)?;
        Allocator::new(&vehicle, S::zero())?;
        self.dynamics.vehicle = vehicle;
        Ok(())
    }

    /// The controller's current model of the vehicle.
    #[must_use]
    pub fn model(&self) -> &Vehicle<S> {
        &self.dynamics.vehicle
    }

    /// Replaces the model (and the description [`Self::adapt`] starts from)
    /// by `vehicle`. The integral and the lag memory are kept.
    ///
    /// # Errors
    /// `ControlError::Core` if the vehicle's effectiveness matrix at cart
    /// angle 0 cannot be inverted; the model is then unchanged.
    pub fn set_model(&mut self, vehicle: &Vehicle<S>) -> Result<(), ControlError> {
        Allocator::new(vehicle, S::zero())?;
        self.nominal = *vehicle;
        self.dynamics.vehicle = *vehicle;
        Ok(())
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The position loop's integral acceleration `a_I`, world frame, m/s²
    /// (subtracted from the commanded acceleration).
    #[must_use]
    pub fn integral(&self) -> &Vector3<S> {
        &self.integral
    }

    /// Clears the integral and the lag lead's memory (the next step has no lead).
    pub fn reset(&mut self) {
        self.integral = Vector3::zeros();
        self.limited = false;
        self.previous_speeds = None;
    }

    /// The model at the observed state, with the modelled cart.
    fn evaluate(
        &self,
        obs: &Observation<S>,
        q: &Quaternion<S>,
        cart: &CartKinematics<S>,
    ) -> Result<ModelPoint<S>, ControlError> {
        model::evaluate(
            &self.dynamics,
            &obs.position,
            &obs.velocity,
            q,
            &obs.omega,
            &modelled_cart(cart, self.config.cart_aware),
        )
    }

    /// Torque, allocation and motor commands for `collective` (N) and the
    /// angular acceleration `alpha`; returns the command (attitude and
    /// position errors zero) and the desired speeds for the lead's memory.
    fn output(
        &self,
        point: &ModelPoint<S>,
        collective: S,
        alpha: &Vector3<S>,
        dt: S,
    ) -> Result<(Command<S>, Vector4<S>), ControlError> {
        let torque = point.torque_for(alpha);
        let wrench_desired = Vector4::new(collective, torque.x, torque.y, torque.z);
        let allocation = point.allocator.allocate(&wrench_desired)?;
        let rotors = self.dynamics.vehicle.rotors();
        let speeds = Vector4::from_fn(|i, _| {
            rotors[i]
                .speed_for_thrust(allocation.thrusts[i])
                .clamp(S::zero(), S::one())
        });
        let u_in = match (self.config.motor_lag_compensation, &self.previous_speeds) {
            (true, Some(previous)) => {
                let tau = Vector4::from_fn(|i, _| rotors[i].time_constant);
                lag::lead(&speeds, previous, &tau, dt)
            }
            _ => speeds,
        };
        Ok((
            Command {
                u_in,
                thrusts: allocation.thrusts,
                wrench_desired,
                wrench: allocation.wrench,
                saturated: allocation.saturated,
                attitude_error: S::zero(),
                position_error: Vector3::zeros(),
            },
            speeds,
        ))
    }
}

/// Checks the reference's numbers, naming `reference.*`.
fn validate_reference<S: Real>(r: &FlatOutput<S>) -> Result<(), ControlError> {
    bounded_all(r.position.iter(), "reference.position")?;
    bounded_all(r.velocity.iter(), "reference.velocity")?;
    bounded_all(r.acceleration.iter(), "reference.acceleration")?;
    bounded_all(r.jerk.iter(), "reference.jerk")?;
    bounded_all(r.snap.iter(), "reference.snap")?;
    bounded_all([r.yaw].iter(), "reference.yaw")?;
    bounded_all([r.yaw_rate].iter(), "reference.yaw_rate")?;
    bounded_all([r.yaw_acceleration].iter(), "reference.yaw_acceleration")
}

/// Checks the cart kinematics, naming `cart.*`.
fn validate_cart<S: Real>(c: &CartKinematics<S>) -> Result<(), ControlError> {
    bounded_all([c.angle].iter(), "cart.angle")?;
    bounded_all([c.rate].iter(), "cart.rate")?;
    bounded_all([c.acceleration].iter(), "cart.acceleration")
}

/// `v` scaled down to norm `bound` if longer, and whether it was.
fn clamp_norm<S: Real>(v: Vector3<S>, bound: S) -> (Vector3<S>, bool) {
    let n = v.norm();
    if n > bound {
        (v * (bound / n), true)
    } else {
        (v, false)
    }
}

/// The velocity, relative to the reference, at which the position error `e`
/// should close ([`crate::shaping`], linear gain `kp`, braking at
/// `deceleration`), and whether the braking curve gave it.
fn approach_velocity<S: Real>(e: &Vector3<S>, kp: S, deceleration: S) -> (Vector3<S>, bool) {
    let distance = e.norm();
    let (speed, shaped) = approach_speed(distance, kp, deceleration);
    if distance > S::zero() {
        (-e * (speed / distance), shaped)
    } else {
        (Vector3::zeros(), false)
    }
}

/// The specific thrust `f` with its vertical part at least `MIN_VERTICAL g`
/// and its tilt from `e₃` at most the angle whose tangent is `tan_max_tilt`
/// (the horizontal part is cut, the vertical part kept), and whether anything
/// was changed.
fn tilt_limit<S: Real>(f: Vector3<S>, tan_max_tilt: S, g: S) -> (Vector3<S>, bool) {
    let vertical = f.z.max(S::lit(MIN_VERTICAL) * g);
    let horizontal = (f.x * f.x + f.y * f.y).sqrt();
    let bound = vertical * tan_max_tilt;
    let limited = vertical != f.z || horizontal > bound;
    let scale = if horizontal > bound {
        bound / horizontal
    } else {
        S::one()
    };
    (Vector3::new(f.x * scale, f.y * scale, vertical), limited)
}
