//! `ParameterEkf` and `identify`: quadcart-estimator's online identification.
//!
//! Settings are dictionaries keyed like the Rust structs' fields
//! (`process_noise={"omega": 0.05}`); unknown keys are errors. `frozen` is a
//! list or tuple of parameter names. The GIL is released while `identify`
//! runs. Errors are `quadcart.EstimatorError`.

use nalgebra::{Vector3, Vector4};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use quadcart_estimator::{
    CartKinematics, CommandTiming, EkfConfig, Estimates, GateDecision, InitialStd, LeverArm,
    MeasurementNoise, MotorModel, PARAMETER_NAMES, ParameterEkf, Parameters, Phase, ProcessNoise,
    Recording, WarmStart,
};

use crate::arrays::{NdArray, float_array, read_rows_any, read_scalar, shape_text, to_array};
use crate::errors::{EstimatorError as PyEstimatorError, ResultExt, invalid, narrow};
use crate::simulate::check_keys;
use crate::vehicle::PyVehicle;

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

/// The filter settings the Python keywords give.
pub(crate) struct Settings<'a, 'py> {
    pub(crate) motor_model: &'a str,
    pub(crate) cart_aware: bool,
    pub(crate) process_noise: Option<&'a Bound<'py, PyAny>>,
    pub(crate) measurement_noise: Option<&'a Bound<'py, PyAny>>,
    pub(crate) initial_std: Option<&'a Bound<'py, PyAny>>,
    pub(crate) warm_start: Option<&'a Bound<'py, PyAny>>,
    pub(crate) imu_position: Option<&'a Bound<'py, PyAny>>,
    pub(crate) lever_arm: &'a str,
    pub(crate) frozen: Option<&'a Bound<'py, PyAny>>,
}

/// `commands=`: `"held"` or `"issued"`.
pub(crate) fn command_timing(commands: &str) -> PyResult<CommandTiming> {
    CommandTiming::from_name(commands).ok_or_else(|| {
        invalid(format!(
            "`commands`: must be \"held\" or \"issued\", got \"{commands}\""
        ))
    })
}

/// The filter settings from the Python keywords.
pub(crate) fn config(settings: &Settings<'_, '_>) -> PyResult<EkfConfig> {
    let Settings {
        motor_model,
        cart_aware,
        process_noise,
        measurement_noise,
        initial_std,
        warm_start,
        imu_position,
        lever_arm,
        frozen,
    } = *settings;
    let mut c = EkfConfig {
        motor_model: MotorModel::from_name(motor_model).ok_or_else(|| {
            invalid(format!(
                "`motor_model`: must be \"exact\" or \"squared\", got \"{motor_model}\""
            ))
        })?,
        cart_aware,
        ..EkfConfig::default()
    };
    c.lever_arm = LeverArm::from_name(lever_arm).ok_or_else(|| {
        invalid(format!(
            "`lever_arm`: must be \"full\", \"centripetal\" or \"none\", got \"{lever_arm}\""
        ))
    })?;
    if let Some(position) = imu_position {
        c.imu_position = Vector3::from(single_row::<3>("imu_position", position)?);
    }
    if let Some(names) = frozen {
        let names = names_of("frozen", names)?;
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        c.frozen = EkfConfig::frozen_from_names(&names).py()?;
    }
    let mut pn = ProcessNoise::default();
    settings!(
        "process_noise",
        process_noise,
        pn,
        [
            omega,
            motor,
            max_thrust_over_mass,
            max_thrust_over_inertia,
            max_torque_over_izz,
            cog_offset,
            motor_time_constant,
        ]
    );
    let mut mn = MeasurementNoise::default();
    settings!(
        "measurement_noise",
        measurement_noise,
        mn,
        [gyro_std, accel_std]
    );
    let mut st = InitialStd::default();
    settings!(
        "initial_std",
        initial_std,
        st,
        [
            omega,
            motor,
            max_thrust_over_mass,
            max_thrust_over_inertia,
            max_torque_over_izz,
            cog_offset,
            motor_time_constant,
        ]
    );
    let mut ws = WarmStart::default();
    settings!(
        "warm_start",
        warm_start,
        ws,
        [
            duration,
            settle,
            span,
            inflation,
            relative_floor,
            offset_floor,
        ]
    );
    c.process_noise = pn;
    c.measurement_noise = mn;
    c.initial_std = st;
    c.warm_start = ws;
    c.validate().py()?;
    Ok(c)
}

/// The strings of a list or tuple (a lone string is not taken as a list of
/// its characters).
fn names_of(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    let expected = || {
        invalid(format!(
            "`{name}`: expected a list or tuple of parameter names"
        ))
    };
    let items = if let Ok(list) = obj.cast::<PyList>() {
        list.iter().collect::<Vec<_>>()
    } else if let Ok(tuple) = obj.cast::<PyTuple>() {
        tuple.iter().collect()
    } else {
        return Err(expected());
    };
    items
        .iter()
        .map(|item| item.extract::<String>().map_err(|_| expected()))
        .collect()
}

/// The names of the parameters `frozen` marks, in `PARAMETER_NAMES` order.
fn frozen_names(frozen: &[bool]) -> Vec<&'static str> {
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
    #[pyo3(signature = (
        vehicle,
        *,
        motor_model = "exact".to_owned(),
        cart_aware = false,
        process_noise = None,
        measurement_noise = None,
        initial_std = None,
        initial = None,
        warm_start = None,
        imu_position = None,
        lever_arm = "full".to_owned(),
        frozen = None,
    ))]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(
        text_signature = "(vehicle, *, motor_model=\"exact\", cart_aware=False, process_noise=None, measurement_noise=None, initial_std=None, initial=None, warm_start=None, imu_position=None, lever_arm=\"full\", frozen=None)"
    )]
    fn new(
        #[pyo3(from_py_with = crate::scalars::vehicle)] vehicle: Bound<'_, PyVehicle>,
        #[pyo3(from_py_with = crate::scalars::text::motor_model)] motor_model: String,
        #[pyo3(from_py_with = crate::scalars::flag::cart_aware)] cart_aware: bool,
        process_noise: Option<&Bound<'_, PyAny>>,
        measurement_noise: Option<&Bound<'_, PyAny>>,
        initial_std: Option<&Bound<'_, PyAny>>,
        initial: Option<&Bound<'_, PyAny>>,
        warm_start: Option<&Bound<'_, PyAny>>,
        imu_position: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::scalars::text::lever_arm)] lever_arm: String,
        frozen: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let v = vehicle.get().inner();
        let build = || -> PyResult<Self> {
            let c = config(&Settings {
                motor_model: &motor_model,
                cart_aware,
                process_noise,
                measurement_noise,
                initial_std,
                warm_start,
                imu_position,
                lever_arm: &lever_arm,
                frozen,
            })?;
            let inner = match initial_parameters(v, initial)? {
                Some(p) => ParameterEkf::with_initial(v, c, &p),
                None => ParameterEkf::new(v, c),
            }
            .py()?;
            Ok(Self { inner })
        };
        build().map_err(|e| narrow::<PyEstimatorError>(vehicle.py(), e))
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

/// Runs the filter over a recorded flight; `frozen` names parameters held at
/// their guesses, listed again in the result's `frozen`.
#[pyfunction]
#[pyo3(signature = (
    t,
    gyro,
    accel,
    u_in,
    vehicle,
    *,
    commands = "held".to_owned(),
    cart_angle = None,
    cart_rate = None,
    cart_acceleration = None,
    motor_model = "exact".to_owned(),
    cart_aware = false,
    process_noise = None,
    measurement_noise = None,
    initial_std = None,
    initial = None,
    warm_start = None,
    imu_position = None,
    lever_arm = "full".to_owned(),
    frozen = None,
))]
#[allow(clippy::too_many_arguments)]
#[pyo3(
    text_signature = "(t, gyro, accel, u_in, vehicle, *, commands=\"held\", cart_angle=None, cart_rate=None, cart_acceleration=None, motor_model=\"exact\", cart_aware=False, process_noise=None, measurement_noise=None, initial_std=None, initial=None, warm_start=None, imu_position=None, lever_arm=\"full\", frozen=None)"
)]
pub fn identify<'py>(
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    gyro: &Bound<'py, PyAny>,
    accel: &Bound<'py, PyAny>,
    u_in: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::scalars::vehicle)] vehicle: Bound<'py, PyVehicle>,
    #[pyo3(from_py_with = crate::scalars::text::commands)] commands: String,
    cart_angle: Option<&Bound<'py, PyAny>>,
    cart_rate: Option<&Bound<'py, PyAny>>,
    cart_acceleration: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::scalars::text::motor_model)] motor_model: String,
    #[pyo3(from_py_with = crate::scalars::flag::cart_aware)] cart_aware: bool,
    process_noise: Option<&Bound<'py, PyAny>>,
    measurement_noise: Option<&Bound<'py, PyAny>>,
    initial_std: Option<&Bound<'py, PyAny>>,
    initial: Option<&Bound<'py, PyAny>>,
    warm_start: Option<&Bound<'py, PyAny>>,
    imu_position: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::scalars::text::lever_arm)] lever_arm: String,
    frozen: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let run = || -> PyResult<Bound<'py, PyDict>> {
        let v = *vehicle.get().inner();
        let c = config(&Settings {
            motor_model: &motor_model,
            cart_aware,
            process_noise,
            measurement_noise,
            initial_std,
            warm_start,
            imu_position,
            lever_arm: &lever_arm,
            frozen,
        })?;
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
                    "`{argument}`: given without cart_aware=True, where the filter would ignore \
                     it (the vehicle is taken as rigid); pass cart_aware=True or leave it out"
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
        let n = result.len();
        let p = result.names.len();
        let d = PyDict::new(py);
        d.set_item("names", PyList::new(py, &result.names)?)?;
        d.set_item("parameters", to_array(py, &[n, p], result.parameters)?)?;
        d.set_item("std", to_array(py, &[n, p], result.std)?)?;
        let omega: Vec<f64> = result.omega.iter().flatten().copied().collect();
        d.set_item("omega", to_array(py, &[n, 3], omega)?)?;
        d.set_item("nis", to_array(py, &[n], result.nis)?)?;
        d.set_item("final", estimates_dict(py, &result.final_estimate)?)?;
        d.set_item("frozen", PyList::new(py, frozen_names(&result.frozen))?)?;
        d.set_item("downweighted", result.counts.downweighted)?;
        d.set_item("bounded", result.counts.bounded)?;
        d.set_item("warm_up", result.counts.warm_up)?;
        Ok(d)
    };
    run().map_err(|e| narrow::<PyEstimatorError>(py, e))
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
