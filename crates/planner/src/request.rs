//! What to plan: waypoints, durations, the cost, end conditions, corridors and yaw
//! (thesis (4.2), (4.23)-(4.28)).
//!
//! [`PlanRequest::validate`] checks everything before any solver runs, so the
//! solvers can assume well-formed input. Positions are in metres, durations in
//! seconds, yaw in radians.

use nalgebra::Vector3;
use quadcart_core::error::Sig;

use crate::error::PlanError;

/// How corridor constraints are imposed. With the `serde` feature it reads and
/// writes as `"sampled"` or `"guaranteed"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "lowercase")
)]
pub enum CorridorMode {
    /// The thesis (4.26): `n_c` equally spaced interior samples per segment, `2 · 3 · n_c`
    /// inequalities; the trajectory may leave the corridor between samples.
    #[default]
    Sampled,
    /// A continuous-time certificate: every Bernstein control point of the
    /// perpendicular offset lies within the width, so by the convex-hull property no
    /// point of the segment leaves the corridor.
    Guaranteed,
}

impl CorridorMode {
    /// Parses `"sampled"` or `"guaranteed"`.
    ///
    /// # Errors
    /// [`PlanError::InvalidInput`] for any other name.
    pub fn parse(name: &str) -> Result<Self, PlanError> {
        match name {
            "sampled" => Ok(Self::Sampled),
            "guaranteed" => Ok(Self::Guaranteed),
            other => Err(PlanError::invalid(
                "corridor_mode",
                format!("must be \"sampled\" or \"guaranteed\", got \"{other}\""),
            )),
        }
    }
}

/// Conditions on derivatives `1..k-1` at one end of the trajectory.
///
/// Row `r` holds derivative `r + 1` for the three axes; `None` leaves that
/// component free (natural boundary condition).
#[derive(Debug, Clone, PartialEq)]
pub struct EndConditions {
    /// `rows[r][axis]`: the value of derivative `r + 1`, or `None` for free.
    pub rows: Vec<[Option<f64>; 3]>,
}

impl EndConditions {
    /// All derivatives `1..k-1` fixed at zero (at rest), the default.
    #[must_use]
    pub fn rest(derivative: usize) -> Self {
        Self {
            rows: vec![[Some(0.0); 3]; derivative.saturating_sub(1)],
        }
    }

    /// All derivatives `1..k-1` free.
    #[must_use]
    pub fn free(derivative: usize) -> Self {
        Self {
            rows: vec![[None; 3]; derivative.saturating_sub(1)],
        }
    }

    /// Derivative `order` (1-based) of `axis`, `None` when free.
    #[must_use]
    pub fn get(&self, order: usize, axis: usize) -> Option<f64> {
        self.rows
            .get(order.wrapping_sub(1))
            .and_then(|row| row[axis])
    }
}

/// The most corridor samples per segment a sampled corridor may ask for.
/// Each sample adds its bound rows to the QP (about six), so the solve grows
/// with them; 1000 samples resolve a 1 s segment to 1 ms, far finer than any
/// corridor needs (the default is 10), and a million would take gigabytes.
pub const MAX_CORRIDOR_SAMPLES: usize = 1000;

/// The most corridor points of one plan: corridor segments times
/// `corridor_samples` (sampled) or times `degree + 1` control points
/// (guaranteed). Each point adds four QP rows; Clarabel's setup (ordering and
/// symbolic factorisation, which cannot be interrupted) grows faster than
/// linearly with them, and this bound keeps it to a second or two
/// (`docs/benchmarks.md` has the timings).
pub const MAX_CORRIDOR_POINTS: usize = 50_000;

/// The most work of a plan that refines its durations against a
/// `time_penalty` through corridors: `(2m + 3)` (the solves of one iteration,
/// `m` segments) times the corridor points. Each iteration solves the
/// corridor QP that often and up to 100 iterations run; this bound keeps the
/// worst plan to seconds (`docs/benchmarks.md` has the timings).
pub const MAX_REFINED_CORRIDOR_WORK: usize = 20_000;

/// The most segments of one plan. The direct solve is linear in them (its time
/// at this bound is in `docs/benchmarks.md`), and no corridor or mission needs
/// more.
pub const MAX_SEGMENTS: usize = 10_000;

/// The shortest segment duration a request may give or allocate, s. The
/// solvers are scale-free, but the trajectory is returned in seconds: a
/// coefficient of order `j` is `L / Tʲ` (up to `j = 15`), so 1 µs keeps it
/// below `1e90 L`; a thousandth of a 1 kHz control step is shorter than any
/// segment a vehicle can fly. `1e-300` overflowed to infinite coefficients.
pub const MIN_SEGMENT_DURATION: f64 = 1e-6;

/// The longest segment duration a request may give or allocate, s: an hour,
/// the simulator's longest flight (`quadcart_sim::MAX_DURATION`). The end
/// derivatives scale by up to `T⁵` and the cost by `T^(2k−1)`; `1e300` s made
/// them overflow and the optimum NaN.
pub const MAX_SEGMENT_DURATION: f64 = 3600.0;

/// The largest magnitude of a waypoint coordinate, of a corridor width (m) and
/// of a fixed end derivative (SI): the controller's bound
/// on a reference (`quadcart_control::config::MAX_MAGNITUDE`), beyond the
/// Moon's distance. Segment lengths (their squares) and the coefficients
/// `L / Tʲ` stay finite; `1e300` overflowed the length of a segment.
pub const MAX_COORDINATE: f64 = 1e9;

/// The narrowest corridor, m: a micrometre, far below any vehicle's tracking
/// error. The QP's feasibility tolerance is relative to the waypoint spread,
/// so a narrower width stops being resolved (`1e-300` came back "solved" with
/// the corridor violated by 1e285 of its width).
pub const MIN_CORRIDOR_WIDTH: f64 = 1e-6;

/// A complete planning problem.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRequest {
    /// `m + 1` waypoints, m.
    pub waypoints: Vec<Vector3<f64>>,
    /// `m` segment durations, s; `None` allocates them from `max_speed` and `max_acceleration`.
    pub durations: Option<Vec<f64>>,
    /// The derivative whose squared norm is minimised, `k` (4: snap).
    pub derivative: usize,
    /// Polynomial degree `n` (7), at least `2k - 1`.
    pub degree: usize,
    /// Derivatives `1..k-1` at the first waypoint.
    pub start: EndConditions,
    /// Derivatives `1..k-1` at the last waypoint.
    pub end: EndConditions,
    /// Per-segment corridor widths `δ_i` (m) on the ∞-norm of the perpendicular
    /// offset from the segment line; `f64::INFINITY` leaves a segment free.
    pub corridor: Option<Vec<f64>>,
    /// Interior samples per constrained segment in [`CorridorMode::Sampled`], `n_c`.
    pub corridor_samples: usize,
    /// Sampled (the thesis) or guaranteed corridors.
    pub corridor_mode: CorridorMode,
    /// `m + 1` yaw angles (rad), planned minimising `∫ ψ̈²` (`k_ψ = 2`) after unwrapping.
    pub yaw: Option<Vec<f64>>,
    /// Speed limit for time allocation, m/s.
    pub max_speed: Option<f64>,
    /// Acceleration limit for time allocation, m/s².
    pub max_acceleration: Option<f64>,
    /// With allocated durations: refine them by minimising `cost + time_penalty · Σ T_i`
    /// (Richter, Bry & Roy); `None` keeps the allocation.
    pub time_penalty: Option<f64>,
}

/// Highest supported minimised derivative.
pub const MAX_DERIVATIVE: usize = 6;
/// Highest supported polynomial degree (the evaluator's, in `quadcart-core`).
pub const MAX_DEGREE: usize = quadcart_core::polynomial::MAX_DEGREE;

impl PlanRequest {
    /// A minimum-snap, degree-7 request through `waypoints` with the given
    /// durations, starting and ending at rest, without corridors or yaw.
    #[must_use]
    pub fn new(waypoints: Vec<Vector3<f64>>, durations: Vec<f64>) -> Self {
        Self {
            waypoints,
            durations: Some(durations),
            ..Self::default()
        }
    }

    /// Number of segments `m`.
    #[must_use]
    pub fn segment_count(&self) -> usize {
        self.waypoints.len().saturating_sub(1)
    }

    /// Checks every input, before any solver runs.
    ///
    /// # Errors
    /// [`PlanError::InvalidInput`] naming the field.
    pub fn validate(&self) -> Result<(), PlanError> {
        self.check_orders()?;
        self.check_waypoints()?;
        self.check_limits()?;
        self.check_durations()?;
        self.check_ends()?;
        self.check_corridor()?;
        self.check_yaw()
    }

    /// The minimised derivative `k` and the degree `n ≥ 2k − 1`.
    fn check_orders(&self) -> Result<(), PlanError> {
        let k = self.derivative;
        if !(1..=MAX_DERIVATIVE).contains(&k) {
            return Err(PlanError::invalid(
                "derivative",
                format!("must be between 1 and {MAX_DERIVATIVE}, got {k}"),
            ));
        }
        if self.degree < 2 * k - 1 || self.degree > MAX_DEGREE {
            return Err(PlanError::invalid(
                "degree",
                format!(
                    "must be between 2·derivative − 1 = {} and {MAX_DEGREE}, got {}",
                    2 * k - 1,
                    self.degree
                ),
            ));
        }
        Ok(())
    }

    /// The number of waypoints and their coordinates.
    fn check_waypoints(&self) -> Result<(), PlanError> {
        if self.waypoints.len() < 2 {
            return Err(PlanError::invalid(
                "waypoints",
                format!("need at least 2 waypoints, got {}", self.waypoints.len()),
            ));
        }
        if self.waypoints.len() > MAX_SEGMENTS + 1 {
            return Err(PlanError::invalid(
                "waypoints",
                format!(
                    "at most {} waypoints ({MAX_SEGMENTS} segments) in one plan, got {}",
                    MAX_SEGMENTS + 1,
                    self.waypoints.len()
                ),
            ));
        }
        for (i, w) in self.waypoints.iter().enumerate() {
            if !w.iter().all(|x| x.is_finite()) {
                return Err(PlanError::invalid(
                    format!("waypoints[{i}]"),
                    "must be finite",
                ));
            }
            if let Some(x) = w.iter().find(|x| x.abs() > MAX_COORDINATE) {
                return Err(PlanError::invalid(
                    format!("waypoints[{i}]"),
                    format!(
                        "every coordinate must be within ±{} m (docs/limits.md), got {}",
                        Sig(MAX_COORDINATE),
                        Sig(*x)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `max_speed`, `max_acceleration` and `time_penalty`, where given.
    fn check_limits(&self) -> Result<(), PlanError> {
        // A limit that is given must be valid, whether or not it is used.
        for (name, value) in [
            ("max_speed", self.max_speed),
            ("max_acceleration", self.max_acceleration),
            ("time_penalty", self.time_penalty),
        ] {
            if let Some(v) = value
                && !(v.is_finite() && v > 0.0)
            {
                return Err(PlanError::invalid(
                    name,
                    format!("must be finite and positive, got {}", Sig(v)),
                ));
            }
        }
        Ok(())
    }

    /// The durations, or what allocating them needs.
    fn check_durations(&self) -> Result<(), PlanError> {
        let m = self.segment_count();
        match &self.durations {
            Some(d) => {
                if d.len() != m {
                    return Err(PlanError::invalid(
                        "durations",
                        format!("need one per segment ({m}), got {}", d.len()),
                    ));
                }
                for (i, t) in d.iter().enumerate() {
                    check_duration(*t, || format!("durations[{i}]"))?;
                }
                let (lo, hi) = d
                    .iter()
                    .fold((f64::MAX, 0.0_f64), |(a, b), t| (a.min(*t), b.max(*t)));
                if hi / lo > 1e6 {
                    return Err(PlanError::invalid(
                        "durations",
                        format!(
                            "the longest segment is {} times the shortest; at most 1e6 is solvable",
                            Sig(hi / lo)
                        ),
                    ));
                }
            }
            None => {
                for (name, value) in [
                    ("max_speed", self.max_speed),
                    ("max_acceleration", self.max_acceleration),
                ] {
                    if value.is_none() {
                        return Err(PlanError::invalid(
                            name,
                            "needed to allocate segment durations when `durations` is not given",
                        ));
                    }
                }
                for i in 0..m {
                    if (self.waypoints[i + 1] - self.waypoints[i]).norm() == 0.0 {
                        return Err(PlanError::invalid(
                            format!("waypoints[{}]", i + 1),
                            format!(
                                "duplicates waypoints[{i}]; a zero-length segment needs an explicit duration"
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// The fixed or free end derivatives.
    fn check_ends(&self) -> Result<(), PlanError> {
        let k = self.derivative;
        for (name, ends) in [("start", &self.start), ("end", &self.end)] {
            if ends.rows.len() != k - 1 {
                return Err(PlanError::invalid(
                    name,
                    format!(
                        "need derivatives 1..{} ({} rows), got {} rows",
                        k - 1,
                        k - 1,
                        ends.rows.len()
                    ),
                ));
            }
            if let Some(x) = ends
                .rows
                .iter()
                .flatten()
                .flatten()
                .find(|x| x.is_nan() || x.abs() > MAX_COORDINATE)
            {
                return Err(PlanError::invalid(
                    name,
                    format!(
                        "fixed derivatives must be finite and within ±{} (SI; None leaves one \
                         free), got {}",
                        Sig(MAX_COORDINATE),
                        Sig(*x)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `corridor_samples`, the widths and the work the corridors make.
    fn check_corridor(&self) -> Result<(), PlanError> {
        let m = self.segment_count();
        // Checked also where no corridor uses it: a bad value is never ignored.
        if !(1..=MAX_CORRIDOR_SAMPLES).contains(&self.corridor_samples) {
            return Err(PlanError::invalid(
                "corridor_samples",
                format!(
                    "must be between 1 and {MAX_CORRIDOR_SAMPLES} per segment, got {}",
                    self.corridor_samples
                ),
            ));
        }
        if let Some(widths) = &self.corridor {
            if widths.len() != m {
                return Err(PlanError::invalid(
                    "corridor",
                    format!("need one width per segment ({m}), got {}", widths.len()),
                ));
            }
            for (i, w) in widths.iter().enumerate() {
                if !(*w >= MIN_CORRIDOR_WIDTH && (*w <= MAX_COORDINATE || *w == f64::INFINITY)) {
                    return Err(PlanError::invalid(
                        format!("corridor[{i}]"),
                        format!(
                            "must be between {} m and {} m (inf for no corridor), got {}",
                            Sig(MIN_CORRIDOR_WIDTH),
                            Sig(MAX_COORDINATE),
                            Sig(*w)
                        ),
                    ));
                }
                if w.is_finite() && (self.waypoints[i + 1] - self.waypoints[i]).norm() == 0.0 {
                    return Err(PlanError::invalid(
                        format!("corridor[{i}]"),
                        "a corridor needs a segment of non-zero length to define its direction",
                    ));
                }
            }
            let constrained = widths.iter().filter(|w| w.is_finite()).count();
            let (field, per_segment, what) = match self.corridor_mode {
                CorridorMode::Sampled => ("corridor_samples", self.corridor_samples, "samples"),
                CorridorMode::Guaranteed => ("corridor", self.degree + 1, "control points"),
            };
            let points = constrained.saturating_mul(per_segment);
            let refined = self.time_penalty.is_some() && self.durations.is_none();
            let work = (2 * m + 3).saturating_mul(points);
            if refined && work > MAX_REFINED_CORRIDOR_WORK {
                return Err(PlanError::invalid(
                    "time_penalty",
                    format!(
                        "refining the durations solves the corridor QP (2m + 3) = {} times an \
                         iteration; with its {points} corridor points that is {work} point-solves, \
                         more than the {MAX_REFINED_CORRIDOR_WORK} of one plan: give durations, \
                         fewer corridor samples, or refine without corridors",
                        2 * m + 3
                    ),
                ));
            }
            if points > MAX_CORRIDOR_POINTS {
                return Err(PlanError::invalid(
                    field,
                    format!(
                        "{constrained} corridor segments × {per_segment} ({what}) make {points} \
                         corridor points, more than the {MAX_CORRIDOR_POINTS} of one plan: fewer \
                         samples per segment, or split the plan"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The yaw angles.
    fn check_yaw(&self) -> Result<(), PlanError> {
        let m = self.segment_count();
        if let Some(yaw) = &self.yaw {
            if yaw.len() != m + 1 {
                return Err(PlanError::invalid(
                    "yaw",
                    format!("need one angle per waypoint ({}), got {}", m + 1, yaw.len()),
                ));
            }
            if let Some(i) = yaw.iter().position(|y| !y.is_finite()) {
                return Err(PlanError::invalid(format!("yaw[{i}]"), "must be finite"));
            }
        }
        Ok(())
    }

    /// Whether any segment has a finite corridor width.
    #[must_use]
    pub fn has_corridor(&self) -> bool {
        self.corridor
            .as_ref()
            .is_some_and(|w| w.iter().any(|x| x.is_finite()))
    }

    /// Whether [`crate::plan`] answers this request with one banded solve
    /// ([`crate::hermite`]): durations given and no finite corridor. Such a plan
    /// takes `O(m)` time, about 2 ms at the segment limit, and asks a
    /// [`crate::Stop`] only once, before it starts; the others allocate the
    /// times (refining them with a solve per round under a time penalty) or
    /// solve corridor QPs, whose iterations ask it too.
    #[must_use]
    pub fn is_one_banded_solve(&self) -> bool {
        self.durations.is_some() && !self.has_corridor()
    }
}

/// `Ok` if `t` (s) is a segment duration within
/// [`MIN_SEGMENT_DURATION`, `MAX_SEGMENT_DURATION`]; otherwise an error naming
/// `field()`.
///
/// # Errors
/// [`PlanError::InvalidInput`] naming the field, with the bound.
pub(crate) fn check_duration(t: f64, field: impl FnOnce() -> String) -> Result<(), PlanError> {
    if !(t.is_finite() && t > 0.0) {
        return Err(PlanError::invalid(
            field(),
            format!("must be finite and positive, got {}", Sig(t)),
        ));
    }
    if !(MIN_SEGMENT_DURATION..=MAX_SEGMENT_DURATION).contains(&t) {
        return Err(PlanError::invalid(
            field(),
            format!(
                "must be between {} s and {} s per segment (docs/limits.md), got {} s",
                Sig(MIN_SEGMENT_DURATION),
                Sig(MAX_SEGMENT_DURATION),
                Sig(t)
            ),
        ));
    }
    Ok(())
}

impl Default for PlanRequest {
    fn default() -> Self {
        Self {
            waypoints: Vec::new(),
            durations: None,
            derivative: 4,
            degree: 7,
            start: EndConditions::rest(4),
            end: EndConditions::rest(4),
            corridor: None,
            corridor_samples: 10,
            corridor_mode: CorridorMode::Sampled,
            yaw: None,
            max_speed: None,
            max_acceleration: None,
            time_penalty: None,
        }
    }
}
