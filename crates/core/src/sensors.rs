//! An IMU: gyroscope and accelerometer with white noise and bias random walks.
//!
//! The gyroscope measures the body rates plus a bias; the accelerometer measures
//! the specific force (acceleration minus gravity) at its mounting point, which
//! is fixed to the frame and therefore not the moving centre of mass:
//! `f = a_O + ω̇ × r + ω × (ω × r) − Rᵀ g` in body axes. Noise is drawn from a
//! seeded RNG passed in by the caller, so runs are reproducible. The thesis'
//! flight controller samples at 222 Hz, the default rate.
//!
//! Noise densities follow the usual datasheet units: white noise in
//! `unit/√Hz` (discrete standard deviation `density · √rate`) and bias random
//! walks in `unit/√s` (a step of `density · √dt` per sample).
//!
//! This is the simulator's sensor, so it stays `f64` (the default scalar of
//! the model it samples); a flight controller reads a real IMU instead.

use nalgebra::Vector3;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::dynamics::{CartFrame, Dynamics, State};
use crate::error::{CoreError, Field};
use crate::math;
use crate::vehicle::{finite_vector, positive};

/// The thesis' IMU and control rate, Hz.
pub const THESIS_RATE_HZ: f64 = 222.0;

/// IMU parameters.
///
/// With `std` it reads and writes (serde) as a table of its fields but the
/// rate, each optional and unknown ones an error: a scenario's `[imu]`, whose
/// rate is `rates.imu`. The noise figures are checked while they are read
/// (so a file's error has its line) by the same check as [`Self::validate`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "std",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct ImuConfig {
    /// Sample rate, Hz. Not part of the serde form (the caller's rate).
    #[cfg_attr(feature = "std", serde(skip))]
    pub rate: f64,
    /// Mounting point in the body frame, m.
    pub position: Vector3<f64>,
    /// Gyro white noise, rad/s/√Hz.
    #[cfg_attr(feature = "std", serde(deserialize_with = "density"))]
    pub gyro_noise_density: f64,
    /// Gyro bias random walk, rad/s/√s.
    #[cfg_attr(feature = "std", serde(deserialize_with = "density"))]
    pub gyro_bias_random_walk: f64,
    /// Accelerometer white noise, m/s²/√Hz.
    #[cfg_attr(feature = "std", serde(deserialize_with = "density"))]
    pub accel_noise_density: f64,
    /// Accelerometer bias random walk, m/s²/√s.
    #[cfg_attr(feature = "std", serde(deserialize_with = "density"))]
    pub accel_bias_random_walk: f64,
}

/// A noise figure, `field`: finite and not negative.
fn check_density(value: f64, field: Field) -> Result<(), CoreError> {
    if !value.is_finite() {
        return Err(CoreError::NonFinite { field });
    }
    if value < 0.0 {
        return Err(CoreError::Negative { field, value });
    }
    Ok(())
}

/// Reads a noise figure through [`check_density`]; serde's path names it.
#[cfg(feature = "std")]
fn density<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
    let value = <f64 as serde::Deserialize>::deserialize(deserializer)?;
    check_density(value, Field::new("density"))
        .map_err(|e| <D::Error as serde::de::Error>::custom(e.reason()))?;
    Ok(value)
}

impl Default for ImuConfig {
    /// A MEMS IMU of the MPU-6000 class at 222 Hz, mounted 2 cm above the frame centre:
    /// gyro 1.5e-4 rad/s/√Hz (σ ≈ 2.2e-3 rad/s per sample), accelerometer
    /// 2e-3 m/s²/√Hz (σ ≈ 0.03 m/s²), slow bias walks.
    fn default() -> Self {
        Self {
            rate: THESIS_RATE_HZ,
            position: Vector3::new(0.0, 0.0, 0.02),
            gyro_noise_density: 1.5e-4,
            gyro_bias_random_walk: 2e-5,
            accel_noise_density: 2e-3,
            accel_bias_random_walk: 1e-4,
        }
    }
}

impl ImuConfig {
    /// A noiseless IMU at `rate` Hz mounted at the frame centre.
    #[must_use]
    pub fn ideal(rate: f64) -> Self {
        Self {
            rate,
            position: Vector3::zeros(),
            gyro_noise_density: 0.0,
            gyro_bias_random_walk: 0.0,
            accel_noise_density: 0.0,
            accel_bias_random_walk: 0.0,
        }
    }

    /// Checks the numbers.
    ///
    /// # Errors
    /// Non-positive rate, non-finite position, negative or non-finite densities.
    pub fn validate(&self) -> Result<(), CoreError> {
        positive(self.rate, Field::new("imu.rate"))?;
        finite_vector(&self.position, Field::new("imu.position"))?;
        for (value, name) in [
            (self.gyro_noise_density, "imu.gyro_noise_density"),
            (self.gyro_bias_random_walk, "imu.gyro_bias_random_walk"),
            (self.accel_noise_density, "imu.accel_noise_density"),
            (self.accel_bias_random_walk, "imu.accel_bias_random_walk"),
        ] {
            check_density(value, Field::new(name))?;
        }
        Ok(())
    }

    /// The sample period, s.
    #[must_use]
    pub fn period(&self) -> f64 {
        1.0 / self.rate
    }
}

/// One IMU sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Sample time, s.
    pub time: f64,
    /// Measured body rates, rad/s.
    pub gyro: Vector3<f64>,
    /// Measured specific force, body axes, m/s².
    pub accel: Vector3<f64>,
}

/// An IMU with its current biases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Imu {
    config: ImuConfig,
    gyro_bias: Vector3<f64>,
    accel_bias: Vector3<f64>,
}

impl Imu {
    /// An IMU with zero initial biases.
    ///
    /// # Errors
    /// As [`ImuConfig::validate`].
    pub fn new(config: ImuConfig) -> Result<Self, CoreError> {
        config.validate()?;
        Ok(Self {
            config,
            gyro_bias: Vector3::zeros(),
            accel_bias: Vector3::zeros(),
        })
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &ImuConfig {
        &self.config
    }

    /// Current gyro and accelerometer biases.
    #[must_use]
    pub fn biases(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.gyro_bias, self.accel_bias)
    }

    /// The noiseless measurement: true body rates and the specific force at the
    /// mounting point, body axes, with the cart at `frame`
    /// ([`Dynamics::frame`]; a simulator has it from its last step).
    #[must_use]
    pub fn truth(
        &self,
        dynamics: &Dynamics,
        state: &State,
        frame: &CartFrame,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let acc = dynamics.accelerations(state, frame);
        let r = self.config.position;
        let w = state.omega;
        let f = acc.specific_force + acc.omega_dot.cross(&r) + w.cross(&w.cross(&r));
        (w, f)
    }

    /// Samples the IMU at `state` with the cart at `frame`, advancing the bias
    /// random walks by one period.
    pub fn sample<R: Rng + ?Sized>(
        &mut self,
        dynamics: &Dynamics,
        state: &State,
        frame: &CartFrame,
        rng: &mut R,
    ) -> ImuSample {
        let (w, f) = self.truth(dynamics, state, frame);
        let c = self.config;
        let sqrt_rate = math::sqrt(c.rate);
        let sqrt_dt = math::sqrt(c.period());
        self.gyro_bias += gaussian(rng) * (c.gyro_bias_random_walk * sqrt_dt);
        self.accel_bias += gaussian(rng) * (c.accel_bias_random_walk * sqrt_dt);
        ImuSample {
            time: state.time,
            gyro: w + self.gyro_bias + gaussian(rng) * (c.gyro_noise_density * sqrt_rate),
            accel: f + self.accel_bias + gaussian(rng) * (c.accel_noise_density * sqrt_rate),
        }
    }
}

/// A vector of three independent standard normal draws.
fn gaussian<R: Rng + ?Sized>(rng: &mut R) -> Vector3<f64> {
    Vector3::from_fn(|_, _| StandardNormal.sample(rng))
}
