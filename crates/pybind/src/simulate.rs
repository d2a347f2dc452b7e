//! `hover_command` and `simulate_open_loop`: the vehicle flown open loop with
//! [`quadcart_core::integrate::step`] (RK4 at a fixed step).

use nalgebra::{Vector3, Vector4};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quadcart_core::cart::CartProfile;
use quadcart_core::dynamics::{CartCoupling, Dynamics, Input, State};
use quadcart_core::error::Sig;
use quadcart_core::{CoreError, Quaternion, ROTOR_COUNT, integrate};

use crate::arrays::{
    NdArray, check_finite, float_text, read_rows, read_scalar, read_vector, to_array, values_text,
};
use crate::errors::{ResultExt, invalid};
use crate::vehicle::PyVehicle;

/// Most steps one call of `simulate_open_loop` integrates (about 2 GB of results).
const MAX_STEPS: usize = 10_000_000;

/// The motor commands `u_in` (one per rotor, in `[0, 1]`) that hold the vehicle
/// still and level with the cart fixed at `cart_angle` (rad).
#[pyfunction]
#[pyo3(signature = (vehicle, *, cart_angle = 0.0))]
pub fn hover_command<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::scalars::vehicle)] vehicle: Bound<'py, PyVehicle>,
    #[pyo3(from_py_with = crate::scalars::real::cart_angle)] cart_angle: f64,
) -> PyResult<NdArray<'py>> {
    check_finite("cart_angle", cart_angle)?;
    let u = Dynamics::new(*vehicle.get().inner())
        .hover_command(cart_angle)
        .py()?;
    to_array(py, &[ROTOR_COUNT], u.iter().copied().collect())
}

/// The number of steps `duration / dt`, which must be a positive integer.
fn step_count(duration: f64, dt: f64) -> PyResult<usize> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(invalid(format!(
            "`dt`: must be finite and positive, got {}",
            float_text(dt)
        )));
    }
    if !(duration.is_finite() && duration > 0.0) {
        return Err(invalid(format!(
            "`duration`: must be finite and positive, got {}",
            float_text(duration)
        )));
    }
    let ratio = duration / dt;
    let steps = ratio.round();
    if (ratio - steps).abs() > 1e-9 * steps.max(1.0) || steps < 1.0 {
        return Err(invalid(format!(
            "`duration`: must be a whole number of steps `dt`, got duration / dt = {}",
            Sig(ratio)
        )));
    }
    if steps > MAX_STEPS as f64 {
        return Err(invalid(format!(
            "`duration`, `dt`: {} s in steps of {} s make {} steps, more than the {MAX_STEPS} of one call",
            Sig(duration),
            Sig(dt),
            Sig(steps)
        )));
    }
    // `steps` is a positive integer not above MAX_STEPS, so the cast is exact.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    Ok(steps as usize)
}

/// Fails if `dict` has a key outside `allowed`.
pub(crate) fn check_keys(name: &str, dict: &Bound<'_, PyDict>, allowed: &[&str]) -> PyResult<()> {
    for key in dict.keys() {
        let text: String = key
            .extract()
            .map_err(|_| invalid(format!("`{name}`: keys must be strings, got {key}")))?;
        if !allowed.contains(&text.as_str()) {
            let expected: Vec<String> = allowed.iter().map(|k| format!("'{k}'")).collect();
            return Err(invalid(format!(
                "`{name}`: unknown key {}, expected one of {}",
                key.repr()?,
                expected.join(", ")
            )));
        }
    }
    Ok(())
}

/// Reads the optional argument `name` as a dict.
fn as_dict<'a, 'py>(name: &str, obj: &'a Bound<'py, PyAny>) -> PyResult<&'a Bound<'py, PyDict>> {
    obj.cast::<PyDict>()
        .map_err(|_| invalid(format!("`{name}`: expected a dict or None")))
}

/// Reads a required number `dict[key]`.
fn required_number(name: &str, dict: &Bound<'_, PyDict>, key: &str) -> PyResult<f64> {
    let value = dict
        .get_item(key)?
        .ok_or_else(|| invalid(format!("`{name}`: missing key '{key}'")))?;
    read_scalar(&format!("{name}['{key}']"), &value)
}

/// The cart profile from `None` (held at 0) or a dict such as
/// `{"profile": "sweep", "from": a, "to": b, "rate": r}`.
pub(crate) fn cart_profile(cart: Option<&Bound<'_, PyAny>>) -> PyResult<CartProfile> {
    let Some(cart) = cart.filter(|c| !c.is_none()) else {
        return Ok(CartProfile::Fixed { angle: 0.0 });
    };
    let dict = as_dict("cart", cart)?;
    let kind: String = dict
        .get_item("profile")?
        .ok_or_else(|| {
            invalid("`cart`: missing key 'profile' ('fixed', 'constant_rate' or 'sweep')")
        })?
        .extract()
        .map_err(|_| invalid("`cart['profile']`: expected a string"))?;
    let profile = match kind.as_str() {
        "fixed" => {
            check_keys("cart", dict, &["profile", "angle"])?;
            CartProfile::Fixed {
                angle: required_number("cart", dict, "angle")?,
            }
        }
        "constant_rate" => {
            check_keys("cart", dict, &["profile", "initial_angle", "rate"])?;
            CartProfile::ConstantRate {
                initial_angle: required_number("cart", dict, "initial_angle")?,
                rate: required_number("cart", dict, "rate")?,
            }
        }
        "sweep" => {
            check_keys("cart", dict, &["profile", "from", "to", "rate"])?;
            CartProfile::Sweep {
                from: required_number("cart", dict, "from")?,
                to: required_number("cart", dict, "to")?,
                rate: required_number("cart", dict, "rate")?,
            }
        }
        other => {
            return Err(invalid(format!(
                "`cart['profile']`: unknown profile '{other}', expected 'fixed', 'constant_rate' or 'sweep'"
            )));
        }
    };
    profile.validate().py()?;
    Ok(profile)
}

/// The initial state from `None` or a dict with any of `position`, `velocity`,
/// `attitude`, `omega`, `motor`; the rest defaults to rest at the origin, level,
/// motors at the hover command.
fn read_initial_state(
    dynamics: &Dynamics,
    profile: &CartProfile,
    given: Option<&Bound<'_, PyAny>>,
) -> PyResult<State> {
    let cart_angle = profile.angle(0.0);
    let dict = match given.filter(|g| !g.is_none()) {
        Some(obj) => Some(as_dict("initial_state", obj)?),
        None => None,
    };
    let item = |key: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
        match dict {
            Some(d) => Ok(d.get_item(key)?.filter(|v| !v.is_none())),
            None => Ok(None),
        }
    };
    if let Some(d) = dict {
        check_keys(
            "initial_state",
            d,
            &["position", "velocity", "attitude", "omega", "motor"],
        )?;
    }
    let vector3 = |key: &str| -> PyResult<Vector3<f64>> {
        match item(key)? {
            Some(v) => Ok(Vector3::from(read_vector::<3>(
                &format!("initial_state['{key}']"),
                &v,
            )?)),
            None => Ok(Vector3::zeros()),
        }
    };
    let attitude = match item("attitude")? {
        Some(v) => {
            let [w, x, y, z] = read_vector::<4>("initial_state['attitude']", &v)?;
            Quaternion::new(w, x, y, z)
                .normalize()
                .map_err(|err| invalid(format!("`initial_state['attitude']`: {err}")))?
        }
        None => Quaternion::IDENTITY,
    };
    let motor = match item("motor")? {
        Some(v) => {
            let motor = read_vector::<4>("initial_state['motor']", &v)?;
            if motor.iter().any(|u| !(0.0..=1.0).contains(u)) {
                return Err(invalid(format!(
                    "`initial_state['motor']`: motor states must be in [0, 1], got {}",
                    values_text(&motor)
                )));
            }
            Vector4::from(motor)
        }
        None => dynamics.hover_command(cart_angle).py()?,
    };
    Ok(State {
        time: 0.0,
        position: vector3("position")?,
        velocity: vector3("velocity")?,
        attitude,
        omega: vector3("omega")?,
        motor,
        cart_angle,
    })
}

/// Every sample of a flight, in row-major buffers.
struct Trajectory {
    samples: usize,
    t: Vec<f64>,
    position: Vec<f64>,
    com: Vec<f64>,
    velocity: Vec<f64>,
    attitude: Vec<f64>,
    omega: Vec<f64>,
    motor: Vec<f64>,
    cart_angle: Vec<f64>,
    saturated: Vec<bool>,
}

impl Trajectory {
    fn with_capacity(samples: usize) -> Self {
        Self {
            samples: 0,
            t: Vec::with_capacity(samples),
            position: Vec::with_capacity(3 * samples),
            com: Vec::with_capacity(3 * samples),
            velocity: Vec::with_capacity(3 * samples),
            attitude: Vec::with_capacity(4 * samples),
            omega: Vec::with_capacity(3 * samples),
            motor: Vec::with_capacity(4 * samples),
            cart_angle: Vec::with_capacity(samples),
            saturated: Vec::with_capacity(ROTOR_COUNT * samples.saturating_sub(1)),
        }
    }

    fn record(&mut self, dynamics: &Dynamics, s: &State) {
        self.samples += 1;
        self.t.push(s.time);
        self.position.extend_from_slice(s.position.as_slice());
        self.com
            .extend_from_slice(dynamics.centre_of_mass_world(s).as_slice());
        self.velocity.extend_from_slice(s.velocity.as_slice());
        let q = s.attitude;
        self.attitude.extend_from_slice(&[q.w, q.x, q.y, q.z]);
        self.omega.extend_from_slice(s.omega.as_slice());
        self.motor.extend_from_slice(s.motor.as_slice());
        self.cart_angle.push(s.cart_angle);
    }
}

/// Integrates `steps` steps of `dt` from `state`; `commands` holds one row, held,
/// or one row per step. Runs without the GIL.
fn fly(
    dynamics: &Dynamics,
    mut state: State,
    commands: &[[f64; ROTOR_COUNT]],
    cart: CartProfile,
    steps: usize,
    dt: f64,
) -> Result<Trajectory, (usize, f64, CoreError)> {
    let mut out = Trajectory::with_capacity(steps + 1);
    out.record(dynamics, &state);
    for k in 0..steps {
        let row = if commands.len() == 1 { 0 } else { k };
        let input = Input::new(Vector4::from(commands[row]), cart);
        // Time of step k is k·dt exactly, not an accumulated sum.
        #[allow(clippy::cast_precision_loss)]
        let t_next = (k + 1) as f64 * dt;
        let report =
            integrate::step(dynamics, &mut state, &input, dt).map_err(|e| (k, state.time, e))?;
        state.time = t_next;
        state.cart_angle = cart.angle(t_next);
        out.saturated.extend_from_slice(&report.saturated);
        out.record(dynamics, &state);
    }
    Ok(out)
}

/// How the cart acts on the body: `"full"` (the default) or `"quasi_static"`.
fn cart_coupling(name: &str) -> PyResult<CartCoupling> {
    match name {
        "full" => Ok(CartCoupling::Full),
        "quasi_static" => Ok(CartCoupling::QuasiStatic),
        other => Err(invalid(format!(
            "`coupling`: expected 'full' or 'quasi_static', got '{other}'"
        ))),
    }
}

/// Flies `vehicle` open loop for `duration` seconds in steps of `dt` and returns
/// every sample as numpy arrays.
#[pyfunction]
#[pyo3(signature = (vehicle, u_in, duration, *, dt = 0.001, initial_state = None, cart = None, coupling = "full".to_owned()))]
#[allow(clippy::too_many_arguments)]
#[pyo3(
    text_signature = "(vehicle, u_in, duration, *, dt=0.001, initial_state=None, cart=None, coupling=\"full\")"
)]
pub fn simulate_open_loop<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::scalars::vehicle)] vehicle: Bound<'py, PyVehicle>,
    u_in: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::scalars::real::duration)] duration: f64,
    #[pyo3(from_py_with = crate::scalars::real::dt)] dt: f64,
    initial_state: Option<&Bound<'py, PyAny>>,
    cart: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::scalars::text::coupling)] coupling: String,
) -> PyResult<Bound<'py, PyDict>> {
    let steps = step_count(duration, dt)?;
    let commands = read_rows::<ROTOR_COUNT>("u_in", u_in)?;
    if !commands.single && commands.rows.len() != steps {
        return Err(invalid(format!(
            "`u_in`: expected shape (4,) or one row per step ({steps}, 4), got ({}, 4)",
            commands.rows.len()
        )));
    }
    let dynamics = Dynamics::new(*vehicle.get().inner()).with_coupling(cart_coupling(&coupling)?);
    let profile = cart_profile(cart)?;
    if cart.is_some_and(|c| !c.is_none()) && dynamics.vehicle.cart().is_none() {
        return Err(CoreError::NoCart).py();
    }
    let state = read_initial_state(&dynamics, &profile, initial_state)?;
    let rows = commands.rows;
    let trajectory = py
        .detach(|| fly(&dynamics, state, &rows, profile, steps, dt))
        .map_err(|(k, t, err)| invalid(format!("step {k} (t = {t} s): {err}")))?;

    let n = trajectory.samples;
    let result = PyDict::new(py);
    result.set_item("t", to_array(py, &[n], trajectory.t)?)?;
    result.set_item("position", to_array(py, &[n, 3], trajectory.position)?)?;
    result.set_item("com", to_array(py, &[n, 3], trajectory.com)?)?;
    result.set_item("velocity", to_array(py, &[n, 3], trajectory.velocity)?)?;
    result.set_item("attitude", to_array(py, &[n, 4], trajectory.attitude)?)?;
    result.set_item("omega", to_array(py, &[n, 3], trajectory.omega)?)?;
    result.set_item("motor", to_array(py, &[n, 4], trajectory.motor)?)?;
    result.set_item("cart_angle", to_array(py, &[n], trajectory.cart_angle)?)?;
    result.set_item(
        "saturated",
        to_array(py, &[steps, ROTOR_COUNT], trajectory.saturated)?,
    )?;
    Ok(result)
}

/// Adds the simulation functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(hover_command, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_open_loop, m)?)?;
    Ok(())
}
