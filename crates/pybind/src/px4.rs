//! PX4 flight logs (ULog) through `quadcart-px4`: the engine of the
//! pure-Python `quadcart.px4`, which documents the public API.
//!
//! - `_px4_load_ulog`: [`Px4Log::read`] as a dict of numpy arrays, the motor
//!   commands and rotor geometry in quadcart's rotor order.
//! - `_px4_airborne_window`: [`airborne_window`] over the `t` and `u_in` of
//!   such a dict.
//! - `_px4_identify`: [`quadcart_px4::identify`] as a dict, with its report
//!   (the `Display` text that `quadcart identify flight.ulg` prints). The EKF
//!   keywords are parsed by the same helpers as `quadcart.identify`'s.
//! - `_px4_write_ulog`: a [`UlogWriter`] fed from numpy arrays, one ULog
//!   field type per dtype.
//!
//! The GIL is released while a log is read, identified or written. Argument
//! errors are `quadcart.Px4Error`; a file that cannot be opened is the
//! `OSError` of its `errno` (`errors.rs`).

use std::path::PathBuf;

use numpy::{PyArrayDescrMethods, PyReadonlyArrayDyn, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};
use quadcart_core::ROTOR_COUNT;
use quadcart_estimator::PARAMETER_NAMES;
use quadcart_px4::commands::CommandSource;
use quadcart_px4::identify::identify_log;
use quadcart_px4::{
    FieldKind, Frame, IdentifyOptions, LoadOptions, Px4Identification, Px4Log, SourceChoice,
    UlogWriter, WindowChoice, WindowOptions,
};

use crate::arrays::{check_finite, read_rows_any, to_array};
use crate::errors::{Px4Error as PyPx4Error, ResultExt, invalid, narrow};
use crate::estimator::{
    column, command_timing, filter_config, identification_dict, initial_parameters,
};
use crate::vehicle::PyVehicle;

/// The largest integer every `f64` below it represents exactly (2⁵³): the
/// writer takes field values as `f64`.
const EXACT_INTEGER: f64 = 9_007_199_254_740_992.0;

// ---- options --------------------------------------------------------------------

/// `source=` as a [`SourceChoice`].
fn source_choice(source: &str) -> PyResult<SourceChoice> {
    SourceChoice::from_name(source).ok_or_else(|| {
        invalid(format!(
            "`source`: must be \"auto\", \"actuator_motors\", \"actuator_outputs\", \
             \"actuator_controls_0\" or \"vehicle_thrust_setpoint\", got \"{source}\""
        ))
    })
}

/// `motor_order=`: four PX4 motor indices (their distinctness and range are
/// checked by `quadcart-px4`).
fn motor_order(obj: &Bound<'_, PyAny>) -> PyResult<[usize; ROTOR_COUNT]> {
    let values = if obj.is_instance_of::<PyString>() {
        None
    } else {
        obj.extract::<Vec<i64>>().ok()
    };
    let order = values
        .and_then(|v| <[i64; ROTOR_COUNT]>::try_from(v).ok())
        .and_then(|v| {
            let mut out = [0; ROTOR_COUNT];
            for (slot, value) in out.iter_mut().zip(v) {
                *slot = usize::try_from(value).ok()?;
            }
            Some(out)
        });
    match order {
        Some(order) => Ok(order),
        None => Err(invalid(format!(
            "`motor_order`: expected {ROTOR_COUNT} distinct PX4 motor indices 0-3 (0 = Motor1), \
             got {}",
            obj.repr()?
        ))),
    }
}

/// `pwm_limits=`: `(min, max)`.
fn pwm_limits(obj: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
    obj.extract::<(f64, f64)>().map_err(|_| {
        invalid(format!(
            "`pwm_limits`: expected (min, max), the output values of zero and full signal, got {}",
            obj.repr()
                .map_or_else(|_| "?".to_owned(), |r| r.to_string())
        ))
    })
}

/// `frame=`: `"x"`, `"h"` or `"+"`.
fn frame(name: &str) -> PyResult<Frame> {
    Frame::from_name(name).ok_or_else(|| {
        invalid(format!(
            "`frame`: must be \"x\", \"h\" or \"+\" (PX4's quadrotor X, H or +), got \"{name}\""
        ))
    })
}

/// The load options from the keywords that say how to read a log
/// (`source`, `motor_order`, `pwm_limits`, `command_delay`, `frame`).
fn load_options(
    source: &str,
    order: Option<&Bound<'_, PyAny>>,
    limits: Option<&Bound<'_, PyAny>>,
    command_delay: f64,
    frame_name: Option<&str>,
) -> PyResult<LoadOptions> {
    Ok(LoadOptions {
        source: source_choice(source)?,
        motor_order: order.map(motor_order).transpose()?,
        pwm_limits: limits.map(pwm_limits).transpose()?,
        command_delay,
        frame: frame_name.map(frame).transpose()?,
    })
}

/// `window=`: `"airborne"`, `None` (the whole log) or `(t_start, t_end)`.
fn window_choice(
    window: Option<&Bound<'_, PyAny>>,
    min_command: f64,
    hover_fraction: f64,
) -> PyResult<WindowChoice> {
    let Some(window) = window else {
        return Ok(WindowChoice::All);
    };
    if let Ok(name) = window.extract::<String>() {
        if name == "airborne" {
            return Ok(WindowChoice::Airborne(WindowOptions {
                min_command,
                hover_fraction,
            }));
        }
    } else if let Ok((t0, t1)) = window.extract::<(f64, f64)>() {
        return Ok(WindowChoice::Range(t0, t1));
    }
    Err(invalid(format!(
        "`window`: expected \"airborne\", None or (t_start, t_end), got {}",
        window.repr()?
    )))
}

// ---- results ----------------------------------------------------------------------

/// `rows` of `W` numbers as an `(N, W)` array.
fn rows_array<'py, const W: usize>(
    py: Python<'py>,
    rows: &[[f64; W]],
) -> PyResult<Bound<'py, PyAny>> {
    let data = rows.iter().flatten().copied().collect();
    Ok(to_array(py, &[rows.len(), W], data)?.into_any())
}

/// `{name: value}` in `PARAMETER_NAMES` order.
fn by_name<'py, T: IntoPyObject<'py> + Clone>(
    py: Python<'py>,
    values: &[T],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, value) in PARAMETER_NAMES.iter().zip(values) {
        d.set_item(name, value.clone())?;
    }
    Ok(d)
}

/// A loaded log as `quadcart.px4.load_ulog` returns it.
fn log_dict<'py>(py: Python<'py>, log: &Px4Log) -> PyResult<Bound<'py, PyDict>> {
    let order = log.motor_order;
    let n = log.t.len();
    let d = PyDict::new(py);
    d.set_item("t", to_array(py, &[n], log.t.clone())?)?;
    d.set_item("gyro", rows_array(py, &log.gyro)?)?;
    d.set_item("accel", rows_array(py, &log.accel)?)?;
    d.set_item("u_in", rows_array(py, &log.u_in)?)?;
    d.set_item("attitude", rows_array(py, &log.attitude)?)?;
    d.set_item("rate_hz", log.rate_hz())?;
    let commands = &log.commands;
    let command_t: Vec<f64> = commands.t_us.iter().map(|&us| us as f64 * 1e-6).collect();
    d.set_item("command_t", to_array(py, &[command_t.len()], command_t)?)?;
    let reordered: Vec<[f64; ROTOR_COUNT]> = commands
        .u
        .iter()
        .map(|u| std::array::from_fn(|i| u[order[i]]))
        .collect();
    d.set_item("command", rows_array(py, &reordered)?)?;
    d.set_item("command_rate_hz", log.command_rate_hz())?;
    d.set_item("source", commands.source.name())?;
    d.set_item("motor_order", PyTuple::new(py, order)?)?;
    let rotors = &log.geometry.rotors;
    let position: Vec<[f64; 3]> = order.iter().map(|&j| rotors[j].position.into()).collect();
    d.set_item("rotor_position", rows_array(py, &position)?)?;
    let direction: Vec<f64> = order.iter().map(|&j| rotors[j].direction).collect();
    d.set_item("rotor_direction", to_array(py, &[ROTOR_COUNT], direction)?)?;
    d.set_item("thrust_model_factor", commands.thrust_model_factor)?;
    match &commands.source {
        CommandSource::ActuatorOutputs { map, .. } => {
            let limits: Vec<[f64; 2]> = order
                .iter()
                .map(|&j| [map.limits[j].0, map.limits[j].1])
                .collect();
            d.set_item("output_limits", rows_array(py, &limits)?)?;
        }
        _ => d.set_item("output_limits", py.None())?,
    }
    d.set_item("start_timestamp_us", log.start_timestamp_us)?;
    d.set_item("path", &log.path)?;
    d.set_item("geometry_source", log.geometry.source.to_string())?;
    d.set_item("px4_version", log.ulog.px4_version())?;
    let parameters = PyDict::new(py);
    for (name, value) in &log.ulog.parameters {
        parameters.set_item(name, value)?;
    }
    d.set_item("parameters", parameters)?;
    Ok(d)
}

/// An identification as `quadcart.px4.identify` returns it.
fn px4_identification_dict<'py>(
    py: Python<'py>,
    r: &Px4Identification,
) -> PyResult<Bound<'py, PyDict>> {
    let e = &r.estimates;
    let a = &r.assessment;
    let d = identification_dict(py, e)?;
    let log = &r.log;
    let t = &log.t[r.rows.clone()];
    d.set_item("t", to_array(py, &[t.len()], t.to_vec())?)?;
    d.set_item("gyro", rows_array(py, &log.gyro[r.rows.clone()])?)?;
    d.set_item("window", r.window)?;
    d.set_item("source", log.commands.source.name())?;
    d.set_item("motor_order", PyTuple::new(py, log.motor_order)?)?;

    d.set_item("identifiable", by_name(py, &a.identifiable)?)?;
    d.set_item("reasons", by_name(py, &a.reasons)?)?;
    let plausible = PyDict::new(py);
    let plausibility = PyDict::new(py);
    for check in &r.checks {
        plausible.set_item(check.name, check.plausible)?;
        plausibility.set_item(check.name, &check.reason)?;
    }
    d.set_item("plausible", plausible)?;
    d.set_item("plausibility", plausibility)?;
    d.set_item("hover_balance", a.hover_balance)?;

    let px4 = PyDict::new(py);
    let hover = r.px4.hover_thrust.as_ref();
    px4.set_item("hover_thrust", hover.map(|h| h.hover_thrust))?;
    px4.set_item(
        "max_thrust_over_mass",
        hover.map(|h| h.max_thrust_over_mass),
    )?;
    let esc = r.px4.esc.as_ref();
    px4.set_item("esc_rpm_correlation", esc.map(|c| c.correlation.clone()))?;
    px4.set_item("esc_matches", esc.map(|c| c.matches))?;
    d.set_item("px4", px4)?;

    let assessment = PyDict::new(py);
    assessment.set_item("imu_rate_hz", a.imu_rate_hz)?;
    assessment.set_item("command_rate_hz", a.command_rate_hz)?;
    assessment.set_item("time_constant", a.time_constant)?;
    assessment.set_item("commands_resolve", a.commands_resolve)?;
    assessment.set_item("excitation", to_array(py, &[3], a.excitation.to_vec())?)?;
    assessment.set_item(
        "excitation_noise",
        to_array(py, &[3], a.excitation_noise.to_vec())?,
    )?;
    assessment.set_item("airborne", a.airborne)?;
    d.set_item("assessment", assessment)?;

    d.set_item("vehicle", Bound::new(py, PyVehicle::from_inner(r.vehicle))?)?;
    d.set_item("guess", by_name(py, &r.guess.to_array())?)?;
    d.set_item("geometry_source", log.geometry.source.to_string())?;
    d.set_item("px4_version", log.ulog.px4_version())?;
    Ok(d)
}

// ---- functions --------------------------------------------------------------------

/// Reads a PX4 log (`quadcart.px4.load_ulog`; `motor_order=None` is PX4's
/// own order here).
#[pyfunction]
#[pyo3(name = "_px4_load_ulog")]
#[pyo3(signature = (path, *, source = "auto".to_owned(), motor_order = None, pwm_limits = None, command_delay = 0.0, frame = None))]
#[pyo3(
    text_signature = "(path, *, source=\"auto\", motor_order=None, pwm_limits=None, command_delay=0.0, frame=None)"
)]
fn load_ulog<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::scalars::path::path)] path: PathBuf,
    #[pyo3(from_py_with = crate::scalars::text::source)] source: String,
    motor_order: Option<&Bound<'py, PyAny>>,
    pwm_limits: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::scalars::real::command_delay)] command_delay: f64,
    #[pyo3(from_py_with = crate::scalars::optional_text::frame)] frame: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let run = || -> PyResult<Bound<'py, PyDict>> {
        let options = load_options(
            &source,
            motor_order,
            pwm_limits,
            command_delay,
            frame.as_deref(),
        )?;
        let log = py.detach(|| Px4Log::read(&path, &options)).py()?;
        log_dict(py, &log)
    };
    run().map_err(|e| narrow::<PyPx4Error>(py, e))
}

/// The airborne window `(t_start, t_end)` of a loaded log's `t` (N,) and
/// `u_in` (N, 4) (`quadcart.px4.airborne_window`).
#[pyfunction]
#[pyo3(name = "_px4_airborne_window")]
#[pyo3(signature = (t, u_in, path, *, min_command = 0.25, hover_fraction = 0.95))]
fn window<'py>(
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    u_in: &Bound<'py, PyAny>,
    path: String,
    #[pyo3(from_py_with = crate::scalars::real::min_command)] min_command: f64,
    #[pyo3(from_py_with = crate::scalars::real::hover_fraction)] hover_fraction: f64,
) -> PyResult<(f64, f64)> {
    let run = || -> PyResult<(f64, f64)> {
        let t = column("t", t)?;
        let u_in = read_rows_any::<ROTOR_COUNT>("u_in", u_in)?.rows;
        if t.len() != u_in.len() || t.is_empty() {
            return Err(invalid(format!(
                "`log`: \"t\" has {} samples and \"u_in\" {}; expected the same number, at least 1",
                t.len(),
                u_in.len()
            )));
        }
        let options = WindowOptions {
            min_command,
            hover_fraction,
        };
        let (first, last) = quadcart_px4::airborne_rows(&u_in, options, &path).py()?;
        Ok((t[first], t[last]))
    };
    run().map_err(|e| narrow::<PyPx4Error>(py, e))
}

/// Identifies a PX4 log (`quadcart.px4.identify`): the result dict and the
/// report text. `window` is required here: `None` is the whole log.
#[pyfunction]
#[pyo3(name = "_px4_identify")]
#[pyo3(signature = (
    path,
    *,
    vehicle = None,
    window,
    min_command = 0.25,
    hover_fraction = 0.95,
    source = "auto".to_owned(),
    motor_order = None,
    pwm_limits = None,
    command_delay = 0.0,
    commands = "held".to_owned(),
    cart_angle = None,
    mass = None,
    time_constant = None,
    frame = None,
    estimate_all = false,
    filter = None,
    initial = None,
))]
#[allow(clippy::too_many_arguments)]
#[pyo3(
    text_signature = "(path, *, vehicle=None, window, min_command=0.25, hover_fraction=0.95, source=\"auto\", motor_order=None, pwm_limits=None, command_delay=0.0, commands=\"held\", cart_angle=None, mass=None, time_constant=None, frame=None, estimate_all=False, filter=None, initial=None)"
)]
fn identify<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::scalars::path::path)] path: PathBuf,
    #[pyo3(from_py_with = crate::scalars::optional_vehicle)] vehicle: Option<Bound<'py, PyVehicle>>,
    window: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::scalars::real::min_command)] min_command: f64,
    #[pyo3(from_py_with = crate::scalars::real::hover_fraction)] hover_fraction: f64,
    #[pyo3(from_py_with = crate::scalars::text::source)] source: String,
    motor_order: Option<&Bound<'py, PyAny>>,
    pwm_limits: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::scalars::real::command_delay)] command_delay: f64,
    #[pyo3(from_py_with = crate::scalars::text::commands)] commands: String,
    #[pyo3(from_py_with = crate::scalars::optional_real::cart_angle)] cart_angle: Option<f64>,
    #[pyo3(from_py_with = crate::scalars::optional_real::mass)] mass: Option<f64>,
    #[pyo3(from_py_with = crate::scalars::optional_real::time_constant)] time_constant: Option<f64>,
    #[pyo3(from_py_with = crate::scalars::optional_text::frame)] frame: Option<String>,
    #[pyo3(from_py_with = crate::scalars::flag::estimate_all)] estimate_all: bool,
    filter: Option<&Bound<'py, PyAny>>,
    initial: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyDict>, String)> {
    let run = || -> PyResult<(Bound<'py, PyDict>, String)> {
        let load = load_options(
            &source,
            motor_order,
            pwm_limits,
            command_delay,
            frame.as_deref(),
        )?;
        let timing = command_timing(&commands)?;
        let config = filter_config(filter)?;
        // `None` lets the log's EKF2_IMU_POS_X/Y/Z decide.
        let imu_position_given = match filter.map(|f| f.cast::<PyDict>()) {
            Some(Ok(d)) => d.contains("imu_position")?,
            _ => false,
        };
        let imu_position = imu_position_given.then_some(config.imu_position);
        let cart_angle = cart_angle
            .map(|a| check_finite("cart_angle", a))
            .transpose()?;
        let vehicle = vehicle.map(|v| *v.get().inner());
        let mut options = IdentifyOptions {
            load,
            window: window_choice(window, min_command, hover_fraction)?,
            commands: timing,
            config,
            initial: None,
            vehicle,
            mass,
            time_constant,
            cart_angle,
            imu_position,
            estimate_all,
        };
        let result = match (initial, vehicle) {
            (Some(initial), Some(v)) => {
                options.initial = initial_parameters(&v, Some(initial))?;
                py.detach(|| quadcart_px4::identify(&path, &options)).py()?
            }
            (Some(initial), None) => {
                // The guesses `initial` amends are those of the vehicle the
                // log implies, known once the log is read: identify with
                // them, then again from the amended guesses.
                let first = py.detach(|| quadcart_px4::identify(&path, &options)).py()?;
                options.initial = initial_parameters(&first.vehicle, Some(initial))?;
                py.detach(|| identify_log(first.log, &options)).py()?
            }
            (None, _) => py.detach(|| quadcart_px4::identify(&path, &options)).py()?,
        };
        Ok((px4_identification_dict(py, &result)?, result.to_string()))
    };
    run().map_err(|e| narrow::<PyPx4Error>(py, e))
}

// ---- writing --------------------------------------------------------------------

/// One topic instance to write.
struct TopicData {
    name: String,
    multi_id: u8,
    /// (field, type, array length).
    fields: Vec<(String, FieldKind, usize)>,
    timestamp_us: Vec<u64>,
    /// Per field, its values row-major (samples × array length).
    values: Vec<Vec<f64>>,
}

/// A parameter as written: `int32_t` or `float`.
enum ParameterValue {
    Int(i32),
    Float(f32),
}

/// An info value as written: `char[len]` or `uint32_t`.
enum InfoData {
    Text(String),
    Integer(u32),
}

/// `obj` as a numpy array (lists and tuples through `numpy.asarray`).
fn numpy_array<'py>(what: &str, obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyUntypedArray>> {
    let array = obj
        .py()
        .import("numpy")?
        .call_method1("asarray", (obj,))
        .map_err(|err| invalid(format!("{what}: expected an array ({err})")))?;
    Ok(array.cast_into::<PyUntypedArray>()?)
}

/// The ULog field type of a numpy dtype: `float64` is `double`, other floats
/// `float`, integers their own width and sign, `bool` `bool`.
fn field_kind(what: &str, array: &Bound<'_, PyUntypedArray>) -> PyResult<FieldKind> {
    let dtype = array.dtype();
    let kind = match (dtype.kind(), dtype.itemsize()) {
        (b'f', 8) => Some(FieldKind::F64),
        (b'f', 2 | 4) => Some(FieldKind::F32),
        (b'i', 1) => Some(FieldKind::I8),
        (b'i', 2) => Some(FieldKind::I16),
        (b'i', 4) => Some(FieldKind::I32),
        (b'i', 8) => Some(FieldKind::I64),
        (b'u', 1) => Some(FieldKind::U8),
        (b'u', 2) => Some(FieldKind::U16),
        (b'u', 4) => Some(FieldKind::U32),
        (b'u', 8) => Some(FieldKind::U64),
        (b'b', 1) => Some(FieldKind::Bool),
        _ => None,
    };
    kind.ok_or_else(|| {
        invalid(format!(
            "{what}: dtype {} has no ULog field type (use a float, integer or bool dtype)",
            dtype
                .str()
                .map_or_else(|_| "?".to_owned(), |s| s.to_string())
        ))
    })
}

/// The values of `array` (row-major) as `f64`; integers beyond 2⁵³ are
/// rejected, since the writer takes `f64`.
fn field_values(
    what: &str,
    array: &Bound<'_, PyUntypedArray>,
    kind: FieldKind,
) -> PyResult<Vec<f64>> {
    let as_type = |dtype: &str| array.call_method1("astype", (dtype,));
    let values: Vec<f64> = match kind {
        FieldKind::I64 => {
            let ints = as_type("int64")?.extract::<PyReadonlyArrayDyn<'_, i64>>()?;
            ints.as_array().iter().map(|&v| v as f64).collect()
        }
        FieldKind::U64 => {
            let ints = as_type("uint64")?.extract::<PyReadonlyArrayDyn<'_, u64>>()?;
            ints.as_array().iter().map(|&v| v as f64).collect()
        }
        _ => {
            let floats = as_type("float64")?.extract::<PyReadonlyArrayDyn<'_, f64>>()?;
            floats.as_array().iter().copied().collect()
        }
    };
    if matches!(kind, FieldKind::I64 | FieldKind::U64)
        && let Some(v) = values.iter().find(|v| v.abs() > EXACT_INTEGER)
    {
        return Err(invalid(format!(
            "{what}: {v} is beyond 2^53, which cannot be written exactly"
        )));
    }
    Ok(values)
}

/// `timestamp`: unsigned µs, an integer dtype.
fn timestamps(what: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<u64>> {
    let array = numpy_array(what, obj)?;
    let kind = array.dtype().kind();
    if array.ndim() != 1 || !matches!(kind, b'i' | b'u') {
        return Err(invalid(format!(
            "{what}: expected a 1-D integer array of µs (uint64), got shape {:?} of dtype {}",
            array.shape(),
            array.dtype().str()?
        )));
    }
    if kind == b'u' {
        let raw = array
            .call_method1("astype", ("uint64",))?
            .extract::<PyReadonlyArrayDyn<'_, u64>>()?;
        return Ok(raw.as_array().iter().copied().collect());
    }
    let ints = array
        .call_method1("astype", ("int64",))?
        .extract::<PyReadonlyArrayDyn<'_, i64>>()?;
    ints.as_array()
        .iter()
        .map(|&v| u64::try_from(v).map_err(|_| invalid(format!("{what}: {v} µs is negative"))))
        .collect()
}

/// One entry of `topics`: `(name, multi_id, {field: array})`.
fn topic_data(index: usize, entry: &Bound<'_, PyAny>) -> PyResult<TopicData> {
    let what = format!("`topics[{index}]`");
    let (name, multi_id, fields): (String, u8, Bound<'_, PyDict>) =
        entry.extract().map_err(|_| {
            invalid(format!(
                "{what}: expected (name, multi_id, {{field: array}}) with multi_id 0-255, got {}",
                entry
                    .repr()
                    .map_or_else(|_| "?".to_owned(), |r| r.to_string())
            ))
        })?;
    let what = format!("`topics[{index}]` ({name})");
    let Some(stamps) = fields.get_item("timestamp")? else {
        return Err(invalid(format!(
            "{what}: has no \"timestamp\" (uint64 µs, which every ULog topic has)"
        )));
    };
    let timestamp_us = timestamps(&format!("{what} \"timestamp\""), &stamps)?;
    let samples = timestamp_us.len();
    let mut out = TopicData {
        name,
        multi_id,
        fields: Vec::new(),
        timestamp_us,
        values: Vec::new(),
    };
    for (key, value) in fields.iter() {
        let field: String = key
            .extract()
            .map_err(|_| invalid(format!("{what}: field names must be strings, got {key}")))?;
        if field == "timestamp" {
            continue;
        }
        let where_ = format!("{what} \"{field}\"");
        let array = numpy_array(&where_, &value)?;
        let len = match array.shape() {
            [n] if *n == samples => 1,
            [n, k] if *n == samples => *k,
            shape => {
                return Err(invalid(format!(
                    "{where_}: expected shape ({samples},) or ({samples}, k) like \"timestamp\", got {shape:?}"
                )));
            }
        };
        let kind = field_kind(&where_, &array)?;
        out.values.push(field_values(&where_, &array, kind)?);
        out.fields.push((field, kind, len));
    }
    Ok(out)
}

/// The entries of the dict argument `arg` (`parameters`, `info`), each value
/// read by `read(name, value)`; a key that is not a string is an error calling
/// the keys `keys`.
fn named_values<T>(
    arg: &str,
    keys: &str,
    obj: &Bound<'_, PyDict>,
    read: impl Fn(&str, &Bound<'_, PyAny>) -> PyResult<T>,
) -> PyResult<Vec<(String, T)>> {
    obj.iter()
        .map(|(key, value)| {
            let name: String = key
                .extract()
                .map_err(|_| invalid(format!("`{arg}`: {keys} must be strings, got {key}")))?;
            let read = read(&name, &value)?;
            Ok((name, read))
        })
        .collect()
}

/// `parameters`: `{name: int | float}`.
fn parameter_values(obj: &Bound<'_, PyDict>) -> PyResult<Vec<(String, ParameterValue)>> {
    named_values("parameters", "names", obj, |name, value| {
        if let Ok(integer) = value.extract::<i64>() {
            let integer = i32::try_from(integer).map_err(|_| {
                invalid(format!(
                    "`parameters`: {name} = {integer} does not fit an int32 parameter"
                ))
            })?;
            return Ok(ParameterValue::Int(integer));
        }
        if let Ok(float) = value.extract::<f64>() {
            let single = float as f32;
            if float.is_finite() && !single.is_finite() {
                return Err(invalid(format!(
                    "`parameters`: {name} = {float} does not fit a float parameter (float32)"
                )));
            }
            return Ok(ParameterValue::Float(single));
        }
        Err(invalid(format!(
            "`parameters`: {name}: expected an int (int32) or a float (float32), got {}",
            value.repr()?
        )))
    })
}

/// `info`: `{key: str | int}`.
fn info_values(obj: &Bound<'_, PyDict>) -> PyResult<Vec<(String, InfoData)>> {
    named_values("info", "keys", obj, |name, value| {
        if let Ok(text) = value.extract::<String>() {
            return Ok(InfoData::Text(text));
        }
        if let Ok(integer) = value.extract::<u32>() {
            return Ok(InfoData::Integer(integer));
        }
        Err(invalid(format!(
            "`info`: {name}: expected a str or an int 0 to 2^32 - 1 (uint32_t), got {}",
            value.repr()?
        )))
    })
}

/// Writes a ULog file (`quadcart.px4.write_ulog`).
#[pyfunction]
#[pyo3(name = "_px4_write_ulog")]
#[pyo3(signature = (path, topics, *, parameters = None, info = None, start_timestamp_us = 0))]
fn write_ulog(
    py: Python<'_>,
    #[pyo3(from_py_with = crate::scalars::path::path)] path: PathBuf,
    topics: &Bound<'_, PyAny>,
    parameters: Option<&Bound<'_, PyDict>>,
    info: Option<&Bound<'_, PyDict>>,
    #[pyo3(from_py_with = crate::scalars::integer::start_timestamp_us)] start_timestamp_us: i64,
) -> PyResult<()> {
    let run = || -> PyResult<()> {
        if topics.is_instance_of::<PyString>() || topics.is_instance_of::<PyDict>() {
            return Err(invalid(
                "`topics`: expected a list of (name, multi_id, {field: array})",
            ));
        }
        let data: Vec<TopicData> = topics
            .try_iter()
            .map_err(|_| invalid("`topics`: expected a list of (name, multi_id, {field: array})"))?
            .enumerate()
            .map(|(index, entry)| topic_data(index, &entry?))
            .collect::<PyResult<_>>()?;
        let parameters = parameters
            .map(parameter_values)
            .transpose()?
            .unwrap_or_default();
        let info = info.map(info_values).transpose()?.unwrap_or_default();
        let start_timestamp_us = u64::try_from(start_timestamp_us).map_err(|_| {
            invalid(format!(
                "`start_timestamp_us`: must not be negative, got {start_timestamp_us}"
            ))
        })?;
        py.detach(|| write(&path, start_timestamp_us, &data, &parameters, &info))
            .py()
    };
    run().map_err(|e| narrow::<PyPx4Error>(py, e))
}

/// The log of `topics`, `parameters` and `info` written to `path`.
fn write(
    path: &std::path::Path,
    start_timestamp_us: u64,
    topics: &[TopicData],
    parameters: &[(String, ParameterValue)],
    info: &[(String, InfoData)],
) -> Result<(), quadcart_px4::Px4Error> {
    let mut writer = UlogWriter::new(start_timestamp_us);
    for (key, value) in info {
        match value {
            InfoData::Text(text) => writer.info(key, text),
            InfoData::Integer(integer) => writer.info_u32(key, *integer),
        };
    }
    for (name, value) in parameters {
        match value {
            ParameterValue::Int(v) => writer.parameter_i32(name, *v),
            ParameterValue::Float(v) => writer.parameter_f32(name, *v),
        };
    }
    for topic in topics {
        let fields: Vec<(&str, FieldKind, usize)> = topic
            .fields
            .iter()
            .map(|(name, kind, len)| (name.as_str(), *kind, *len))
            .collect();
        let id = writer.topic(&topic.name, topic.multi_id, &fields)?;
        let width: usize = topic.fields.iter().map(|(_, _, len)| len).sum();
        let mut row = Vec::with_capacity(width);
        for (k, &timestamp) in topic.timestamp_us.iter().enumerate() {
            row.clear();
            for ((_, _, len), values) in topic.fields.iter().zip(&topic.values) {
                row.extend_from_slice(&values[k * len..(k + 1) * len]);
            }
            writer.push(id, timestamp, &row)?;
        }
    }
    writer.write(path)
}

/// Adds the PX4 functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(load_ulog, m)?)?;
    m.add_function(wrap_pyfunction!(window, m)?)?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add_function(wrap_pyfunction!(write_ulog, m)?)?;
    Ok(())
}
