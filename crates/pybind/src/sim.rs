//! `quadcart.Scenario`, `quadcart.simulate` and `quadcart.FlightResult`: the
//! closed loop of `quadcart-sim` from Python.
//!
//! A scenario is a dict in the schema of the scenario file (`docs/scenario.md`)
//! or a `Scenario` object; `simulate` releases the GIL while it flies and
//! returns the flight as numpy arrays with its summary as a dict.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use quadcart_sim::recorder::Recorder;
use quadcart_sim::{Flight, Observer, Scenario, Simulation, Summary};

use crate::arrays::{NdArray, to_array};
use crate::dicts::{from_dict, to_dict};
use crate::errors::{InfeasibleWarning, ResultExt, narrow};
use crate::planner::PyTrajectory;
use crate::signals::SignalWatch;

/// A simulation scenario (the schema of `docs/scenario.md`), validated when
/// it is flown.
#[pyclass(module = "quadcart", name = "Scenario", frozen)]
pub struct PyScenario {
    inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// The embedded default mission (what `quadcart scenario` prints).
    #[staticmethod]
    fn default() -> PyResult<Self> {
        Ok(Self {
            inner: Scenario::default_mission().py()?,
        })
    }

    /// Reads a scenario TOML file.
    #[staticmethod]
    fn from_toml(
        #[pyo3(from_py_with = crate::scalars::path::path)] path: PathBuf,
    ) -> PyResult<Self> {
        let inner = Scenario::from_toml_file(&path).py()?;
        checked(inner, path.parent())
    }

    /// Parses scenario TOML text.
    #[staticmethod]
    fn from_toml_str(
        #[pyo3(from_py_with = crate::scalars::text::text)] text: String,
    ) -> PyResult<Self> {
        let inner = Scenario::from_toml_str(&text, "<string>").py()?;
        checked(inner, None)
    }

    /// A scenario from a dict in the file's schema.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<Self> {
        checked(from_dict("d", "scenario", d)?, None)
    }

    /// The scenario as a dict in the file's schema; `from_dict` and
    /// `simulate` accept it back.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_dict(py, &self.inner)
    }

    /// The scenario as TOML text.
    fn to_toml(&self) -> PyResult<String> {
        self.inner.to_toml_string().py()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, waypoints={}, seed={})",
            self.inner.name,
            self.inner.trajectory.waypoints.len(),
            self.inner.seed
        )
    }
}

/// `scenario` as a `Scenario` once every field has been checked as a flight
/// checks it (the vehicle resolved relative to `base`, the trajectory
/// planned), so that a `Scenario` object is always one that can fly: a bad
/// value is an error where it is given, not at `simulate`.
fn checked(scenario: Scenario, base: Option<&Path>) -> PyResult<PyScenario> {
    Simulation::with_base_dir(&scenario, base)
        .py()
        .map_err(|e| Python::attach(|py| narrow::<crate::errors::SimError>(py, e)))?;
    Ok(PyScenario { inner: scenario })
}

/// A `Scenario` object or a dict in its schema.
pub(crate) fn read_scenario(obj: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    if let Ok(s) = obj.cast::<PyScenario>() {
        return Ok(s.get().inner.clone());
    }
    from_dict("scenario", "scenario", obj)
}

/// Flies `scenario` (a dict in the scenario file's schema or a `Scenario`)
/// in closed loop: plan, physics, IMU, estimator, controller. With `log`, the
/// flight is also written to that MCAP file, as `quadcart simulate` writes
/// it. The GIL is released during the run.
#[pyfunction]
#[pyo3(signature = (scenario, *, log = None))]
fn simulate(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    #[pyo3(from_py_with = crate::scalars::optional_path::log)] log: Option<PathBuf>,
) -> PyResult<PyFlightResult> {
    let run = || -> PyResult<PyFlightResult> {
        let scenario = read_scenario(scenario)?;
        let (sim, feasibility) = py
            .detach(|| -> Result<_, quadcart_sim::SimError> {
                let sim = Simulation::new(&scenario)?;
                let feasibility = sim.feasibility()?;
                Ok((sim, feasibility))
            })
            .py()?;
        if !feasibility.feasible {
            let why = feasibility
                .worst
                .map_or_else(String::new, |w| format!(": {w}"));
            let category = py.get_type::<InfeasibleWarning>();
            let message =
                format!("the vehicle cannot fly the planned trajectory{why}; flying it anyway");
            PyErr::warn(py, &category, &std::ffi::CString::new(message)?, 1)?;
        }
        fly(py, &sim, scenario, log.as_deref())
    };
    run().map_err(|e| narrow::<crate::errors::SimError>(py, e))
}

/// Flies `sim` (the simulation of `scenario`) with the GIL released, writing
/// its MCAP log to `log` if given: what `simulate` does once the scenario is
/// checked, and what `Campaign.fly` does for one run. A Ctrl-C stops the
/// flight; its log is finished up to there and the `KeyboardInterrupt`
/// raised.
pub(crate) fn fly(
    py: Python<'_>,
    sim: &Simulation,
    scenario: Scenario,
    log: Option<&Path>,
) -> PyResult<PyFlightResult> {
    let (flight, summary, pending) = py
        .detach(|| -> Result<_, quadcart_sim::SimError> {
            let mut recorder = log
                .map(|path| {
                    Recorder::create(
                        path,
                        sim.vehicle(),
                        &sim.scenario().logging,
                        &sim.parameter_names(),
                    )
                })
                .transpose()?;
            let signals = SignalWatch::default();
            let mut watch = Interruptible {
                recorder: recorder.as_mut(),
                steps: 0,
                signals: signals.clone(),
            };
            let result = sim.run_observed(&mut watch);
            let pending = signals.take();
            let (flight, summary) = match &mut recorder {
                Some(recorder) => recorder.finish_after(result)?,
                None => result?,
            };
            Ok((flight, summary, pending))
        })
        .py()?;
    if let Some(err) = pending {
        return Err(err);
    }
    Ok(PyFlightResult {
        flight,
        summary,
        scenario,
        trajectory: sim.trajectory().clone(),
    })
}

/// The observer of a Python `simulate`: the log's recorder, if any, and a
/// check for signals (Ctrl-C) every [`SIGNAL_CHECK_STEPS`] controller steps
/// ([`crate::signals`]). A pending `KeyboardInterrupt` stops the run like the
/// command's Ctrl-C: the flight so far is kept, the log finished, and the
/// interrupt raised after.
struct Interruptible<'a> {
    recorder: Option<&'a mut Recorder>,
    steps: u64,
    signals: SignalWatch,
}

/// Controller steps between two signal checks (about 5 ms of wall clock at
/// the default 222 Hz and 1000× real time).
const SIGNAL_CHECK_STEPS: u64 = 1024;

impl Observer for Interruptible<'_> {
    fn start(
        &mut self,
        scenario: &Scenario,
        trajectory: &quadcart_planner::Trajectory,
        duration: f64,
    ) -> Result<(), quadcart_sim::SimError> {
        match &mut self.recorder {
            Some(r) => r.start(scenario, trajectory, duration),
            None => Ok(()),
        }
    }

    fn sample(&mut self, sample: &quadcart_sim::Sample) -> Result<(), quadcart_sim::SimError> {
        if let Some(r) = &mut self.recorder {
            r.sample(sample)?;
        }
        self.steps += 1;
        if self.steps.is_multiple_of(SIGNAL_CHECK_STEPS) {
            self.signals.interrupted();
        }
        Ok(())
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), quadcart_sim::SimError> {
        match &mut self.recorder {
            Some(r) => r.finish(summary),
            None => Ok(()),
        }
    }

    fn interrupted(&self) -> bool {
        self.signals.raised()
    }
}

/// The recorded flight of `simulate`: one row per controller step.
#[pyclass(module = "quadcart", name = "FlightResult", frozen)]
pub struct PyFlightResult {
    flight: Flight,
    summary: Summary,
    scenario: Scenario,
    trajectory: quadcart_planner::Trajectory,
}

impl PyFlightResult {
    /// `(N, W)` rows of `f(sample)`.
    fn column<'py, const W: usize>(
        &self,
        py: Python<'py>,
        f: impl Fn(&quadcart_sim::Sample) -> [f64; W],
    ) -> PyResult<NdArray<'py>> {
        let data: Vec<f64> = self.flight.samples.iter().flat_map(&f).collect();
        to_array(py, &[self.flight.len(), W], data)
    }

    /// `(N,)` values of `f(sample)`.
    fn scalar_column<'py, T: numpy::Element>(
        &self,
        py: Python<'py>,
        f: impl Fn(&quadcart_sim::Sample) -> T,
    ) -> PyResult<Bound<'py, numpy::PyArrayDyn<T>>> {
        let data: Vec<T> = self.flight.samples.iter().map(f).collect();
        to_array(py, &[self.flight.len()], data)
    }

    /// `(N, P)` estimates or their standard deviations.
    fn parameters<'py>(&self, py: Python<'py>, std: bool) -> PyResult<NdArray<'py>> {
        let p = self.flight.parameter_names.len();
        let data: Vec<f64> = self
            .flight
            .samples
            .iter()
            .flat_map(|s| {
                let row = if std { s.estimate_std } else { s.estimate };
                row.into_iter().take(p)
            })
            .collect();
        to_array(py, &[self.flight.len(), p], data)
    }
}

#[pymethods]
impl PyFlightResult {
    /// Times of the controller steps, s, `(N,)`.
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.scalar_column(py, |s| s.state.time)
    }

    /// Position of the body-frame origin, world frame, m, `(N, 3)`.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.column(py, |s| s.state.position.into())
    }

    /// The combined centre of mass (what the reference is for), world, m, `(N, 3)`.
    #[getter]
    fn centre_of_mass<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.column(py, |s| s.centre_of_mass.into())
    }

    /// Velocity of the body-frame origin, world frame, m/s, `(N, 3)`.
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.column(py, |s| s.state.velocity.into())
    }

    /// Attitude quaternions `[w, x, y, z]`, body to world, `(N, 4)`.
    #[getter]
    fn attitude<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.column(py, |s| s.state.attitude.to_vector().into())
    }

    /// Body rates, rad/s, `(N, 3)`.
    #[getter]
    fn omega<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.column(py, |s| s.state.omega.into())
    }

    /// Motor states (normalised rotor speeds), `(N, 4)`.
    #[getter]
    fn motor<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.column(py, |s| s.state.motor.into())
    }

    /// Motor commands in `[0, 1]` issued at each step, `(N, 4)`.
    #[getter]
    fn u_in<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.column(py, |s| s.command.u_in.into())
    }

    /// Whether the allocation saturated at each step, `(N,)` of bool.
    #[getter]
    fn saturated<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArrayDyn<bool>>> {
        self.scalar_column(py, |s| s.command.saturated)
    }

    /// Allocated rotor thrusts, N, `(N, 4)`.
    #[getter]
    fn thrusts<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.column(py, |s| s.command.thrusts.into())
    }

    /// Cart angle, rad, `(N,)`.
    #[getter]
    fn cart_angle<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.scalar_column(py, |s| s.cart.angle)
    }

    /// Reference position of the centre of mass, m, `(N, 3)`.
    #[getter]
    fn reference_position<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.column(py, |s| s.reference.position.into())
    }

    /// Reference yaw, rad, `(N,)`.
    #[getter]
    fn reference_yaw<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.scalar_column(py, |s| s.reference.yaw)
    }

    /// Distance of the centre of mass from the reference, m, `(N,)`.
    #[getter]
    fn tracking_error<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.scalar_column(py, |s| s.tracking_error)
    }

    /// Angle between the desired and the actual attitude, rad, `(N,)`.
    #[getter]
    fn attitude_error<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.scalar_column(py, |s| s.command.attitude_error)
    }

    /// Gyro samples (the latest at each step), rad/s, `(N, 3)`.
    #[getter]
    fn imu_gyro<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.column(py, |s| s.imu.gyro.into())
    }

    /// Accelerometer samples (specific force, body axes), m/s², `(N, 3)`.
    #[getter]
    fn imu_accel<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.column(py, |s| s.imu.accel.into())
    }

    /// Parameter estimates, `(N, P)` in the order of `parameter_names`.
    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.parameters(py, false)
    }

    /// Standard deviations of the estimates, `(N, P)`.
    #[getter]
    fn estimate_std<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.parameters(py, true)
    }

    /// The estimator's normalised innovation squared, `(N,)` (NaN before the first update).
    #[getter]
    fn nis<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        self.scalar_column(py, |s| s.nis.unwrap_or(f64::NAN))
    }

    /// Names of the estimated parameters (empty without an estimator).
    #[getter]
    fn parameter_names(&self) -> Vec<&'static str> {
        self.flight.parameter_names.clone()
    }

    /// The summary: `tracking_rmse_m`, `tracking_max_m`,
    /// `attitude_error_max_deg`, `corridor_violation_max_m`, `saturation_s`,
    /// `parameters` (name → `{estimate, std, truth, error_pct}`), `wall_s`,
    /// `sim_s`, `real_time_factor`.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_dict(py, &self.summary)
    }

    /// The scenario that was flown, as a dict.
    #[getter]
    fn scenario<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_dict(py, &self.scenario)
    }

    /// The planned trajectory that was flown.
    #[getter]
    fn trajectory(&self) -> PyTrajectory {
        PyTrajectory::from(self.trajectory.clone())
    }

    fn __len__(&self) -> usize {
        self.flight.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "FlightResult(samples={}, sim_s={:.2}, tracking_rmse_m={:.4})",
            self.flight.len(),
            self.summary.sim_s,
            self.summary.tracking_rmse_m
        )
    }
}

/// Adds `Scenario`, `FlightResult` and `simulate` to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PyFlightResult>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
