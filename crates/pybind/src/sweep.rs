//! `quadcart.Campaign`: the Monte-Carlo campaigns of `quadcart_sim::sweep`
//! from Python (`docs/sweeps.md`), and the description of their tables.
//! `quadcart.sweep` (`python/quadcart/_sweep.py`) builds on it: locally it
//! calls [`PyCampaign::run`] once, on every core; with an executor (Dask,
//! Ray, a process pool) it sends the pickled campaign with a chunk of run
//! indices to each worker, which runs them single-threaded.
//!
//! A campaign pickles as its scenario, `[sweep]` section included, in JSON
//! (`to_json`), from which any process rebuilds the same campaign; run `i`
//! depends on the campaign's seed and `i` alone, so the rows a worker
//! returns are bit for bit those of a local run. JSON holds every finite
//! `f64` exactly (quadcart-sim reads it with serde_json's `float_roundtrip`).
//!
//! [`PyCampaign::run`] flies on threads without the GIL, in batches of
//! [`BATCH`] runs so that what it holds besides the table stays small; every
//! [`TICK`] the calling thread takes the GIL to run Python's signal handlers
//! and the progress callback. A `KeyboardInterrupt` (or an exception of the
//! callback) stops the campaign: the runs in flight finish, no more start,
//! and the exception is raised.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use quadcart_sim::sweep::{Campaign, Limit, Perturbation, SweepSpec, Table, default_limits};
use quadcart_sim::{Scenario, Simulation};
use serde::{Deserialize, Serialize};

use crate::arrays::{float_array, shape_text, to_array};
use crate::dicts::{from_dict, to_dict};
use crate::errors::{ResultExt, SimError, invalid, invalid_field, narrow};
use crate::sim::{PyFlightResult, read_scenario};

/// How often [`PyCampaign::run`] runs Python's signal handlers and the
/// progress callback while the runs fly.
const TICK: Duration = Duration::from_millis(100);

/// Runs flown per call of `Campaign::run`: the rows of a batch (each with
/// its summary, about 1 kB) become table columns (about 0.5 kB a run)
/// before the next batch starts. 10 000 held 5 MiB more at the peak of a
/// 10 000-run campaign (`docs/benchmarks.md`, "Campaigns"); the barrier
/// between batches costs at most one run's time per thousand.
const BATCH: usize = 1_000;

/// A campaign: one scenario flown `runs` times with the perturbations of its
/// `[sweep]` section, run `i` drawn from `(seed, i)` alone.
#[pyclass(module = "quadcart", name = "Campaign", frozen)]
pub struct PyCampaign {
    inner: Campaign,
    /// The scenario with the campaign's `[sweep]` section (what `to_json`
    /// writes and `from_json` reads back).
    scenario: Scenario,
    /// Where a relative vehicle path resolves (a scenario file's directory,
    /// absolute so that a worker elsewhere resolves it the same way).
    base_dir: Option<PathBuf>,
}

/// What a pickled campaign carries: the scenario (its `sweep` the
/// campaign's) and the directory a relative vehicle path resolves against.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Saved {
    scenario: Scenario,
    base_dir: Option<PathBuf>,
}

impl PyCampaign {
    /// The campaign of `scenario`'s own `[sweep]` section.
    fn build(py: Python<'_>, scenario: Scenario, base_dir: Option<PathBuf>) -> PyResult<Self> {
        let inner = py
            .detach(|| Campaign::new(&scenario, base_dir.as_deref()))
            .py()?;
        Ok(Self {
            inner,
            scenario,
            base_dir,
        })
    }

    /// The scenario argument (a `Scenario`, a dict, or the path of a TOML
    /// file) and the directory its vehicle path resolves against.
    fn read(obj: &Bound<'_, PyAny>) -> PyResult<(Scenario, Option<PathBuf>)> {
        if obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__")? {
            let path: PathBuf = obj.extract()?;
            let scenario = Scenario::from_toml_file(&path).py()?;
            let dir = path.parent().unwrap_or(Path::new(""));
            let dir = std::path::absolute(dir).map_err(|e| {
                invalid(format!(
                    "`scenario`: cannot resolve the directory of {}: {e}",
                    path.display()
                ))
            })?;
            return Ok((scenario, Some(dir)));
        }
        Ok((read_scenario(obj)?, None))
    }

    /// The table of `rows` as columns: `index` and `seed` int64, the others
    /// float64, `error` an array of str.
    fn table_dict<'py>(
        py: Python<'py>,
        names: &[String],
        values: Vec<Vec<f64>>,
        errors: Vec<String>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for (k, (name, column)) in names.iter().zip(values).enumerate() {
            let n = column.len();
            if k < 2 {
                // Whole numbers below 2^53 (the index, the 53-bit seed).
                #[allow(clippy::cast_possible_truncation)]
                let whole: Vec<i64> = column.iter().map(|x| *x as i64).collect();
                out.set_item(name, to_array(py, &[n], whole)?)?;
            } else {
                out.set_item(name, to_array(py, &[n], column)?)?;
            }
        }
        let numpy = py.import("numpy")?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("dtype", "str")?;
        let errors = numpy.call_method("array", (PyList::new(py, errors)?,), Some(&kwargs))?;
        out.set_item("error", errors)?;
        Ok(out)
    }

    /// `index` as a run of the campaign: below `runs`.
    fn index(&self, index: u64) -> PyResult<usize> {
        let runs = self.inner.runs();
        match usize::try_from(index) {
            Ok(i) if i < runs => Ok(i),
            _ => Err(invalid(format!(
                "`index`: run {index} is past the campaign's {runs} runs (0 to {})",
                runs - 1
            ))),
        }
    }

    /// `indices` as sorted run indices, each below `runs` and given once.
    fn indices(&self, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<usize>> {
        let runs = self.inner.runs();
        let Some(obj) = obj else {
            return Ok((0..runs).collect());
        };
        if obj.is_instance_of::<PyString>() {
            return Err(invalid(
                "`indices`: expected a sequence of run indices, got str",
            ));
        }
        let mut indices = Vec::new();
        for item in obj
            .try_iter()
            .map_err(|_| invalid("`indices`: expected a sequence of run indices"))?
        {
            let index = crate::scalars::unsigned::index(&item?)?;
            match usize::try_from(index) {
                Ok(i) if i < runs => indices.push(i),
                _ => {
                    return Err(invalid(format!(
                        "`indices`: run {index} is past the campaign's {runs} runs (0 to {})",
                        runs - 1
                    )));
                }
            }
        }
        indices.sort_unstable();
        if let Some(pair) = indices.windows(2).find(|w| w[0] == w[1]) {
            return Err(invalid(format!(
                "`indices`: run {} is given twice",
                pair[0]
            )));
        }
        Ok(indices)
    }
}

#[pymethods]
impl PyCampaign {
    /// The campaign of `scenario` (a `Scenario`, a dict in the scenario
    /// file's schema, or the path of a scenario TOML file, whose directory a
    /// relative vehicle path resolves against) with `sweep` (a dict in the
    /// schema of the `[sweep]` section) or else the scenario's own `[sweep]`
    /// section; `runs`, `seed` and `perturb` (a dict path → distribution)
    /// replace its values. Every path and distribution is checked here.
    #[new]
    #[pyo3(signature = (scenario, sweep = None, *, runs = None, seed = None, perturb = None))]
    fn new(
        py: Python<'_>,
        scenario: &Bound<'_, PyAny>,
        sweep: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::scalars::optional_unsigned::runs)] runs: Option<u64>,
        #[pyo3(from_py_with = crate::scalars::optional_unsigned::seed)] seed: Option<u64>,
        perturb: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let build = || -> PyResult<Self> {
            let (mut scenario, base_dir) = Self::read(scenario)?;
            let own = match sweep {
                Some(d) => Some(from_dict::<SweepSpec>("sweep", "sweep", d)?),
                None => scenario.sweep.take(),
            };
            let perturb = perturb
                .map(|d| {
                    from_dict::<std::collections::BTreeMap<String, Perturbation>>(
                        "perturb", "perturb", d,
                    )
                })
                .transpose()?;
            let mut spec = match (own, runs) {
                (Some(spec), _) => spec,
                (None, Some(_)) => SweepSpec {
                    runs: 0,
                    seed: 0,
                    perturb: std::collections::BTreeMap::new(),
                },
                (None, None) => {
                    return Err(invalid_field(
                        "sweep.runs",
                        "`runs`: the scenario has no [sweep] section and no `runs` was given: \
                         say how many runs to fly (runs=...)",
                    ));
                }
            };
            if let Some(runs) = runs {
                spec.runs = usize::try_from(runs).unwrap_or(usize::MAX);
            }
            if let Some(seed) = seed {
                spec.seed = seed;
            }
            if let Some(perturb) = perturb {
                spec.perturb = perturb;
            }
            scenario.sweep = Some(spec);
            Self::build(py, scenario, base_dir)
        };
        build().map_err(|e| narrow::<SimError>(py, e))
    }

    /// The campaign `to_json` wrote.
    #[staticmethod]
    fn from_json(
        py: Python<'_>,
        #[pyo3(from_py_with = crate::scalars::text::text)] text: String,
    ) -> PyResult<Self> {
        let saved: Saved = serde_json::from_str(&text)
            .map_err(|e| invalid(format!("`text`: not a campaign's JSON: {e}")))?;
        Self::build(py, saved.scenario, saved.base_dir).map_err(|e| narrow::<SimError>(py, e))
    }

    /// The campaign as JSON text: its scenario with the `[sweep]` section,
    /// and the directory a relative vehicle path resolves against.
    fn to_json(&self) -> PyResult<String> {
        let saved = Saved {
            scenario: self.scenario.clone(),
            base_dir: self.base_dir.clone(),
        };
        serde_json::to_string(&saved).map_err(|e| invalid(format!("internal error: {e}")))
    }

    /// Pickles as `to_json`'s text, from which `from_json` rebuilds it.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let rebuild = slf
            .py()
            .import("quadcart._core")?
            .getattr("_campaign_from_json")?;
        Ok((rebuild, (slf.get().to_json()?,)))
    }

    /// Number of runs.
    #[getter]
    fn runs(&self) -> usize {
        self.inner.runs()
    }

    /// The campaign's seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.spec().seed
    }

    /// The `[sweep]` section, as a dict: `runs`, `seed`, `perturb`.
    #[getter]
    fn sweep<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_dict(py, self.inner.spec())
    }

    /// The drawn values' columns, in table order: a scalar field's path,
    /// `path[k]` for element `k` of a vector.
    #[getter]
    fn drawn_columns(&self) -> Vec<String> {
        self.inner.drawn_columns()
    }

    /// Every column of `run`'s table, in order: `index`, `seed`, the drawn
    /// values, the summary metrics, `<parameter>.estimate`, `.std` and
    /// `.error_pct` for each estimated parameter, then `error`.
    #[getter]
    fn columns(&self) -> Vec<String> {
        let mut columns = Table::new(&self.inner, &[]).columns;
        columns.push("error".to_owned());
        columns
    }

    /// Run `index`'s scenario as a dict (its seed and draws applied), which
    /// `quadcart.simulate` flies as the campaign does.
    fn scenario<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::scalars::unsigned::index)] index: u64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let index = self.index(index)?;
        let (scenario, _, _) = self
            .inner
            .scenario(index)
            .py()
            .map_err(|e| narrow::<SimError>(py, e))?;
        to_dict(py, &scenario)
    }

    /// Flies runs `indices` (default: all; any order, each once) on
    /// `workers` threads (0: one per core) with the GIL released, and
    /// returns their table as a dict of columns in index order (see
    /// `columns`): `index` and `seed` int64, `error` str ("" for a run
    /// that flew), the rest float64 (NaN where a failed run has no value).
    /// `progress_callback(done)` is called with the number of runs done,
    /// about every 0.1 s while it changes. A `KeyboardInterrupt`, or an
    /// exception of the callback, lets the runs in flight finish, starts no
    /// more, and is raised.
    #[pyo3(signature = (indices = None, *, workers = 0, progress_callback = None))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        indices: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = crate::scalars::unsigned::workers)] workers: u64,
        progress_callback: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let indices = self.indices(indices)?;
        let workers = usize::try_from(workers).unwrap_or(usize::MAX);
        if let Some(callback) = &progress_callback
            && !callback.is_callable()
        {
            return Err(invalid(
                "`progress_callback`: expected a function of the number of runs done",
            ));
        }
        let callback = progress_callback.map(Bound::unbind);
        let names = Table::new(&self.inner, &[]).columns;
        let width = names.len();
        let stop = AtomicBool::new(false);
        let done = AtomicUsize::new(0);
        let (values, errors, pending) = py.detach(|| {
            std::thread::scope(|scope| {
                let (finished, wait) = mpsc::channel::<()>();
                let (stop, done) = (&stop, &done);
                let indices = &indices;
                let flying = scope.spawn(move || {
                    let mut values = vec![Vec::with_capacity(indices.len()); width];
                    let mut errors = Vec::with_capacity(indices.len());
                    for batch in indices.chunks(BATCH) {
                        if stop.load(Ordering::Relaxed) {
                            break;
                        }
                        let rows = self.inner.run(batch, workers, stop, |_| {
                            done.fetch_add(1, Ordering::Relaxed);
                        });
                        let table = Table::new(&self.inner, &rows);
                        for (column, part) in values.iter_mut().zip(table.values) {
                            column.extend(part);
                        }
                        errors.extend(table.errors);
                    }
                    drop(finished);
                    (values, errors)
                });
                let mut pending: Option<PyErr> = None;
                let mut reported = 0;
                loop {
                    let over = matches!(
                        wait.recv_timeout(TICK),
                        Err(mpsc::RecvTimeoutError::Disconnected)
                    );
                    if pending.is_none() {
                        let count = done.load(Ordering::Relaxed);
                        let checked = Python::attach(|py| -> PyResult<()> {
                            py.check_signals()?;
                            if let Some(callback) = &callback
                                && count != reported
                            {
                                callback.call1(py, (count,))?;
                            }
                            Ok(())
                        });
                        reported = count;
                        if let Err(err) = checked {
                            stop.store(true, Ordering::Relaxed);
                            pending = Some(err);
                        }
                    }
                    if over {
                        break;
                    }
                }
                let (values, errors) = flying.join().unwrap_or_else(|_| (Vec::new(), Vec::new()));
                (values, errors, pending)
            })
        });
        if let Some(err) = pending {
            return Err(err);
        }
        if errors.len() != indices.len() {
            return Err(invalid(
                "internal error: the campaign's threads stopped before its last run",
            ));
        }
        Self::table_dict(py, &names, values, errors)
    }

    /// Flies run `index` again as the campaign flew it, with the GIL
    /// released, and returns the whole flight; with `log`, its MCAP log is
    /// written to that file as `quadcart.simulate` writes one. Its summary is
    /// the run's row (the wall-clock figures aside).
    #[pyo3(signature = (index, *, log = None))]
    fn fly(
        &self,
        py: Python<'_>,
        #[pyo3(from_py_with = crate::scalars::unsigned::index)] index: u64,
        #[pyo3(from_py_with = crate::scalars::optional_path::log)] log: Option<PathBuf>,
    ) -> PyResult<PyFlightResult> {
        let index = self.index(index)?;
        let run = || -> PyResult<PyFlightResult> {
            let (scenario, ..) = self.inner.scenario(index).py()?;
            let sim = py
                .detach(|| Simulation::with_base_dir(&scenario, self.base_dir.as_deref()))
                .py()?;
            crate::sim::fly(py, &sim, scenario, log.as_deref())
        };
        run().map_err(|e| narrow::<SimError>(py, e))
    }

    fn __repr__(&self) -> String {
        let spec = self.inner.spec();
        let perturbed: Vec<&str> = spec.perturb.keys().map(String::as_str).collect();
        format!(
            "Campaign(runs={}, seed={}, perturb={perturbed:?})",
            spec.runs, spec.seed
        )
    }
}

/// The campaign `Campaign.to_json` wrote (what a pickled campaign calls).
#[pyfunction]
fn _campaign_from_json(
    py: Python<'_>,
    #[pyo3(from_py_with = crate::scalars::text::text)] text: String,
) -> PyResult<PyCampaign> {
    PyCampaign::from_json(py, text)
}

/// `table` (a mapping column → values, as `Campaign.run` returns: numbers,
/// and `error` strings) as a [`Table`].
fn read_table(table: &Bound<'_, PyAny>) -> PyResult<Table> {
    let table = table.cast::<PyDict>().map_err(|_| {
        invalid(format!(
            "`table`: expected a dict of columns, got {}",
            table
                .get_type()
                .name()
                .map_or_else(|_| "object".to_owned(), |n| n.to_string())
        ))
    })?;
    let mut columns = Vec::new();
    let mut values = Vec::new();
    let mut errors = None;
    for (key, value) in table.iter() {
        let name: String = key
            .extract()
            .map_err(|_| invalid("`table`: column names must be strings"))?;
        if name == "error" {
            let texts: Vec<String> = value
                .try_iter()
                .and_then(|items| items.map(|item| item?.extract()).collect())
                .map_err(|_| invalid("`table`: `error` must be a sequence of str"))?;
            errors = Some(texts);
            continue;
        }
        let array = float_array(&format!("table[{name:?}]"), &value)?;
        let view = array.as_array();
        if view.ndim() != 1 {
            return Err(invalid(format!(
                "`table[{name:?}]`: expected shape (N,), got {}",
                shape_text(view.shape())
            )));
        }
        columns.push(name);
        values.push(view.iter().copied().collect::<Vec<f64>>());
    }
    let errors = errors.ok_or_else(|| invalid("`table`: has no `error` column"))?;
    for (name, column) in columns.iter().zip(&values) {
        if column.len() != errors.len() {
            return Err(invalid(format!(
                "`table`: column `{name}` has {} rows, `error` {}",
                column.len(),
                errors.len()
            )));
        }
    }
    Ok(Table {
        columns,
        values,
        errors,
    })
}

/// `limits` (None, a dict metric → above, or pairs `(metric, above)`), each
/// metric a column of `table`.
fn read_limits(table: &Table, limits: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Limit>> {
    let Some(limits) = limits else {
        return Ok(default_limits());
    };
    let pairs: Vec<(Bound<'_, PyAny>, Bound<'_, PyAny>)> = if let Ok(d) = limits.cast::<PyDict>() {
        d.iter().collect()
    } else {
        let mut pairs = Vec::new();
        let expected = || {
            invalid("`limits`: expected a dict metric → limit or a list of (metric, limit) pairs")
        };
        for item in limits.try_iter().map_err(|_| expected())? {
            let pair: Vec<Bound<'_, PyAny>> = item?.extract().map_err(|_| expected())?;
            let [metric, above] = <[_; 2]>::try_from(pair).map_err(|_| expected())?;
            pairs.push((metric, above));
        }
        pairs
    };
    pairs
        .into_iter()
        .map(|(metric, above)| {
            let metric = crate::scalars::text("limits", &metric)?;
            let above = crate::scalars::real(&format!("limits[{metric:?}]"), &above)?;
            if above.is_nan() {
                return Err(invalid(format!(
                    "`limits[{metric:?}]`: must be a number, got nan"
                )));
            }
            let numeric = table.column(&metric).is_some() && metric != "index" && metric != "seed";
            if !numeric {
                return Err(invalid(format!(
                    "`limits`: `{metric}` is not a column of the table (a summary metric such as \
                     tracking_max_m, or a parameter's <name>.error_pct)"
                )));
            }
            Ok(Limit { metric, above })
        })
        .collect()
}

/// Percentiles of every metric over the runs that flew, and the share of runs
/// past each limit (a failed run counts as past every limit), as
/// `quadcart sweep` reports them.
#[pyfunction]
#[pyo3(signature = (table, limits = None))]
fn _describe_sweep<'py>(
    py: Python<'py>,
    table: &Bound<'py, PyAny>,
    limits: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let table = read_table(table)?;
    let limits = read_limits(&table, limits)?;
    let description = table.describe(&limits);
    let out = to_dict(py, &description)?;
    out.set_item("text", description.to_text())?;
    Ok(out)
}

/// Adds `Campaign` and the campaign helpers to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCampaign>()?;
    m.add_function(wrap_pyfunction!(_campaign_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(_describe_sweep, m)?)?;
    Ok(())
}
