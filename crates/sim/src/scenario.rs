//! What to simulate: the scenario, one serde schema shared by the TOML file,
//! the Python dict and the Rust API (documented field by field in
//! `docs/scenario.md`).
//!
//! Every section has defaults, so [`Scenario::default_mission`] (the embedded
//! `scenarios/default.toml`) and a file that only lists waypoints both work.
//! Unknown fields are rejected: a typo never silently falls back to a default.
//! [`Scenario::validate`] checks every number before anything runs and names
//! the field (`controller.gains.position.damping`), so a bad scenario never
//! gives a partial run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use quadcart_core::cart::{CartProfile, InertiaTable};
use quadcart_core::dynamics::CartCoupling;
use quadcart_core::error::Sig;
use quadcart_core::sensors::ImuConfig;
use quadcart_core::vehicle::{Body, Rotor, Vehicle, VehicleConfig, toml_error_line};
use quadcart_estimator::{EkfConfig, PARAMETER_NAMES, Parameters};
use quadcart_planner::{CorridorMode, PlanError, PlanRequest};
use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// The embedded default scenario: the *Prometheus* exploring a cave-like space.
pub const DEFAULT_SCENARIO: &str = include_str!("../scenarios/default.toml");

/// A complete closed-loop simulation: vehicle, mission, sensors, estimator,
/// controller, rates, seed and duration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A short name, shown in summaries and logs.
    #[serde(default = "default_name")]
    pub name: String,
    /// Seed of the random number generator (IMU noise); the same seed gives
    /// bit-identical flights.
    #[serde(default)]
    pub seed: u64,
    /// Simulated time, s; by default the trajectory's duration plus
    /// [`Scenario::settle`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
    /// Hover time after the trajectory ends when `duration` is not given, s.
    #[serde(default = "default_settle")]
    pub settle: f64,
    /// The vehicle that flies (the truth).
    #[serde(default)]
    pub vehicle: VehicleSpec,
    /// The mission: waypoints and how to plan through them.
    pub trajectory: TrajectorySpec,
    /// How the cart moves on its ring.
    #[serde(default)]
    pub cart: CartProfile,
    /// The IMU.
    #[serde(default)]
    pub imu: ImuConfig,
    /// The parameter-identification EKF.
    #[serde(default)]
    pub estimator: EstimatorSpec,
    /// The tracking controller.
    #[serde(default)]
    pub controller: ControllerSpec,
    /// Subsystem rates.
    #[serde(default)]
    pub rates: Rates,
    /// The physics model.
    #[serde(default)]
    pub physics: PhysicsSpec,
    /// What the MCAP log records (used by the `quadcart` command).
    #[serde(default)]
    pub logging: LoggingSpec,
    /// A Monte-Carlo campaign on this scenario (`quadcart sweep`,
    /// `quadcart.sweep`; `docs/sweeps.md`); a single flight ignores it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<crate::sweep::SweepSpec>,
}

fn default_name() -> String {
    "scenario".to_owned()
}

fn default_settle() -> f64 {
    2.0
}

/// Which vehicle: a preset, a vehicle TOML file, or an inline description
/// (the tables of the vehicle file, `docs/vehicle.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    /// `"prometheus"` (the default when nothing else is given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// A vehicle TOML file, relative to the scenario file's directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<PathBuf>,
    /// Inline: the frame without the cart.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body: Option<quadcart_core::vehicle::BodyConfig>,
    /// Inline: the four rotors.
    #[serde(default, rename = "rotor", skip_serializing_if = "Option::is_none")]
    pub rotors: Option<Vec<quadcart_core::vehicle::RotorConfig>>,
    /// Inline: the cart and its ring.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cart: Option<quadcart_core::vehicle::CartConfig>,
}

impl VehicleSpec {
    /// The vehicle this section describes; `base` resolves a relative `path`.
    ///
    /// # Errors
    /// [`SimError::Scenario`] when more than one kind is given, the preset is
    /// unknown, the file cannot be read, or the description is invalid.
    pub fn resolve(&self, base: Option<&Path>) -> Result<Vehicle, SimError> {
        let inline = self.body.is_some() || self.rotors.is_some() || self.cart.is_some();
        let kinds = usize::from(self.preset.is_some())
            + usize::from(self.path.is_some())
            + usize::from(inline);
        if kinds > 1 {
            return Err(SimError::scenario(
                "vehicle",
                "give one of `preset`, `path` or the inline tables `body`/`rotor`/`cart`",
            ));
        }
        if let Some(path) = &self.path {
            let full = match base {
                Some(dir) if path.is_relative() => dir.join(path),
                _ => path.clone(),
            };
            return Vehicle::from_toml_file(&full)
                .map_err(|e| SimError::scenario("vehicle.path", e.to_string()));
        }
        if inline {
            let (Some(body), Some(rotors)) = (&self.body, &self.rotors) else {
                return Err(SimError::scenario(
                    "vehicle",
                    "an inline vehicle needs `body` and four `rotor` tables",
                ));
            };
            let config = VehicleConfig {
                body: body.clone(),
                rotors: rotors.clone(),
                cart: self.cart.clone(),
            };
            return Vehicle::try_from(&config).map_err(|e| SimError::scenario_core("vehicle", &e));
        }
        match self.preset.as_deref().unwrap_or("prometheus") {
            "prometheus" => Ok(Vehicle::prometheus()),
            other => Err(SimError::scenario(
                "vehicle.preset",
                format!("unknown preset \"{other}\", expected \"prometheus\""),
            )),
        }
    }
}

/// How the yaw is planned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum YawSpec {
    /// `"follow"`: face the direction of travel of each segment; `"zero"`:
    /// hold yaw 0.
    Mode(YawMode),
    /// One yaw per waypoint, rad.
    Angles(Vec<f64>),
}

/// Named yaw policies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum YawMode {
    /// Face the direction of travel (the heading of each segment's chord).
    Follow,
    /// Hold yaw 0.
    Zero,
}

/// A corridor on one segment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorridorSpec {
    /// Segment index (0 is from waypoint 0 to waypoint 1).
    pub segment: usize,
    /// Half-width on the ∞-norm of the offset from the segment line, m.
    pub width: f64,
}

/// The mission: waypoints and the planner's settings (`quadcart-planner`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
    /// Waypoints of the combined centre of mass, world frame (z up), m.
    pub waypoints: Vec<[f64; 3]>,
    /// Segment durations, s; allocated from the speed limits when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub durations: Option<Vec<f64>>,
    /// Yaw: `"follow"` (default), `"zero"`, or one angle per waypoint (rad).
    #[serde(default = "default_yaw")]
    pub yaw: YawSpec,
    /// Corridors on chosen segments.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub corridors: Vec<CorridorSpec>,
    /// `"sampled"` (the thesis, default) or `"guaranteed"`.
    #[serde(default)]
    pub corridor_mode: CorridorMode,
    /// Interior samples per constrained segment (sampled mode).
    #[serde(default = "default_corridor_samples")]
    pub corridor_samples: usize,
    /// Speed limit for time allocation, m/s; [`DEFAULT_MAX_SPEED`] when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f64>,
    /// Acceleration limit for time allocation, m/s²;
    /// [`DEFAULT_MAX_ACCELERATION`] when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_acceleration: Option<f64>,
    /// The minimised derivative (4: snap).
    #[serde(default = "default_derivative")]
    pub derivative: usize,
    /// Polynomial degree.
    #[serde(default = "default_degree")]
    pub degree: usize,
}

/// The speed limit of the time allocation when a scenario gives none, m/s:
/// the default scenario's, a brisk indoor pace for the Prometheus.
pub const DEFAULT_MAX_SPEED: f64 = 2.0;

/// The acceleration limit of the time allocation when a scenario gives none,
/// m/s²: the default scenario's, a quarter of g (tilts of about 14°).
pub const DEFAULT_MAX_ACCELERATION: f64 = 2.5;

fn default_yaw() -> YawSpec {
    YawSpec::Mode(YawMode::Follow)
}

fn default_corridor_samples() -> usize {
    10
}

fn default_derivative() -> usize {
    4
}

fn default_degree() -> usize {
    7
}

impl TrajectorySpec {
    /// The planner request: waypoints, durations or limits (the defaults
    /// [`DEFAULT_MAX_SPEED`] and [`DEFAULT_MAX_ACCELERATION`] where absent),
    /// corridors and the yaw of every waypoint.
    ///
    /// # Errors
    /// [`SimError::Scenario`] for non-finite waypoints, a corridor on a
    /// segment that does not exist, a wrong number of yaw angles or an unknown
    /// corridor mode.
    pub fn request(&self) -> Result<PlanRequest, SimError> {
        let waypoints: Vec<Vector3<f64>> =
            self.waypoints.iter().map(|w| Vector3::from(*w)).collect();
        let yaw = match &self.yaw {
            YawSpec::Mode(YawMode::Zero) => vec![0.0; waypoints.len()],
            YawSpec::Mode(YawMode::Follow) => quadcart_planner::yaw::follow(&waypoints),
            YawSpec::Angles(angles) => angles.clone(),
        };
        let mut request = PlanRequest {
            corridor: self.corridor_widths(waypoints.len().saturating_sub(1))?,
            waypoints,
            durations: self.durations.clone(),
            derivative: self.derivative,
            degree: self.degree,
            corridor_samples: self.corridor_samples,
            corridor_mode: self.corridor_mode,
            yaw: Some(yaw),
            max_speed: Some(self.max_speed.unwrap_or(DEFAULT_MAX_SPEED)),
            max_acceleration: Some(self.max_acceleration.unwrap_or(DEFAULT_MAX_ACCELERATION)),
            ..PlanRequest::default()
        };
        request.start = quadcart_planner::EndConditions::rest(self.derivative);
        request.end = quadcart_planner::EndConditions::rest(self.derivative);
        request.validate().map_err(|e| self.planner_error(e))?;
        Ok(request)
    }

    /// The planner's per-segment widths from the list of corridors (`None`
    /// without any): what only the list form can get wrong is checked here,
    /// a segment that does not exist or that has two entries, an infinite
    /// width (the planner's "no corridor"); the widths' range is
    /// [`PlanRequest::validate`]'s.
    fn corridor_widths(&self, segments: usize) -> Result<Option<Vec<f64>>, SimError> {
        if self.corridors.is_empty() || segments == 0 {
            return Ok(None);
        }
        let mut widths = vec![f64::INFINITY; segments];
        let mut given = vec![false; segments];
        for (i, c) in self.corridors.iter().enumerate() {
            if c.segment >= segments {
                return Err(SimError::scenario(
                    format!("trajectory.corridors[{i}].segment"),
                    format!(
                        "the {} `trajectory.waypoints` make {segments} segments (0 to {}), got {}",
                        segments + 1,
                        segments - 1,
                        c.segment
                    ),
                ));
            }
            if given[c.segment] {
                return Err(SimError::scenario(
                    format!("trajectory.corridors[{i}].segment"),
                    format!(
                        "segment {} already has a corridor (one entry per segment)",
                        c.segment
                    ),
                ));
            }
            if c.width.is_infinite() {
                return Err(SimError::scenario(
                    format!("trajectory.corridors[{i}].width"),
                    "must be finite (a segment without a corridor is left out of the list)",
                ));
            }
            given[c.segment] = true;
            widths[c.segment] = c.width;
        }
        Ok(Some(widths))
    }

    /// A planner's validation error in the scenario's terms: `waypoints[3]`
    /// is `trajectory.waypoints[3]`, the width of segment `s` (`corridor[s]`)
    /// is that of the entry of `trajectory.corridors` that names `s`.
    fn planner_error(&self, error: PlanError) -> SimError {
        let PlanError::InvalidInput { field, reason } = error else {
            return SimError::scenario("trajectory", error.to_string());
        };
        let entry = field
            .strip_prefix("corridor[")
            .and_then(|rest| rest.strip_suffix(']'))
            .and_then(|segment| segment.parse::<usize>().ok())
            .and_then(|segment| self.corridors.iter().position(|c| c.segment == segment));
        match entry {
            Some(k) => SimError::scenario(format!("trajectory.corridors[{k}].width"), reason),
            None => SimError::scenario(format!("trajectory.{field}"), reason),
        }
    }
}

/// Checks the cart's profile, naming the `cart` section.
///
/// # Errors
/// [`SimError::Scenario`] for non-finite numbers, a sweep with equal ends or
/// a non-positive sweep rate.
pub fn cart_profile(profile: &CartProfile) -> Result<CartProfile, SimError> {
    profile.validate().map_err(|e| match e {
        quadcart_core::CoreError::InvalidCartProfile { reason } => {
            SimError::scenario("cart", reason)
        }
        other => SimError::scenario_core("cart", &other),
    })?;
    Ok(*profile)
}

/// The IMU at `rate` (Hz, [`Rates::imu`]): the scenario's `[imu]` is
/// [`ImuConfig`] without its rate.
///
/// # Errors
/// [`SimError::Scenario`] naming `imu.<field>` for negative or non-finite
/// values, `rates.imu` for a bad rate.
pub fn imu_config(imu: &ImuConfig, rate: f64) -> Result<ImuConfig, SimError> {
    let config = ImuConfig { rate, ..*imu };
    config.validate().map_err(|e| match e {
        quadcart_core::CoreError::NonFinite { field }
        | quadcart_core::CoreError::NonPositive { field, .. }
            if field.path == "imu.rate" =>
        {
            SimError::scenario("rates.imu", format!("must be positive, got {}", Sig(rate)))
        }
        // Core names the IMU's fields `imu.*` already, as the scenario does.
        other => SimError::scenario_core("", &other),
    })?;
    Ok(config)
}

/// The parameter-identification EKF: when it runs, how it is excited and
/// where it starts; the filter itself is [`EkfConfig`], whose fields
/// (`motor_model`, `process_noise.omega`, `frozen`, ...) stand in the same
/// table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "EstimatorTable")]
pub struct EstimatorSpec {
    /// Run the estimator (on every IMU sample).
    pub enabled: bool,
    /// Initial guesses as factors on the controller model's parameters, by
    /// name (`max_thrust_over_mass = 0.7`); absent names start at factor 1.
    pub initial_scale: BTreeMap<String, f64>,
    /// Identification excitation: doublets on roll, pitch and yaw in turn
    /// added to the motor commands, as a fraction of the rotor speed (0: none).
    /// In closed loop the only other excitation is the controller's response
    /// to gyro noise, which correlates the commands with the measurement noise
    /// and biases the estimates.
    pub excitation: f64,
    /// Duration of each half of a doublet, s.
    pub excitation_period: f64,
    /// The filter. Unlike [`EkfConfig::default`], a scenario's filter is
    /// cart-aware unless it says `cart_aware = false`: the adaptive
    /// controller needs the parameters of the vehicle with its cart at 0.
    #[serde(flatten)]
    pub filter: EkfConfig,
}

/// [`EstimatorSpec`] as the file spells it: `cart_aware` read apart so that
/// its absence means the scenario's default (`true`), not the filter's.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct EstimatorTable {
    enabled: bool,
    cart_aware: Option<bool>,
    initial_scale: BTreeMap<String, f64>,
    excitation: f64,
    excitation_period: f64,
    #[serde(flatten)]
    filter: EkfConfig,
}

impl Default for EstimatorTable {
    fn default() -> Self {
        let spec = EstimatorSpec::default();
        Self {
            enabled: spec.enabled,
            cart_aware: None,
            initial_scale: spec.initial_scale,
            excitation: spec.excitation,
            excitation_period: spec.excitation_period,
            filter: EkfConfig::default(),
        }
    }
}

impl From<EstimatorTable> for EstimatorSpec {
    fn from(table: EstimatorTable) -> Self {
        Self {
            enabled: table.enabled,
            initial_scale: table.initial_scale,
            excitation: table.excitation,
            excitation_period: table.excitation_period,
            filter: EkfConfig {
                cart_aware: table.cart_aware.unwrap_or(true),
                ..table.filter
            },
        }
    }
}

impl Default for EstimatorSpec {
    fn default() -> Self {
        Self {
            enabled: true,
            initial_scale: BTreeMap::new(),
            excitation: 0.0,
            excitation_period: 0.15,
            filter: EkfConfig {
                cart_aware: true,
                ..EkfConfig::default()
            },
        }
    }
}

impl EstimatorSpec {
    /// The initial guess: `base` with the factors of `initial_scale` applied.
    ///
    /// # Errors
    /// [`SimError::Scenario`] for an unknown name or a factor that is not
    /// positive and finite.
    pub fn initial(&self, base: &Parameters) -> Result<Parameters, SimError> {
        let mut p = base.to_array();
        for (name, factor) in &self.initial_scale {
            let field = format!("estimator.initial_scale.{name}");
            if !(factor.is_finite() && *factor > 0.0) {
                return Err(SimError::scenario(
                    field,
                    format!("must be positive, got {}", Sig(*factor)),
                ));
            }
            let Some(k) = PARAMETER_NAMES.iter().position(|n| n == name) else {
                return Err(SimError::scenario(
                    field,
                    format!(
                        "unknown parameter \"{name}\", expected one of {}",
                        PARAMETER_NAMES.join(", ")
                    ),
                ));
            };
            p[k] *= factor;
        }
        Ok(Parameters::from_array(p))
    }
}

/// How the controller's model uses the estimates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ControlMode {
    /// The controller keeps its model (the nominal vehicle with `model_error`).
    Nominal,
    /// Adaptive: every parameter the estimator knows to better than
    /// [`ControllerSpec::adapt_std`] (relative) replaces the model's value.
    #[default]
    Adaptive,
}

/// The largest factor of a [`ModelErrorSpec`] (and the inverse of the
/// smallest): a model off by a thousand times is of another vehicle, and
/// beyond it the rotors' thrust and torque reach the ends of `f64` (a factor
/// of 1e300 was reported as rotors that cannot produce the torques).
pub const MAX_MODEL_FACTOR: f64 = 1000.0;

/// Errors in the controller's model of the vehicle: factors on the true
/// values (1 = exact) and an offset of the centre of mass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelErrorSpec {
    /// Factor on the body's and the cart's mass.
    pub mass: f64,
    /// Factor on the body's and the cart's inertia.
    pub inertia: f64,
    /// Factor on every rotor's `max_thrust`.
    pub max_thrust: f64,
    /// Factor on every rotor's `max_torque`.
    pub max_torque: f64,
    /// Factor on every rotor's `time_constant`.
    pub time_constant: f64,
    /// Offset added to the body's centre of mass, m.
    pub centre_of_mass: [f64; 3],
}

impl Default for ModelErrorSpec {
    fn default() -> Self {
        Self {
            mass: 1.0,
            inertia: 1.0,
            max_thrust: 1.0,
            max_torque: 1.0,
            time_constant: 1.0,
            centre_of_mass: [0.0; 3],
        }
    }
}

impl ModelErrorSpec {
    /// `truth` as the controller believes it to be.
    ///
    /// # Errors
    /// [`SimError::Scenario`] naming `controller.model_error.<field>` for a
    /// factor that is not positive and finite, or when the perturbed vehicle is
    /// invalid.
    pub fn apply(&self, truth: &Vehicle) -> Result<Vehicle, SimError> {
        let factors = [
            ("mass", self.mass),
            ("inertia", self.inertia),
            ("max_thrust", self.max_thrust),
            ("max_torque", self.max_torque),
            ("time_constant", self.time_constant),
        ];
        for (name, f) in factors {
            if !((1.0 / MAX_MODEL_FACTOR..=MAX_MODEL_FACTOR).contains(&f)) {
                return Err(SimError::scenario(
                    format!("controller.model_error.{name}"),
                    format!(
                        "must be a factor between {} and {}, got {}",
                        Sig(1.0 / MAX_MODEL_FACTOR),
                        Sig(MAX_MODEL_FACTOR),
                        Sig(f)
                    ),
                ));
            }
        }
        let body = truth.body();
        let body = Body {
            mass: body.mass * self.mass,
            inertia: body.inertia * self.inertia,
            centre_of_mass: body.centre_of_mass + Vector3::from(self.centre_of_mass),
        };
        let rotors = truth.rotors().map(|r| Rotor {
            max_thrust: r.max_thrust * self.max_thrust,
            max_torque: r.max_torque * self.max_torque,
            time_constant: r.time_constant * self.time_constant,
            ..r
        });
        let cart = truth.cart().map(|c| quadcart_core::cart::Cart {
            mass: c.mass * self.mass,
            inertia: c.inertia * self.inertia,
            inertia_table: None,
            ..*c
        });
        let cart = match (cart, truth.cart().and_then(|c| c.inertia_table.as_ref())) {
            (Some(mut c), Some(table)) => {
                let rows: Vec<_> = table.rows().map(|(a, i)| (a, i * self.inertia)).collect();
                c.inertia_table = Some(
                    InertiaTable::new(&rows)
                        .map_err(|e| SimError::scenario_core("controller.model_error", &e))?,
                );
                Some(c)
            }
            (cart, _) => cart,
        };
        Vehicle::new(body, rotors, cart)
            .map_err(|e| SimError::scenario_core("controller.model_error", &e))
    }
}

/// The tracking controller (`quadcart-control`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSpec {
    /// `"adaptive"` (default) or `"nominal"`.
    pub mode: ControlMode,
    /// Allocate about the current centre of mass with the cart's effect
    /// (default); `false` is the cart-unaware baseline.
    pub cart_aware: bool,
    /// Lead on the rotor speeds against the motor lag.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motor_lag_compensation: Option<bool>,
    /// Relative standard deviation below which an estimate replaces the
    /// model's value in adaptive mode.
    pub adapt_std: f64,
    /// How often the controller's model takes the estimates in adaptive
    /// mode, Hz (the model changes slowly, and each rebuild costs time).
    pub adapt_rate: f64,
    /// Gains in physical terms; absent entries keep
    /// [`quadcart_control::Gains::default`].
    pub gains: quadcart_control::Gains,
    /// Errors of the controller's model.
    pub model_error: ModelErrorSpec,
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            mode: ControlMode::default(),
            cart_aware: true,
            motor_lag_compensation: None,
            adapt_std: 0.02,
            adapt_rate: 10.0,
            gains: quadcart_control::Gains::default(),
            model_error: ModelErrorSpec::default(),
        }
    }
}

impl ControllerSpec {
    /// The controller configuration.
    #[must_use]
    pub fn config(&self) -> quadcart_control::ControllerConfig {
        let mut config = quadcart_control::ControllerConfig {
            gains: self.gains,
            cart_aware: self.cart_aware,
            ..quadcart_control::ControllerConfig::default()
        };
        if let Some(lag) = self.motor_lag_compensation {
            config.motor_lag_compensation = lag;
        }
        config
    }
}

/// Subsystem rates, Hz. The physics integrates from one sensor or controller
/// tick to the next in equal steps of at most `1/physics`, so any combination
/// is exact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Rates {
    /// The physics' least number of RK4 steps per second (its largest step is `1/physics`).
    pub physics: f64,
    /// IMU samples (the estimator updates on each).
    pub imu: f64,
    /// Controller steps.
    pub control: f64,
}

impl Default for Rates {
    fn default() -> Self {
        Self {
            physics: 1000.0,
            imu: 222.0,
            control: 222.0,
        }
    }
}

/// The physics model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsSpec {
    /// `"full"` (default: the cart's motion pushes the body) or
    /// `"quasi_static"` (the thesis).
    pub coupling: CouplingSpec,
}

/// Cart coupling in the physics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CouplingSpec {
    /// [`CartCoupling::Full`].
    #[default]
    Full,
    /// [`CartCoupling::QuasiStatic`].
    QuasiStatic,
}

impl From<CouplingSpec> for CartCoupling {
    fn from(c: CouplingSpec) -> Self {
        match c {
            CouplingSpec::Full => Self::Full,
            CouplingSpec::QuasiStatic => Self::QuasiStatic,
        }
    }
}

/// What the MCAP log records: a rate per topic group (Hz, 0 disables).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoggingSpec {
    /// `/state`, `/tf`, `/pose/true`, `/pose/reference`, `/metrics`.
    pub state: f64,
    /// `/imu`.
    pub imu: f64,
    /// `/command`.
    pub command: f64,
    /// `/estimator`.
    pub estimator: f64,
}

impl Default for LoggingSpec {
    fn default() -> Self {
        Self {
            state: 50.0,
            imu: 222.0,
            command: 222.0,
            estimator: 22.2,
        }
    }
}

impl Scenario {
    /// The embedded default mission ([`DEFAULT_SCENARIO`], what
    /// `quadcart scenario` prints).
    ///
    /// # Errors
    /// As [`Self::from_toml_str`]: never for the file shipped with the crate
    /// (the tests parse it), but a broken embedded file is reported, not
    /// replaced by another mission.
    pub fn default_mission() -> Result<Self, SimError> {
        Self::from_toml_str(DEFAULT_SCENARIO, "<default>")
    }

    /// Parses a scenario from TOML text; `origin` (a path or `<default>`)
    /// names the source in errors.
    ///
    /// # Errors
    /// [`SimError::Parse`] with the line, the column and (where the schema
    /// knows it) the field of the first problem, on one line.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, SimError> {
        let parse_error = |error: &toml::de::Error, field: Option<&str>| SimError::Parse {
            origin: origin.to_owned(),
            message: toml_error_line(error, text, field),
        };
        let document = toml::Deserializer::parse(text).map_err(|e| parse_error(&e, None))?;
        serde_path_to_error::deserialize(document).map_err(|e| {
            let field = e.path().to_string();
            let field = (field != ".").then_some(field);
            parse_error(e.inner(), field.as_deref())
        })
    }

    /// Reads and parses a scenario file. A relative vehicle `path` in it is
    /// relative to the file's directory: pass that directory to
    /// [`crate::Simulation::with_base_dir`].
    ///
    /// # Errors
    /// [`SimError::Io`] when the file cannot be read, otherwise as
    /// [`Scenario::from_toml_str`].
    pub fn from_toml_file(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The scenario as TOML text.
    ///
    /// # Errors
    /// [`SimError::Scenario`] if a value cannot be written as TOML.
    pub fn to_toml_string(&self) -> Result<String, SimError> {
        toml::to_string_pretty(self).map_err(|e| SimError::scenario("scenario", e.to_string()))
    }

    /// A hover at 1 m for `duration` seconds: the smallest valid scenario.
    #[must_use]
    pub fn hover(duration: f64) -> Self {
        Self {
            name: "hover".to_owned(),
            seed: 0,
            duration: Some(duration),
            settle: default_settle(),
            vehicle: VehicleSpec::default(),
            trajectory: TrajectorySpec {
                waypoints: vec![[0.0, 0.0, 1.0], [0.0, 0.0, 1.0 + 1e-3]],
                durations: Some(vec![duration.max(1e-3)]),
                yaw: YawSpec::Mode(YawMode::Zero),
                corridors: Vec::new(),
                corridor_mode: CorridorMode::default(),
                corridor_samples: default_corridor_samples(),
                max_speed: None,
                max_acceleration: None,
                derivative: default_derivative(),
                degree: default_degree(),
            },
            cart: CartProfile::default(),
            imu: ImuConfig::default(),
            estimator: EstimatorSpec::default(),
            controller: ControllerSpec::default(),
            rates: Rates::default(),
            physics: PhysicsSpec::default(),
            logging: LoggingSpec::default(),
            sweep: None,
        }
    }

    /// Checks the numbers that are not checked where they are used.
    ///
    /// # Errors
    /// [`SimError::Scenario`] naming the field.
    pub fn validate(&self) -> Result<(), SimError> {
        if let Some(d) = self.duration.filter(|d| !(d.is_finite() && *d > 0.0)) {
            return Err(SimError::scenario(
                "duration",
                format!("must be positive, got {}", Sig(d)),
            ));
        }
        if !(self.settle.is_finite() && self.settle >= 0.0) {
            return Err(SimError::scenario(
                "settle",
                format!("must be zero or positive, got {}", Sig(self.settle)),
            ));
        }
        let rates = [
            ("rates.physics", self.rates.physics),
            ("rates.imu", self.rates.imu),
            ("rates.control", self.rates.control),
        ];
        for (name, r) in rates {
            if !(r.is_finite() && r > 0.0) {
                return Err(SimError::scenario(
                    name,
                    format!("must be positive, got {}", Sig(r)),
                ));
            }
            if !(MIN_RATE..=MAX_RATE).contains(&r) {
                return Err(SimError::scenario(
                    name,
                    format!(
                        "must be between {} Hz and {} Hz (docs/limits.md), got {} Hz",
                        Sig(MIN_RATE),
                        Sig(MAX_RATE),
                        Sig(r)
                    ),
                ));
            }
        }
        let logs = [
            ("logging.state", self.logging.state),
            ("logging.imu", self.logging.imu),
            ("logging.command", self.logging.command),
            ("logging.estimator", self.logging.estimator),
        ];
        for (name, r) in logs {
            if !(r.is_finite() && r >= 0.0) {
                return Err(SimError::scenario(
                    name,
                    format!("must be zero (off) or positive, got {}", Sig(r)),
                ));
            }
        }
        let e = &self.estimator;
        if !(e.excitation.is_finite() && (0.0..=0.2).contains(&e.excitation)) {
            return Err(SimError::scenario(
                "estimator.excitation",
                format!("must be between 0 and 0.2, got {}", Sig(e.excitation)),
            ));
        }
        if !(e.excitation_period.is_finite() && e.excitation_period > 0.0) {
            return Err(SimError::scenario(
                "estimator.excitation_period",
                format!("must be positive, got {}", Sig(e.excitation_period)),
            ));
        }
        e.filter.validate().map_err(|error| match error.field() {
            Some(field) => {
                SimError::scenario(format!("estimator.{field}"), error.reason().to_string())
            }
            None => SimError::scenario("estimator", error.to_string()),
        })?;
        if e.filter.imu_position != Vector3::zeros() {
            return Err(SimError::scenario(
                "estimator.imu_position",
                "the filter takes the IMU's position from `imu.position`; set it there",
            ));
        }
        let r = self.controller.adapt_rate;
        if !(r.is_finite() && r > 0.0) {
            return Err(SimError::scenario(
                "controller.adapt_rate",
                format!("must be positive, got {}", Sig(r)),
            ));
        }
        let a = self.controller.adapt_std;
        if !(a.is_finite() && a > 0.0) {
            return Err(SimError::scenario(
                "controller.adapt_std",
                format!("must be positive, got {}", Sig(a)),
            ));
        }
        Ok(())
    }
}

/// Highest accepted rate of any subsystem (`rates.physics`, `rates.imu`,
/// `rates.control`), Hz: the controller's own bound
/// ([`quadcart_control::config::MAX_RATE`], set by its motor-lag lead), which
/// is also above any IMU's output rate (8 kHz) and gives RK4 300 steps per
/// motor time constant. It bounds the work of a run: an hour (the longest,
/// [`crate::MAX_DURATION`]) at 10 kHz is 3.6e7 steps of each subsystem; a
/// physics rate of 1e9 Hz would have run for days.
pub const MAX_RATE: f64 = quadcart_control::config::MAX_RATE;

/// Lowest accepted rate of any subsystem, Hz: a step of a second is longer
/// than any time constant of the loop (30 ms motors, the attitude loop's
/// 0.1 s), and `1e-300` Hz gave one controller step per flight.
pub const MIN_RATE: f64 = 1.0;
