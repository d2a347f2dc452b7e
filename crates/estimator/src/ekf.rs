//! The parameter-identification EKF (thesis 3.3), with the corrections of
//! errata 6 and 7.
//!
//! Each step is a prediction (3.10)-(3.13) over the held command and a
//! measurement update with the gyro and the body-z accelerometer:
//!
//! ```text
//! P⁻ = F P Fᵀ + Q Δt                      (F exploited by blocks: identity parameter rows)
//! S  = H P⁻ Hᵀ + R,   K = P⁻ Hᵀ S⁻¹        (S by Cholesky)
//! x⁺ = x⁻ + K ν,      ν = z − h(x⁻)
//! P⁺ = P⁻ − K H P⁻ − (K H P⁻)ᵀ + K S Kᵀ    (the Joseph form (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ, expanded)
//! ```
//!
//! The printed update `P_k = (I − K H) P_{k−1}` uses the covariance before the
//! prediction (erratum 7) and is not symmetric in floating point; the
//! expanded Joseph form costs `O(n² m)` like the short form, stays correct to
//! second order in gain errors, and is evaluated on the upper triangle and
//! mirrored, so the covariance is exactly symmetric. A floor on the diagonal
//! keeps variances from collapsing.
//!
//! Innovation gating: an update whose normalised innovation squared exceeds
//! the threshold is skipped and counted ([`Gating`]). Inputs are checked
//! before anything changes, so an error leaves the filter untouched. After
//! every update the covariance is checked (finite, positive variances,
//! correlations within ±1, and a Cholesky factorisation every
//! [`EkfConfig::full_check_interval`] updates); a step that fails is undone
//! and reported as [`EstimatorError::Diverged`].
//!
//! [`Gating`]: crate::Gating

use nalgebra::{SMatrix, Vector3, Vector4};
use quadcart_core::{ROTOR_COUNT, Vehicle, math};

use crate::config::{EkfConfig, MotorModel};
use crate::error::{Divergence, EstimatorError};
use crate::linalg;
use crate::model::{CartCorrection, Decoded, Model};
use crate::parameters::{
    Estimate, Estimates, PARAMETER_COUNT, PARAMETER_NAMES, Parameters, STATE_DIM, StateVector,
    index,
};

/// The filter covariance.
pub type Covariance = SMatrix<f64, STATE_DIM, STATE_DIM>;

/// What the gate decided for one measurement update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GateDecision {
    /// The NIS was within the threshold: the update was applied.
    Accepted,
    /// The NIS exceeded the threshold: the update was skipped.
    Rejected,
    /// The NIS exceeded the threshold but the gate was open after a run of
    /// rejections: the update was applied.
    Reopened,
}

/// The outcome of one measurement update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateReport {
    /// Innovation `ν = z − h(x⁻)`: `[gyro x, y, z (rad/s), accel z (m/s²)]`.
    pub innovation: Vector4<f64>,
    /// Normalised innovation squared `νᵀ S⁻¹ ν` (χ² with 4 dof when consistent).
    pub nis: f64,
    /// What the gate decided.
    pub decision: GateDecision,
}

/// Running counts of what the filter did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    /// Prediction steps.
    pub predictions: u64,
    /// Measurement updates attempted (accepted, rejected or reopened).
    pub updates: u64,
    /// Updates applied with the NIS within the threshold.
    pub accepted: u64,
    /// Updates skipped by the gate (outliers).
    pub rejected: u64,
    /// Updates applied above the threshold because the gate was open.
    pub reopened: u64,
    /// Current run of consecutive rejections.
    pub consecutive_rejections: u32,
    /// Steps undone because the covariance diverged.
    pub divergences: u64,
}

/// The online parameter-identification EKF of thesis chapter 3.
///
/// ```
/// use nalgebra::{Vector3, Vector4};
/// use quadcart_core::Vehicle;
/// use quadcart_estimator::{EkfConfig, ParameterEkf};
///
/// let vehicle = Vehicle::prometheus();
/// let mut ekf = ParameterEkf::new(&vehicle, EkfConfig::default())?;
/// let u_hover = Vector4::repeat(0.67);
/// let report = ekf.update(&Vector3::zeros(), 9.81, &u_hover, 1.0 / 222.0, None)?;
/// assert!(report.nis.is_finite());
/// assert_eq!(ekf.counts().updates, 1);
/// # Ok::<(), quadcart_estimator::EstimatorError>(())
/// ```
#[derive(Debug, Clone)]
pub struct ParameterEkf {
    model: Model,
    config: EkfConfig,
    x: StateVector,
    /// Three covariance buffers: the committed one is `p[current]`, the
    /// others hold intermediate results, so a step that fails is undone by
    /// not moving `current` (no copies).
    p: [Covariance; 3],
    current: usize,
    /// Process-noise densities squared (per second), in state coordinates;
    /// the offsets' entries are in m²/s and mapped at each step.
    q: StateVector,
    r: Vector4<f64>,
    fixed_correction: CartCorrection,
    cached: Option<(u64, CartCorrection)>,
    cart_angle: Option<f64>,
    previous_correction: Option<CartCorrection>,
    frozen_thrust_over_izz: f64,
    last: Option<UpdateReport>,
    counts: Counts,
    gate_open: bool,
}

/// Filters are equal when everything observable is: configuration, model,
/// state, covariance, cart angle, gate and counts (not the scratch buffers).
impl PartialEq for ParameterEkf {
    fn eq(&self, other: &Self) -> bool {
        self.model == other.model
            && self.config == other.config
            && self.x == other.x
            && self.covariance() == other.covariance()
            && self.cart_angle == other.cart_angle
            && self.frozen_thrust_over_izz == other.frozen_thrust_over_izz
            && self.last == other.last
            && self.counts == other.counts
            && self.gate_open == other.gate_open
    }
}

fn sq(x: f64) -> f64 {
    x * x
}

fn finite3(v: &Vector3<f64>, argument: &'static str) -> Result<(), EstimatorError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(EstimatorError::NonFinite { argument })
    }
}

fn finite4(v: &Vector4<f64>, argument: &'static str) -> Result<(), EstimatorError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(EstimatorError::NonFinite { argument })
    }
}

fn check_dt(dt: f64) -> Result<(), EstimatorError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(EstimatorError::InvalidTimeStep { dt })
    }
}

impl ParameterEkf {
    /// A filter for `vehicle` with the initial guesses the vehicle implies
    /// ([`Parameters::from_vehicle`] at cart angle 0), body rates zero and the
    /// motors at the hover command.
    ///
    /// # Errors
    /// As [`EkfConfig::validate`].
    pub fn new(vehicle: &Vehicle, config: EkfConfig) -> Result<Self, EstimatorError> {
        Self::with_initial(vehicle, config, &Parameters::from_vehicle(vehicle, 0.0))
    }

    /// A filter for `vehicle` starting from the guesses `initial`.
    ///
    /// # Errors
    /// As [`EkfConfig::validate`], and as [`Parameters::to_coordinates`] for the
    /// guesses (non-finite, non-positive, or an offset beyond the arm length).
    pub fn with_initial(
        vehicle: &Vehicle,
        config: EkfConfig,
        initial: &Parameters,
    ) -> Result<Self, EstimatorError> {
        config.validate()?;
        let model = Model::new(vehicle, &config);
        let theta = initial.to_coordinates(model.arm_length())?;
        let mut x = StateVector::zeros();
        for (k, t) in theta.iter().enumerate() {
            x[index::PARAMETERS + k] = *t;
        }
        // Motors at the hover command of the guesses: Σ f = g / β_m, shared equally.
        let f_hover = (quadcart_core::GRAVITY / initial.max_thrust_over_mass / 4.0).clamp(0.0, 1.0);
        let motor = match config.motor_model {
            MotorModel::Exact => math::sqrt(f_hover),
            MotorModel::Squared => f_hover,
        };
        for i in 0..ROTOR_COUNT {
            x[index::MOTOR + i] = motor;
        }
        let s = &config.initial_std;
        let l = model.arm_length();
        let mut p0 = StateVector::zeros();
        for k in 0..3 {
            p0[index::OMEGA + k] = s.omega * s.omega;
        }
        for i in 0..ROTOR_COUNT {
            p0[index::MOTOR + i] = s.motor * s.motor;
        }
        p0[index::LN_THRUST_OVER_MASS] = sq(s.max_thrust_over_mass);
        p0[index::LN_THRUST_OVER_IXX] = sq(s.max_thrust_over_inertia);
        p0[index::LN_THRUST_OVER_IYY] = sq(s.max_thrust_over_inertia);
        p0[index::LN_TORQUE_OVER_IZZ] = sq(s.max_torque_over_izz);
        for k in [index::OFFSET_X, index::OFFSET_Y] {
            let slope = offset_slope(l, x[k]);
            p0[k] = sq(s.cog_offset / slope);
        }
        p0[index::LN_TIME_CONSTANT] = sq(s.motor_time_constant);
        p0[index::LN_THRUST_OVER_IZZ] = sq(s.max_thrust_over_inertia);

        let n = &config.process_noise;
        let mut q = StateVector::zeros();
        for k in 0..3 {
            q[index::OMEGA + k] = n.omega * n.omega;
        }
        for i in 0..ROTOR_COUNT {
            q[index::MOTOR + i] = n.motor * n.motor;
        }
        q[index::LN_THRUST_OVER_MASS] = sq(n.max_thrust_over_mass);
        q[index::LN_THRUST_OVER_IXX] = sq(n.max_thrust_over_inertia);
        q[index::LN_THRUST_OVER_IYY] = sq(n.max_thrust_over_inertia);
        q[index::LN_TORQUE_OVER_IZZ] = sq(n.max_torque_over_izz);
        q[index::OFFSET_X] = sq(n.cog_offset);
        q[index::OFFSET_Y] = sq(n.cog_offset);
        q[index::LN_TIME_CONSTANT] = sq(n.motor_time_constant);
        q[index::LN_THRUST_OVER_IZZ] = if model.tilted() {
            sq(n.max_thrust_over_inertia)
        } else {
            0.0
        };
        let m = &config.measurement_noise;
        let r = Vector4::new(
            sq(m.gyro_std),
            sq(m.gyro_std),
            sq(m.gyro_std),
            sq(m.accel_std),
        );
        let fixed_correction = model.correction(0.0);
        Ok(Self {
            model,
            config,
            x,
            p: [Covariance::from_diagonal(&p0); 3],
            current: 0,
            q,
            r,
            fixed_correction,
            cached: None,
            cart_angle: None,
            previous_correction: None,
            frozen_thrust_over_izz: initial.max_thrust_over_izz,
            last: None,
            counts: Counts::default(),
            gate_open: false,
        })
    }

    /// Sets the body rates (rad/s) and motor states (normalised speed, or its
    /// square for [`MotorModel::Squared`]), e.g. from the first gyro sample
    /// and the command the motors settled at, as the thesis initialises them.
    /// The covariance is kept.
    ///
    /// # Errors
    /// [`EstimatorError::NonFinite`] naming `omega` or `motor`.
    pub fn set_rates_and_motors(
        &mut self,
        omega: &Vector3<f64>,
        motor: &Vector4<f64>,
    ) -> Result<(), EstimatorError> {
        finite3(omega, "omega")?;
        finite4(motor, "motor")?;
        for k in 0..3 {
            self.x[index::OMEGA + k] = omega[k];
        }
        for i in 0..ROTOR_COUNT {
            self.x[index::MOTOR + i] = motor[i];
        }
        Ok(())
    }

    /// Starts the filter on its first sample, as the thesis initialises it:
    /// the body rates from the gyro, the motors steady at `settled_u_in` (the
    /// command they have settled at, saturated into `[0, 1]`), then a
    /// measurement update without prediction. Every later sample goes to
    /// [`Self::update`].
    ///
    /// # Errors
    /// As [`Self::set_rates_and_motors`] and [`Self::correct`].
    pub fn start(
        &mut self,
        gyro: &Vector3<f64>,
        accel_z: f64,
        settled_u_in: &Vector4<f64>,
        cart_angle: Option<f64>,
    ) -> Result<UpdateReport, EstimatorError> {
        finite4(settled_u_in, "u_in")?;
        let u = settled_u_in.map(|u| u.clamp(0.0, 1.0));
        let motor = match self.config.motor_model {
            MotorModel::Exact => u,
            MotorModel::Squared => u.component_mul(&u),
        };
        self.set_rates_and_motors(gyro, &motor)?;
        self.correct(gyro, accel_z, cart_angle)
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &EkfConfig {
        &self.config
    }

    /// The model (rotor geometry, motor model, cart correction).
    #[must_use]
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The state vector (see [`crate::parameters`] for its layout).
    #[must_use]
    pub fn state(&self) -> &StateVector {
        &self.x
    }

    /// The state covariance, in the state's coordinates.
    #[must_use]
    pub fn covariance(&self) -> &Covariance {
        &self.p[self.current]
    }

    /// The estimated body rates, rad/s.
    #[must_use]
    pub fn omega(&self) -> Vector3<f64> {
        Vector3::new(
            self.x[index::OMEGA],
            self.x[index::OMEGA + 1],
            self.x[index::OMEGA + 2],
        )
    }

    /// The estimated motor states (normalised speed, or its square for
    /// [`MotorModel::Squared`]).
    #[must_use]
    pub fn motor(&self) -> Vector4<f64> {
        Vector4::new(
            self.x[index::MOTOR],
            self.x[index::MOTOR + 1],
            self.x[index::MOTOR + 2],
            self.x[index::MOTOR + 3],
        )
    }

    /// The last measurement update, if any.
    #[must_use]
    pub fn last_update(&self) -> Option<&UpdateReport> {
        self.last.as_ref()
    }

    /// The innovation of the last measurement update.
    #[must_use]
    pub fn innovation(&self) -> Option<Vector4<f64>> {
        self.last.map(|r| r.innovation)
    }

    /// The NIS of the last measurement update.
    #[must_use]
    pub fn nis(&self) -> Option<f64> {
        self.last.map(|r| r.nis)
    }

    /// What the filter did so far.
    #[must_use]
    pub fn counts(&self) -> &Counts {
        &self.counts
    }

    /// Whether `max_thrust_over_izz` is estimated (tilted rotors).
    #[must_use]
    pub fn estimates_thrust_over_izz(&self) -> bool {
        self.model.tilted()
    }

    /// The names of the estimated parameters, in the order of [`Self::estimate`]'s
    /// [`Estimates::iter`]: seven, or eight with tilted rotors.
    #[must_use]
    pub fn parameter_names(&self) -> &'static [&'static str] {
        if self.model.tilted() {
            &PARAMETER_NAMES
        } else {
            &PARAMETER_NAMES[..PARAMETER_COUNT - 1]
        }
    }

    /// Each parameter in physical units with its standard deviation (delta
    /// method through `exp` and the logistic).
    #[must_use]
    pub fn estimate(&self) -> Estimates {
        let positive = |k: usize| {
            let value = math::exp(self.x[k]);
            Estimate {
                value,
                std: value * math::sqrt(self.covariance()[(k, k)]),
            }
        };
        let l = self.model.arm_length();
        let offset = |k: usize| Estimate {
            value: l * math::tanh(0.5 * self.x[k]),
            std: offset_slope(l, self.x[k]) * math::sqrt(self.covariance()[(k, k)]),
        };
        Estimates {
            max_thrust_over_mass: positive(index::LN_THRUST_OVER_MASS),
            max_thrust_over_ixx: positive(index::LN_THRUST_OVER_IXX),
            max_thrust_over_iyy: positive(index::LN_THRUST_OVER_IYY),
            max_torque_over_izz: positive(index::LN_TORQUE_OVER_IZZ),
            cog_offset_x: offset(index::OFFSET_X),
            cog_offset_y: offset(index::OFFSET_Y),
            motor_time_constant: positive(index::LN_TIME_CONSTANT),
            max_thrust_over_izz: self
                .model
                .tilted()
                .then(|| positive(index::LN_THRUST_OVER_IZZ)),
        }
    }

    /// The estimated values (with the frozen guess of `max_thrust_over_izz`
    /// for untilted rotors).
    #[must_use]
    pub fn parameters(&self) -> Parameters {
        self.estimate().values(self.frozen_thrust_over_izz)
    }

    /// Values and standard deviations in [`PARAMETER_NAMES`] order; the first
    /// [`Self::parameter_names`]`.len()` entries are the estimated ones.
    #[must_use]
    pub fn estimate_arrays(&self) -> ([f64; PARAMETER_COUNT], [f64; PARAMETER_COUNT]) {
        let e = self.estimate();
        let mut values = [0.0; PARAMETER_COUNT];
        let mut stds = [0.0; PARAMETER_COUNT];
        for (k, (_, est)) in e.iter().enumerate() {
            values[k] = est.value;
            stds[k] = est.std;
        }
        (values, stds)
    }

    /// Checks the whole covariance: finite, symmetric, positive definite
    /// (Cholesky).
    ///
    /// # Errors
    /// [`EstimatorError::Diverged`] with what failed.
    pub fn check_covariance(&self) -> Result<(), EstimatorError> {
        check_cheap(&self.x, self.covariance())
            .and_then(|()| check_cholesky(self.covariance()))
            .map_err(|reason| EstimatorError::Diverged { reason })
    }

    /// Resolves the cart angle argument: required in cart-aware mode on a
    /// vehicle with a cart, checked for finiteness whenever given.
    fn resolve_angle(&self, cart_angle: Option<f64>) -> Result<Option<f64>, EstimatorError> {
        if let Some(a) = cart_angle
            && !a.is_finite()
        {
            return Err(EstimatorError::NonFinite {
                argument: "cart_angle",
            });
        }
        if self.model.cart_aware() {
            cart_angle.map(Some).ok_or(EstimatorError::MissingCartAngle)
        } else {
            Ok(None)
        }
    }

    fn correction(&mut self, angle: Option<f64>) -> CartCorrection {
        let Some(a) = angle else {
            return self.fixed_correction;
        };
        let key = a.to_bits();
        if let Some((k, c)) = &self.cached
            && *k == key
        {
            return *c;
        }
        let c = self.model.correction(a);
        self.cached = Some((key, c));
        c
    }

    /// The prediction step alone: advances the state by `dt` seconds with the
    /// commands `u_in` held (saturated into `[0, 1]`). `cart_angle` is the
    /// angle at the end of the step (rad; required in cart-aware mode on a
    /// vehicle with a cart, ignored otherwise).
    ///
    /// # Errors
    /// [`EstimatorError::NonFinite`] naming `u_in` or `cart_angle`,
    /// [`EstimatorError::InvalidTimeStep`], [`EstimatorError::MissingCartAngle`],
    /// [`EstimatorError::Diverged`] (the step is undone).
    pub fn predict(
        &mut self,
        u_in: &Vector4<f64>,
        dt: f64,
        cart_angle: Option<f64>,
    ) -> Result<(), EstimatorError> {
        finite4(u_in, "u_in")?;
        check_dt(dt)?;
        let angle = self.resolve_angle(cart_angle)?;
        let (x, slot, _) = self.predicted(u_in, dt, angle);
        if let Err(reason) = check_cheap(&x, &self.p[slot]) {
            self.counts.divergences += 1;
            return Err(EstimatorError::Diverged { reason });
        }
        self.x = x;
        self.current = slot;
        self.counts.predictions += 1;
        self.set_angle(angle);
        Ok(())
    }

    /// The measurement update alone, with the gyro (rad/s), the body-z
    /// specific force (m/s²) and the cart angle (rad) at the sample time.
    ///
    /// # Errors
    /// [`EstimatorError::NonFinite`] naming `gyro`, `accel_z` or `cart_angle`,
    /// [`EstimatorError::MissingCartAngle`], [`EstimatorError::Diverged`] (the
    /// update is undone).
    pub fn correct(
        &mut self,
        gyro: &Vector3<f64>,
        accel_z: f64,
        cart_angle: Option<f64>,
    ) -> Result<UpdateReport, EstimatorError> {
        finite3(gyro, "gyro")?;
        if !accel_z.is_finite() {
            return Err(EstimatorError::NonFinite {
                argument: "accel_z",
            });
        }
        let angle = self.resolve_angle(cart_angle)?;
        let x = self.x;
        let decoded = self.model.decode(&x);
        self.corrected(x, &decoded, self.current, gyro, accel_z, angle)
    }

    /// One filter step: [`Self::predict`] over the `dt` seconds that just ended,
    /// during which the commands `u_in` were held, then [`Self::correct`] with
    /// the samples taken at its end. `cart_angle` (rad) is the angle at the
    /// sample time; it is required in cart-aware mode on a vehicle with a cart
    /// and ignored (but checked) otherwise.
    ///
    /// # Errors
    /// [`EstimatorError::NonFinite`] naming `gyro`, `accel_z`, `u_in` or
    /// `cart_angle`, [`EstimatorError::InvalidTimeStep`],
    /// [`EstimatorError::MissingCartAngle`]: all checked before anything
    /// changes. [`EstimatorError::Diverged`]: the whole step is undone.
    pub fn update(
        &mut self,
        gyro: &Vector3<f64>,
        accel_z: f64,
        u_in: &Vector4<f64>,
        dt: f64,
        cart_angle: Option<f64>,
    ) -> Result<UpdateReport, EstimatorError> {
        finite3(gyro, "gyro")?;
        if !accel_z.is_finite() {
            return Err(EstimatorError::NonFinite {
                argument: "accel_z",
            });
        }
        finite4(u_in, "u_in")?;
        check_dt(dt)?;
        let angle = self.resolve_angle(cart_angle)?;
        let (x, slot, decoded) = self.predicted(u_in, dt, angle);
        let report = self.corrected(x, &decoded, slot, gyro, accel_z, angle)?;
        self.counts.predictions += 1;
        Ok(report)
    }

    fn set_angle(&mut self, angle: Option<f64>) {
        if let Some(a) = angle {
            self.cart_angle = Some(a);
            self.previous_correction = Some(self.correction(angle));
        }
    }

    /// `x⁻ = f(x)`, `P⁻ = F P Fᵀ + Q Δt` into a spare covariance slot, without
    /// committing or checking: returns `x⁻`, the slot and the decoded
    /// parameters. (In `update`, a non-finite or indefinite `P⁻` shows in the
    /// innovation covariance or in the checks after the correction.)
    fn predicted(
        &mut self,
        u_in: &Vector4<f64>,
        dt: f64,
        angle: Option<f64>,
    ) -> (StateVector, usize, Decoded) {
        // C and c₀ at the middle of the step: the mean of the corrections at its ends.
        let end = self.correction(angle);
        let corr = match (angle, self.previous_correction) {
            (Some(_), Some(start)) => CartCorrection {
                centre: (start.centre + end.centre) * 0.5,
                inertia: (start.inertia + end.inertia) * 0.5,
                inertia_inverse: (start.inertia_inverse + end.inertia_inverse) * 0.5,
            },
            _ => end,
        };
        let decoded = self.model.decode(&self.x);
        let (x, jac) = self
            .model
            .transition_decoded(&self.x, &decoded, u_in, dt, &corr);
        let slot = (self.current + 1) % 3;
        let (src, dst) = slots(&mut self.p, self.current, slot);
        linalg::propagate(&src.data.0, &jac, &mut dst.data.0);
        let l = self.model.arm_length();
        for k in 0..STATE_DIM {
            let q = match k {
                index::OFFSET_X | index::OFFSET_Y => self.q[k] / sq(offset_slope(l, self.x[k])),
                _ => self.q[k],
            };
            dst[(k, k)] += q * dt;
        }
        (x, slot, decoded)
    }

    /// The measurement update of `x` with the covariance in slot `src`;
    /// commits on success.
    fn corrected(
        &mut self,
        x: StateVector,
        decoded: &Decoded,
        src: usize,
        gyro: &Vector3<f64>,
        accel_z: f64,
        angle: Option<f64>,
    ) -> Result<UpdateReport, EstimatorError> {
        let corr = self.correction(angle);
        let meas = self.model.measurement_decoded(&x, decoded, &corr);
        let mut h = [0.0; STATE_DIM];
        for (k, v) in h.iter_mut().enumerate() {
            *v = meas.accel_row[k];
        }
        let Some(inn) = linalg::innovation(&self.p[src].data.0, &h, &self.r) else {
            self.counts.divergences += 1;
            return Err(EstimatorError::Diverged {
                reason: Divergence::InnovationCovariance,
            });
        };
        let z = Vector4::new(gyro.x, gyro.y, gyro.z, accel_z);
        let innovation = z - meas.predicted;
        // An innovation so large that its NIS overflows counts as infinite.
        let nis = linalg::forward4(&inn.l, &innovation).norm_squared();
        let nis = if nis.is_nan() { f64::INFINITY } else { nis };

        let gating = self.config.gating;
        let within = nis <= gating.nis_threshold;
        let decision = if within {
            GateDecision::Accepted
        } else if self.gate_open
            || self.counts.consecutive_rejections >= gating.max_consecutive_rejections
        {
            GateDecision::Reopened
        } else {
            GateDecision::Rejected
        };

        let (x_new, slot) = if decision == GateDecision::Rejected {
            (x, src)
        } else {
            let kt = linalg::gain(&inn);
            let mut x_new = x;
            for (j, v) in x_new.iter_mut().enumerate() {
                *v += kt[0][j] * innovation[0]
                    + kt[1][j] * innovation[1]
                    + kt[2][j] * innovation[2]
                    + kt[3][j] * innovation[3];
            }
            // A slot that is neither the committed covariance nor `src`.
            let slot = (0..3)
                .find(|s| *s != src && *s != self.current)
                .unwrap_or((src + 1) % 3);
            let (p, out) = slots(&mut self.p, src, slot);
            linalg::joseph(&p.data.0, &inn, &kt, &mut out.data.0);
            let floor = self.config.covariance_floor;
            for i in 0..STATE_DIM {
                if out[(i, i)] < floor {
                    out[(i, i)] = floor;
                }
            }
            (x_new, slot)
        };

        let p_new = &self.p[slot];
        let interval = self.config.full_check_interval;
        let full = interval > 0 && (self.counts.updates + 1).is_multiple_of(u64::from(interval));
        let check = check_cheap(&x_new, p_new)
            .and_then(|()| if full { check_cholesky(p_new) } else { Ok(()) });
        if let Err(reason) = check {
            self.counts.divergences += 1;
            return Err(EstimatorError::Diverged { reason });
        }

        // Commit.
        self.x = x_new;
        self.current = slot;
        self.set_angle(angle);
        self.counts.updates += 1;
        match decision {
            GateDecision::Accepted => {
                self.counts.accepted += 1;
                self.counts.consecutive_rejections = 0;
                self.gate_open = false;
            }
            GateDecision::Rejected => {
                self.counts.rejected += 1;
                self.counts.consecutive_rejections += 1;
            }
            GateDecision::Reopened => {
                self.counts.reopened += 1;
                self.counts.consecutive_rejections = 0;
                self.gate_open = true;
            }
        }
        let report = UpdateReport {
            innovation,
            nis,
            decision,
        };
        self.last = Some(report);
        Ok(report)
    }
}

/// A shared and a mutable reference to two different covariance slots.
fn slots(p: &mut [Covariance; 3], src: usize, dst: usize) -> (&Covariance, &mut Covariance) {
    if src < dst {
        let (a, b) = p.split_at_mut(dst);
        (&a[src], &mut b[0])
    } else {
        let (a, b) = p.split_at_mut(src);
        (&b[0], &mut a[dst])
    }
}

/// `∂(L tanh(ξ/2))/∂ξ`, never below `1e-9 L` so variances stay finite.
fn offset_slope(arm_length: f64, xi: f64) -> f64 {
    let t = math::tanh(0.5 * xi);
    (0.5 * arm_length * (1.0 - t * t)).max(1e-9 * arm_length)
}

/// Finite state; finite covariance with positive variances and correlations
/// within ±1.
fn check_cheap(x: &StateVector, p: &Covariance) -> Result<(), Divergence> {
    if !x.iter().fold(true, |ok, v| ok & v.is_finite()) {
        return Err(Divergence::NonFinite);
    }
    linalg::cheap_check(&p.data.0)
}

fn check_cholesky(p: &Covariance) -> Result<(), Divergence> {
    if linalg::positive_definite(&p.data.0) {
        Ok(())
    } else {
        Err(Divergence::Covariance)
    }
}
