//! Offline identification over a recorded flight (needs `std`).
//!
//! [`identify`] runs a [`ParameterEkf`] over arrays of samples and returns the
//! estimate after every sample, the shape `quadcart.identify` returns to
//! Python.

use std::vec::Vec;

use core::fmt;

use nalgebra::{Vector3, Vector4};
use quadcart_core::Vehicle;

use crate::config::EkfConfig;
use crate::ekf::{Counts, ParameterEkf};
use crate::error::EstimatorError;
use crate::parameters::{Estimates, Parameters};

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

/// A recorded flight: samples at times `t` with what the filter needs.
///
/// - `t`: sample times, s, strictly increasing.
/// - `gyro`: body rates, rad/s; `accel_z`: body-z specific force, m/s².
/// - `u_in[k]`: the motor commands held over `(t[k−1], t[k]]`, the interval
///   that ends at sample `k` (the same convention as [`ParameterEkf::update`]);
///   `u_in[0]` is the command the motors are assumed to have settled at when
///   the recording starts. A log that stores with each sample the command
///   computed from it must be shifted by one.
/// - `cart_angle`: the cart angle at each sample, rad; required in cart-aware
///   mode on a vehicle with a cart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recording<'a> {
    /// Sample times, s.
    pub t: &'a [f64],
    /// Gyro samples, rad/s.
    pub gyro: &'a [[f64; 3]],
    /// Body-z specific force samples, m/s².
    pub accel_z: &'a [f64],
    /// Commands held over the interval ending at each sample.
    pub u_in: &'a [[f64; 4]],
    /// Cart angle at each sample, rad.
    pub cart_angle: Option<&'a [f64]>,
}

/// Runs the filter over a recorded flight.
///
/// `initial`: the guesses; `None` takes them from `vehicle`. The first sample
/// initialises the body rates (from the gyro) and the motors (steady at
/// `u_in[0]`) and is a measurement update without prediction.
///
/// # Errors
/// [`EstimatorError::LengthMismatch`] or [`EstimatorError::NoSamples`] for the
/// arrays, configuration errors as [`ParameterEkf::with_initial`], and any
/// error of [`ParameterEkf::update`] with the index of its sample (a
/// non-increasing `t` is an invalid `dt`).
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
        cart_angle,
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
    let names: Vec<&'static str> = ekf.parameter_names().to_vec();
    let p = names.len();
    let mut out = Identification {
        names,
        parameters: Vec::with_capacity(n * p),
        std: Vec::with_capacity(n * p),
        omega: Vec::with_capacity(n),
        nis: Vec::with_capacity(n),
        final_estimate: ekf.estimate(),
        counts: *ekf.counts(),
    };
    for k in 0..n {
        let angle = cart_angle.map(|a| a[k]);
        let g = Vector3::from(gyro[k]);
        let report = if k == 0 {
            ekf.start(&g, accel_z[k], &Vector4::from(u_in[0]), angle)
        } else {
            ekf.update(
                &g,
                accel_z[k],
                &Vector4::from(u_in[k]),
                t[k] - t[k - 1],
                angle,
            )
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
