//! Monte-Carlo campaigns: one scenario flown many times with perturbed
//! fields (`docs/sweeps.md`).
//!
//! A [`SweepSpec`] (the scenario's `[sweep]` section) names scenario fields
//! by their dotted path (`controller.model_error.mass`,
//! `trajectory.waypoints[2]`) and gives each a distribution. A [`Campaign`]
//! checks the paths and distributions once, before anything runs, then draws
//! and flies run `i` from `(seed, i)` alone: the same campaign gives the same
//! [`Table`] whatever the number of workers, the engine that schedules the
//! runs or the order in which they finish. A draw that makes the scenario
//! invalid (a negative mass) is that run's error, never the campaign's.
//!
//! The fields are addressed through the scenario's serde form, so every
//! numeric field of `docs/scenario.md` can be perturbed without a list of
//! them here; the scenario's own validation then judges each draw.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use quadcart_core::error::Sig;
use quadcart_estimator::PARAMETER_NAMES;
use quadcart_planner::Trajectory;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::SimError;
use crate::scenario::Scenario;
use crate::summary::Summary;

/// The most runs a campaign may ask for.
pub const MAX_RUNS: usize = 100_000_000;

/// A campaign: how many runs, the seed they are drawn from, and what is
/// perturbed (the `[sweep]` section of a scenario file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Number of runs, 1 to [`MAX_RUNS`].
    pub runs: usize,
    /// The campaign's seed: run `i` is drawn from `(seed, i)` alone.
    #[serde(default)]
    pub seed: u64,
    /// The perturbed fields by dotted path, each with its distribution.
    #[serde(default)]
    pub perturb: BTreeMap<String, Perturbation>,
}

/// A distribution of a scalar field, or of each element of a vector field
/// (with vector parameters, one per element).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Perturbation {
    /// `uniform = [low, high]`: uniform on `[low, high)`.
    Uniform(Parameter, Parameter),
    /// `normal = [mean, std]`: Gaussian.
    Normal(Parameter, Parameter),
    /// `log_uniform = [low, high]`: `exp` of a uniform on `[ln low, ln high)`,
    /// for factors and other positive scales (`0 < low ≤ high`).
    LogUniform(Parameter, Parameter),
    /// `choice = [a, b, …]`: one of the values, each equally likely (for a
    /// vector field, each value a whole vector).
    Choice(Vec<Parameter>),
}

/// A distribution's parameter: one number, or one per element of a vector
/// field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Parameter {
    /// The same for every element.
    Scalar(f64),
    /// One per element.
    Vector(Vec<f64>),
}

impl Parameter {
    fn len(&self) -> Option<usize> {
        match self {
            Self::Scalar(_) => None,
            Self::Vector(v) => Some(v.len()),
        }
    }

    /// The parameter as a message shows it: `1.5`, `[0, 0.5, 1]` (six
    /// significant digits, so `1e300` is not printed in full).
    fn show(&self) -> String {
        match self {
            Self::Scalar(x) => Sig(*x).to_string(),
            Self::Vector(v) => {
                let items: Vec<String> = v.iter().map(|x| Sig(*x).to_string()).collect();
                format!("[{}]", items.join(", "))
            }
        }
    }

    /// Element `k` (the scalar for every `k`).
    fn at(&self, k: usize) -> f64 {
        match self {
            Self::Scalar(x) => *x,
            Self::Vector(v) => v[k],
        }
    }
}

/// One step of a dotted path.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// A checked perturbation: where, how many elements, what distribution.
#[derive(Debug, Clone)]
struct Draw {
    path: String,
    steps: Vec<Step>,
    /// `None` for a scalar field, else the vector's length.
    elements: Option<usize>,
    /// The base value is an integer: draws must be whole numbers.
    integer: bool,
    perturbation: Perturbation,
}

/// Summary metrics, one column each, in [`Table`] order. The wall-clock
/// figures (`wall_s`, `real_time_factor`) are not in the table: they differ
/// between two runs of the same campaign.
pub const METRICS: [&str; 6] = [
    "tracking_rmse_m",
    "tracking_max_m",
    "attitude_error_max_deg",
    "corridor_violation_max_m",
    "saturation_s",
    "sim_s",
];

/// A campaign, checked and ready to fly any of its runs.
#[derive(Debug, Clone)]
pub struct Campaign {
    base: Value,
    spec: SweepSpec,
    draws: Vec<Draw>,
    base_dir: Option<PathBuf>,
    /// The base scenario's plan, when no perturbation touches the trajectory.
    trajectory: Option<Trajectory>,
}

/// What one run gave: its draws and its summary, or why it failed.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The run's index, `0..runs`.
    pub index: usize,
    /// The scenario seed of the run (IMU noise), drawn from `(seed, index)`.
    pub seed: u64,
    /// The drawn values, one per [`Campaign::drawn_columns`] entry.
    pub drawn: Vec<f64>,
    /// The run's summary, or its error text.
    pub outcome: Result<Summary, String>,
}

impl Campaign {
    /// The campaign of `scenario`'s own `[sweep]` section.
    ///
    /// # Errors
    /// [`SimError::Scenario`] naming `sweep` when the scenario has none, else
    /// as [`Campaign::with_spec`].
    pub fn new(scenario: &Scenario, base_dir: Option<&Path>) -> Result<Self, SimError> {
        let spec = scenario
            .sweep
            .clone()
            .ok_or_else(|| SimError::scenario("sweep", "the scenario has no [sweep] section"))?;
        Self::with_spec(scenario, spec, base_dir)
    }

    /// The campaign `spec` on `scenario` (whose own `sweep` is ignored); a
    /// relative vehicle path resolves against `base_dir`.
    ///
    /// # Errors
    /// [`SimError::Scenario`] naming `sweep.runs`, or the path of a
    /// perturbation (`sweep.perturb."imu.gyro_noise_density"`) that does not
    /// exist in the scenario, is not numeric, or has a bad distribution; a
    /// planning error of the base scenario when the trajectory is not
    /// perturbed (it is planned once).
    pub fn with_spec(
        scenario: &Scenario,
        spec: SweepSpec,
        base_dir: Option<&Path>,
    ) -> Result<Self, SimError> {
        if spec.runs == 0 || spec.runs > MAX_RUNS {
            return Err(SimError::scenario(
                "sweep.runs",
                format!("must be 1 to {MAX_RUNS}, got {}", spec.runs),
            ));
        }
        let base_scenario = Scenario {
            sweep: None,
            ..scenario.clone()
        };
        let base = serde_json::to_value(&base_scenario)
            .map_err(|e| SimError::scenario("sweep", format!("internal error: {e}")))?;
        let draws = spec
            .perturb
            .iter()
            .map(|(path, perturbation)| Draw::new(&base, path, perturbation))
            .collect::<Result<Vec<_>, _>>()?;
        // A dry run per path: it takes a value of its distribution and the
        // scenario still reads (an unknown key, a number for a string).
        for draw in &draws {
            let mut probe = base.clone();
            draw.write(&mut probe, &draw.probe())?;
            read_scenario(probe).map_err(|e| {
                SimError::scenario(format!("sweep.perturb.\"{}\"", draw.path), e.to_string())
            })?;
        }
        let replan = draws
            .iter()
            .any(|d| matches!(d.steps.first(), Some(Step::Key(k)) if k == "trajectory"));
        let trajectory = if replan {
            None
        } else {
            base_scenario.validate()?;
            Some(quadcart_planner::plan(
                &base_scenario.trajectory.request()?,
            )?)
        };
        Ok(Self {
            base,
            spec,
            draws,
            base_dir: base_dir.map(Path::to_path_buf),
            trajectory,
        })
    }

    /// The campaign's settings.
    #[must_use]
    pub fn spec(&self) -> &SweepSpec {
        &self.spec
    }

    /// Number of runs.
    #[must_use]
    pub fn runs(&self) -> usize {
        self.spec.runs
    }

    /// The drawn values' column names, in draw order: the path of a scalar,
    /// `path[k]` for element `k` of a vector.
    #[must_use]
    pub fn drawn_columns(&self) -> Vec<String> {
        let mut columns = Vec::new();
        for draw in &self.draws {
            match draw.elements {
                None => columns.push(draw.path.clone()),
                Some(n) => columns.extend((0..n).map(|k| format!("{}[{k}]", draw.path))),
            }
        }
        columns
    }

    /// Run `index`'s scenario (its seed and every draw applied) and its
    /// drawn values.
    ///
    /// # Errors
    /// [`SimError::Scenario`] naming `sweep.runs` for an index past the
    /// campaign, or the field that the draw made invalid.
    pub fn scenario(&self, index: usize) -> Result<(Scenario, u64, Vec<f64>), SimError> {
        if index >= self.spec.runs {
            return Err(SimError::scenario(
                "sweep.runs",
                format!("run {index} is past the campaign's {} runs", self.spec.runs),
            ));
        }
        let (seed, drawn, value) = self.draw(index)?;
        let scenario = read_scenario(value)?;
        scenario.validate()?;
        Ok((scenario, seed, drawn))
    }

    /// Flies run `index`; an error of its draw or its flight (or a panic,
    /// which would be a bug) is the row's outcome, never the campaign's.
    #[must_use]
    pub fn fly(&self, index: usize) -> Row {
        let flown = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let (seed, drawn, value) = self.draw(index)?;
            // `Simulation`'s constructors validate the scenario first.
            let outcome = read_scenario(value)
                .and_then(|scenario| self.simulate(&scenario))
                .map_err(|e| e.to_string());
            Ok::<_, SimError>((seed, drawn, outcome))
        }));
        let (seed, drawn, outcome) = match flown {
            Ok(Ok(flown)) => flown,
            Ok(Err(e)) => (0, vec![f64::NAN; self.width()], Err(e.to_string())),
            Err(panic) => {
                let message = panic
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_owned())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                let error = format!("internal error: the run panicked: {message}");
                (0, vec![f64::NAN; self.width()], Err(error))
            }
        };
        Row {
            index,
            seed,
            drawn,
            outcome,
        }
    }

    /// Flies `indices` on `workers` threads (0: one per core), calling
    /// `on_row` on the calling thread as each run finishes, and returns the
    /// rows in index order. Setting `stop` finishes the runs in flight and
    /// starts no more; the rows so far are returned.
    pub fn run(
        &self,
        indices: &[usize],
        workers: usize,
        stop: &AtomicBool,
        mut on_row: impl FnMut(&Row),
    ) -> Vec<Row> {
        let workers = if workers == 0 {
            std::thread::available_parallelism().map_or(1, usize::from)
        } else {
            workers
        }
        .min(indices.len().max(1));
        let next = AtomicUsize::new(0);
        let mut rows = Vec::with_capacity(indices.len());
        std::thread::scope(|scope| {
            let (sender, receiver) = mpsc::channel();
            for _ in 0..workers {
                let sender = sender.clone();
                let next = &next;
                scope.spawn(move || {
                    while !stop.load(Ordering::Relaxed) {
                        let Some(&index) = indices.get(next.fetch_add(1, Ordering::Relaxed)) else {
                            break;
                        };
                        if sender.send(self.fly(index)).is_err() {
                            break;
                        }
                    }
                });
            }
            drop(sender);
            for row in receiver {
                on_row(&row);
                rows.push(row);
            }
        });
        rows.sort_by_key(|r| r.index);
        rows
    }

    /// Number of drawn values per run.
    fn width(&self) -> usize {
        self.draws.iter().map(|d| d.elements.unwrap_or(1)).sum()
    }

    /// Run `index`'s seed, drawn values and scenario value.
    fn draw(&self, index: usize) -> Result<(u64, Vec<f64>, Value), SimError> {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&self.spec.seed.to_le_bytes());
        key[8..16].copy_from_slice(&(index as u64).to_le_bytes());
        let mut rng = ChaCha8Rng::from_seed(key);
        // 53 bits: exact in a float column and in JSON.
        let seed = rng.random::<u64>() >> 11;
        let mut value = self.base.clone();
        value["seed"] = Value::from(seed);
        let mut drawn = Vec::with_capacity(self.width());
        for draw in &self.draws {
            let values = draw.sample(&mut rng);
            draw.write(&mut value, &values)?;
            drawn.extend(values);
        }
        Ok((seed, drawn, value))
    }

    fn simulate(&self, scenario: &Scenario) -> Result<Summary, SimError> {
        let base = self.base_dir.as_deref();
        let simulation = match &self.trajectory {
            Some(trajectory) => {
                crate::Simulation::with_trajectory(scenario, trajectory.clone(), base)?
            }
            None => crate::Simulation::with_base_dir(scenario, base)?,
        };
        Ok(simulation.run()?.1)
    }
}

/// A scenario from its serde value, with the field of an error.
fn read_scenario(value: Value) -> Result<Scenario, SimError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let field = e.path().to_string();
        SimError::scenario(field, e.into_inner().to_string())
    })
}

impl Draw {
    fn new(base: &Value, path: &str, perturbation: &Perturbation) -> Result<Self, SimError> {
        let field = format!("sweep.perturb.\"{path}\"");
        let bad = |reason: String| SimError::scenario(field.clone(), reason);
        let steps = parse_path(path).map_err(bad)?;
        let (current, parent_is_object) = lookup(base, &steps).map_err(bad)?;
        let (elements, integer) = match current {
            Some(Value::Number(n)) => (None, !n.is_f64()),
            Some(Value::Array(items)) if items.iter().all(Value::is_number) => (
                Some(items.len()),
                items.iter().all(|v| v.is_i64() || v.is_u64()),
            ),
            Some(Value::Null) | None if parent_is_object => (None, false),
            Some(other) => {
                return Err(bad(format!(
                    "is {}, not a number or a vector of numbers",
                    describe_value(other)
                )));
            }
            None => return Err(bad("is not in the scenario".to_owned())),
        };
        let draw = Self {
            path: path.to_owned(),
            steps,
            elements,
            integer,
            perturbation: perturbation.clone(),
        };
        draw.check().map_err(bad)?;
        Ok(draw)
    }

    /// The distribution's parameters against the field's shape.
    fn check(&self) -> Result<(), String> {
        let shape = |p: &Parameter| match (p.len(), self.elements) {
            (None, _) => Ok(()),
            (Some(n), Some(m)) if n == m => Ok(()),
            (Some(n), Some(m)) => Err(format!("a parameter has {n} elements, the field {m}")),
            (Some(n), None) => Err(format!("a parameter has {n} elements for a scalar field")),
        };
        let finite = |p: &Parameter, what: &str| {
            let n = p.len().unwrap_or(1);
            match (0..n).map(|k| p.at(k)).find(|x| !x.is_finite()) {
                Some(x) => Err(format!("{what} must be finite, got {}", Sig(x))),
                None => Ok(()),
            }
        };
        let elements = self.elements.unwrap_or(1);
        // A two-parameter distribution: shapes, finiteness, then `valid` on
        // each element's pair.
        let pair = |kind: &str,
                    names: [&str; 2],
                    parameters: [&Parameter; 2],
                    valid: fn(f64, f64) -> bool,
                    rule: &str| {
            for (name, p) in names.iter().zip(parameters) {
                shape(p)?;
                finite(p, &format!("{kind}'s {name}"))?;
            }
            (0..elements).try_for_each(|k| {
                let (a, b) = (parameters[0].at(k), parameters[1].at(k));
                if valid(a, b) {
                    Ok(())
                } else {
                    Err(format!("{kind} needs {rule}, got [{}, {}]", Sig(a), Sig(b)))
                }
            })
        };
        if self.integer && !matches!(self.perturbation, Perturbation::Choice(_)) {
            return Err("is an integer field: draw it with `choice`".to_owned());
        }
        match &self.perturbation {
            Perturbation::Uniform(low, high) => pair(
                "uniform",
                ["low", "high"],
                [low, high],
                |a, b| a <= b,
                "low ≤ high",
            ),
            Perturbation::Normal(mean, std) => pair(
                "normal",
                ["mean", "std"],
                [mean, std],
                |_, s| s >= 0.0,
                "std ≥ 0 (not negative)",
            ),
            Perturbation::LogUniform(low, high) => pair(
                "log_uniform",
                ["low", "high"],
                [low, high],
                |a, b| a > 0.0 && a <= b,
                "0 < low ≤ high",
            ),
            Perturbation::Choice(values) => {
                if values.is_empty() {
                    return Err("choice needs at least one value".to_owned());
                }
                for value in values {
                    shape(value)?;
                    finite(value, "a choice")?;
                    let n = value.len().unwrap_or(1);
                    if self.integer && (0..n).any(|k| value.at(k).fract() != 0.0) {
                        return Err(format!(
                            "is an integer field: every choice must be a whole number, got {}",
                            value.show()
                        ));
                    }
                }
                Ok(())
            }
        }
    }

    /// A value of the distribution, for the dry run.
    fn probe(&self) -> Vec<f64> {
        let elements = self.elements.unwrap_or(1);
        (0..elements)
            .map(|k| match &self.perturbation {
                Perturbation::Uniform(low, _) | Perturbation::LogUniform(low, _) => low.at(k),
                Perturbation::Normal(mean, _) => mean.at(k),
                Perturbation::Choice(values) => values[0].at(k),
            })
            .collect()
    }

    /// One draw: a value per element, in element order.
    fn sample(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let elements = self.elements.unwrap_or(1);
        match &self.perturbation {
            Perturbation::Choice(values) => {
                let value = &values[rng.random_range(0..values.len())];
                (0..elements).map(|k| value.at(k)).collect()
            }
            Perturbation::Uniform(low, high) => (0..elements)
                .map(|k| {
                    let u: f64 = rng.random();
                    low.at(k) + (high.at(k) - low.at(k)) * u
                })
                .collect(),
            Perturbation::LogUniform(low, high) => (0..elements)
                .map(|k| {
                    let u: f64 = rng.random();
                    let (a, b) = (low.at(k).ln(), high.at(k).ln());
                    (a + (b - a) * u).exp()
                })
                .collect(),
            Perturbation::Normal(mean, std) => (0..elements)
                .map(|k| {
                    let z: f64 = StandardNormal.sample(rng);
                    mean.at(k) + std.at(k) * z
                })
                .collect(),
        }
    }

    /// Writes `values` at the path in `root`.
    fn write(&self, root: &mut Value, values: &[f64]) -> Result<(), SimError> {
        let number = |x: f64| -> Value {
            if self.integer {
                // Whole by `check`.
                #[allow(clippy::cast_possible_truncation)]
                Value::from(x as i64)
            } else {
                serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
            }
        };
        let target = match self.elements {
            None => number(values[0]),
            Some(_) => Value::Array(values.iter().map(|x| number(*x)).collect()),
        };
        let slot = slot(root, &self.steps).ok_or_else(|| {
            SimError::scenario(
                format!("sweep.perturb.\"{}\"", self.path),
                "is not in the scenario",
            )
        })?;
        *slot = target;
        Ok(())
    }
}

/// `a.b[2].c` as steps; keys are non-empty, indices whole numbers.
fn parse_path(path: &str) -> Result<Vec<Step>, String> {
    let mut steps = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = part.split_once('[').map_or((part, ""), |(k, r)| (k, r));
        if key.is_empty() {
            return Err("is not a dotted path (an empty name)".to_owned());
        }
        steps.push(Step::Key(key.to_owned()));
        while !rest.is_empty() {
            let Some((index, after)) = rest.split_once(']') else {
                return Err("has an unclosed `[`".to_owned());
            };
            let index = index
                .parse()
                .map_err(|_| format!("has `[{index}]`, not an index"))?;
            steps.push(Step::Index(index));
            rest = after.strip_prefix('[').unwrap_or(after);
            if !after.is_empty() && !after.starts_with('[') {
                return Err(format!("has `{after}` after an index"));
            }
        }
    }
    Ok(steps)
}

/// The value at `steps` (`None` if its last key is missing), and whether its
/// parent is a table (where a missing key may be an optional field).
fn lookup<'a>(root: &'a Value, steps: &[Step]) -> Result<(Option<&'a Value>, bool), String> {
    let mut here = root;
    for (k, step) in steps.iter().enumerate() {
        let last = k + 1 == steps.len();
        let next = match (step, here) {
            (Step::Key(key), Value::Object(map)) => map.get(key),
            (Step::Index(i), Value::Array(items)) => items.get(*i),
            (Step::Key(key), other) => {
                return Err(format!(
                    "has `{key}` inside {}, which is not a table",
                    describe_value(other)
                ));
            }
            (Step::Index(i), other) => {
                return Err(format!(
                    "has `[{i}]` on {}, which is not a list",
                    describe_value(other)
                ));
            }
        };
        match next {
            Some(v) => here = v,
            None if last => return Ok((None, here.is_object())),
            None => return Err("is not in the scenario".to_owned()),
        }
    }
    Ok((Some(here), false))
}

/// The slot at `steps`, created if only its last key is missing.
fn slot<'a>(root: &'a mut Value, steps: &[Step]) -> Option<&'a mut Value> {
    let mut here = root;
    for step in steps {
        here = match step {
            Step::Key(key) => here
                .as_object_mut()?
                .entry(key.clone())
                .or_insert(Value::Null),
            Step::Index(i) => here.as_array_mut()?.get_mut(*i)?,
        };
    }
    Some(here)
}

fn describe_value(value: &Value) -> String {
    match value {
        Value::Null => "empty".to_owned(),
        Value::Bool(b) => format!("a boolean ({b})"),
        Value::Number(n) => format!("a number ({n})"),
        Value::String(s) => format!("a string (\"{s}\")"),
        Value::Array(_) => "a list that is not all numbers".to_owned(),
        Value::Object(_) => "a table".to_owned(),
    }
}

/// The campaign's results, one row per run, one column per quantity (see
/// [`Table::columns`]); failed runs hold NaN where they have no value.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Column names: `index`, `seed`, the drawn values, [`METRICS`], then
    /// `<parameter>.estimate`, `<parameter>.std` and `<parameter>.error_pct`
    /// for each of [`PARAMETER_NAMES`].
    pub columns: Vec<String>,
    /// The numeric columns, in `columns` order.
    pub values: Vec<Vec<f64>>,
    /// The error text of each run, empty for a run that flew.
    pub errors: Vec<String>,
}

impl Table {
    /// The table of `rows` (any order; they are sorted by index).
    #[must_use]
    pub fn new(campaign: &Campaign, rows: &[Row]) -> Self {
        let mut columns = vec!["index".to_owned(), "seed".to_owned()];
        columns.extend(campaign.drawn_columns());
        columns.extend(METRICS.iter().map(|m| (*m).to_owned()));
        for name in PARAMETER_NAMES {
            for what in ["estimate", "std", "error_pct"] {
                columns.push(format!("{name}.{what}"));
            }
        }
        let mut sorted: Vec<&Row> = rows.iter().collect();
        sorted.sort_by_key(|r| r.index);
        let mut values = vec![Vec::with_capacity(sorted.len()); columns.len()];
        let mut errors = Vec::with_capacity(sorted.len());
        for row in sorted {
            #[allow(clippy::cast_precision_loss)] // index < 2^53, seed < 2^53
            let mut line = vec![row.index as f64, row.seed as f64];
            line.extend(&row.drawn);
            match &row.outcome {
                Ok(summary) => {
                    line.extend(metrics(summary));
                    for name in PARAMETER_NAMES {
                        let p = summary.parameters.get(name);
                        line.push(p.map_or(f64::NAN, |p| p.estimate));
                        line.push(p.map_or(f64::NAN, |p| p.std));
                        line.push(p.map_or(f64::NAN, |p| p.error_pct));
                    }
                    errors.push(String::new());
                }
                Err(e) => {
                    line.resize(columns.len(), f64::NAN);
                    errors.push(e.clone());
                }
            }
            for (column, x) in values.iter_mut().zip(line) {
                column.push(x);
            }
        }
        Self {
            columns,
            values,
            errors,
        }
    }

    /// Number of rows.
    #[must_use]
    pub fn len(&self) -> usize {
        self.errors.len()
    }

    /// Whether there are no rows.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// The column called `name`.
    #[must_use]
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(&self.values[k])
    }

    /// The table as CSV: a header, then one line per run (`index` and `seed`
    /// as integers, numbers in their shortest exact form, NaN as empty), the
    /// error text last.
    ///
    /// # Errors
    /// The writer's.
    pub fn write_csv(&self, out: impl std::io::Write) -> std::io::Result<()> {
        let mut writer = csv::Writer::from_writer(out);
        let mut header: Vec<&str> = self.columns.iter().map(String::as_str).collect();
        header.push("error");
        writer.write_record(&header)?;
        let mut record = Vec::with_capacity(header.len());
        for (r, error) in self.errors.iter().enumerate() {
            record.clear();
            for (k, column) in self.values.iter().enumerate() {
                let x = column[r];
                record.push(if x.is_nan() {
                    String::new()
                } else if k < 2 {
                    format!("{x:.0}")
                } else {
                    format!("{x:?}")
                });
            }
            record.push(error.clone());
            writer.write_record(&record)?;
        }
        writer.flush()
    }

    /// Percentiles of every metric, and the share of runs past each of
    /// `limits` (a failed run counts as past every limit).
    #[must_use]
    pub fn describe(&self, limits: &[Limit]) -> Description {
        let runs = self.len();
        let failed = self.errors.iter().filter(|e| !e.is_empty()).count();
        let metrics = METRICS
            .iter()
            .filter_map(|m| {
                let column = self.column(m)?;
                let mut finite: Vec<f64> = column.iter().copied().filter(|x| !x.is_nan()).collect();
                finite.sort_by(f64::total_cmp);
                Some(MetricSummary {
                    metric: (*m).to_owned(),
                    percentiles: Percentiles::of(&finite),
                })
            })
            .collect();
        let past = limits
            .iter()
            .map(|limit| {
                let past = self.column(&limit.metric).map_or(failed, |column| {
                    column
                        .iter()
                        .filter(|x| x.is_nan() || **x > limit.above)
                        .count()
                });
                LimitShare {
                    limit: limit.clone(),
                    share: share(past, runs),
                }
            })
            .collect();
        Description {
            runs,
            failed,
            failed_share: share(failed, runs),
            metrics,
            past,
        }
    }
}

fn metrics(summary: &Summary) -> [f64; 6] {
    [
        summary.tracking_rmse_m,
        summary.tracking_max_m,
        summary.attitude_error_max_deg,
        summary.corridor_violation_max_m,
        summary.saturation_s,
        summary.sim_s,
    ]
}

#[allow(clippy::cast_precision_loss)] // counts of runs
fn share(count: usize, of: usize) -> f64 {
    if of == 0 {
        0.0
    } else {
        count as f64 / of as f64
    }
}

/// A limit on a metric: a run whose value is above it counts against the
/// campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Limit {
    /// A column of the table (a [`METRICS`] entry, or a parameter's
    /// `<name>.error_pct`).
    pub metric: String,
    /// The value above which a run is past the limit.
    pub above: f64,
}

/// The limits [`Table::describe`] reports by default (`docs/sweeps.md`):
/// tracking worse than 0.1 m, attitude error above 10°, more than 5 cm
/// outside a corridor, saturation for more than 0.5 s.
#[must_use]
pub fn default_limits() -> Vec<Limit> {
    [
        ("tracking_max_m", 0.1),
        ("attitude_error_max_deg", 10.0),
        ("corridor_violation_max_m", 0.05),
        ("saturation_s", 0.5),
    ]
    .into_iter()
    .map(|(metric, above)| Limit {
        metric: metric.to_owned(),
        above,
    })
    .collect()
}

/// Percentiles of a metric over the runs that flew (linear interpolation
/// between order statistics, as numpy's default); NaN without any.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    /// The smallest value.
    pub min: f64,
    /// 5th percentile.
    pub p5: f64,
    /// The median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// The largest value.
    pub max: f64,
    /// The mean.
    pub mean: f64,
}

impl Percentiles {
    /// Of the sorted `values`.
    #[must_use]
    pub fn of(sorted: &[f64]) -> Self {
        #[allow(clippy::cast_precision_loss)]
        let at = |q: f64| -> f64 {
            if sorted.is_empty() {
                return f64::NAN;
            }
            let position = q * (sorted.len() - 1) as f64;
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let lo = position.floor() as usize;
            let hi = (lo + 1).min(sorted.len() - 1);
            let t = position - position.floor();
            sorted[lo] + (sorted[hi] - sorted[lo]) * t
        };
        #[allow(clippy::cast_precision_loss)]
        let mean = if sorted.is_empty() {
            f64::NAN
        } else {
            sorted.iter().sum::<f64>() / sorted.len() as f64
        };
        Self {
            min: at(0.0),
            p5: at(0.05),
            p50: at(0.5),
            p95: at(0.95),
            max: at(1.0),
            mean,
        }
    }
}

/// What [`Table::describe`] reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Description {
    /// Runs in the table.
    pub runs: usize,
    /// Runs that failed.
    pub failed: usize,
    /// `failed / runs`.
    pub failed_share: f64,
    /// Percentiles of each metric over the runs that flew.
    pub metrics: Vec<MetricSummary>,
    /// Each limit with the share of runs past it.
    pub past: Vec<LimitShare>,
}

/// A metric's percentiles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricSummary {
    /// The metric's column.
    pub metric: String,
    /// Its percentiles.
    #[serde(flatten)]
    pub percentiles: Percentiles,
}

/// A limit and the share of runs past it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LimitShare {
    /// The limit.
    #[serde(flatten)]
    pub limit: Limit,
    /// The share of all runs past it (failed runs included), 0 to 1.
    pub share: f64,
}

impl Description {
    /// The description as a plain-text table.
    #[must_use]
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{} runs, {} failed ({:.1} %)",
            self.runs,
            self.failed,
            100.0 * self.failed_share
        );
        let _ = writeln!(
            out,
            "{:<26} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11}",
            "metric", "min", "p5", "p50", "p95", "max", "mean"
        );
        for MetricSummary {
            metric,
            percentiles: p,
        } in &self.metrics
        {
            let _ = writeln!(
                out,
                "{metric:<26} {:>11.4e} {:>11.4e} {:>11.4e} {:>11.4e} {:>11.4e} {:>11.4e}",
                p.min, p.p5, p.p50, p.p95, p.max, p.mean
            );
        }
        for LimitShare { limit, share } in &self.past {
            let _ = writeln!(
                out,
                "past {} > {}: {:.1} % of runs",
                limit.metric,
                Sig(limit.above),
                100.0 * share
            );
        }
        out
    }
}
