//! `quadcart.Controller`: the geometric tracking controller of
//! `quadcart-control` with its cart-aware allocation, one step per call.
//!
//! `state` and `reference` are dicts of arrays; the controller keeps its
//! integrator and lag-compensation memory between calls, so call it at its
//! `rate`.

use nalgebra::Vector3;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quadcart_control::{Command, ControlError, Controller, ControllerConfig, Gains, Observation};
use quadcart_core::Quaternion;
use quadcart_core::cart::CartKinematics;
use quadcart_core::flatness::FlatOutput;

use crate::arrays::{NdArray, read_scalar, read_vector, to_array};
use crate::dicts::from_dict;
use crate::errors::{RaisePy, ResultExt, invalid, invalid_field, narrow};
use crate::simulate::check_keys;
use crate::vehicle::PyVehicle;

/// The SE(3) tracking controller with cart-aware allocation.
#[pyclass(module = "quadcart", name = "Controller")]
pub struct PyController {
    inner: Controller,
    period: f64,
    last: Option<Command>,
}

/// `dict[key]` as a 3-vector, or `default` when absent.
fn vector3(
    name: &str,
    dict: &Bound<'_, PyDict>,
    key: &str,
    default: Option<Vector3<f64>>,
) -> PyResult<Vector3<f64>> {
    match (dict.get_item(key)?, default) {
        (Some(v), _) => Ok(Vector3::from(read_vector::<3>(
            &format!("{name}['{key}']"),
            &v,
        )?)),
        (None, Some(d)) => Ok(d),
        (None, None) => Err(invalid(format!("`{name}`: missing key '{key}'"))),
    }
}

/// `dict[key]` as a number, or 0 when absent.
fn number(name: &str, dict: &Bound<'_, PyDict>, key: &str) -> PyResult<f64> {
    dict.get_item(key)?
        .map_or(Ok(0.0), |v| read_scalar(&format!("{name}['{key}']"), &v))
}

fn as_dict<'a, 'py>(name: &str, obj: &'a Bound<'py, PyAny>) -> PyResult<&'a Bound<'py, PyDict>> {
    obj.cast::<PyDict>()
        .map_err(|_| invalid(format!("`{name}`: expected a dict")))
}

/// The observation from `{"position", "attitude", "velocity"?, "omega"?}`.
fn read_state(obj: &Bound<'_, PyAny>) -> PyResult<Observation> {
    let d = as_dict("state", obj)?;
    check_keys("state", d, &["position", "velocity", "attitude", "omega"])?;
    let q = d
        .get_item("attitude")?
        .ok_or_else(|| invalid("`state`: missing key 'attitude'"))?;
    let q = read_vector::<4>("state['attitude']", &q)?;
    Ok(Observation {
        position: vector3("state", d, "position", None)?,
        velocity: vector3("state", d, "velocity", Some(Vector3::zeros()))?,
        attitude: Quaternion::new(q[0], q[1], q[2], q[3]),
        omega: vector3("state", d, "omega", Some(Vector3::zeros()))?,
    })
}

/// The flat reference from `{"position", "velocity"?, ..., "yaw"?, ...}`.
fn read_reference(obj: &Bound<'_, PyAny>) -> PyResult<FlatOutput> {
    let d = as_dict("reference", obj)?;
    let keys = [
        "position",
        "velocity",
        "acceleration",
        "jerk",
        "snap",
        "yaw",
        "yaw_rate",
        "yaw_acceleration",
    ];
    check_keys("reference", d, &keys)?;
    let zero = Some(Vector3::zeros());
    Ok(FlatOutput {
        position: vector3("reference", d, "position", None)?,
        velocity: vector3("reference", d, "velocity", zero)?,
        acceleration: vector3("reference", d, "acceleration", zero)?,
        jerk: vector3("reference", d, "jerk", zero)?,
        snap: vector3("reference", d, "snap", zero)?,
        yaw: number("reference", d, "yaw")?,
        yaw_rate: number("reference", d, "yaw_rate")?,
        yaw_acceleration: number("reference", d, "yaw_acceleration")?,
    })
}

/// The controller's error about an input of `Controller.command`, naming the
/// input as Python spells it: its `cart.rate` is the argument `cart_rate`,
/// `observation.velocity` is `state['velocity']`, `reference.jerk` is
/// `reference['jerk']`. The bounds themselves are the controller's
/// (`quadcart_control::config::MAX_MAGNITUDE`).
fn command_error(error: ControlError) -> PyErr {
    let Some(field) = error.field() else {
        return error.into_py_err();
    };
    let name = if let Some(rest) = field.strip_prefix("cart.") {
        format!("cart_{rest}")
    } else if let Some(rest) = field.strip_prefix("observation.") {
        format!("state['{rest}']")
    } else if let Some(rest) = field.strip_prefix("reference.") {
        format!("reference['{rest}']")
    } else {
        return error.into_py_err();
    };
    invalid_field(&name, format!("`{name}`: {}", error.reason()))
}

#[pymethods]
impl PyController {
    /// A controller for `vehicle` (its model), stepped at `rate` Hz.
    /// `gains` is a dict in the scenario file's `controller.gains` schema
    /// (`{"position": {"natural_frequency": 4.0, "damping": 0.9}, ...}`);
    /// missing entries keep the defaults.
    #[new]
    #[pyo3(signature = (vehicle, *, gains = None, cart_aware = true, rate = 222.0, motor_lag_compensation = None))]
    fn new(
        py: Python<'_>,
        #[pyo3(from_py_with = crate::scalars::vehicle)] vehicle: Bound<'_, PyVehicle>,
        gains: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::scalars::flag::cart_aware)] cart_aware: bool,
        #[pyo3(from_py_with = crate::scalars::real::rate)] rate: f64,
        #[pyo3(from_py_with = crate::scalars::optional_flag::motor_lag_compensation)]
        motor_lag_compensation: Option<bool>,
    ) -> PyResult<Self> {
        let build = || -> PyResult<Self> {
            let period = quadcart_control::config::period_of_rate(rate).py()?;
            let gains: Gains = match gains.filter(|g| !g.is_none()) {
                Some(g) => from_dict("gains", "gains", g)?,
                None => Gains::default(),
            };
            let mut config = ControllerConfig {
                gains,
                cart_aware,
                ..ControllerConfig::default()
            };
            if let Some(lag) = motor_lag_compensation {
                config.motor_lag_compensation = lag;
            }
            let inner = Controller::new(vehicle.get().inner(), config).py()?;
            Ok(Self {
                inner,
                period,
                last: None,
            })
        };
        build().map_err(|e| narrow::<crate::errors::ControlError>(py, e))
    }

    /// One step: motor commands `u_in` in `[0, 1]`, shape `(4,)`. `state`:
    /// `position` and `velocity` (m, m/s) of the body-frame origin in the
    /// world, `attitude` `[w, x, y, z]`, body rates `omega` (rad/s);
    /// `reference`: the centre of mass's `position` (required), `velocity`,
    /// `acceleration`, `jerk`, `snap` and `yaw`, `yaw_rate`,
    /// `yaw_acceleration` (0 when absent); the cart's angle (rad),
    /// rate (rad/s) and acceleration (rad/s²).
    #[pyo3(signature = (state, reference, *, cart_angle = 0.0, cart_rate = 0.0, cart_acceleration = 0.0))]
    fn command<'py>(
        &mut self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        reference: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::scalars::real::cart_angle)] cart_angle: f64,
        #[pyo3(from_py_with = crate::scalars::real::cart_rate)] cart_rate: f64,
        #[pyo3(from_py_with = crate::scalars::real::cart_acceleration)] cart_acceleration: f64,
    ) -> PyResult<NdArray<'py>> {
        let mut step = || -> PyResult<NdArray<'py>> {
            let observation = read_state(state)?;
            let reference = read_reference(reference)?;
            let cart = CartKinematics {
                angle: cart_angle,
                rate: cart_rate,
                acceleration: cart_acceleration,
            };
            let command = self
                .inner
                .track(&observation, &reference, &cart, self.period)
                .map_err(command_error)?;
            self.last = Some(command);
            to_array(py, &[4], command.u_in.iter().copied().collect())
        };
        step().map_err(|e| narrow::<crate::errors::ControlError>(py, e))
    }

    /// What the last step decided: `thrusts` (N), `wrench_desired` and
    /// `wrench` (`[collective N, torque N m]`), `saturated`,
    /// `attitude_error` (rad) and `position_error` (m); `None` before the
    /// first step.
    #[getter]
    fn last<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(c) = &self.last else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item(
            "thrusts",
            to_array(py, &[4], c.thrusts.iter().copied().collect())?,
        )?;
        d.set_item(
            "wrench_desired",
            to_array(py, &[4], c.wrench_desired.iter().copied().collect())?,
        )?;
        d.set_item(
            "wrench",
            to_array(py, &[4], c.wrench.iter().copied().collect())?,
        )?;
        d.set_item("saturated", c.saturated)?;
        d.set_item("attitude_error", c.attitude_error)?;
        d.set_item(
            "position_error",
            to_array(py, &[3], c.position_error.iter().copied().collect())?,
        )?;
        Ok(Some(d))
    }

    /// Forgets the integrator and the lag-compensation memory.
    fn reset(&mut self) {
        self.inner.reset();
        self.last = None;
    }
}

/// Adds `Controller` to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyController>()
}
