//! The parameter-identification EKF (thesis 3.3), with the corrections of
//! errata 6 and 7, a warm start, robust weighting and physical bounds.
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
//! second order in gain errors (it holds for any gain, which the warm-up and
//! the robust weighting below use), and is evaluated on the upper triangle
//! and mirrored, so the covariance is exactly symmetric. A floor on the
//! diagonal keeps variances from collapsing.
//!
//! In `f64`, a full update with the optimal gain (tracking, the NIS within
//! the threshold, nothing frozen) takes the short form `P⁺ = P⁻ − K H P⁻`
//! instead, on the upper triangle and mirrored: the same in exact
//! arithmetic at half the work; the rounding of the gain enters it to first
//! order, at about `10⁻¹⁶` of `P⁻`, far below the floor and a step's process
//! noise. Every other gain (the warm-up's, the robust weighting's, a frozen
//! parameter's) and every update in `f32` takes the Joseph form.
//!
//! The filter runs in two phases ([`Phase`]):
//! 1. **Warm-up**: while the [`crate::warm_start`] fit collects its data, only
//!    the body rates are updated (the gain rows of the motors and parameters
//!    are zero: a Schmidt "consider" filter), so neither the unknown initial
//!    motor state nor a violent start can corrupt the parameters.
//! 2. **Tracking**: the fit's result replaces the guesses (with its inflated
//!    covariance) and the full filter runs.
//!
//! Frozen parameters ([`EkfConfig::frozen`]) are Schmidt consider states in
//! both phases: their gain rows are zero in every update and their process
//! noise is zero, so each keeps its guess and exactly its initial variance
//! (`P⁺ᵢᵢ = P⁻ᵢᵢ − 0`), while their cross-covariances with the other states
//! are propagated and updated as usual; the warm start, the bounds and the
//! covariance floor leave them alone.
//!
//! Robust weighting: an update whose normalised innovation squared exceeds
//! the threshold is applied with the motor and parameter rows of its gain
//! scaled by `threshold / NIS` ([`Gating`]): a bounded step, a covariance that
//! shrinks by less than a full update, no rejection and no lockout; the body
//! rates keep their full gain. After every update the
//! parameters are kept within physical [`Bounds`] (counted).
//!
//! ## Numerics, in `f64` and `f32`
//! The filter runs in the scalar `S` (`f64` by default, `f32` onboard). `P`
//! is symmetric bit for bit in either (the Joseph form is evaluated on the
//! upper triangle and mirrored), and the state is well scaled already:
//! logarithms of the positive parameters, the logistic of the offsets,
//! normalised motor speeds, rates in rad/s. Rescaling it by a diagonal would
//! change nothing: the rounding of a Joseph update or of a Cholesky
//! factorisation is relative to `√(Pᵢᵢ Pⱼⱼ)`, so whether `P` stays positive
//! definite is decided by its correlation matrix.
//!
//! That matrix has one ill-conditioned part, and it is physical: a motor
//! state (3.7), (3.11) is almost a deterministic function of `τ` and the
//! commands. With the default motor noise its variance given `τ` is about
//! `10⁻⁹` of its variance while the warm-up considers `τ` at its prior: a
//! correlation of `1 − 10⁻⁹`, which `f64` resolves and `f32` (`ε = 1.2·10⁻⁷`)
//! cannot (rounded to `f32`, such a `P` is indefinite). So the process noise of
//! each motor over a step is at least `κ P⁻ᵢᵢ`, with `κ = 64 ε` of the scalar
//! (the precision floor): in `f32` a random walk of at least 4 % of the
//! motor's standard deviation per √s at 222 Hz, which keeps the motors'
//! correlations clear of one update's rounding (about `n ε`). In `f64`
//! (`κ = 1.4·10⁻¹⁴`) the configured noise is larger, for any
//! `process_noise.motor` above `√(κ P⁻ᵢᵢ / Δt)`, at most `1.8·10⁻⁶`/√s at
//! 222 Hz (a motor standard deviation of 1, the whole range; the default is
//! `10⁻⁵`): the floor never acts and the results are those of the filter
//! without it, bit for bit.
//!
//! A square-root or UD filter would hold such correlations without a floor,
//! but its time update (a triangularisation of `[F L, Q^½]`) costs several
//! times the block-structured `F P Fᵀ` used here, Bierman's UD
//! update assumes the optimal gain (the warm-up, the frozen parameters and
//! the robust weighting apply others, which the Joseph form allows), and it
//! would change the `f64` results.
//!
//! Inputs are checked before anything changes, so an error leaves the filter
//! untouched. After every update the covariance is checked (finite, positive
//! variances, correlations within ±1, and a Cholesky factorisation every
//! [`EkfConfig::full_check_interval`] updates); a step that fails is undone
//! and reported as [`EstimatorError::Diverged`].
//!
//! [`Gating`]: crate::Gating
//! [`Bounds`]: crate::Bounds

use nalgebra::{Cholesky, SMatrix, Vector3, Vector4};
use quadcart_core::cart::CartKinematics;
use quadcart_core::{ROTOR_COUNT, Real, Vehicle};

use crate::config::{EkfConfig, MotorModel};
use crate::error::{Divergence, EstimatorError};
use crate::linalg;
use crate::model::{CartCorrection, Decoded, Model};
use crate::parameters::{
    Estimate, Estimates, PARAMETER_COUNT, PARAMETER_NAMES, Parameters, STATE_DIM, StateVector,
    index, to_coordinates,
};
use crate::warm_start::{Fit, Solution, Step};

/// The filter covariance, in the scalar `S` (`f64` by default).
pub type Covariance<S = f64> = SMatrix<S, STATE_DIM, STATE_DIM>;

/// The standard deviation of the motor states when the warm start hands over
/// (they come from the commands through the chosen `τ`), normalised speed.
const MOTOR_STD_AFTER_WARM_START: f64 = 0.01;

/// The machine epsilon below which the optimal gain's covariance update
/// takes the short form `P − K H P` (`f64`; `f32` keeps the Joseph form).
const SHORT_FORM_BELOW_EPS: f64 = 1e-10;

/// How one measurement update was weighted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GateDecision {
    /// The NIS was within the threshold: the update was applied in full.
    Accepted,
    /// The NIS exceeded the threshold: the update was applied with its
    /// innovation covariance inflated by `NIS / threshold`.
    Downweighted,
}

/// The outcome of one measurement update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateReport<S = f64> {
    /// Innovation `ν = z − h(x⁻)`: `[gyro x, y, z (rad/s), accel z (m/s²)]`.
    pub innovation: Vector4<S>,
    /// Normalised innovation squared `νᵀ S⁻¹ ν` (χ² with 4 dof when consistent).
    pub nis: S,
    /// How the update was weighted.
    pub decision: GateDecision,
}

/// Running counts of what the filter did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    /// Prediction steps.
    pub predictions: u64,
    /// Measurement updates.
    pub updates: u64,
    /// Updates applied in full (NIS within the threshold).
    pub accepted: u64,
    /// Updates downweighted because their NIS exceeded the threshold.
    pub downweighted: u64,
    /// Updates during the warm-up (body rates only).
    pub warm_up: u64,
    /// Updates after which a physical bound held a parameter.
    pub bounded: u64,
    /// Steps undone because the covariance diverged.
    pub divergences: u64,
}

/// Where the filter is (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The warm start collects data; the parameters are held at the guesses.
    WarmUp,
    /// The full filter runs.
    Tracking,
}

/// The online parameter-identification EKF of thesis chapter 3.
///
/// ```
/// use nalgebra::{Vector3, Vector4};
/// use quadcart_core::Vehicle;
/// use quadcart_estimator::{EkfConfig, ParameterEkf, Phase};
///
/// let vehicle = Vehicle::prometheus();
/// let mut ekf = ParameterEkf::new(&vehicle, EkfConfig::default())?;
/// let u_hover = Vector4::repeat(0.67);
/// let report = ekf.update(&Vector3::zeros(), 9.81, &u_hover, 1.0 / 222.0, None)?;
/// assert!(report.nis.is_finite());
/// assert_eq!(ekf.counts().updates, 1);
/// assert_eq!(ekf.phase(), Phase::WarmUp);
/// # Ok::<(), quadcart_estimator::EstimatorError>(())
/// ```
#[derive(Debug, Clone)]
pub struct ParameterEkf<S: Real = f64> {
    model: Model<S>,
    config: EkfConfig,
    x: StateVector<S>,
    /// Three covariance buffers: the committed one is `p[current]`, the
    /// others hold intermediate results, so a step that fails is undone by
    /// not moving `current` (no copies).
    p: [Covariance<S>; 3],
    current: usize,
    /// Process-noise densities squared (per second), in state coordinates;
    /// the offsets' entries are in m²/s and mapped at each step.
    q: StateVector<S>,
    r: Vector4<S>,
    /// [`Gating::nis_threshold`](crate::Gating::nis_threshold).
    threshold: S,
    /// [`EkfConfig::covariance_floor`].
    floor: S,
    fixed_correction: CartCorrection<S>,
    /// The last cart correction computed, with the cart motion it is for.
    cached: Option<(CartKinematics<S>, CartCorrection<S>)>,
    cart: Option<CartKinematics<S>>,
    previous_correction: Option<CartCorrection<S>>,
    /// `[lower, upper]` of each parameter coordinate.
    bounds: [[S; 2]; PARAMETER_COUNT],
    last: Option<UpdateReport<S>>,
    counts: Counts,
    /// The warm start while it runs.
    warm: Option<Fit<S>>,
    /// The step of the last prediction, until its measurement update (the
    /// warm start needs it).
    pending: Option<Step<S>>,
}

/// Filters are equal when everything observable is: configuration, model,
/// state, covariance, cart, warm start and counts (not the scratch buffers).
impl<S: Real> PartialEq for ParameterEkf<S> {
    fn eq(&self, other: &Self) -> bool {
        self.model == other.model
            && self.config == other.config
            && self.x == other.x
            && self.covariance() == other.covariance()
            && self.cart == other.cart
            && self.last == other.last
            && self.counts == other.counts
            && self.warm == other.warm
            && self.pending == other.pending
    }
}

fn sq<S: Real>(x: S) -> S {
    x * x
}

/// A diagonal of variances from standard deviations: `omega` on each body
/// rate, `motor` on each motor and `parameters[k]` on parameter `k` (in
/// [`PARAMETER_NAMES`] order, in the filter's coordinates).
fn variances<S: Real>(omega: S, motor: S, parameters: [S; PARAMETER_COUNT]) -> StateVector<S> {
    let mut v = StateVector::zeros();
    for k in 0..3 {
        v[index::OMEGA + k] = sq(omega);
    }
    for i in 0..ROTOR_COUNT {
        v[index::MOTOR + i] = sq(motor);
    }
    for (k, sigma) in parameters.iter().enumerate() {
        v[index::PARAMETERS + k] = sq(*sigma);
    }
    v
}

fn finite3<S: Real>(v: &Vector3<S>, argument: &'static str) -> Result<(), EstimatorError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(EstimatorError::NonFinite { argument })
    }
}

fn finite4<S: Real>(v: &Vector4<S>, argument: &'static str) -> Result<(), EstimatorError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(EstimatorError::NonFinite { argument })
    }
}

/// Checks the samples of a measurement update: `gyro` and `accel_z` finite.
fn check_samples<S: Real>(gyro: &Vector3<S>, accel_z: S) -> Result<(), EstimatorError> {
    finite3(gyro, "gyro")?;
    if accel_z.is_finite() {
        Ok(())
    } else {
        Err(EstimatorError::NonFinite {
            argument: "accel_z",
        })
    }
}

fn check_dt<S: Real>(dt: S) -> Result<(), EstimatorError> {
    if dt.is_finite() && dt > S::zero() {
        Ok(())
    } else {
        Err(EstimatorError::InvalidTimeStep { dt: dt.to_f64() })
    }
}

/// Whether two cart motions are the same bit for bit (for finite values: the
/// same numbers with the same signs of zero).
fn same_cart<S: Real>(a: &CartKinematics<S>, b: &CartKinematics<S>) -> bool {
    let same = |x: S, y: S| x == y && x.is_sign_negative() == y.is_sign_negative();
    same(a.angle, b.angle) && same(a.rate, b.rate) && same(a.acceleration, b.acceleration)
}

impl<S: Real> ParameterEkf<S> {
    /// A filter for `vehicle` with the initial guesses the vehicle implies
    /// ([`Parameters::from_vehicle`] at cart angle 0), body rates zero and the
    /// motors at the hover command.
    ///
    /// # Errors
    /// As [`EkfConfig::validate`].
    pub fn new(vehicle: &Vehicle<S>, config: EkfConfig) -> Result<Self, EstimatorError> {
        Self::with_initial(
            vehicle,
            config,
            &Parameters::from_vehicle(vehicle, S::zero()),
        )
    }

    /// A filter for `vehicle` starting from the guesses `initial`.
    ///
    /// # Errors
    /// As [`EkfConfig::validate`], and as [`to_coordinates`] for the
    /// guesses (non-finite, non-positive, or an offset beyond the arm length).
    pub fn with_initial(
        vehicle: &Vehicle<S>,
        config: EkfConfig,
        initial: &Parameters<S>,
    ) -> Result<Self, EstimatorError> {
        config.validate()?;
        let model = Model::new(vehicle, &config);
        let theta = to_coordinates(initial, model.arm_length())?;
        let mut x = StateVector::zeros();
        for (k, t) in theta.iter().enumerate() {
            x[index::PARAMETERS + k] = *t;
        }
        // Motors at the hover command of the guesses: Σ f = g / β_m, shared equally.
        let f_hover = (S::lit(quadcart_core::GRAVITY) / initial.max_thrust_over_mass / S::lit(4.0))
            .clamp(S::zero(), S::one());
        let motor = match config.motor_model {
            MotorModel::Exact => f_hover.sqrt(),
            MotorModel::Squared => f_hover,
        };
        for i in 0..ROTOR_COUNT {
            x[index::MOTOR + i] = motor;
        }
        let s = &config.initial_std;
        let l = model.arm_length();
        let offset = |k: usize| S::lit(s.cog_offset) / offset_slope(l, x[k]);
        let p0 = variances(
            S::lit(s.omega),
            S::lit(s.motor),
            [
                S::lit(s.max_thrust_over_mass),
                S::lit(s.max_thrust_over_inertia),
                S::lit(s.max_thrust_over_inertia),
                S::lit(s.max_torque_over_izz),
                offset(index::OFFSET_X),
                offset(index::OFFSET_Y),
                S::lit(s.motor_time_constant),
                S::lit(s.max_thrust_over_inertia),
            ],
        );

        let n = &config.process_noise;
        let mut q = variances(
            S::lit(n.omega),
            S::lit(n.motor),
            [
                n.max_thrust_over_mass,
                n.max_thrust_over_inertia,
                n.max_thrust_over_inertia,
                n.max_torque_over_izz,
                n.cog_offset,
                n.cog_offset,
                n.motor_time_constant,
                n.max_thrust_over_inertia,
            ]
            .map(S::lit),
        );
        // A frozen parameter does not drift: its variance stays the prior's.
        for (k, frozen) in config.frozen.iter().enumerate() {
            if *frozen {
                q[index::PARAMETERS + k] = S::zero();
            }
        }
        let m = &config.measurement_noise;
        let (gyro_std, accel_std) = (S::lit(m.gyro_std), S::lit(m.accel_std));
        let r = Vector4::new(sq(gyro_std), sq(gyro_std), sq(gyro_std), sq(accel_std));
        let b = &config.bounds;
        let span = S::lit(b.factor).ln();
        let infinity = S::lit(f64::INFINITY);
        // A frozen parameter never moves, so no bound may act on it (a guess
        // of τ outside the time-constant bounds stays as it is).
        let bounds = core::array::from_fn(|k| {
            let t = theta[k];
            if config.frozen[k]
                || k == index::OFFSET_X - index::PARAMETERS
                || k == index::OFFSET_Y - index::PARAMETERS
            {
                [-infinity, infinity]
            } else if k == index::LN_TIME_CONSTANT - index::PARAMETERS {
                [
                    (t - span).max(S::lit(b.min_time_constant).ln()),
                    (t + span).min(S::lit(b.max_time_constant).ln()),
                ]
            } else {
                [t - span, t + span]
            }
        });
        let warm = (config.warm_start.duration > 0.0).then(|| {
            let prior: [S; PARAMETER_COUNT] =
                core::array::from_fn(|k| p0[index::PARAMETERS + k].sqrt());
            Fit::new(
                &model,
                config.warm_start,
                theta,
                prior,
                config.frozen,
                Vector4::repeat(motor),
                (gyro_std, accel_std),
            )
        });
        let fixed_correction = model.correction(&CartKinematics::default());
        Ok(Self {
            model,
            config,
            x,
            p: [Covariance::from_diagonal(&p0); 3],
            current: 0,
            q,
            r,
            threshold: S::lit(config.gating.nis_threshold),
            floor: S::lit(config.covariance_floor),
            fixed_correction,
            cached: None,
            cart: None,
            previous_correction: None,
            bounds,
            last: None,
            counts: Counts::default(),
            warm,
            pending: None,
        })
    }

    /// Sets the body rates (rad/s) and motor states (normalised speed, or its
    /// square for [`MotorModel::Squared`]), e.g. from the first gyro sample
    /// and the command the motors settled at, as the thesis initialises them.
    /// The covariance is kept; a running warm start restarts its motors there.
    ///
    /// # Errors
    /// [`EstimatorError::NonFinite`] naming `omega` or `motor`.
    pub fn set_rates_and_motors(
        &mut self,
        omega: &Vector3<S>,
        motor: &Vector4<S>,
    ) -> Result<(), EstimatorError> {
        finite3(omega, "omega")?;
        finite4(motor, "motor")?;
        for k in 0..3 {
            self.x[index::OMEGA + k] = omega[k];
        }
        for i in 0..ROTOR_COUNT {
            self.x[index::MOTOR + i] = motor[i];
        }
        if let Some(fit) = &mut self.warm {
            fit.set_motors(motor);
        }
        Ok(())
    }

    /// Starts the filter on its first sample, as the thesis initialises it:
    /// the body rates from the gyro, the motors steady at `settled_u_in` (a
    /// guess: the command they have settled at, saturated into `[0, 1]`; the
    /// warm start does not rely on it), then a measurement update without
    /// prediction. Every later sample goes to [`Self::update`].
    ///
    /// # Errors
    /// As [`Self::set_rates_and_motors`] and [`Self::correct`].
    pub fn start(
        &mut self,
        gyro: &Vector3<S>,
        accel_z: S,
        settled_u_in: &Vector4<S>,
        cart: Option<CartKinematics<S>>,
    ) -> Result<UpdateReport<S>, EstimatorError> {
        finite4(settled_u_in, "u_in")?;
        let u = settled_u_in.map(|u| u.clamp(S::zero(), S::one()));
        let motor = match self.config.motor_model {
            MotorModel::Exact => u,
            MotorModel::Squared => u.component_mul(&u),
        };
        self.set_rates_and_motors(gyro, &motor)?;
        self.correct(gyro, accel_z, cart)
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &EkfConfig {
        &self.config
    }

    /// The model (rotor geometry, motor model, cart correction).
    #[must_use]
    pub fn model(&self) -> &Model<S> {
        &self.model
    }

    /// The state vector (see [`crate::parameters`] for its layout).
    #[must_use]
    pub fn state(&self) -> &StateVector<S> {
        &self.x
    }

    /// The state covariance, in the state's coordinates.
    #[must_use]
    pub fn covariance(&self) -> &Covariance<S> {
        &self.p[self.current]
    }

    /// The estimated body rates, rad/s.
    #[must_use]
    pub fn omega(&self) -> Vector3<S> {
        Vector3::new(
            self.x[index::OMEGA],
            self.x[index::OMEGA + 1],
            self.x[index::OMEGA + 2],
        )
    }

    /// The estimated motor states (normalised speed, or its square for
    /// [`MotorModel::Squared`]).
    #[must_use]
    pub fn motor(&self) -> Vector4<S> {
        self.x.fixed_rows::<4>(index::MOTOR).into_owned()
    }

    /// The last measurement update, if any.
    #[must_use]
    pub fn last_update(&self) -> Option<&UpdateReport<S>> {
        self.last.as_ref()
    }

    /// The innovation of the last measurement update.
    #[must_use]
    pub fn innovation(&self) -> Option<Vector4<S>> {
        self.last.map(|r| r.innovation)
    }

    /// The NIS of the last measurement update.
    #[must_use]
    pub fn nis(&self) -> Option<S> {
        self.last.map(|r| r.nis)
    }

    /// What the filter did so far.
    #[must_use]
    pub fn counts(&self) -> &Counts {
        &self.counts
    }

    /// The phase the filter is in.
    #[must_use]
    pub fn phase(&self) -> Phase {
        if self.warm.is_some() {
            Phase::WarmUp
        } else {
            Phase::Tracking
        }
    }

    /// The names of the estimated parameters, in the order of
    /// [`Self::estimate`]'s [`Estimates::iter`]: all eight.
    #[must_use]
    pub fn parameter_names(&self) -> &'static [&'static str] {
        &PARAMETER_NAMES
    }

    /// Each parameter in physical units with its standard deviation (delta
    /// method through `exp` and the logistic), in the filter's scalar.
    #[must_use]
    pub fn estimate(&self) -> Estimates<S> {
        let positive = |k: usize| {
            let value = self.x[k].exp();
            Estimate {
                value,
                std: value * self.covariance()[(k, k)].sqrt(),
            }
        };
        let l = self.model.arm_length();
        let offset = |k: usize| Estimate {
            value: l * (S::lit(0.5) * self.x[k]).tanh(),
            std: offset_slope(l, self.x[k]) * self.covariance()[(k, k)].sqrt(),
        };
        Estimates {
            max_thrust_over_mass: positive(index::LN_THRUST_OVER_MASS),
            max_thrust_over_ixx: positive(index::LN_THRUST_OVER_IXX),
            max_thrust_over_iyy: positive(index::LN_THRUST_OVER_IYY),
            max_torque_over_izz: positive(index::LN_TORQUE_OVER_IZZ),
            cog_offset_x: offset(index::OFFSET_X),
            cog_offset_y: offset(index::OFFSET_Y),
            motor_time_constant: positive(index::LN_TIME_CONSTANT),
            max_thrust_over_izz: positive(index::LN_THRUST_OVER_IZZ),
        }
    }

    /// The estimated values.
    #[must_use]
    pub fn parameters(&self) -> Parameters<S> {
        self.estimate().values()
    }

    /// Values and standard deviations in [`PARAMETER_NAMES`] order, widened
    /// to `f64` (for logs and reports).
    #[must_use]
    pub fn estimate_arrays(&self) -> ([f64; PARAMETER_COUNT], [f64; PARAMETER_COUNT]) {
        let e = self.estimate();
        let mut values = [0.0; PARAMETER_COUNT];
        let mut stds = [0.0; PARAMETER_COUNT];
        for (k, (_, est)) in e.iter().enumerate() {
            values[k] = est.value.to_f64();
            stds[k] = est.std.to_f64();
        }
        (values, stds)
    }

    /// Checks the state and the whole covariance: a finite state, a finite
    /// upper triangle with positive variances and correlations within ±1
    /// (the cheap check), and positive definiteness (Cholesky). Symmetry is not checked: the filter mirrors every update,
    /// so its covariance is symmetric bit for bit by construction.
    ///
    /// # Errors
    /// [`EstimatorError::Diverged`] with what failed.
    pub fn check_covariance(&self) -> Result<(), EstimatorError> {
        check_cheap(&self.x, self.covariance())
            .and_then(|()| check_cholesky(self.covariance()))
            .map_err(|reason| EstimatorError::Diverged { reason })
    }

    /// Checks the cart argument: finite whenever given, required in
    /// cart-aware mode on a vehicle with a cart.
    fn resolve_cart(
        &self,
        cart: Option<CartKinematics<S>>,
    ) -> Result<Option<CartKinematics<S>>, EstimatorError> {
        if let Some(k) = &cart {
            for (value, argument) in [
                (k.angle, "cart_angle"),
                (k.rate, "cart_rate"),
                (k.acceleration, "cart_acceleration"),
            ] {
                if !value.is_finite() {
                    return Err(EstimatorError::NonFinite { argument });
                }
            }
        }
        if self.model.cart_aware() {
            cart.map(Some).ok_or(EstimatorError::MissingCartAngle)
        } else {
            Ok(None)
        }
    }

    fn correction(&mut self, cart: Option<CartKinematics<S>>) -> CartCorrection<S> {
        let Some(k) = cart else {
            return self.fixed_correction;
        };
        if let Some((cached, c)) = &self.cached
            && same_cart(cached, &k)
        {
            return *c;
        }
        let c = self.model.correction(&k);
        self.cached = Some((k, c));
        c
    }

    /// The prediction step alone: advances the state by `dt` seconds with the
    /// commands `u_in` held (saturated into `[0, 1]`). `cart` is the cart's
    /// angle (rad), rate (rad/s) and acceleration (rad/s²) at the end of the
    /// step (required in cart-aware mode on a vehicle with a cart, ignored
    /// otherwise).
    ///
    /// # Errors
    /// [`EstimatorError::NonFinite`] naming `u_in`, `cart_angle`, `cart_rate`
    /// or `cart_acceleration`, [`EstimatorError::InvalidTimeStep`],
    /// [`EstimatorError::MissingCartAngle`], [`EstimatorError::Diverged`] (the
    /// step is undone).
    pub fn predict(
        &mut self,
        u_in: &Vector4<S>,
        dt: S,
        cart: Option<CartKinematics<S>>,
    ) -> Result<(), EstimatorError> {
        finite4(u_in, "u_in")?;
        check_dt(dt)?;
        let cart = self.resolve_cart(cart)?;
        let (x, slot, _, step) = self.predicted(u_in, dt, cart);
        if let Err(reason) = check_cheap(&x, &self.p[slot]) {
            self.counts.divergences += 1;
            return Err(EstimatorError::Diverged { reason });
        }
        self.x = x;
        self.current = slot;
        self.counts.predictions += 1;
        self.set_cart(cart);
        self.pending = Some(step);
        Ok(())
    }

    /// The measurement update alone, with the gyro (rad/s), the body-z
    /// specific force (m/s²) and the cart's motion at the sample time.
    ///
    /// # Errors
    /// [`EstimatorError::NonFinite`] naming `gyro`, `accel_z` or a cart field,
    /// [`EstimatorError::MissingCartAngle`], [`EstimatorError::Diverged`] (the
    /// update is undone).
    pub fn correct(
        &mut self,
        gyro: &Vector3<S>,
        accel_z: S,
        cart: Option<CartKinematics<S>>,
    ) -> Result<UpdateReport<S>, EstimatorError> {
        check_samples(gyro, accel_z)?;
        let cart = self.resolve_cart(cart)?;
        let x = self.x;
        let decoded = self.model.decode(&x);
        let step = self.pending;
        self.corrected(x, &decoded, self.current, gyro, accel_z, cart, step)
    }

    /// One filter step: [`Self::predict`] over the `dt` seconds that just ended,
    /// during which the commands `u_in` were held, then [`Self::correct`] with
    /// the samples taken at its end. `cart` is the cart's angle (rad), rate
    /// (rad/s) and acceleration (rad/s²) at the sample time; it is required
    /// in cart-aware mode on a vehicle with a cart and ignored (but checked)
    /// otherwise.
    ///
    /// # Errors
    /// [`EstimatorError::NonFinite`] naming `gyro`, `accel_z`, `u_in` or a cart
    /// field, [`EstimatorError::InvalidTimeStep`],
    /// [`EstimatorError::MissingCartAngle`]: all checked before anything
    /// changes. [`EstimatorError::Diverged`]: the whole step is undone.
    pub fn update(
        &mut self,
        gyro: &Vector3<S>,
        accel_z: S,
        u_in: &Vector4<S>,
        dt: S,
        cart: Option<CartKinematics<S>>,
    ) -> Result<UpdateReport<S>, EstimatorError> {
        check_samples(gyro, accel_z)?;
        finite4(u_in, "u_in")?;
        check_dt(dt)?;
        let cart = self.resolve_cart(cart)?;
        let (x, slot, decoded, step) = self.predicted(u_in, dt, cart);
        let report = self.corrected(x, &decoded, slot, gyro, accel_z, cart, Some(step))?;
        self.counts.predictions += 1;
        Ok(report)
    }

    fn set_cart(&mut self, cart: Option<CartKinematics<S>>) {
        if cart.is_some() {
            self.cart = cart;
            self.previous_correction = Some(self.correction(cart));
        }
    }

    /// `x⁻ = f(x)`, `P⁻ = F P Fᵀ + Q Δt` into a spare covariance slot, without
    /// committing or checking: returns `x⁻`, the slot, the decoded parameters
    /// and the step. (In `update`, a non-finite or indefinite `P⁻` shows in
    /// the innovation covariance or in the checks after the correction.)
    fn predicted(
        &mut self,
        u_in: &Vector4<S>,
        dt: S,
        cart: Option<CartKinematics<S>>,
    ) -> (StateVector<S>, usize, Decoded<S>, Step<S>) {
        // The cart terms at the middle of the step: the mean of their ends.
        let end = self.correction(cart);
        let mid = match (cart, self.previous_correction) {
            (Some(_), Some(start)) => start.midpoint(&end),
            _ => end,
        };
        let decoded = self.model.decode(&self.x);
        let (x, jac) = self
            .model
            .transition_decoded(&self.x, &decoded, u_in, dt, &mid);
        let slot = (self.current + 1) % 3;
        let (src, dst) = slots(&mut self.p, self.current, slot);
        linalg::propagate(&src.data.0, &jac, &mut dst.data.0);
        // The offsets' noise in metres, through the logistic's slope (decoded
        // already); the motors' at least the precision floor `κ P⁻ᵢᵢ`.
        let l = self.model.arm_length();
        let kappa = precision_floor::<S>();
        for k in 0..STATE_DIM {
            let noise = match k {
                index::OFFSET_X => self.q[k] / sq(floored_slope(l, decoded.slope[0])) * dt,
                index::OFFSET_Y => self.q[k] / sq(floored_slope(l, decoded.slope[1])) * dt,
                index::MOTOR..index::PARAMETERS => (self.q[k] * dt).max(kappa * dst[(k, k)]),
                _ => self.q[k] * dt,
            };
            dst[(k, k)] += noise;
        }
        let step = Step {
            u_in: *u_in,
            dt,
            mid,
        };
        (x, slot, decoded, step)
    }

    /// The measurement update of `x` with the covariance in slot `src`;
    /// commits on success. `step` is the prediction that led to `x`, if any.
    #[allow(clippy::too_many_arguments)]
    fn corrected(
        &mut self,
        x: StateVector<S>,
        decoded: &Decoded<S>,
        src: usize,
        gyro: &Vector3<S>,
        accel_z: S,
        cart: Option<CartKinematics<S>>,
        step: Option<Step<S>>,
    ) -> Result<UpdateReport<S>, EstimatorError> {
        let corr = self.correction(cart);
        let meas = self.model.measurement_decoded(&x, decoded, &corr);
        let mut h = [S::zero(); STATE_DIM];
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
        let nis = inn.whiten(&innovation).norm_squared();
        let nis = if nis.is_nan() {
            S::lit(f64::INFINITY)
        } else {
            nis
        };

        // Robust weighting: the motor and parameter rows of the gain shrink by
        // threshold/NIS; the body rates, which the gyro measures directly,
        // keep their full gain. The Joseph form gives the covariance of any gain.
        let threshold = self.threshold;
        let (decision, weight) = if nis > threshold {
            (GateDecision::Downweighted, threshold / nis)
        } else {
            (GateDecision::Accepted, S::one())
        };
        let mut kt = linalg::gain(&inn);
        let warming = self.warm.is_some();
        // Schmidt update while warming up: the motors and parameters are
        // "considered", not updated.
        let weight = if warming { S::zero() } else { weight };
        if weight < S::one() {
            for row in &mut kt {
                for v in &mut row[index::MOTOR..] {
                    *v *= weight;
                }
            }
        }
        // Frozen parameters are Schmidt "consider" states in every update: no
        // gain, so the Joseph form leaves their variance exactly as it was
        // and still updates their cross-covariances.
        for (k, frozen) in self.config.frozen.iter().enumerate() {
            if *frozen {
                for row in &mut kt {
                    row[index::PARAMETERS + k] = S::zero();
                }
            }
        }
        let mut x_new = x;
        for (j, v) in x_new.iter_mut().enumerate() {
            *v += kt[0][j] * innovation[0]
                + kt[1][j] * innovation[1]
                + kt[2][j] * innovation[2]
                + kt[3][j] * innovation[3];
        }
        let bounded = self.bound(&mut x_new);
        // A slot that is neither the committed covariance nor `src`.
        let slot = (0..3)
            .find(|s| *s != src && *s != self.current)
            .unwrap_or((src + 1) % 3);
        let (p, out) = slots(&mut self.p, src, slot);
        // The optimal gain (a full update, nothing frozen) in `f64` takes the
        // short form; every other gain, and every gain in `f32`, the Joseph
        // form (module docs).
        let optimal = weight == S::one() && !self.config.frozen.iter().any(|f| *f);
        if optimal && S::EPS.to_f64() < SHORT_FORM_BELOW_EPS {
            linalg::optimal_update(&p.data.0, &inn, &kt, &mut out.data.0);
        } else {
            linalg::joseph(&p.data.0, &inn, &kt, &mut out.data.0);
        }
        // The floor spares the frozen parameters: their variance is the
        // prior's, whatever its size.
        let floor = self.floor;
        for i in 0..STATE_DIM {
            let frozen = i >= index::PARAMETERS && self.config.frozen[i - index::PARAMETERS];
            if out[(i, i)] < floor && !frozen {
                out[(i, i)] = floor;
            }
        }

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
        self.set_cart(cart);
        self.pending = None;
        self.counts.updates += 1;
        match decision {
            GateDecision::Accepted => self.counts.accepted += 1,
            GateDecision::Downweighted => self.counts.downweighted += 1,
        }
        if bounded {
            self.counts.bounded += 1;
        }
        if warming {
            self.counts.warm_up += 1;
            self.warm_up(gyro, accel_z, &x, decoded, meas.predicted.w, step);
        }
        let report = UpdateReport {
            innovation,
            nis,
            decision,
        };
        self.last = Some(report);
        Ok(report)
    }

    /// Feeds the warm start with one sample (`x` the predicted state whose
    /// accelerometer prediction is `predicted_accel`) and hands over to the
    /// full filter once it is done.
    fn warm_up(
        &mut self,
        gyro: &Vector3<S>,
        accel_z: S,
        x: &StateVector<S>,
        decoded: &Decoded<S>,
        predicted_accel: S,
        step: Option<Step<S>>,
    ) {
        let Some(fit) = &mut self.warm else {
            return;
        };
        match step {
            None => fit.start(gyro),
            Some(step) => {
                // What the model adds to β_m Σ n_z f at the guesses (lever arm, cart).
                let motor = x.fixed_rows::<4>(index::MOTOR).into_owned();
                let extra = predicted_accel - decoded.beta_m * self.model.thrust_z(&motor);
                fit.push(&self.model, &step, gyro, accel_z, extra);
            }
        }
        if fit.done() {
            let solution = fit.solve(&self.model);
            self.warm = None;
            if let Some(solution) = solution {
                self.hand_over(&solution);
            }
        }
    }

    /// Starts the full filter from the warm start's `solution`: its parameters
    /// and variances (within the bounds), its motor states, the body rates as
    /// they are; no correlations. Frozen parameters keep their guess and
    /// their prior variance exactly.
    fn hand_over(&mut self, solution: &Solution<S>) {
        let p = &mut self.p[self.current];
        let omega = p
            .fixed_view::<3, 3>(index::OMEGA, index::OMEGA)
            .into_owned();
        let diagonal = p.diagonal();
        p.fill(S::zero());
        p.fixed_view_mut::<3, 3>(index::OMEGA, index::OMEGA)
            .copy_from(&omega);
        for i in 0..ROTOR_COUNT {
            self.x[index::MOTOR + i] = solution.motor[i];
            p[(index::MOTOR + i, index::MOTOR + i)] = sq(S::lit(MOTOR_STD_AFTER_WARM_START));
        }
        for k in 0..PARAMETER_COUNT {
            let i = index::PARAMETERS + k;
            if self.config.frozen[k] {
                p[(i, i)] = diagonal[i];
            } else {
                self.x[i] = solution.theta[k];
                p[(i, i)] = solution.variance[k];
            }
        }
        let mut x = self.x;
        self.bound(&mut x);
        self.x = x;
    }

    /// Keeps every parameter coordinate within its bounds; whether one acted.
    fn bound(&self, x: &mut StateVector<S>) -> bool {
        let mut acted = false;
        for (k, [lo, hi]) in self.bounds.iter().enumerate() {
            let v = &mut x[index::PARAMETERS + k];
            if *v < *lo {
                *v = *lo;
                acted = true;
            } else if *v > *hi {
                *v = *hi;
                acted = true;
            }
        }
        acted
    }
}

/// `κ = 64 ε` of the scalar `S` (`7.6e-6` in `f32`, `1.4e-14` in `f64`): the
/// smallest process noise of a motor state per step relative to its predicted
/// variance (see the module docs, "Numerics").
fn precision_floor<S: Real>() -> S {
    S::lit(64.0) * S::EPS
}

/// A shared and a mutable reference to two different covariance slots.
fn slots<S: Real>(
    p: &mut [Covariance<S>; 3],
    src: usize,
    dst: usize,
) -> (&Covariance<S>, &mut Covariance<S>) {
    if src < dst {
        let (a, b) = p.split_at_mut(dst);
        (&a[src], &mut b[0])
    } else {
        let (a, b) = p.split_at_mut(src);
        (&b[0], &mut a[dst])
    }
}

/// `∂(L tanh(ξ/2))/∂ξ`, never below `1e-9 L` so variances stay finite.
fn offset_slope<S: Real>(arm_length: S, xi: S) -> S {
    let half = S::lit(0.5);
    let t = (half * xi).tanh();
    floored_slope(arm_length, half * arm_length * (S::one() - t * t))
}

/// A slope of the offset logistic, never below `1e-9 L`.
fn floored_slope<S: Real>(arm_length: S, slope: S) -> S {
    slope.max(S::lit(1e-9) * arm_length)
}

/// Finite state; finite covariance with positive variances and correlations
/// within ±1.
fn check_cheap<S: Real>(x: &StateVector<S>, p: &Covariance<S>) -> Result<(), Divergence> {
    if !x.iter().fold(true, |ok, v| ok & v.is_finite()) {
        return Err(Divergence::NonFinite);
    }
    linalg::cheap_check(&p.data.0)
}

/// Positive definite: nalgebra's Cholesky factorisation succeeds (on a
/// covariance [`check_cheap`] found finite, so no pivot is infinite).
fn check_cholesky<S: Real>(p: &Covariance<S>) -> Result<(), Divergence> {
    if Cholesky::new(*p).is_some() {
        Ok(())
    } else {
        Err(Divergence::Covariance)
    }
}
