//! The planned trajectory: piecewise polynomials in local time (thesis (4.1), (4.12)).
//!
//! Segment `i` covers `t ∈ [tᵢ, tᵢ₊₁]` and is `pᵢ(s) = Σ_j c[i][axis][j] sʲ` in local
//! seconds `s = t − tᵢ ∈ [0, Tᵢ]`, ascending powers. Position derivatives up to the
//! degree and yaw derivatives up to its degree can be evaluated anywhere.

use nalgebra::Vector3;
use quadcart_core::reference::Reference;

use crate::error::PlanError;
use crate::polynomial;

/// The yaw track, `ψᵢ(s) = Σ_j c[i][j] sʲ` (rad).
#[derive(Debug, Clone, PartialEq)]
pub struct YawTrack {
    /// Polynomial degree.
    pub degree: usize,
    /// `(m, degree + 1)` coefficients, row-major, local seconds, ascending.
    pub coefficients: Vec<f64>,
    /// `∫ ψ̈² dt`, rad²/s³.
    pub cost: f64,
}

/// A planned piecewise-polynomial trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    waypoints: Vec<Vector3<f64>>,
    durations: Vec<f64>,
    starts: Vec<f64>,
    degree: usize,
    derivative: usize,
    coefficients: Vec<f64>,
    cost: f64,
    corridor: Option<Vec<f64>>,
    yaw: Option<YawTrack>,
}

/// Relative tolerance on times just outside `[0, duration]` (rounding of sums).
const TIME_SLACK: f64 = 1e-9;

/// Whether every value is finite, without stopping early so that the check
/// vectorises (it runs on every planned coefficient).
fn all_finite(values: &[f64]) -> bool {
    values
        .chunks(8)
        .all(|chunk| chunk.iter().fold(true, |ok, v| ok & v.is_finite()))
}

/// The error of a solution with a coefficient or its cost not finite.
pub(crate) fn not_finite() -> PlanError {
    PlanError::Singular {
        detail: "the solution is not finite".into(),
    }
}

impl Trajectory {
    /// Assembles a trajectory from SI coefficients `(m, 3, degree + 1)` in local seconds.
    ///
    /// # Errors
    /// [`PlanError::InvalidInput`] if the shapes disagree or a number is not finite.
    pub fn new(
        waypoints: Vec<Vector3<f64>>,
        durations: Vec<f64>,
        degree: usize,
        derivative: usize,
        coefficients: Vec<f64>,
        cost: f64,
        corridor: Option<Vec<f64>>,
    ) -> Result<Self, PlanError> {
        let m = durations.len();
        if waypoints.len() != m + 1 || coefficients.len() != m * 3 * (degree + 1) {
            return Err(PlanError::invalid(
                "coefficients",
                format!(
                    "expected {} segments of 3 × {} coefficients for {} waypoints",
                    m,
                    degree + 1,
                    waypoints.len()
                ),
            ));
        }
        if !all_finite(&coefficients) || !cost.is_finite() {
            return Err(not_finite());
        }
        Ok(Self::from_finite(
            waypoints,
            durations,
            degree,
            derivative,
            coefficients,
            cost,
            corridor,
        ))
    }

    /// [`Trajectory::new`] for a solver that has checked the shapes, the cost
    /// and every coefficient finite itself, as it wrote them: the same
    /// trajectory without a second scan of the coefficients.
    pub(crate) fn from_finite(
        waypoints: Vec<Vector3<f64>>,
        durations: Vec<f64>,
        degree: usize,
        derivative: usize,
        coefficients: Vec<f64>,
        cost: f64,
        corridor: Option<Vec<f64>>,
    ) -> Self {
        let m = durations.len();
        debug_assert!(waypoints.len() == m + 1 && coefficients.len() == m * 3 * (degree + 1));
        debug_assert!(all_finite(&coefficients) && cost.is_finite());
        let mut starts = Vec::with_capacity(m + 1);
        let mut t = 0.0;
        starts.push(t);
        for d in &durations {
            t += d;
            starts.push(t);
        }
        Self {
            waypoints,
            durations,
            starts,
            degree,
            derivative,
            coefficients,
            cost,
            corridor,
            yaw: None,
        }
    }

    /// Attaches a yaw track with one row per segment.
    ///
    /// # Errors
    /// [`PlanError::InvalidInput`] if its shape does not match the segments.
    pub fn with_yaw(mut self, yaw: YawTrack) -> Result<Self, PlanError> {
        if yaw.coefficients.len() != self.durations.len() * (yaw.degree + 1) {
            return Err(PlanError::invalid(
                "yaw",
                "one row of coefficients per segment",
            ));
        }
        self.yaw = Some(yaw);
        Ok(self)
    }

    /// Total duration, s.
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.starts.last().copied().unwrap_or(0.0)
    }

    /// Segment durations, s.
    #[must_use]
    pub fn durations(&self) -> &[f64] {
        &self.durations
    }

    /// Segment start times `t₀ = 0, t₁, …, t_m`, s (`m + 1` values).
    #[must_use]
    pub fn start_times(&self) -> &[f64] {
        &self.starts
    }

    /// The waypoints, m.
    #[must_use]
    pub fn waypoints(&self) -> &[Vector3<f64>] {
        &self.waypoints
    }

    /// Number of segments `m`.
    #[must_use]
    pub fn segment_count(&self) -> usize {
        self.durations.len()
    }

    /// Polynomial degree `n`.
    #[must_use]
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The minimised derivative order `k`.
    #[must_use]
    pub fn derivative_order(&self) -> usize {
        self.derivative
    }

    /// `Σ_axes ∫ ‖dᵏp/dtᵏ‖² dt` (no ½), m²/s^(2k−1).
    #[must_use]
    pub fn cost(&self) -> f64 {
        self.cost
    }

    /// All coefficients `(m, 3, n + 1)`, row-major, SI, local seconds, ascending.
    #[must_use]
    pub fn coefficients(&self) -> &[f64] {
        &self.coefficients
    }

    /// The coefficients of one axis of one segment.
    #[must_use]
    pub fn segment_coefficients(&self, segment: usize, axis: usize) -> &[f64] {
        let n1 = self.degree + 1;
        let start = (segment * 3 + axis) * n1;
        &self.coefficients[start..start + n1]
    }

    /// Corridor widths per segment, m, if the plan had corridors.
    #[must_use]
    pub fn corridor(&self) -> Option<&[f64]> {
        self.corridor.as_deref()
    }

    /// The yaw track, if yaw was planned.
    #[must_use]
    pub fn yaw_track(&self) -> Option<&YawTrack> {
        self.yaw.as_ref()
    }

    /// The segment containing `t` and the local time in it.
    ///
    /// # Errors
    /// [`PlanError::TimeOutOfRange`] outside `[0, duration]` (with a relative slack of 1e-9).
    pub fn locate(&self, t: f64) -> Result<(usize, f64), PlanError> {
        let total = self.duration();
        let slack = TIME_SLACK * total.max(1.0);
        if !(t.is_finite() && t >= -slack && t <= total + slack) {
            return Err(PlanError::TimeOutOfRange { t, duration: total });
        }
        let t = t.clamp(0.0, total);
        let m = self.durations.len();
        let i = self.starts[1..m].partition_point(|&s| s <= t);
        Ok((i, (t - self.starts[i]).min(self.durations[i])))
    }

    /// Derivative `order` of the position at `t`, SI units.
    ///
    /// # Errors
    /// [`PlanError::TimeOutOfRange`] or [`PlanError::DerivativeOutOfRange`] (above the degree).
    pub fn evaluate(&self, t: f64, order: usize) -> Result<Vector3<f64>, PlanError> {
        if order > self.degree {
            return Err(PlanError::DerivativeOutOfRange {
                order,
                max: self.degree,
            });
        }
        let (i, s) = self.locate(t)?;
        Ok(Vector3::from_fn(|axis, _| {
            polynomial::evaluate(self.segment_coefficients(i, axis), s, order)
        }))
    }

    /// The position and its first `N − 1` derivatives at `t`, SI units, with one
    /// segment lookup (orders above the degree are zero): what a controller
    /// asks for at every tick.
    ///
    /// ```
    /// # use quadcart_planner::{plan, PlanRequest};
    /// # use nalgebra::Vector3;
    /// let waypoints = [Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0), Vector3::new(1.0, 1.0, 0.5)];
    /// let trajectory = plan(&PlanRequest::new(waypoints.to_vec(), vec![1.0, 1.5]))?;
    /// let [p, v, a, j, s] = trajectory.derivatives::<5>(0.7)?;
    /// assert_eq!(p, trajectory.evaluate(0.7, 0)?);
    /// assert!((s - trajectory.evaluate(0.7, 4)?).norm() < 1e-9);
    /// # let _ = (v, a, j);
    /// # Ok::<(), quadcart_planner::PlanError>(())
    /// ```
    ///
    /// # Errors
    /// [`PlanError::TimeOutOfRange`] outside `[0, duration]`.
    pub fn derivatives<const N: usize>(&self, t: f64) -> Result<[Vector3<f64>; N], PlanError> {
        let (i, s) = self.locate(t)?;
        let mut out = [Vector3::zeros(); N];
        let mut values = [0.0; N];
        for axis in 0..3 {
            polynomial::evaluate_derivatives(self.segment_coefficients(i, axis), s, &mut values);
            for (o, v) in out.iter_mut().zip(values.iter()) {
                o[axis] = *v;
            }
        }
        Ok(out)
    }

    /// [`Self::evaluate`] at many times.
    ///
    /// # Errors
    /// As [`Self::evaluate`], for the first bad time.
    pub fn sample(&self, times: &[f64], order: usize) -> Result<Vec<Vector3<f64>>, PlanError> {
        times.iter().map(|t| self.evaluate(*t, order)).collect()
    }

    /// Derivative `order` of yaw at `t`, rad/sʳ; without a yaw track, 0.
    ///
    /// # Errors
    /// [`PlanError::TimeOutOfRange`] or [`PlanError::DerivativeOutOfRange`].
    pub fn yaw(&self, t: f64, order: usize) -> Result<f64, PlanError> {
        let (i, s) = self.locate(t)?;
        match &self.yaw {
            None => Ok(0.0),
            Some(track) => {
                if order > track.degree {
                    return Err(PlanError::DerivativeOutOfRange {
                        order,
                        max: track.degree,
                    });
                }
                let n1 = track.degree + 1;
                Ok(polynomial::evaluate(
                    &track.coefficients[i * n1..(i + 1) * n1],
                    s,
                    order,
                ))
            }
        }
    }

    /// Yaw and its first `N − 1` derivatives at `t`, rad/sʳ, with one segment
    /// lookup (orders above the yaw track's degree are zero; all zero without
    /// a yaw track).
    ///
    /// # Errors
    /// [`PlanError::TimeOutOfRange`] outside `[0, duration]`.
    pub fn yaw_derivatives<const N: usize>(&self, t: f64) -> Result<[f64; N], PlanError> {
        let (i, s) = self.locate(t)?;
        let mut out = [0.0; N];
        if let Some(track) = &self.yaw {
            let n1 = track.degree + 1;
            polynomial::evaluate_derivatives(
                &track.coefficients[i * n1..(i + 1) * n1],
                s,
                &mut out,
            );
        }
        Ok(out)
    }

    /// The onboard [`Reference`] of up to `N` segments of degree 15 that
    /// evaluates as [`Self::derivatives::<5>`](Self::derivatives) and
    /// [`Self::yaw_derivatives::<3>`](Self::yaw_derivatives) do, bit for bit;
    /// `Reference::<N, f64, C>::try_from(&trajectory)` chooses the coefficient
    /// capacity `C` too, and [`Reference::cast`] rounds it to `f32` for a
    /// flight controller.
    ///
    /// ```
    /// # use quadcart_planner::{plan, PlanRequest};
    /// # use nalgebra::Vector3;
    /// let waypoints = [Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0), Vector3::new(1.0, 1.0, 0.5)];
    /// let trajectory = plan(&PlanRequest::new(waypoints.to_vec(), vec![1.0, 1.5]))?;
    /// let onboard = trajectory.to_onboard::<8>()?;
    /// let flat = onboard.evaluate(0.7).expect("a finite time");
    /// assert_eq!(flat.snap, trajectory.derivatives::<5>(0.7)?[4]);
    /// assert!(trajectory.to_onboard::<1>().is_err()); // two segments do not fit one
    /// # Ok::<(), quadcart_planner::PlanError>(())
    /// ```
    ///
    /// # Errors
    /// [`PlanError::Onboard`] with [`CoreError::TooManySegments`](quadcart_core::CoreError::TooManySegments)
    /// for more than `N` segments.
    pub fn to_onboard<const N: usize>(&self) -> Result<Reference<N>, PlanError> {
        self.try_into()
    }

    /// How far `point` (m) lies outside the corridor of `segment`: the
    /// ∞-norm of its offset from the segment's line minus the width, m; 0
    /// inside, without a corridor on that segment, or for a segment that does
    /// not exist.
    #[must_use]
    pub fn corridor_violation(&self, segment: usize, point: &Vector3<f64>) -> f64 {
        let Some(width) = self.corridor.as_ref().and_then(|w| w.get(segment)) else {
            return 0.0;
        };
        if !width.is_finite() {
            return 0.0;
        }
        let (a, b) = (self.waypoints[segment], self.waypoints[segment + 1]);
        let Some(u) = (b - a).try_normalize(0.0) else {
            return 0.0;
        };
        let d = (point - a) - u * (point - a).dot(&u);
        (d.amax() - width).max(0.0)
    }

    /// The largest amount by which the trajectory leaves its corridors on a dense
    /// grid of `samples_per_segment` points per constrained segment (ends
    /// included), m; 0 inside or without corridors.
    #[must_use]
    pub fn max_corridor_violation(&self, samples_per_segment: usize) -> f64 {
        let Some(widths) = &self.corridor else {
            return 0.0;
        };
        let n = samples_per_segment.max(2);
        let mut worst: f64 = 0.0;
        for (i, width) in widths.iter().enumerate() {
            if !width.is_finite() {
                continue;
            }
            for j in 0..n {
                let s = self.durations[i] * j as f64 / (n - 1) as f64;
                let p = Vector3::from_fn(|axis, _| {
                    polynomial::evaluate(self.segment_coefficients(i, axis), s, 0)
                });
                worst = worst.max(self.corridor_violation(i, &p));
            }
        }
        worst
    }
}

impl<const N: usize, const C: usize> TryFrom<&Trajectory> for Reference<N, f64, C> {
    type Error = PlanError;

    /// The onboard reference of a trajectory ([`Trajectory::to_onboard`]).
    ///
    /// # Errors
    /// [`PlanError::Onboard`] when it has more than `N` segments or a degree
    /// (of position or yaw) above `C − 1`.
    fn try_from(trajectory: &Trajectory) -> Result<Self, PlanError> {
        let (yaw_degree, yaw): (_, &[f64]) = match &trajectory.yaw {
            Some(track) => (Some(track.degree), &track.coefficients),
            None => (None, &[]),
        };
        Self::from_parts(
            trajectory.degree,
            yaw_degree,
            &trajectory.durations,
            &trajectory.coefficients,
            yaw,
        )
        .map_err(|error| PlanError::Onboard { error })
    }
}
