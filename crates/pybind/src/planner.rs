//! `plan` and `Trajectory`: quadcart-planner's minimum-snap trajectories.
//!
//! The GIL is released while solving a corridor QP or allocating the segment
//! times, and Ctrl-C stops such a plan; a single banded solve (durations given,
//! no corridor: at most about 2 ms) keeps it. Errors are `quadcart.PlanError`.

use nalgebra::Vector3;
use pyo3::prelude::*;
use quadcart_planner::{
    CorridorMode, EndConditions, Method, PlanError, PlanRequest, Trajectory, plan_until, plan_with,
};

use pyo3::types::PyDict;
use quadcart_planner::feasibility::{FeasibilityLimits, check_samples_per_segment};

use crate::arrays::{NdArray, float_array, float_text, named, read_rows, shape_text, to_array};
use crate::errors::{PlanError as PyPlanError, RaisePy, ResultExt, invalid, narrow};
use crate::signals::SignalWatch;
use crate::simulate::cart_profile;
use crate::vehicle::PyVehicle;

/// Reads any numeric array as float64, naming `name` in errors.
fn any_array<'py>(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let array = float_array(name, obj)?;
    let view = array.as_array();
    let data = match view.as_slice() {
        Some(contiguous) => contiguous.to_vec(),
        None => view.iter().copied().collect(),
    };
    Ok((view.shape().to_vec(), data))
}

/// End conditions from `None` (at rest) or a `(k-1, 3)` array, NaN meaning free.
fn end_conditions(name: &str, obj: Option<&Bound<'_, PyAny>>, k: usize) -> PyResult<EndConditions> {
    let Some(obj) = obj else {
        return Ok(EndConditions::rest(k));
    };
    let (shape, data) = any_array(name, obj)?;
    let rows = k.saturating_sub(1);
    if shape != [rows, 3] && !(rows == 0 && data.is_empty()) {
        return Err(invalid(format!(
            "`{name}`: expected shape ({rows}, 3) for derivatives 1..{} of x, y, z, got {}",
            k.saturating_sub(1),
            shape_text(&shape)
        )));
    }
    if let Some(v) = data.iter().find(|v| v.is_infinite()) {
        return Err(invalid(format!(
            "`{name}`: values must be finite or NaN (free), got {}",
            float_text(*v)
        )));
    }
    Ok(EndConditions {
        rows: data
            .chunks_exact(3)
            .map(|c| core::array::from_fn(|a| (!c[a].is_nan()).then_some(c[a])))
            .collect(),
    })
}

/// Corridor widths from a number (every segment) or an `(m,)` array (`inf` = none).
fn corridor_widths(obj: &Bound<'_, PyAny>, m: usize) -> PyResult<Vec<f64>> {
    let (shape, data) = any_array("corridor", obj)?;
    if let ([], [width]) = (shape.as_slice(), data.as_slice()) {
        return Ok(vec![*width; m]);
    }
    if shape != [m] {
        return Err(invalid(format!(
            "`corridor`: expected a number or shape ({m},), got {}",
            shape_text(&shape)
        )));
    }
    Ok(data)
}

/// A 1-D array of exactly `len` values (`None` for any length).
fn vector(name: &str, obj: &Bound<'_, PyAny>, len: Option<usize>) -> PyResult<Vec<f64>> {
    let (shape, data) = any_array(name, obj)?;
    match (shape.as_slice(), len) {
        ([n], Some(expected)) if *n == expected => Ok(data),
        ([_], None) => Ok(data),
        _ => Err(invalid(format!(
            "`{name}`: expected shape ({},), got {}",
            len.map_or("N".to_owned(), |l| l.to_string()),
            shape_text(&shape)
        ))),
    }
}

/// Plans a minimum-snap trajectory through `waypoints` (thesis chapter 4).
#[pyfunction]
#[pyo3(signature = (
    waypoints,
    durations = None,
    *,
    derivative = 4,
    degree = 7,
    start = None,
    end = None,
    corridor = None,
    corridor_samples = 10,
    corridor_mode = "sampled".to_owned(),
    yaw = None,
    max_speed = None,
    max_acceleration = None,
    time_penalty = None,
))]
#[allow(clippy::too_many_arguments)]
#[pyo3(
    text_signature = "(waypoints, durations=None, *, derivative=4, degree=7, start=None, end=None, corridor=None, corridor_samples=10, corridor_mode=\"sampled\", yaw=None, max_speed=None, max_acceleration=None, time_penalty=None)"
)]
pub fn plan(
    py: Python<'_>,
    waypoints: &Bound<'_, PyAny>,
    durations: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = crate::scalars::integer::derivative)] derivative: i64,
    #[pyo3(from_py_with = crate::scalars::integer::degree)] degree: i64,
    start: Option<&Bound<'_, PyAny>>,
    end: Option<&Bound<'_, PyAny>>,
    corridor: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = crate::scalars::integer::corridor_samples)] corridor_samples: i64,
    #[pyo3(from_py_with = crate::scalars::text::corridor_mode)] corridor_mode: String,
    yaw: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = crate::scalars::optional_real::max_speed)] max_speed: Option<f64>,
    #[pyo3(from_py_with = crate::scalars::optional_real::max_acceleration)]
    max_acceleration: Option<f64>,
    #[pyo3(from_py_with = crate::scalars::optional_real::time_penalty)] time_penalty: Option<f64>,
) -> PyResult<PyTrajectory> {
    let parse_and_solve = || -> PyResult<PyTrajectory> {
        let points = read_rows::<3>("waypoints", waypoints)?;
        if points.single {
            return Err(invalid(
                "`waypoints`: expected shape (m + 1, 3) with at least 2 rows, got (3,)",
            ));
        }
        let waypoints: Vec<Vector3<f64>> = points.rows.iter().map(|r| Vector3::from(*r)).collect();
        let m = waypoints.len().saturating_sub(1);
        let derivative = count("derivative", derivative)?;
        let request = PlanRequest {
            durations: durations
                .map(|d| vector("durations", d, None))
                .transpose()?,
            derivative,
            degree: count("degree", degree)?,
            start: end_conditions("start", start, derivative)?,
            end: end_conditions("end", end, derivative)?,
            corridor: corridor.map(|c| corridor_widths(c, m)).transpose()?,
            corridor_samples: count("corridor_samples", corridor_samples)?,
            corridor_mode: CorridorMode::parse(&corridor_mode).py()?,
            yaw: yaw.map(|y| vector("yaw", y, None)).transpose()?,
            max_speed,
            max_acceleration,
            time_penalty,
            waypoints,
        };
        let planned = if request.is_one_banded_solve() {
            // About 1 µs at a few segments and 2 ms at the 10 000-segment
            // limit: releasing the GIL and watching for signals would cost a
            // tenth of a small plan; a Ctrl-C meanwhile is raised as the call
            // returns.
            plan_with(&request, Method::Auto)
        } else {
            let signals = SignalWatch::default();
            let stop = signals.stop();
            let planned = py.detach(|| plan_until(&request, Method::Auto, &stop));
            if let Some(interrupt) = signals.take() {
                return Err(interrupt);
            }
            planned
        };
        Ok(PyTrajectory {
            inner: planned.py()?,
        })
    };
    parse_and_solve().map_err(|e| narrow::<PyPlanError>(py, e))
}

/// A planned trajectory: piecewise polynomials in local time.
#[pyclass(module = "quadcart", name = "Trajectory", frozen)]
pub struct PyTrajectory {
    inner: Trajectory,
}

impl From<Trajectory> for PyTrajectory {
    fn from(inner: Trajectory) -> Self {
        Self { inner }
    }
}

impl PyTrajectory {
    /// The arguments of `sample` and `sample_yaw`: times from a number or a
    /// 1-D array, whether it was a number, and the derivative as a count.
    fn times(
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        derivative: i64,
    ) -> PyResult<(Vec<f64>, bool, usize)> {
        let read = || -> PyResult<(Vec<f64>, bool)> {
            let (shape, data) = any_array("t", t)?;
            if shape.is_empty() {
                return Ok((data, true));
            }
            Ok((vector("t", t, None)?, false))
        };
        let (times, single) = read().map_err(|e| narrow::<PyPlanError>(py, e))?;
        Ok((times, single, count("derivative", derivative)?))
    }
}

#[pymethods]
impl PyTrajectory {
    /// Derivative `derivative` of the position at times `t` (s): `(N, 3)`, or
    /// `(3,)` for a single number.
    #[pyo3(signature = (t, *, derivative = 0))]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::scalars::integer::derivative)] derivative: i64,
    ) -> PyResult<NdArray<'py>> {
        let (times, single, derivative) = Self::times(py, t, derivative)?;
        let points = py.detach(|| self.inner.sample(&times, derivative)).py()?;
        let data: Vec<f64> = points.iter().flat_map(|p| p.iter().copied()).collect();
        if single {
            to_array(py, &[3], data)
        } else {
            to_array(py, &[times.len(), 3], data)
        }
    }

    /// Derivative `derivative` of yaw at times `t` (rad/sʳ): `(N,)`, or `(1,)` for
    /// a number. Zero when no yaw was planned.
    #[pyo3(signature = (t, *, derivative = 0))]
    fn sample_yaw<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::scalars::integer::derivative)] derivative: i64,
    ) -> PyResult<NdArray<'py>> {
        let (times, _, derivative) = Self::times(py, t, derivative)?;
        let values = times
            .iter()
            .map(|t| self.inner.yaw(*t, derivative))
            .collect::<Result<Vec<f64>, _>>()
            .py()?;
        to_array(py, &[times.len()], values)
    }

    /// Total duration, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// Segment durations `(m,)`, s.
    #[getter]
    fn durations<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        let d = self.inner.durations().to_vec();
        to_array(py, &[d.len()], d)
    }

    /// Segment start times `(m + 1,)`, s.
    #[getter]
    fn start_times<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        let d = self.inner.start_times().to_vec();
        to_array(py, &[d.len()], d)
    }

    /// The waypoints `(m + 1, 3)`, m.
    #[getter]
    fn waypoints<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        let w = self.inner.waypoints();
        to_array(
            py,
            &[w.len(), 3],
            w.iter().flat_map(|p| p.iter().copied()).collect(),
        )
    }

    /// `Σ_axes ∫ ‖dᵏp/dtᵏ‖² dt` (no ½).
    #[getter]
    fn cost(&self) -> f64 {
        self.inner.cost()
    }

    /// Polynomial degree `n`.
    #[getter]
    fn degree(&self) -> usize {
        self.inner.degree()
    }

    /// The minimised derivative `k`.
    #[getter]
    fn derivative(&self) -> usize {
        self.inner.derivative_order()
    }

    /// Coefficients `(m, 3, n + 1)`, ascending powers of local time in seconds.
    #[getter]
    fn coefficients<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        let t = &self.inner;
        to_array(
            py,
            &[t.segment_count(), 3, t.degree() + 1],
            t.coefficients().to_vec(),
        )
    }

    /// Yaw coefficients `(m, d + 1)` (ascending, local seconds), or `None`.
    #[getter]
    fn yaw_coefficients<'py>(&self, py: Python<'py>) -> PyResult<Option<NdArray<'py>>> {
        self.inner
            .yaw_track()
            .map(|y| {
                to_array(
                    py,
                    &[self.inner.segment_count(), y.degree + 1],
                    y.coefficients.clone(),
                )
            })
            .transpose()
    }

    /// Corridor widths `(m,)` (m, `inf` = none), or `None` without corridors.
    #[getter]
    fn corridor<'py>(&self, py: Python<'py>) -> PyResult<Option<NdArray<'py>>> {
        self.inner
            .corridor()
            .map(|c| to_array(py, &[c.len()], c.to_vec()))
            .transpose()
    }

    /// How far the trajectory leaves its corridors on a grid of
    /// `samples_per_segment` points per segment, m (0 when inside).
    #[pyo3(signature = (*, samples_per_segment = 1000))]
    fn max_corridor_violation(
        &self,
        py: Python<'_>,
        #[pyo3(from_py_with = crate::scalars::integer::samples_per_segment)]
        samples_per_segment: i64,
    ) -> PyResult<f64> {
        let n = count("samples_per_segment", samples_per_segment)?;
        check_samples_per_segment(n, self.inner.segment_count()).py()?;
        Ok(py.detach(|| self.inner.max_corridor_violation(n)))
    }

    /// Whether `vehicle` can fly this trajectory as the path of its centre of mass:
    /// per-rotor thrust within `[0, max_thrust]` (through the flatness map, with the
    /// cart following `cart`) and `|ω|` within `max_body_rate` (rad/s), checked on
    /// `samples_per_segment` samples per segment with the worst violation refined.
    #[pyo3(signature = (vehicle, *, cart = None, max_body_rate = 6.0, samples_per_segment = 100))]
    fn check_feasibility<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::scalars::vehicle)] vehicle: Bound<'py, PyVehicle>,
        cart: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = crate::scalars::real::max_body_rate)] max_body_rate: f64,
        #[pyo3(from_py_with = crate::scalars::integer::samples_per_segment)]
        samples_per_segment: i64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let profile = cart_profile(cart)?;
        let limits = FeasibilityLimits {
            max_body_rate,
            samples_per_segment: count("samples_per_segment", samples_per_segment)?,
        };
        let v = *vehicle.get().inner();
        let report = py
            .detach(|| self.inner.check_feasibility(&v, &profile, &limits))
            .py()?;
        let d = PyDict::new(py);
        d.set_item("feasible", report.feasible)?;
        d.set_item("worst_violation", report.worst_violation)?;
        let worst = match &report.worst {
            None => None,
            Some(w) => {
                let item = PyDict::new(py);
                item.set_item("limit", w.limit.to_string())?;
                item.set_item("time", w.time)?;
                item.set_item("value", w.value)?;
                item.set_item("excess", w.excess)?;
                item.set_item("relative", w.relative)?;
                item.set_item("message", w.to_string())?;
                Some(item)
            }
        };
        d.set_item("worst", worst)?;
        for (key, extreme) in [
            ("min_rotor_thrust", report.min_rotor_thrust),
            ("max_rotor_thrust", report.max_rotor_thrust),
        ] {
            d.set_item(key, named(py, "RotorExtreme", extreme)?)?;
        }
        d.set_item("max_body_rate", named(py, "Extreme", report.max_body_rate)?)?;
        let mins: Vec<f64> = report.rotor_thrusts.iter().map(|r| r.min.0).collect();
        let maxs: Vec<f64> = report.rotor_thrusts.iter().map(|r| r.max.0).collect();
        d.set_item("rotor_thrust_min", to_array(py, &[mins.len()], mins)?)?;
        d.set_item("rotor_thrust_max", to_array(py, &[maxs.len()], maxs)?)?;
        d.set_item("violating_samples", report.violating_samples)?;
        d.set_item("samples", report.samples)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Trajectory({} segments, degree {}, {:.3} s, cost {:.6e})",
            self.inner.segment_count(),
            self.inner.degree(),
            self.inner.duration(),
            self.inner.cost()
        )
    }
}

/// Adds `plan` and `Trajectory` to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_class::<PyTrajectory>()?;
    Ok(())
}

/// A count argument: a negative value is a [`PlanError`] naming `argument`,
/// not Python's `OverflowError` for an unsigned conversion.
fn count(argument: &str, value: i64) -> PyResult<usize> {
    usize::try_from(value).map_err(|_| {
        PlanError::invalid(argument, format!("must not be negative, got {value}")).into_py_err()
    })
}
