//! Segment durations when the caller gives none: an allocation from speed and
//! acceleration limits, optionally refined by minimising cost plus a total-time
//! penalty (Richter, Bry & Roy).
//!
//! # Allocation
//! Each segment gets the time a rest-to-rest trapezoidal velocity profile with
//! speed `v` and acceleration `a` needs for its length `L`:
//! `T = L/v + v/a` when the segment is long enough to reach `v` (`L ≥ v²/a`),
//! otherwise the triangular profile's `T = 2√(L/a)`. The two agree at
//! `L = v²/a`. This is a heuristic (the planned trajectory does not stop at
//! every waypoint), but it gives durations in proportion to what the vehicle can
//! fly.
//!
//! # Refinement
//! With a penalty `ρ` (cost units per second), [`refine`] minimises
//! `J(T) + ρ Σ Tᵢ` over the durations, where `J(T)` is the optimal cost for
//! durations `T`. Short segments make `J` grow like `T^−(2k−1)`, long ones cost
//! time, so the objective has a minimum. The search runs in `log T` (durations
//! stay positive and scale-free) with L-BFGS directions, central-difference
//! gradients (each evaluation is one solve; `docs/benchmarks.md` has their
//! cost) and a backtracking line search that accepts only decreases, so the
//! returned durations never have a higher objective than the ones given. It
//! stops after [`MAX_ITERATIONS`] iterations or when an iteration gains less
//! than `1e-12` relative; each iteration costs `2m + O(1)` solves.
//!
//! ```
//! use nalgebra::Vector3;
//! use quadcart_planner::{hermite, timing, PlanRequest};
//!
//! let mut request = PlanRequest::new(vec![Vector3::zeros(), Vector3::x() * 10.0], vec![1.0]);
//! request.durations = None;
//! request.max_speed = Some(2.0);
//! request.max_acceleration = Some(1.0);
//! let durations = timing::allocate(&request)?;
//! assert!((durations[0] - (10.0 / 2.0 + 2.0 / 1.0)).abs() < 1e-12); // trapezoid
//! let refined = timing::refine(&durations, 1.0, &|t: &[f64]| hermite::solve(&request, t))?;
//! assert!(refined[0] > 0.0);
//! # Ok::<(), quadcart_planner::PlanError>(())
//! ```

use std::collections::VecDeque;

use quadcart_core::error::Sig;

use crate::request::check_duration;
use crate::{MAX_SEGMENT_DURATION, MIN_SEGMENT_DURATION, PlanError, PlanRequest, Trajectory};

/// Most iterations of [`refine`].
pub const MAX_ITERATIONS: usize = 100;

/// Central-difference step in `log T`.
const GRADIENT_STEP: f64 = 1e-4;

/// Largest change of any `log Tᵢ` in one step (a factor e).
const MAX_LOG_STEP: f64 = 1.0;

/// Pairs kept by the L-BFGS memory.
const MEMORY: usize = 6;

/// Allocates one duration per segment from `request.max_speed` and
/// `request.max_acceleration` (trapezoid or triangle velocity profile over the
/// straight segment, see the module docs).
///
/// # Errors
/// [`PlanError::InvalidInput`] when a limit is missing, not finite or not
/// positive, when there are fewer than two waypoints, when a segment has zero
/// (or non-finite) length, or when a duration falls outside
/// [`MIN_SEGMENT_DURATION`, `MAX_SEGMENT_DURATION`].
pub fn allocate(request: &PlanRequest) -> Result<Vec<f64>, PlanError> {
    let limit = |name: &str, value: Option<f64>| match value {
        Some(v) if v.is_finite() && v > 0.0 => Ok(v),
        Some(v) => Err(PlanError::invalid(
            name,
            format!("must be finite and positive, got {}", Sig(v)),
        )),
        None => Err(PlanError::invalid(
            name,
            "needed to allocate segment durations when `durations` is not given",
        )),
    };
    let v = limit("max_speed", request.max_speed)?;
    let a = limit("max_acceleration", request.max_acceleration)?;
    if request.waypoints.len() < 2 {
        return Err(PlanError::invalid(
            "waypoints",
            format!("need at least 2 waypoints, got {}", request.waypoints.len()),
        ));
    }
    request
        .waypoints
        .windows(2)
        .enumerate()
        .map(|(i, pair)| {
            let length = (pair[1] - pair[0]).norm();
            if !(length.is_finite() && length > 0.0) {
                return Err(PlanError::invalid(
                    format!("waypoints[{}]", i + 1),
                    format!(
                        "segment {i} has length {}; a zero-length segment needs an explicit duration",
                        Sig(length)
                    ),
                ));
            }
            let duration = if length >= v * v / a {
                length / v + v / a
            } else {
                2.0 * (length / a).sqrt()
            };
            let bound = if duration > MAX_SEGMENT_DURATION || duration.is_nan() {
                format!("more than {} s", Sig(MAX_SEGMENT_DURATION))
            } else if duration < MIN_SEGMENT_DURATION {
                format!("less than {} s", Sig(MIN_SEGMENT_DURATION))
            } else {
                return Ok(duration);
            };
            Err(PlanError::invalid(
                format!("durations[{i}]"),
                format!(
                    "allocated from `max_speed` = {} m/s and `max_acceleration` = {} m/s², \
                     segment {i} ({} m) would last {bound}, outside the bounds of a segment \
                     (docs/limits.md)",
                    Sig(v),
                    Sig(a),
                    Sig(length)
                ),
            ))
        })
        .collect()
}

/// The objective `J(T) + penalty · Σ T`, `None` where the solve fails or a
/// duration leaves [`MIN_SEGMENT_DURATION`, `MAX_SEGMENT_DURATION`] (the
/// search stays where a request could have given the durations).
fn objective(
    durations: &[f64],
    penalty: f64,
    solve: &dyn Fn(&[f64]) -> Result<Trajectory, PlanError>,
) -> Option<f64> {
    if !durations
        .iter()
        .all(|t| (MIN_SEGMENT_DURATION..=MAX_SEGMENT_DURATION).contains(t))
    {
        return None;
    }
    let value = solve(durations).ok()?.cost() + penalty * durations.iter().sum::<f64>();
    value.is_finite().then_some(value)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The central-difference gradient of the objective in `log T` at `log_t`.
fn gradient(
    log_t: &[f64],
    penalty: f64,
    solve: &dyn Fn(&[f64]) -> Result<Trajectory, PlanError>,
) -> Vec<f64> {
    let mut probe: Vec<f64> = log_t.iter().map(|x| x.exp()).collect();
    (0..log_t.len())
        .map(|i| {
            probe[i] = (log_t[i] + GRADIENT_STEP).exp();
            let up = objective(&probe, penalty, solve);
            probe[i] = (log_t[i] - GRADIENT_STEP).exp();
            let down = objective(&probe, penalty, solve);
            probe[i] = log_t[i].exp();
            match (up, down) {
                (Some(u), Some(d)) => (u - d) / (2.0 * GRADIENT_STEP),
                _ => 0.0,
            }
        })
        .collect()
}

/// The L-BFGS direction `−H g` from the stored pairs `(s, y)` (two-loop recursion).
fn direction(g: &[f64], memory: &VecDeque<(Vec<f64>, Vec<f64>)>) -> Vec<f64> {
    let mut q = g.to_vec();
    let mut alphas = Vec::with_capacity(memory.len());
    for (s, y) in memory.iter().rev() {
        let rho = 1.0 / dot(y, s);
        let alpha = rho * dot(s, &q);
        q.iter_mut().zip(y).for_each(|(q, y)| *q -= alpha * y);
        alphas.push((alpha, rho));
    }
    if let Some((s, y)) = memory.back() {
        let gamma = dot(s, y) / dot(y, y);
        q.iter_mut().for_each(|q| *q *= gamma);
    }
    for ((s, y), (alpha, rho)) in memory.iter().zip(alphas.into_iter().rev()) {
        let beta = rho * dot(y, &q);
        q.iter_mut()
            .zip(s)
            .for_each(|(q, s)| *q += (alpha - beta) * s);
    }
    q.iter_mut().for_each(|q| *q = -*q);
    q
}

/// Refines `durations` (s) by minimising `J(T) + penalty · Σ Tᵢ`, where `solve`
/// returns the optimal trajectory (and so the cost `J`) for given durations (see
/// the module docs). The result never has a higher objective than `durations`;
/// if no step improves it, it is `durations` unchanged.
///
/// # Errors
/// [`PlanError::InvalidInput`] for empty durations, durations outside
/// [`MIN_SEGMENT_DURATION`, `MAX_SEGMENT_DURATION`], or a penalty
/// that is not finite and positive; the error of `solve` when it fails at
/// `durations` themselves.
pub fn refine(
    durations: &[f64],
    penalty: f64,
    solve: &dyn Fn(&[f64]) -> Result<Trajectory, PlanError>,
) -> Result<Vec<f64>, PlanError> {
    if !(penalty.is_finite() && penalty > 0.0) {
        return Err(PlanError::invalid(
            "time_penalty",
            format!("must be finite and positive, got {}", Sig(penalty)),
        ));
    }
    if durations.is_empty() {
        return Err(PlanError::invalid("durations", "need at least one segment"));
    }
    for (i, t) in durations.iter().enumerate() {
        check_duration(*t, || format!("durations[{i}]"))?;
    }
    let first = solve(durations)?;
    let mut best = durations.to_vec();
    let mut value = first.cost() + penalty * durations.iter().sum::<f64>();
    if !value.is_finite() {
        return Ok(best);
    }
    let mut x: Vec<f64> = durations.iter().map(|t| t.ln()).collect();
    let mut g = gradient(&x, penalty, solve);
    let mut memory: VecDeque<(Vec<f64>, Vec<f64>)> = VecDeque::with_capacity(MEMORY);
    for _ in 0..MAX_ITERATIONS {
        let mut d = direction(&g, &memory);
        let mut slope = dot(&g, &d);
        if slope.is_nan() || slope >= 0.0 {
            memory.clear();
            d = g.iter().map(|g| -g).collect();
            slope = -dot(&g, &g);
            if slope.is_nan() || slope >= 0.0 {
                break;
            }
        }
        // Without curvature information, start with a step of at most 0.5 in log T.
        let largest = d.iter().fold(0.0_f64, |a, d| a.max(d.abs()));
        let cap = if memory.is_empty() { 0.5 } else { MAX_LOG_STEP };
        let mut step = if largest > cap { cap / largest } else { 1.0 };
        let mut accepted = None;
        for _ in 0..40 {
            let trial_x: Vec<f64> = x.iter().zip(&d).map(|(x, d)| x + step * d).collect();
            let trial_t: Vec<f64> = trial_x.iter().map(|x| x.exp()).collect();
            if let Some(v) = objective(&trial_t, penalty, solve)
                && v < value
                && v <= value + 1e-4 * step * slope
            {
                accepted = Some((trial_x, trial_t, v));
                break;
            }
            step *= 0.5;
        }
        let Some((new_x, new_t, new_value)) = accepted else {
            break;
        };
        let gain = (value - new_value) / value.abs().max(f64::MIN_POSITIVE);
        let new_g = gradient(&new_x, penalty, solve);
        let s: Vec<f64> = new_x.iter().zip(&x).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = new_g.iter().zip(&g).map(|(a, b)| a - b).collect();
        if dot(&s, &y) > 1e-12 * dot(&s, &s).sqrt() * dot(&y, &y).sqrt() {
            if memory.len() == MEMORY {
                memory.pop_front();
            }
            memory.push_back((s, y));
        }
        x = new_x;
        best = new_t;
        value = new_value;
        g = new_g;
        if gain < 1e-12 {
            break;
        }
    }
    Ok(best)
}
