//! Offline identification over a recorded flight (needs `std`).
//!
//! [`identify`] runs a [`ParameterEkf`] over arrays of samples and returns the
//! estimate after every sample, the shape `quadcart.identify` returns to
//! Python.

use std::vec::Vec;

use core::fmt;

use nalgebra::{Vector3, Vector4};
use quadcart_core::Vehicle;
use quadcart_core::cart::CartKinematics;

use crate::config::EkfConfig;
use crate::ekf::{Counts, ParameterEkf};
use crate::error::EstimatorError;
use crate::parameters::{Estimates, PARAMETER_COUNT, Parameters};

/// A failure of [`identify`]: the error and the sample it happened at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifyError {
    /// Index of the offending sample, `None` for errors before the first one
    /// (configuration, lengths).
    pub sample: Option<usize>,
    /// What went wrong.
    pub error: EstimatorError,
}

impl fmt::Display for IdentifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.sample {
            Some(k) => write!(f, "sample {k}: {}", self.error),
            None => write!(f, "{}", self.error),
        }
    }
}

impl std::error::Error for IdentifyError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}

impl From<EstimatorError> for IdentifyError {
    fn from(error: EstimatorError) -> Self {
        Self {
            sample: None,
            error,
        }
    }
}

/// The filter's estimates after every sample of a recorded flight.
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// The estimated parameters' names (the columns of `parameters` and `std`).
    pub names: Vec<&'static str>,
    /// Estimates after each sample, row-major `N × names.len()`, physical units.
    pub parameters: Vec<f64>,
    /// Their standard deviations, row-major `N × names.len()`.
    pub std: Vec<f64>,
    /// Estimated body rates after each sample, rad/s.
    pub omega: Vec<[f64; 3]>,
    /// NIS of each sample's update.
    pub nis: Vec<f64>,
    /// Which parameters were frozen ([`EkfConfig::frozen`]), in
    /// [`crate::PARAMETER_NAMES`] order: their columns are the guesses with
    /// the initial standard deviations throughout.
    pub frozen: [bool; PARAMETER_COUNT],
    /// The estimates after the last sample.
    pub final_estimate: Estimates,
    /// What the filter did.
    pub counts: Counts,
}

impl Identification {
    /// The number of samples `N`.
    #[must_use]
    pub fn len(&self) -> usize {
        self.nis.len()
    }

    /// Whether there are no samples (never, for a successful [`identify`]).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.nis.is_empty()
    }

    /// The estimates after sample `k`, in [`Self::names`] order.
    #[must_use]
    pub fn parameters_at(&self, k: usize) -> &[f64] {
        let p = self.names.len();
        &self.parameters[k * p..(k + 1) * p]
    }

    /// The standard deviations after sample `k`, in [`Self::names`] order.
    #[must_use]
    pub fn std_at(&self, k: usize) -> &[f64] {
        let p = self.names.len();
        &self.std[k * p..(k + 1) * p]
    }
}

/// When the commands of a recording were applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CommandTiming {
    /// `u_in[k]` is the command held over `(t[k−1], t[k]]`, the interval
    /// that ends at sample `k` (the convention of [`ParameterEkf::update`]);
    /// `u_in[0]` is the command the motors are assumed to have settled at. The
    /// default.
    #[default]
    Held,
    /// `u_in[k]` was issued at `t[k]` and held until `t[k+1]`: what a
    /// controller logs next to the sample it just read. Row `k − 1` is the
    /// command of the interval ending at sample `k`; the last row is unused.
    Issued,
}

impl CommandTiming {
    /// `"held"` or `"issued"`.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::Held => "held",
            Self::Issued => "issued",
        }
    }

    /// The timing called `name` (`"held"` or `"issued"`).
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "held" => Some(Self::Held),
            "issued" => Some(Self::Issued),
            _ => None,
        }
    }

    /// The command held over the interval that ends at sample `k`.
    fn held<'a>(&self, u_in: &'a [[f64; 4]], k: usize) -> &'a [f64; 4] {
        match self {
            Self::Held => &u_in[k],
            Self::Issued => &u_in[k.saturating_sub(1)],
        }
    }
}

/// A recorded flight: samples at times `t` with what the filter needs.
///
/// - `t`: sample times, s, strictly increasing.
/// - `gyro`: body rates, rad/s; `accel_z`: body-z specific force, m/s².
/// - `u_in`: the motor commands, timed as `commands` says.
/// - `cart_angle`: the cart angle at each sample, rad; required in cart-aware
///   mode on a vehicle with a cart. `cart_rate` (rad/s) and
///   `cart_acceleration` (rad/s²) at each sample; when absent they are the
///   derivatives of `cart_angle` by finite differences (central inside,
///   one-sided at the ends), which is exact for a constant rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recording<'a> {
    /// Sample times, s.
    pub t: &'a [f64],
    /// Gyro samples, rad/s.
    pub gyro: &'a [[f64; 3]],
    /// Body-z specific force samples, m/s².
    pub accel_z: &'a [f64],
    /// Motor commands.
    pub u_in: &'a [[f64; 4]],
    /// How `u_in` is timed.
    pub commands: CommandTiming,
    /// Cart angle at each sample, rad.
    pub cart_angle: Option<&'a [f64]>,
    /// Cart rate at each sample, rad/s.
    pub cart_rate: Option<&'a [f64]>,
    /// Cart acceleration at each sample, rad/s².
    pub cart_acceleration: Option<&'a [f64]>,
}

impl<'a> Recording<'a> {
    /// A recording without a cart, commands [`CommandTiming::Held`].
    #[must_use]
    pub fn new(
        t: &'a [f64],
        gyro: &'a [[f64; 3]],
        accel_z: &'a [f64],
        u_in: &'a [[f64; 4]],
    ) -> Self {
        Self {
            t,
            gyro,
            accel_z,
            u_in,
            commands: CommandTiming::Held,
            cart_angle: None,
            cart_rate: None,
            cart_acceleration: None,
        }
    }
}

/// The derivative of `y` sampled at `t` by finite differences: central
/// inside, one-sided at the ends (zero for a single sample).
fn derivative(t: &[f64], y: &[f64]) -> Vec<f64> {
    let n = y.len();
    (0..n)
        .map(|k| {
            let (a, b) = match (k, n) {
                (_, 0 | 1) => return 0.0,
                (0, _) => (0, 1),
                (k, n) if k == n - 1 => (n - 2, n - 1),
                (k, _) => (k - 1, k + 1),
            };
            (y[b] - y[a]) / (t[b] - t[a])
        })
        .collect()
}

/// Runs the filter over a recorded flight.
///
/// `initial`: the guesses; `None` takes them from `vehicle`. The first sample
/// initialises the body rates (from the gyro) and the motors (steady at the
/// first command) and is a measurement update without prediction.
///
/// # Errors
/// [`EstimatorError::LengthMismatch`] or [`EstimatorError::NoSamples`] for the
/// arrays; with the index of the first bad sample, [`EstimatorError::NonFinite`]
/// for a non-finite `t` or `u_in` (every sample, also one the filter would not
/// read) and [`EstimatorError::NotIncreasing`] for a `t` that does not increase
/// strictly; configuration errors as [`ParameterEkf::with_initial`]; and any
/// error of [`ParameterEkf::update`] with the index of its sample.
pub fn identify(
    recording: &Recording<'_>,
    vehicle: &Vehicle,
    config: &EkfConfig,
    initial: Option<&Parameters>,
) -> Result<Identification, IdentifyError> {
    let Recording {
        t,
        gyro,
        accel_z,
        u_in,
        commands,
        cart_angle,
        cart_rate,
        cart_acceleration,
    } = *recording;
    let n = t.len();
    if n == 0 {
        return Err(EstimatorError::NoSamples.into());
    }
    let lengths = [
        ("gyro", gyro.len()),
        ("accel_z", accel_z.len()),
        ("u_in", u_in.len()),
        ("cart_angle", cart_angle.map_or(n, <[f64]>::len)),
        ("cart_rate", cart_rate.map_or(n, <[f64]>::len)),
        (
            "cart_acceleration",
            cart_acceleration.map_or(n, <[f64]>::len),
        ),
    ];
    for (argument, got) in lengths {
        if got != n {
            return Err(EstimatorError::LengthMismatch {
                argument,
                expected: n,
                got,
            }
            .into());
        }
    }
    // Every sample is checked before the filter starts, also those it would
    // not read (the last command when commands are issued, the first when held).
    let invalid = |sample: usize, error: EstimatorError| IdentifyError {
        sample: Some(sample),
        error,
    };
    if let Some(k) = t.iter().position(|x| !x.is_finite()) {
        return Err(invalid(k, EstimatorError::NonFinite { argument: "t" }));
    }
    if let Some(k) = (1..n).find(|&k| t[k] <= t[k - 1]) {
        return Err(invalid(k, EstimatorError::NotIncreasing));
    }
    if let Some(k) = u_in.iter().position(|u| !u.iter().all(|x| x.is_finite())) {
        return Err(invalid(k, EstimatorError::NonFinite { argument: "u_in" }));
    }
    let mut ekf = match initial {
        Some(p) => ParameterEkf::with_initial(vehicle, *config, p)?,
        None => ParameterEkf::new(vehicle, *config)?,
    };
    let at = |k: usize| {
        move |error: EstimatorError| IdentifyError {
            sample: Some(k),
            error,
        }
    };
    // The cart's rate and acceleration, differentiated where not given.
    let (rate, acceleration) = match cart_angle {
        Some(angle) => {
            let rate = cart_rate.map_or_else(|| derivative(t, angle), <[f64]>::to_vec);
            let acceleration =
                cart_acceleration.map_or_else(|| derivative(t, &rate), <[f64]>::to_vec);
            (rate, acceleration)
        }
        None => (Vec::new(), Vec::new()),
    };
    let names: Vec<&'static str> = ekf.parameter_names().to_vec();
    let p = names.len();
    let mut out = Identification {
        names,
        parameters: Vec::with_capacity(n * p),
        std: Vec::with_capacity(n * p),
        omega: Vec::with_capacity(n),
        nis: Vec::with_capacity(n),
        frozen: config.frozen,
        final_estimate: ekf.estimate(),
        counts: *ekf.counts(),
    };
    for k in 0..n {
        let cart = cart_angle.map(|a| CartKinematics {
            angle: a[k],
            rate: rate[k],
            acceleration: acceleration[k],
        });
        let g = Vector3::from(gyro[k]);
        let u = Vector4::from(*commands.held(u_in, k));
        let report = if k == 0 {
            ekf.start(&g, accel_z[k], &u, cart)
        } else {
            ekf.update(&g, accel_z[k], &u, t[k] - t[k - 1], cart)
        }
        .map_err(at(k))?;
        let (values, stds) = ekf.estimate_arrays();
        out.parameters.extend_from_slice(&values[..p]);
        out.std.extend_from_slice(&stds[..p]);
        out.omega.push(ekf.omega().into());
        out.nis.push(report.nis);
    }
    out.final_estimate = ekf.estimate();
    out.counts = *ekf.counts();
    Ok(out)
}
