//! Filter settings: motor model, cart awareness, noise, gating, numerics.
//!
//! The thesis found `Q` and `P₀` "by trial and error" and took `R` from the
//! measured noise of a vehicle at rest (3.4). Here `R` is a MEMS IMU's noise
//! with some margin, and `Q` is kept small on the states the model predicts:
//! the filter is a direct (output-error) method, consistent in closed loop,
//! where fictitious process noise would make it a biased equation-error one
//! ([`ProcessNoise`], `docs/estimator.md`). The warm start, the robust
//! weighting and the bounds guard its start and its transients. The defaults
//! hold the truth within 3σ on flights of an independent simulator and of
//! quadcart's own closed loop (`docs/estimator.md`).
//!
//! Every density is per square root of a second, so the discrete process
//! noise of a step is `density² · dt` whatever the rate.

use nalgebra::Vector3;

use crate::error::EstimatorError;
use crate::parameters::{PARAMETER_COUNT, PARAMETER_NAMES};

/// Declares a settings table: a plain `Copy` struct of numbers that, with
/// the `serde` feature, reads and writes as a table whose fields are all
/// optional (absent ones keep [`Default`]) and unknown ones an error.
macro_rules! table {
    ($(#[$meta:meta])* pub struct $name:ident { $($body:tt)* }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[cfg_attr(
            feature = "serde",
            derive(serde::Serialize, serde::Deserialize),
            serde(default, deny_unknown_fields)
        )]
        pub struct $name { $($body)* }
    };
}

/// How the motor state and the rotor thrust relate (thesis (3.2) and (3.7)).
/// With the `serde` feature it reads and writes as `"exact"` or `"squared"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "lowercase")
)]
pub enum MotorModel {
    /// The motor state is the normalised speed `u` with the first-order lag
    /// `u̇ = (u_in − u)/τ` of the simulator and of the thesis' (2.22); the
    /// thrust is `u²`. Discretised exactly for a held command. The default:
    /// it is the model the vehicle actually follows (no bias, see
    /// `docs/estimator.md`).
    #[default]
    Exact,
    /// The thesis' simplification (3.7): the lag acts on the squared command,
    /// `ẇ = (u_in² − w)/τ`, and the thrust is `w`. Linear in the state, but it
    /// keeps only the static relation, so the identified `τ` is biased.
    Squared,
}

impl MotorModel {
    /// `"exact"` or `"squared"`.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::Exact => "exact",
            Self::Squared => "squared",
        }
    }

    /// The model called `name` (`"exact"` or `"squared"`).
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "exact" => Some(Self::Exact),
            "squared" => Some(Self::Squared),
            _ => None,
        }
    }
}

/// The lever-arm terms of the specific force at an accelerometer that sits at
/// `d = r_imu − c` from the centre of mass: `f_z = β_m Σ n_z f + [ω̇ × d]_z +
/// [ω × (ω × d)]_z`. With the `serde` feature it reads and writes as
/// `"none"`, `"centripetal"` or `"full"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "lowercase")
)]
pub enum LeverArm {
    /// The thesis' `β_m Σ f` only: right for an accelerometer at the centre of
    /// mass (simulators that report the specific force there).
    None,
    /// Adds the centripetal term `[ω × (ω × d)]_z = ω_z (ω·d) − |ω|² d_z`, a
    /// function of the well-measured rates whose mean (`−(ω_x² + ω_y²) d_z`)
    /// would otherwise bias `max_thrust_over_mass`.
    Centripetal,
    /// Adds also the tangential term `[ω̇ × d]_z` with the model's `ω̇`: the
    /// exact specific force at the accelerometer. The default: with the
    /// centre of mass a few centimetres from the IMU, the tangential term of
    /// a doublet reaches tenths of m/s², correlated with the excitation, and
    /// left out it biases `max_thrust_over_mass` (`docs/estimator.md`). (It
    /// makes the accelerometer see every torque parameter times the offset,
    /// which from guesses far off once destabilised the start; the warm start
    /// now hands the filter a start near the truth.)
    #[default]
    Full,
}

impl LeverArm {
    /// `"none"`, `"centripetal"` or `"full"`.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Centripetal => "centripetal",
            Self::Full => "full",
        }
    }

    /// The option called `name` (`"none"`, `"centripetal"` or `"full"`).
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "none" => Some(Self::None),
            "centripetal" => Some(Self::Centripetal),
            "full" => Some(Self::Full),
            _ => None,
        }
    }
}

table! {
    /// Process noise `Q`: white-noise densities driving each state, per √s.
    ///
    /// The filter is a direct (output-error) method: the body rates and the motor
    /// states are predicted through the model from the commands, and the noise on
    /// them is kept small on purpose. Any "fictitious" process noise on a state
    /// the model predicts (the rates, the motors, or a random walk of the
    /// centre-of-mass offset, which acts as an integrated torque noise) lets the
    /// filter follow the gyro instead of the model, which turns it into an
    /// equation-error estimator; in closed loop the commands react to the gyro
    /// noise and such an estimator is biased (`docs/estimator.md`).
    ///
    /// The parameters are random walks (thesis (3.12)-(3.13) with noise): their
    /// densities are in the filter's coordinates, so for the positive parameters a
    /// density `σ` is a relative drift of `σ √t` (`σ = 1e-3` allows 0.1 % over a
    /// second, the order of a battery's sag). The offsets' density is in metres
    /// and mapped to the logistic coordinate through its slope at the current
    /// estimate.
    pub struct ProcessNoise {
        /// Unmodelled angular acceleration, rad/s/√s. Default `1e-4`.
        pub omega: f64,
        /// Motor states, normalised speed (or its square for
        /// [`MotorModel::Squared`]) per √s. Default `1e-5`. Over a step the
        /// filter adds at least its precision floor, `64 ε` of its scalar
        /// times the motor's variance, which only `f32` reaches (see
        /// [`crate::ekf`], "Numerics").
        pub motor: f64,
        /// `ln max_thrust_over_mass`, 1/√s. Default `1e-3`.
        pub max_thrust_over_mass: f64,
        /// `ln max_thrust_over_ixx`, `ln max_thrust_over_iyy` and
        /// `ln max_thrust_over_izz`, 1/√s. Default `1e-3`.
        pub max_thrust_over_inertia: f64,
        /// `ln max_torque_over_izz`, 1/√s. Default `1e-3`.
        pub max_torque_over_izz: f64,
        /// `cog_offset_x` and `cog_offset_y`, m/√s. Default `1e-7`.
        pub cog_offset: f64,
        /// `ln motor_time_constant`, 1/√s. Default `1e-3`.
        pub motor_time_constant: f64,
    }
}

impl Default for ProcessNoise {
    fn default() -> Self {
        Self {
            omega: 1e-4,
            motor: 1e-5,
            max_thrust_over_mass: 1e-3,
            max_thrust_over_inertia: 1e-3,
            max_torque_over_izz: 1e-3,
            cog_offset: 1e-7,
            motor_time_constant: 1e-3,
        }
    }
}

table! {
    /// Measurement noise `R` (diagonal).
    pub struct MeasurementNoise {
        /// Standard deviation of one gyro sample per axis, rad/s. Default `3e-3`
        /// (the default IMU's 2.2e-3 rad/s plus model mismatch).
        pub gyro_std: f64,
        /// Standard deviation of one body-z accelerometer sample, m/s². Default
        /// `0.1`: a MEMS accelerometer's 0.03–0.05 m/s² at 200 Hz plus margin for
        /// vibration and unmodelled aerodynamics.
        pub accel_std: f64,
    }
}

impl Default for MeasurementNoise {
    fn default() -> Self {
        Self {
            gyro_std: 3e-3,
            accel_std: 0.1,
        }
    }
}

table! {
    /// Initial standard deviations `P₀` (diagonal) around the initial state.
    pub struct InitialStd {
        /// Body rates, rad/s. Default `0.1`.
        pub omega: f64,
        /// Motor states, normalised. Default `0.05`.
        pub motor: f64,
        /// `ln max_thrust_over_mass` (relative). Default `0.7` (a factor of two is
        /// one standard deviation).
        pub max_thrust_over_mass: f64,
        /// `ln max_thrust_over_ixx`, `ln max_thrust_over_iyy`,
        /// `ln max_thrust_over_izz` (relative). Default `0.7`.
        pub max_thrust_over_inertia: f64,
        /// `ln max_torque_over_izz` (relative). Default `0.7`.
        pub max_torque_over_izz: f64,
        /// `cog_offset_x`, `cog_offset_y`, m, mapped to the logistic coordinate
        /// through its slope at the initial guess. Default `0.03`.
        pub cog_offset: f64,
        /// `ln motor_time_constant` (relative). Default `0.7`.
        pub motor_time_constant: f64,
    }
}

impl Default for InitialStd {
    fn default() -> Self {
        Self {
            omega: 0.1,
            motor: 0.05,
            max_thrust_over_mass: 0.7,
            max_thrust_over_inertia: 0.7,
            max_torque_over_izz: 0.7,
            cog_offset: 0.03,
            motor_time_constant: 0.7,
        }
    }
}

table! {
    /// Robust weighting of large innovations on the normalised innovation squared
    /// `NIS = νᵀ S⁻¹ ν` (χ² with 4 degrees of freedom for a consistent filter).
    ///
    /// An update whose NIS exceeds `nis_threshold` is not rejected but applied
    /// with the motor and parameter rows of its gain scaled by
    /// `nis_threshold / NIS` (a Huber-type weight; the body rates, which the gyro
    /// measures directly, keep their full gain so the filter never loses track of
    /// them). The step of the parameters is then at most `√nis_threshold`
    /// standard deviations, their covariance shrinks by less than a full update
    /// would (the Joseph form gives the covariance of any gain), and there is no
    /// lockout: a burst of outliers, a saturated stretch or a real change of the
    /// vehicle moves the estimates by a bounded amount per sample and never
    /// collapses the covariance.
    pub struct Gating {
        /// NIS above which an update is downweighted. Default `30` (a consistent
        /// filter exceeds it with probability 5e-6); `f64::INFINITY` applies every
        /// update in full.
        pub nis_threshold: f64,
    }
}

impl Default for Gating {
    fn default() -> Self {
        Self {
            nis_threshold: 30.0,
        }
    }
}

table! {
    /// The warm start: an equation-error least-squares fit over the first seconds
    /// of data gives the filter its starting point (see [`crate::warm_start`]).
    ///
    /// Until it is done the filter only tracks the body rates; the parameters and
    /// their covariance stay at the guesses, so [`crate::ParameterEkf::estimate`]
    /// reports the guesses with their initial standard deviations.
    pub struct WarmStart {
        /// Seconds of data the fit uses once the motors have settled. Default
        /// `2`; `0` disables the warm start (the filter starts from the guesses).
        pub duration: f64,
        /// Motor settling before the data count, in time constants of the slowest
        /// `τ` candidate: the unknown initial motor state has decayed by
        /// `e^{−settle}` for it and by `e^{−settle · span}` for the guess. Default
        /// `2` (a longer wait loses the excitation of a start transient, which on
        /// a hovering flight may be all there is).
        pub settle: f64,
        /// The `τ` candidates span `[τ₀/span, τ₀·span]` around the guess `τ₀`.
        /// Default `3`.
        pub span: f64,
        /// Factor on the fit's variances when the filter takes them: the
        /// equation error is biased in closed loop. Default `9` (3σ of the fit is
        /// 1σ of the filter).
        pub inflation: f64,
        /// Smallest relative standard deviation the filter starts a positive
        /// parameter with. Default `0.05`.
        pub relative_floor: f64,
        /// Smallest standard deviation the filter starts an offset with, m.
        /// Default `0.003`.
        pub offset_floor: f64,
    }
}

impl Default for WarmStart {
    fn default() -> Self {
        Self {
            duration: 2.0,
            settle: 2.0,
            span: 3.0,
            inflation: 9.0,
            relative_floor: 0.05,
            offset_floor: 0.003,
        }
    }
}

table! {
    /// Physical bounds on the estimates: after every update a positive parameter
    /// is kept within a factor `factor` of its guess and the motor time constant
    /// within `[min_time_constant, max_time_constant]`; each time a bound acts it
    /// is counted ([`crate::Counts::bounded`]). The offsets are bounded by the
    /// rotor disc already (their logistic coordinate).
    pub struct Bounds {
        /// Largest factor between an estimate and its guess. Default `10`.
        pub factor: f64,
        /// s. Default `1e-3`.
        pub min_time_constant: f64,
        /// s. Default `2`.
        pub max_time_constant: f64,
    }
}

impl Default for Bounds {
    fn default() -> Self {
        Self {
            factor: 10.0,
            min_time_constant: 1e-3,
            max_time_constant: 2.0,
        }
    }
}

table! {
    /// Everything that configures a [`crate::ParameterEkf`].
    ///
    /// With the `serde` feature it reads and writes as a table of these fields,
    /// each optional (absent ones keep their defaults) and unknown ones an error;
    /// `frozen` is a list of parameter names and `imu_position` `[x, y, z]`. A
    /// deserialised configuration still wants [`EkfConfig::validate`].
    pub struct EkfConfig {
        /// Motor model, [`MotorModel::Exact`] by default.
        pub motor_model: MotorModel,
        /// Cart-aware mode: the cart angle is an input, the parameters refer to
        /// the vehicle with its cart at angle 0, and the known change of centre of
        /// mass and inertia with the angle (from the vehicle description) is
        /// applied. Off by default: the parameters are those of the vehicle as it
        /// flies. Without a cart both modes are the same.
        pub cart_aware: bool,
        /// Process noise `Q`.
        #[cfg_attr(feature = "serde", serde(deserialize_with = "table::deserialize"))]
        pub process_noise: ProcessNoise,
        /// Measurement noise `R`.
        #[cfg_attr(feature = "serde", serde(deserialize_with = "table::deserialize"))]
        pub measurement_noise: MeasurementNoise,
        /// Initial standard deviations `P₀`.
        #[cfg_attr(feature = "serde", serde(deserialize_with = "table::deserialize"))]
        pub initial_std: InitialStd,
        /// Robust weighting of large innovations.
        #[cfg_attr(feature = "serde", serde(deserialize_with = "table::deserialize"))]
        pub gating: Gating,
        /// The warm start.
        #[cfg_attr(feature = "serde", serde(deserialize_with = "table::deserialize"))]
        pub warm_start: WarmStart,
        /// Physical bounds on the estimates.
        #[cfg_attr(feature = "serde", serde(deserialize_with = "table::deserialize"))]
        pub bounds: Bounds,
        /// The parameters the filter does not estimate, in [`PARAMETER_NAMES`]
        /// order ([`EkfConfig::frozen_from_names`] builds it from names). A
        /// frozen parameter is a Schmidt "consider" state: its rows of every
        /// gain are zero and its process noise is zero, so it keeps its initial
        /// guess and exactly its initial variance ([`InitialStd`], in the
        /// filter's coordinates) for the whole run, and the Joseph form still
        /// carries its cross-covariances, so its uncertainty widens the others'
        /// instead of being taken as certainty. The warm start fits the others
        /// with it held at the guess and leaves it there; no bound ever acts on
        /// it; the covariance floor does not touch it. For parameters the data
        /// cannot identify: from motor commands logged at 10 Hz (PX4) the motor
        /// time constant and the torque parameters are not identifiable, the
        /// hover balance `max_thrust_over_mass` is. Default: nothing frozen.
        #[cfg_attr(feature = "serde", serde(with = "frozen_names"))]
        pub frozen: [bool; PARAMETER_COUNT],
        /// Lower bound on every diagonal element of the covariance, in the
        /// state's units squared (rad²/s², normalised speed², ln² and logistic
        /// units²). Keeps the filter from collapsing into overconfidence after a
        /// long run. Default `1e-12`.
        pub covariance_floor: f64,
        /// Model the gyroscopic term `−I⁻¹ (ω × I ω)`, which the thesis
        /// neglects (3.1). With the parameters it reads
        /// `−C B (ω × B⁻¹ C⁻¹ ω)`, `B = diag(β_x, β_y, β_z)`, so it needs no
        /// further parameter (with untilted rotors `β_z` stays at its guess). On
        /// the *Prometheus*, whose cart makes `I_yy` twice `I_xx`, neglecting it
        /// biases `max_torque_over_izz` by about 4 % (see `docs/estimator.md`).
        /// Default `true`.
        pub gyroscopic: bool,
        /// Where the accelerometer sits in the body frame, m. Default the
        /// frame's origin.
        pub imu_position: Vector3<f64>,
        /// Which lever-arm terms of an accelerometer away from the centre of mass
        /// the predicted specific force includes. Default [`LeverArm::Full`].
        pub lever_arm: LeverArm,
        /// Every this many updates the whole covariance is checked by a Cholesky
        /// factorisation (its cost: `docs/benchmarks.md`). Every update already checks, in
        /// `O(n²)`, that the covariance is finite with positive variances and
        /// correlations within ±1, and factorises the innovation covariance `S`;
        /// and in exact arithmetic the Joseph update of a positive definite `P⁻`
        /// with `R > 0` is positive definite, so the periodic factorisation only
        /// guards against rounding. `1` checks every update, `0` never.
        /// Default `16`.
        pub full_check_interval: u32,
    }
}

impl Default for EkfConfig {
    fn default() -> Self {
        Self {
            motor_model: MotorModel::Exact,
            cart_aware: false,
            process_noise: ProcessNoise::default(),
            measurement_noise: MeasurementNoise::default(),
            initial_std: InitialStd::default(),
            gating: Gating::default(),
            warm_start: WarmStart::default(),
            bounds: Bounds::default(),
            frozen: [false; PARAMETER_COUNT],
            covariance_floor: 1e-12,
            gyroscopic: true,
            imu_position: Vector3::zeros(),
            lever_arm: LeverArm::Full,
            full_check_interval: 16,
        }
    }
}

/// The largest noise density or standard deviation a configuration may give
/// (in its field's units: rad/s, m/s², m, or the relative units of a
/// parameter's logarithm). A standard deviation of `e^1000` on a logarithm
/// is no statement about a vehicle, and far larger ones overflow the
/// variance (`1e300` squared is infinite) and turn the covariance into NaN.
pub const MAX_STD: f64 = 1e3;

fn at_most(value: f64, argument: &'static str) -> Result<(), EstimatorError> {
    if value > MAX_STD {
        return Err(EstimatorError::AboveMaximum {
            argument,
            value,
            bound: MAX_STD,
        });
    }
    Ok(())
}

fn non_negative(value: f64, argument: &'static str) -> Result<(), EstimatorError> {
    if !value.is_finite() {
        return Err(EstimatorError::NonFinite { argument });
    }
    if value < 0.0 {
        return Err(EstimatorError::Negative { argument, value });
    }
    Ok(())
}

fn positive(value: f64, argument: &'static str) -> Result<(), EstimatorError> {
    if !value.is_finite() {
        return Err(EstimatorError::NonFinite { argument });
    }
    if value <= 0.0 {
        return Err(EstimatorError::NonPositive { argument, value });
    }
    Ok(())
}

/// A noise density: finite, not negative, at most [`MAX_STD`]. This and
/// [`std_dev`] are never inlined: [`EkfConfig::validate`] checks sixteen
/// settings with them, and a copy of each check per setting took 2 kB of a
/// flight controller's flash.
#[inline(never)]
fn density(value: f64, argument: &'static str) -> Result<(), EstimatorError> {
    non_negative(value, argument)?;
    at_most(value, argument)
}

/// A standard deviation: finite, positive, at most [`MAX_STD`].
#[inline(never)]
fn std_dev(value: f64, argument: &'static str) -> Result<(), EstimatorError> {
    positive(value, argument)?;
    at_most(value, argument)
}

fn above(value: f64, bound: f64, argument: &'static str) -> Result<(), EstimatorError> {
    if !value.is_finite() {
        return Err(EstimatorError::NonFinite { argument });
    }
    if value <= bound {
        return Err(EstimatorError::NotAbove {
            argument,
            value,
            bound,
        });
    }
    Ok(())
}

impl EkfConfig {
    /// The [`EkfConfig::frozen`] mask that freezes the parameters called
    /// `names` (each one of [`PARAMETER_NAMES`], in any order; a repeated name
    /// is the same as one).
    ///
    /// ```
    /// use quadcart_estimator::EkfConfig;
    ///
    /// let frozen = EkfConfig::frozen_from_names(&["motor_time_constant", "max_torque_over_izz"])?;
    /// assert_eq!(frozen, [false, false, false, true, false, false, true, false]);
    /// # Ok::<(), quadcart_estimator::EstimatorError>(())
    /// ```
    ///
    /// # Errors
    /// [`EstimatorError::UnknownParameter`] naming `frozen` and the position
    /// of the first name that is not a parameter name.
    pub fn frozen_from_names(names: &[&str]) -> Result<[bool; PARAMETER_COUNT], EstimatorError> {
        let mut frozen = [false; PARAMETER_COUNT];
        for (position, name) in names.iter().enumerate() {
            let k = PARAMETER_NAMES.iter().position(|n| n == name).ok_or(
                EstimatorError::UnknownParameter {
                    argument: "frozen",
                    position,
                },
            )?;
            frozen[k] = true;
        }
        Ok(frozen)
    }

    /// Checks every number.
    ///
    /// # Errors
    /// [`EstimatorError::NonFinite`], [`EstimatorError::Negative`],
    /// [`EstimatorError::NonPositive`] or [`EstimatorError::AboveMaximum`]
    /// naming the field: process noise must be finite and non-negative,
    /// measurement noise and initial standard deviations finite and positive,
    /// all of them at most [`MAX_STD`], the NIS threshold positive (infinity
    /// allowed), the floor finite and non-negative, the IMU position finite.
    pub fn validate(&self) -> Result<(), EstimatorError> {
        let q = &self.process_noise;
        density(q.omega, "process_noise.omega")?;
        density(q.motor, "process_noise.motor")?;
        density(q.max_thrust_over_mass, "process_noise.max_thrust_over_mass")?;
        density(
            q.max_thrust_over_inertia,
            "process_noise.max_thrust_over_inertia",
        )?;
        density(q.max_torque_over_izz, "process_noise.max_torque_over_izz")?;
        density(q.cog_offset, "process_noise.cog_offset")?;
        density(q.motor_time_constant, "process_noise.motor_time_constant")?;
        let r = &self.measurement_noise;
        std_dev(r.gyro_std, "measurement_noise.gyro_std")?;
        std_dev(r.accel_std, "measurement_noise.accel_std")?;
        let p = &self.initial_std;
        std_dev(p.omega, "initial_std.omega")?;
        std_dev(p.motor, "initial_std.motor")?;
        std_dev(p.max_thrust_over_mass, "initial_std.max_thrust_over_mass")?;
        std_dev(
            p.max_thrust_over_inertia,
            "initial_std.max_thrust_over_inertia",
        )?;
        std_dev(p.max_torque_over_izz, "initial_std.max_torque_over_izz")?;
        std_dev(p.cog_offset, "initial_std.cog_offset")?;
        std_dev(p.motor_time_constant, "initial_std.motor_time_constant")?;
        let threshold = self.gating.nis_threshold;
        if threshold.is_nan() {
            return Err(EstimatorError::NonFinite {
                argument: "gating.nis_threshold",
            });
        }
        if threshold <= 0.0 {
            return Err(EstimatorError::NonPositive {
                argument: "gating.nis_threshold",
                value: threshold,
            });
        }
        let w = &self.warm_start;
        non_negative(w.duration, "warm_start.duration")?;
        non_negative(w.settle, "warm_start.settle")?;
        above(w.span, 1.0, "warm_start.span")?;
        positive(w.inflation, "warm_start.inflation")?;
        positive(w.relative_floor, "warm_start.relative_floor")?;
        positive(w.offset_floor, "warm_start.offset_floor")?;
        let b = &self.bounds;
        above(b.factor, 1.0, "bounds.factor")?;
        positive(b.min_time_constant, "bounds.min_time_constant")?;
        if !b.max_time_constant.is_finite() {
            return Err(EstimatorError::NonFinite {
                argument: "bounds.max_time_constant",
            });
        }
        if b.max_time_constant <= b.min_time_constant {
            return Err(EstimatorError::NotAboveField {
                argument: "bounds.max_time_constant",
                value: b.max_time_constant,
                other: "bounds.min_time_constant",
                bound: b.min_time_constant,
            });
        }
        non_negative(self.covariance_floor, "covariance_floor")?;
        if !self.imu_position.iter().all(|x| x.is_finite()) {
            return Err(EstimatorError::NonFinite {
                argument: "imu_position",
            });
        }
        Ok(())
    }
}

/// `frozen` as the names of the frozen parameters, in [`PARAMETER_NAMES`]
/// order (the same mask as [`EkfConfig::frozen_from_names`] builds).
#[cfg(feature = "serde")]
mod frozen_names {
    use serde::de::{Deserializer, Error, SeqAccess, Visitor};
    use serde::ser::{SerializeSeq, Serializer};

    use super::{PARAMETER_COUNT, PARAMETER_NAMES};

    pub(super) fn serialize<S: Serializer>(
        frozen: &[bool; PARAMETER_COUNT],
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        let count = frozen.iter().filter(|f| **f).count();
        let mut seq = serializer.serialize_seq(Some(count))?;
        for (name, _) in PARAMETER_NAMES.iter().zip(frozen).filter(|(_, f)| **f) {
            seq.serialize_element(name)?;
        }
        seq.end()
    }

    struct Names;

    impl<'de> Visitor<'de> for Names {
        type Value = [bool; PARAMETER_COUNT];

        fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            f.write_str("a list of parameter names")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            let mut frozen = [false; PARAMETER_COUNT];
            while let Some(Index(k)) = seq.next_element()? {
                frozen[k] = true;
            }
            Ok(frozen)
        }
    }

    /// A parameter name read as its index in [`PARAMETER_NAMES`] (from a
    /// borrowed or a transient string alike, so without `alloc`).
    struct Index(usize);

    impl<'de> serde::Deserialize<'de> for Index {
        fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
            deserializer.deserialize_str(IndexVisitor)
        }
    }

    struct IndexVisitor;

    impl Visitor<'_> for IndexVisitor {
        type Value = Index;

        fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            f.write_str("a parameter name")
        }

        fn visit_str<E: Error>(self, name: &str) -> Result<Index, E> {
            PARAMETER_NAMES
                .iter()
                .position(|n| *n == name)
                .map(Index)
                .ok_or_else(|| E::unknown_variant(name, &PARAMETER_NAMES))
        }
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<[bool; PARAMETER_COUNT], D::Error> {
        deserializer.deserialize_seq(Names)
    }
}

/// A nested table of [`EkfConfig`] (`process_noise = { omega = 1e-4 }`) read
/// as a map only: serde's derive would also take a list, positionally
/// (`process_noise = [1e-4]`), which neither a file nor a dict ever means.
#[cfg(feature = "serde")]
mod table {
    use serde::de::{Deserialize, Deserializer, Visitor};

    pub(super) fn deserialize<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
        deserializer: D,
    ) -> Result<T, D::Error> {
        T::deserialize(MapOnly(deserializer))
    }

    /// Forwards everything to the wrapped deserializer, a struct as a map.
    struct MapOnly<D>(D);

    impl<'de, D: Deserializer<'de>> Deserializer<'de> for MapOnly<D> {
        type Error = D::Error;

        fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, D::Error> {
            self.0.deserialize_any(visitor)
        }

        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _name: &'static str,
            _fields: &'static [&'static str],
            visitor: V,
        ) -> Result<V::Value, D::Error> {
            self.0.deserialize_map(visitor)
        }

        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
            bytes byte_buf option unit unit_struct newtype_struct seq tuple
            tuple_struct map enum identifier ignored_any
        }
    }
}
