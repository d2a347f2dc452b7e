//! `ParameterEkf` and `identify`: quadcart-estimator's online identification.
//!
//! The filter's settings are one dict, `filter=`, in the schema of
//! [`EkfConfig`] (the scenario file's `[estimator]` table): every key
//! optional, unknown keys errors, read by [`filter_config`]. The keywords that
//! spelled its parts before (`process_noise=`, ...) are merged into it by
//! `quadcart._identification._merged_filter`, which warns. `initial` (the
//! guesses) is a dict of parameter values. The GIL is released while
//! `identify` runs. Errors are `quadcart.EstimatorError`.

use nalgebra::{Vector3, Vector4};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use quadcart_estimator::{
    CartKinematics, CommandTiming, EkfConfig, Estimates, GateDecision, Identification,
    PARAMETER_NAMES, ParameterEkf, Parameters, Phase, Recording,
};

use crate::arrays::{NdArray, float_array, read_rows_any, read_scalar, shape_text, to_array};
use crate::dicts::from_dict;
use crate::errors::{
    EstimatorError as PyEstimatorError, RaisePy, ResultExt, invalid, invalid_field, narrow,
};
use crate::simulate::check_keys;
use crate::vehicle::PyVehicle;

/// `commands=`: `"held"` or `"issued"`.
pub(crate) fn command_timing(commands: &str) -> PyResult<CommandTiming> {
    CommandTiming::from_name(commands).ok_or_else(|| {
        invalid(format!(
            "`commands`: must be \"held\" or \"issued\", got \"{commands}\""
        ))
    })
}

/// `filter=`: the dict of an [`EkfConfig`] (`None` is the default), read
/// with [`from_dict`] and validated. Every error names the key as
/// `filter.<path>` in its message and `.field`.
pub(crate) fn filter_config(filter: Option<&Bound<'_, PyAny>>) -> PyResult<EkfConfig> {
    let Some(filter) = filter else {
        return Ok(EkfConfig::default());
    };
    // A lone string would be read as a list of its characters.
    if let Ok(dict) = filter.cast::<PyDict>()
        && let Some(frozen) = dict.get_item("frozen")?
        && frozen.is_instance_of::<PyString>()
    {
        return Err(invalid_field(
            "filter.frozen",
            "`filter.frozen`: expected a list of parameter names, got a string",
        ));
    }
    let config: EkfConfig = from_dict("filter", "filter", filter).map_err(|err| {
        Python::attach(|py| {
            let field: Option<String> = err
                .value(py)
                .getattr("field")
                .ok()
                .and_then(|f| f.extract().ok());
            let Some(field) = field else {
                return err;
            };
            let message = err.value(py).to_string();
            let prefix = format!("filter dict: `{field}`: ");
            let reason = message.strip_prefix(&prefix).unwrap_or(&message);
            invalid_field(
                &format!("filter.{field}"),
                format!("`filter.{field}`: {reason}"),
            )
        })
    })?;
    config.validate().map_err(|e| match e.field() {
        Some(field) => {
            let field = format!("filter.{field}");
            invalid_field(&field, format!("`{field}`: {}", e.reason()))
        }
        None => e.into_py_err(),
    })?;
    Ok(config)
}

/// `filter` with the deprecated keywords of `function` (`deprecated`, the
/// `**kwargs` of a pyo3 signature) merged in, through
/// `quadcart._identification._merged_filter`, which warns for each and
/// refuses one that `filter` also sets.
pub(crate) fn merged_filter<'py>(
    py: Python<'py>,
    function: &str,
    filter: Option<&Bound<'py, PyAny>>,
    deprecated: Option<&Bound<'py, PyDict>>,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    match deprecated {
        Some(deprecated) if !deprecated.is_empty() => {
            let merged = py
                .import("quadcart._identification")?
                .getattr("_merged_filter")?
                .call1((function, filter, deprecated, 3))?;
            Ok((!merged.is_none()).then_some(merged))
        }
        _ => Ok(filter.cloned()),
    }
}

/// Overwrites the fields of a settings struct named in `dict`.
macro_rules! settings {
    ($name:literal, $dict:expr, $target:expr, [$($field:ident),+ $(,)?]) => {{
        if let Some(dict) = $dict {
            let dict = dict
                .cast::<PyDict>()
                .map_err(|_| invalid(concat!("`", $name, "`: expected a dict")))?;
            check_keys($name, dict, &[$(stringify!($field)),+])?;
            $(
                if let Some(value) = dict.get_item(stringify!($field))? {
                    $target.$field = read_scalar(concat!($name, ".", stringify!($field)), &value)?;
                }
            )+
        }
    }};
}

/// The names of the parameters `frozen` marks, in `PARAMETER_NAMES` order.
pub(crate) fn frozen_names(frozen: &[bool]) -> Vec<&'static str> {
    PARAMETER_NAMES
        .iter()
        .zip(frozen)
        .filter_map(|(name, f)| f.then_some(*name))
        .collect()
}

/// Initial guesses: the vehicle's, with the parameters named in `initial` replaced.
pub(crate) fn initial_parameters(
    vehicle: &quadcart_core::Vehicle,
    initial: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<Parameters>> {
    let Some(initial) = initial else {
        return Ok(None);
    };
    let mut p = Parameters::from_vehicle(vehicle, 0.0);
    settings!(
        "initial",
        Some(initial),
        p,
        [
            max_thrust_over_mass,
            max_thrust_over_ixx,
            max_thrust_over_iyy,
            max_torque_over_izz,
            cog_offset_x,
            cog_offset_y,
            motor_time_constant,
            max_thrust_over_izz,
        ]
    );
    Ok(Some(p))
}

/// `{name: (value, std)}` for every estimated parameter.
pub(crate) fn estimates_dict<'py>(
    py: Python<'py>,
    estimates: &Estimates,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, e) in estimates.iter() {
        d.set_item(name, (e.value, e.std))?;
    }
    Ok(d)
}

/// The online parameter-identification EKF (thesis 3.3). `frozen`: names of
/// parameters not estimated, held at their guesses with their initial
/// standard deviations.
#[pyclass(module = "quadcart", name = "ParameterEkf")]
pub struct PyParameterEkf {
    inner: ParameterEkf,
}

#[pymethods]
impl PyParameterEkf {
    #[new]
    #[pyo3(signature = (vehicle, *, filter = None, initial = None, **deprecated))]
    fn new(
        #[pyo3(from_py_with = crate::scalars::vehicle)] vehicle: Bound<'_, PyVehicle>,
        filter: Option<&Bound<'_, PyAny>>,
        initial: Option<&Bound<'_, PyAny>>,
        deprecated: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let py = vehicle.py();
        let v = vehicle.get().inner();
        let build = || -> PyResult<Self> {
            let filter = merged_filter(py, "ParameterEkf", filter, deprecated)?;
            let c = filter_config(filter.as_ref())?;
            let inner = match initial_parameters(v, initial)? {
                Some(p) => ParameterEkf::with_initial(v, c, &p),
                None => ParameterEkf::new(v, c),
            }
            .py()?;
            Ok(Self { inner })
        };
        build().map_err(|e| narrow::<PyEstimatorError>(py, e))
    }

    /// One step: predict over the `dt` s that just ended with the commands `u_in`
    /// (4,) held, then correct with the gyro (3,) rad/s and the body-z specific
    /// force `accel_z` (m/s²) sampled at its end, with the cart's angle (rad),
    /// rate (rad/s) and acceleration (rad/s²) at that time. Returns whether
    /// the update was applied in full (False when its innovation was so large
    /// that it was downweighted).
    #[pyo3(signature = (gyro, accel_z, u_in, dt, cart_angle = None, cart_rate = 0.0, cart_acceleration = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn update(
        &mut self,
        gyro: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::scalars::real::accel_z)] accel_z: f64,
        u_in: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::scalars::real::dt)] dt: f64,
        #[pyo3(from_py_with = crate::scalars::optional_real::cart_angle)] cart_angle: Option<f64>,
        #[pyo3(from_py_with = crate::scalars::real::cart_rate)] cart_rate: f64,
        #[pyo3(from_py_with = crate::scalars::real::cart_acceleration)] cart_acceleration: f64,
    ) -> PyResult<bool> {
        let narrowed = |e| narrow::<PyEstimatorError>(gyro.py(), e);
        let g = Vector3::from(single_row::<3>("gyro", gyro).map_err(narrowed)?);
        let u = Vector4::from(single_row::<4>("u_in", u_in).map_err(narrowed)?);
        let cart = cart_angle.map(|angle| CartKinematics {
            angle,
            rate: cart_rate,
            acceleration: cart_acceleration,
        });
        let report = self.inner.update(&g, accel_z, &u, dt, cart).py()?;
        Ok(report.decision == GateDecision::Accepted)
    }

    /// `"warm_up"` while the warm start collects its data (the parameters stay
    /// at the guesses), then `"tracking"`.
    #[getter]
    fn phase(&self) -> &'static str {
        match self.inner.phase() {
            Phase::WarmUp => "warm_up",
            Phase::Tracking => "tracking",
        }
    }

    /// `{name: (value, std)}` in physical units.
    fn estimate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        estimates_dict(py, &self.inner.estimate())
    }

    /// Estimated body rates (3,), rad/s.
    #[getter]
    fn omega<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        to_array(py, &[3], self.inner.omega().iter().copied().collect())
    }

    /// State covariance (15, 15) in the filter's coordinates.
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        let p = self.inner.covariance();
        let n = p.nrows();
        to_array(py, &[n, n], (0..n * n).map(|k| p[(k / n, k % n)]).collect())
    }

    /// Normalised innovation squared of the last update, or None.
    #[getter]
    fn nis(&self) -> Option<f64> {
        self.inner.nis()
    }

    /// Innovation (4,) of the last update (gyro x, y, z, accel z), or None.
    #[getter]
    fn innovation<'py>(&self, py: Python<'py>) -> PyResult<Option<NdArray<'py>>> {
        self.inner
            .innovation()
            .map(|v| to_array(py, &[4], v.iter().copied().collect()))
            .transpose()
    }

    /// Names of the estimated parameters, in the order of `identify`'s columns.
    #[getter]
    fn parameter_names(&self) -> Vec<&'static str> {
        self.inner.parameter_names().to_vec()
    }
}

/// Runs the filter over a recorded flight (`quadcart.identify`, which
/// reorders the deprecated argument order, merges the deprecated keywords
/// into `filter` and wraps the dict in an `Identification`).
#[pyfunction]
#[pyo3(name = "_identify")]
#[pyo3(signature = (
    vehicle,
    t,
    gyro,
    accel,
    u_in,
    *,
    commands = "held".to_owned(),
    cart_angle = None,
    cart_rate = None,
    cart_acceleration = None,
    filter = None,
    initial = None,
))]
#[allow(clippy::too_many_arguments)]
#[pyo3(
    text_signature = "(vehicle, t, gyro, accel, u_in, *, commands=\"held\", cart_angle=None, cart_rate=None, cart_acceleration=None, filter=None, initial=None)"
)]
pub fn identify<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::scalars::vehicle)] vehicle: Bound<'py, PyVehicle>,
    t: &Bound<'py, PyAny>,
    gyro: &Bound<'py, PyAny>,
    accel: &Bound<'py, PyAny>,
    u_in: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::scalars::text::commands)] commands: String,
    cart_angle: Option<&Bound<'py, PyAny>>,
    cart_rate: Option<&Bound<'py, PyAny>>,
    cart_acceleration: Option<&Bound<'py, PyAny>>,
    filter: Option<&Bound<'py, PyAny>>,
    initial: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let run = || -> PyResult<Bound<'py, PyDict>> {
        let v = *vehicle.get().inner();
        let c = filter_config(filter)?;
        let timing = command_timing(&commands)?;
        let guesses = initial_parameters(&v, initial)?;
        let times = column("t", t)?;
        let gyro = read_rows_any::<3>("gyro", gyro)?.rows;
        let accel_z = match read_rows_any::<3>("accel", accel) {
            Ok(rows) if !rows.single => rows.rows.iter().map(|r| r[2]).collect(),
            _ => column("accel", accel)?,
        };
        let u = read_rows_any::<4>("u_in", u_in)?.rows;
        if !c.cart_aware {
            let given = [
                ("cart_angle", cart_angle.is_some()),
                ("cart_rate", cart_rate.is_some()),
                ("cart_acceleration", cart_acceleration.is_some()),
            ];
            if let Some((argument, _)) = given.iter().find(|(_, g)| *g) {
                return Err(invalid(format!(
                    "`{argument}`: given without filter={{\"cart_aware\": True}}, where the filter \
                     would ignore it (the vehicle is taken as rigid); set cart_aware in `filter` or \
                     leave it out"
                )));
            }
        }
        let angles = cart_angle.map(|a| column("cart_angle", a)).transpose()?;
        let rates = cart_rate.map(|a| column("cart_rate", a)).transpose()?;
        let accelerations = cart_acceleration
            .map(|a| column("cart_acceleration", a))
            .transpose()?;
        let result = py
            .detach(|| {
                let recording = Recording {
                    commands: timing,
                    cart_angle: angles.as_deref(),
                    cart_rate: rates.as_deref(),
                    cart_acceleration: accelerations.as_deref(),
                    ..Recording::new(&times, &gyro, &accel_z, &u)
                };
                quadcart_estimator::identify(&recording, &v, &c, guesses.as_ref())
            })
            .py()?;
        let d = identification_dict(py, &result)?;
        d.set_item("t", to_array(py, &[times.len()], times)?)?;
        let gyro: Vec<f64> = gyro.iter().flatten().copied().collect();
        d.set_item("gyro", to_array(py, &[gyro.len() / 3, 3], gyro)?)?;
        Ok(d)
    };
    run().map_err(|e| narrow::<PyEstimatorError>(py, e))
}

/// The fields of an `Identification` that every identification has:
/// `names`, per-sample `parameters`, `std` (N, P), `omega` (N, 3) and `nis`
/// (N,), `final`, `frozen` and the counts.
pub(crate) fn identification_dict<'py>(
    py: Python<'py>,
    result: &Identification,
) -> PyResult<Bound<'py, PyDict>> {
    let n = result.len();
    let p = result.names.len();
    let d = PyDict::new(py);
    d.set_item("names", PyList::new(py, &result.names)?)?;
    d.set_item(
        "parameters",
        to_array(py, &[n, p], result.parameters.clone())?,
    )?;
    d.set_item("std", to_array(py, &[n, p], result.std.clone())?)?;
    let omega: Vec<f64> = result.omega.iter().flatten().copied().collect();
    d.set_item("omega", to_array(py, &[n, 3], omega)?)?;
    d.set_item("nis", to_array(py, &[n], result.nis.clone())?)?;
    d.set_item("final", estimates_dict(py, &result.final_estimate)?)?;
    d.set_item("frozen", PyList::new(py, frozen_names(&result.frozen))?)?;
    d.set_item("downweighted", result.counts.downweighted)?;
    d.set_item("bounded", result.counts.bounded)?;
    d.set_item("warm_up", result.counts.warm_up)?;
    Ok(d)
}

/// One row of `W` numbers, non-finite values included: the filter rejects them
/// with its own `EstimatorError`, leaving itself untouched.
fn single_row<const W: usize>(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<[f64; W]> {
    let rows = read_rows_any::<W>(name, obj)?;
    match rows.rows.as_slice() {
        [row] if rows.single => Ok(*row),
        _ => Err(invalid(format!("`{name}`: expected shape ({W},)"))),
    }
}

/// A 1-D array of numbers (NaN allowed here; the filter rejects it with the sample index).
pub(crate) fn column(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let array = float_array(name, obj)?;
    let view = array.as_array();
    if view.ndim() != 1 {
        return Err(invalid(format!(
            "`{name}`: expected shape (N,), got {}",
            shape_text(view.shape())
        )));
    }
    Ok(view.iter().copied().collect())
}

/// Adds `ParameterEkf`, `identify` and `PARAMETER_NAMES` to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyParameterEkf>()?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add("PARAMETER_NAMES", PARAMETER_NAMES.to_vec())?;
    Ok(())
}
