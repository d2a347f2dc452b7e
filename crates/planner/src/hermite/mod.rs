//! The unconstrained minimum-derivative problem as one banded linear solve,
//! `O(m)` in the number of segments (thesis 4.2-4.3, (4.6)-(4.22), without
//! corridors).
//!
//! # Why not the QP of (4.3)
//! Without inequality constraints the optimum is characterised completely by
//! its optimality conditions, and those are much smaller than the QP. The
//! Euler-Lagrange equation of `∫ (x⁽ᵏ⁾)² dt` is `x⁽²ᵏ⁾ = 0`, so on every segment
//! the optimum is a polynomial of degree `2k − 1` (any degree `n ≥ 2k − 1`
//! contains it; higher coefficients come out zero). A polynomial of degree
//! `2k − 1` on `[0, 1]` is fixed by its *Hermite data*, the derivatives
//! `0..k−1` at both ends, so the whole trajectory is fixed by the positions at
//! the knots (given) and the derivatives `1..k−1` at the knots (unknown).
//! Continuity of derivatives `1..k−1` (4.18)-(4.21) then holds by construction.
//!
//! # The system
//! In scaled units ([`Scaling`]: positions `(p − origin)/L`, times `t/T₀`, the
//! nondimensional time of (4.4)) a segment of scaled duration `T̃` with
//! Hermite data `d = [x(0), x'(0), …, x⁽ᵏ⁻¹⁾(0), x(1), …]` (derivatives in scaled
//! time) has `τ`-derivatives `S d`, `S = diag(T̃ʳ)`, and costs
//! `dᵀ S G S d / T̃^(2k−1)` (4.7), with the exponent `2k − 1` of erratum 8.
//! `G = Mᵀ H M` is the cost (4.9) of the Hermite basis on `[0, 1]`, the matrix
//! [`polynomial::hermite_to_power`](crate::polynomial::hermite_to_power) and
//! [`polynomial::hessian`](crate::polynomial::hessian) give for
//! `n = 2k − 1`; here both `M` and `G` are built in exact integer arithmetic
//! from the closed form of the Hermite basis, because the numerical inverse
//! loses up to `1e-10` for `k = 6`, which the derivative blocks amplify. Each
//! knot's derivatives appear in the two segments next to it, so the gradient of
//! the total cost with respect to the unknown derivatives is a symmetric
//! positive definite block-tridiagonal system with `(k−1) × (k−1)` blocks: the
//! same matrix for every axis, one right-hand side per axis. Fixed end
//! derivatives are moved to the right-hand side (their rows and columns become
//! identity, which keeps the matrix symmetric); free ones are unknowns like
//! interior ones, which yields the natural boundary conditions there
//! (derivative `2k − 1 − r` vanishes where derivative `r` is free).
//!
//! # Two sweeps, both `O(m)`
//! - **Block Cholesky** (block Thomas) on the normal equations: the fast path,
//!   used when the longest segment is at most a `k`-dependent multiple of the
//!   shortest (100 for `k = 3`, 10 for `k = 4`, 3 for `k = 5`, 1.5 for `k = 6`,
//!   any ratio for `k ≤ 2`), where it keeps the knot derivatives to `1e-10`.
//! - **Square-root (QR)**: the same optimum as the least-squares problem
//!   `min Σᵢ ‖Fᵢ dᵢ‖²` (each segment's `k`-th derivative at its Gauss nodes),
//!   eliminated knot by knot with Householder reflections. A segment much
//!   shorter than its neighbours makes the normal equations cancel (their
//!   condition grows like the duration ratio to the power `2k − 3`); working on
//!   the factor needs only about the square root of that. Used for the other
//!   problems and whenever a Cholesky pivot cancels.
//!
//! # Honest failure
//! [`PlanError::Singular`] when the optimum is not unique (free end derivatives
//! and too few waypoints to pin a polynomial of degree `k − 1`), when the QR
//! sweep estimates that fewer than about six digits of the knot derivatives are
//! left (from its smallest diagonal relative to its column, calibrated against
//! exact rational solves), and when the optimum swings so far beyond the
//! waypoints (more than [`MAX_SWING`] times their spread) that its power
//! coefficients could not reproduce them in floating point. Measured: `k = 4`
//! keeps `1e-8` with one segment 1000 times shorter than its neighbours and is
//! refused at `1e5`; `k = 5` keeps `1e-7` at 100; `k = 6` `1e-7` at 20.
//!
//! # Cost
//! The cost is evaluated as `Σ_q w_q (x⁽ᵏ⁾(τ_q))²` with a `k`-point
//! Gauss-Legendre rule, exact for the degree `2k − 2` integrand and a sum of
//! squares, so it keeps its relative accuracy where the quadratic form `dᵀ G d`
//! would cancel (nearly straight trajectories).
//!
//! # Layout
//! `constants.rs` holds the exact Hermite constants and the Gauss rule,
//! `cholesky.rs` the block Cholesky sweep, `qr.rs` the square-root sweep and
//! `coefficients.rs` the conversion to power coefficients in seconds with the
//! cost; this file the public [`solve`] and [`solve_scalar`], their shape checks
//! and the choice of sweep.
//!
//! ```
//! use nalgebra::Vector3;
//! use quadcart_planner::{hermite, PlanRequest};
//!
//! // Rest to rest over a unit step in 1 s: the minimum-snap cost is 7!²/(3!² · 7) = 100800.
//! let request = PlanRequest::new(vec![Vector3::zeros(), Vector3::x()], vec![1.0]);
//! let trajectory = hermite::solve(&request, &[1.0])?;
//! assert!((trajectory.cost() - 100800.0).abs() < 1e-7);
//! assert!((trajectory.evaluate(0.5, 0)?.x - 0.5).abs() < 1e-12);
//! # Ok::<(), quadcart_planner::PlanError>(())
//! ```

// Index loops mirror the matrix notation (rows, columns, derivative orders).
#![allow(clippy::needless_range_loop)]

mod cholesky;
mod coefficients;
mod constants;
mod qr;

use nalgebra::{SMatrix, SVector, Vector3};

use self::cholesky::{CHOLESKY_MAX_RATIO, Rows, cholesky_sweep};
use self::coefficients::{Output, SegmentWriter};
use self::constants::{Constants, constants};
use self::qr::qr_sweep;
use crate::request::{MAX_DEGREE, MAX_DERIVATIVE, check_duration};
use crate::scaling::Scaling;
use crate::trajectory::not_finite;
use crate::{PlanError, PlanRequest, Trajectory};

/// Calls `function::<B, K>(arguments)` with the band `B` a constant equal to
/// `band` (0 to 5; a larger value as 5, `MAX_DERIVATIVE - 1`) and `K = B + 1`
/// (the derivative order; its own constant, as array lengths cannot be
/// `B + 1` in stable Rust): the one dispatch from a run-time derivative order
/// to the const-generic solvers.
macro_rules! with_band {
    ($band:expr, $function:ident($($argument:expr),* $(,)?)) => {
        match $band {
            0 => $function::<0, 1>($($argument),*),
            1 => $function::<1, 2>($($argument),*),
            2 => $function::<2, 3>($($argument),*),
            3 => $function::<3, 4>($($argument),*),
            4 => $function::<4, 5>($($argument),*),
            _ => $function::<5, 6>($($argument),*),
        }
    };
}

/// Largest allowed ratio of a segment's `Σ|c̃ⱼ|` (scaled `τ`-coefficients) to the
/// spread of the waypoints: beyond it, evaluating the polynomial at the end of
/// the segment could miss the waypoint by more than about `1e-9` of the spread
/// (and the optimum flies a million times farther than the waypoints reach).
pub const MAX_SWING: f64 = 1e6;

/// Derivative conditions at one end in scaled units: which of derivatives
/// `1..=B` are fixed (the same for every axis of a batch) and their values.
#[derive(Debug, Clone, Copy)]
struct EndFix<const B: usize, const A: usize> {
    fixed: [bool; B],
    values: SMatrix<f64, B, A>,
}

/// One batch's banded problem in scaled units, as both sweeps and
/// [`SegmentWriter`] read it: `durations` in seconds, `inverse_time = 1 / T₀`,
/// `position(j)` the scaled position of knot `j`, and the end conditions.
struct Problem<'a, const B: usize, const A: usize, P> {
    constants: &'a Constants,
    durations: &'a [f64],
    inverse_time: f64,
    position: P,
    start: EndFix<B, A>,
    end: EndFix<B, A>,
}

/// Writes the fixed end derivatives back into the first and last knots: the
/// sweeps solve for them too, only to within rounding.
fn restore_fixed_ends<const B: usize, const A: usize>(
    knots: &mut [SMatrix<f64, B, A>],
    start: &EndFix<B, A>,
    end: &EndFix<B, A>,
) {
    let m = knots.len() - 1;
    for c in 0..B {
        if start.fixed[c] {
            knots[0].row_mut(c).copy_from(&start.values.row(c));
        }
        if end.fixed[c] {
            knots[m].row_mut(c).copy_from(&end.values.row(c));
        }
    }
}

fn singular(knot: usize) -> PlanError {
    PlanError::Singular {
        detail: format!(
            "the derivatives at waypoint {knot} are undetermined or too ill-conditioned to trust \
             (free end derivatives with too few waypoints, or adjacent segment durations that differ too much)"
        ),
    }
}

/// The core: derivatives `1..=B` at every knot for `A` axes at once, then the
/// coefficients written to `out`; returns the scaled cost of the batch.
///
/// Chooses the sweep: Cholesky on the normal equations when the durations are
/// close enough ([`CHOLESKY_MAX_RATIO`]) and its pivots do not cancel, the
/// square-root (QR) sweep otherwise.
fn solve_batch<const B: usize, const K: usize, const A: usize>(
    problem: &Problem<'_, B, A, impl Fn(usize) -> SVector<f64, A>>,
    out: &mut Output<'_, A>,
) -> Result<f64, PlanError> {
    let (shortest, longest) = problem
        .durations
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), t| {
            (lo.min(*t), hi.max(*t))
        });
    let mut writer = SegmentWriter::<B, K, A, _>::new(problem, out);
    let swept = if longest <= CHOLESKY_MAX_RATIO[B] * shortest {
        cholesky_sweep(problem, |i, u_a, u_b| writer.write(i, u_a, u_b))
    } else {
        None
    };
    match swept {
        Some(written) => written?,
        None => {
            let knots = qr_sweep(problem)?.iter().map(rows).collect::<Vec<_>>();
            for (i, pair) in knots.windows(2).enumerate() {
                writer.write(i, &pair[0], &pair[1])?;
            }
        }
    }
    Ok(writer.cost())
}

/// A knot's derivatives by rows, as the sweeps' writer reads them.
fn rows<const B: usize, const A: usize>(knot: &SMatrix<f64, B, A>) -> Rows<B, A> {
    std::array::from_fn(|c| std::array::from_fn(|a| knot[(c, a)]))
}

/// Checks what [`solve`] and [`solve_scalar`] rely on, so that they never panic.
fn check_shape(
    derivative: usize,
    degree: usize,
    knots: usize,
    durations: &[f64],
    end_rows: [usize; 2],
) -> Result<(), PlanError> {
    if !(1..=MAX_DERIVATIVE).contains(&derivative) {
        return Err(PlanError::invalid(
            "derivative",
            format!("must be between 1 and {MAX_DERIVATIVE}, got {derivative}"),
        ));
    }
    if degree < 2 * derivative - 1 || degree > MAX_DEGREE {
        return Err(PlanError::invalid(
            "degree",
            format!(
                "must be between 2·derivative − 1 = {} and {MAX_DEGREE}, got {degree}",
                2 * derivative - 1
            ),
        ));
    }
    if knots < 2 || durations.len() + 1 != knots {
        return Err(PlanError::invalid(
            "durations",
            format!(
                "need one per segment for {knots} waypoints (at least 2), got {}",
                durations.len()
            ),
        ));
    }
    for (i, t) in durations.iter().enumerate() {
        check_duration(*t, || format!("durations[{i}]"))?;
    }
    for (name, rows) in ["start", "end"].into_iter().zip(end_rows) {
        if rows != derivative - 1 {
            return Err(PlanError::invalid(
                name,
                format!(
                    "need derivatives 1..{} ({} rows), got {rows} rows",
                    derivative - 1,
                    derivative - 1
                ),
            ));
        }
    }
    Ok(())
}

/// Solves the unconstrained problem of `request` (its corridors are ignored)
/// for the given segment `durations` (s): minimum `Σ_axes ∫ ‖dᵏp/dtᵏ‖² dt` with
/// positions at the waypoints, derivatives `1..k−1` continuous and the end
/// conditions of `request.start` / `request.end` (fixed values or free).
///
/// The three axes share one factorisation when their end conditions are fixed
/// or free in the same components, otherwise each axis is solved on its own.
/// The returned trajectory has degree `request.degree`; coefficients above
/// `2k − 1` are zero.
///
/// # Errors
/// [`PlanError::InvalidInput`] for malformed shapes or non-finite numbers;
/// [`PlanError::Singular`] when the optimum is not unique (free ends with too
/// few waypoints) or too ill-conditioned to compute (see the module docs).
pub fn solve(request: &PlanRequest, durations: &[f64]) -> Result<Trajectory, PlanError> {
    let k = request.derivative;
    check_shape(
        k,
        request.degree,
        request.waypoints.len(),
        durations,
        [request.start.rows.len(), request.end.rows.len()],
    )?;
    if let Some(i) = request
        .waypoints
        .iter()
        .position(|w| !w.iter().all(|x| x.is_finite()))
    {
        return Err(PlanError::invalid(
            format!("waypoints[{i}]"),
            "must be finite",
        ));
    }
    for (name, ends) in [("start", &request.start), ("end", &request.end)] {
        if ends.rows.iter().flatten().flatten().any(|x| !x.is_finite()) {
            return Err(PlanError::invalid(
                name,
                "fixed derivatives must be finite (use None for free)",
            ));
        }
    }
    let n1 = request.degree + 1;
    let m = durations.len();
    let scaling = Scaling::new(&request.waypoints, durations);
    // Not `vec![0.0; …]`: that is calloc, which skips glibc's thread cache and
    // takes its slow path even for a few segments' buffer (the writer stores
    // every coefficient anyway).
    let mut coefficients = Vec::with_capacity(m * 3 * n1);
    coefficients.resize(m * 3 * n1, 0.0);
    let scaled_cost = with_band!(
        k - 1,
        solve_request(request, durations, &scaling, &mut coefficients)
    )?;
    let cost = scaling.cost(scaled_cost, k);
    if !cost.is_finite() {
        return Err(not_finite());
    }
    // Every coefficient is finite: `SegmentWriter::write` checks each it writes.
    Ok(Trajectory::from_finite(
        request.waypoints.clone(),
        durations.to_vec(),
        request.degree,
        k,
        coefficients,
        cost,
        None,
    ))
}

/// The end conditions of `ends` for `axes`, scaled.
fn end_fix<const B: usize, const A: usize>(
    ends: &crate::EndConditions,
    axes: [usize; A],
    scaling: &Scaling,
) -> EndFix<B, A> {
    let mut fix = EndFix {
        fixed: [false; B],
        values: SMatrix::zeros(),
    };
    for c in 0..B {
        fix.fixed[c] = ends.get(c + 1, axes[0]).is_some();
        for (a, &axis) in axes.iter().enumerate() {
            fix.values[(c, a)] = ends
                .get(c + 1, axis)
                .map_or(0.0, |v| scaling.derivative(v, c + 1));
        }
    }
    fix
}

fn solve_request<const B: usize, const K: usize>(
    request: &PlanRequest,
    durations: &[f64],
    scaling: &Scaling,
    coefficients: &mut [f64],
) -> Result<f64, PlanError> {
    let waypoints = &request.waypoints;
    let pattern = |ends: &crate::EndConditions, axis: usize| -> [bool; B] {
        std::array::from_fn(|c| ends.get(c + 1, axis).is_some())
    };
    let shared = (1..3).all(|axis| {
        pattern(&request.start, axis) == pattern(&request.start, 0)
            && pattern(&request.end, axis) == pattern(&request.end, 0)
    });
    let batch = Batch {
        request,
        durations,
        scaling,
    };
    // Scaled positions by one multiplication each: every knot's is read by
    // the sweep and again by `SegmentWriter`.
    let inverse_length = 1.0 / scaling.length;
    if shared {
        batch.solve::<B, K, 3>(coefficients, [0, 1, 2], |j| {
            (waypoints[j] - scaling.origin) * inverse_length
        })
    } else {
        let mut cost = 0.0;
        for axis in 0..3 {
            cost += batch.solve::<B, K, 1>(&mut *coefficients, [axis], |j| {
                SVector::<f64, 1>::new((waypoints[j][axis] - scaling.origin[axis]) * inverse_length)
            })?;
        }
        Ok(cost)
    }
}

/// What every batch of axes of one request shares.
struct Batch<'a> {
    request: &'a PlanRequest,
    durations: &'a [f64],
    scaling: &'a Scaling,
}

impl Batch<'_> {
    /// Solves the axes `axes` together (knot `j` at the scaled `position(j)`),
    /// writing their coefficients into `coefficients`; returns the scaled cost.
    fn solve<const B: usize, const K: usize, const A: usize>(
        &self,
        coefficients: &mut [f64],
        axes: [usize; A],
        position: impl Fn(usize) -> SVector<f64, A>,
    ) -> Result<f64, PlanError> {
        let n1 = self.request.degree + 1;
        let mut out = Output {
            coefficients,
            segment_stride: 3 * n1,
            axis_offset: axes.map(|axis| axis * n1),
            scaling_axis: axes,
            degree: self.request.degree,
            scaling: self.scaling,
        };
        let problem = Problem {
            constants: constants(B + 1),
            durations: self.durations,
            inverse_time: 1.0 / self.scaling.time,
            position,
            start: end_fix(&self.request.start, axes, self.scaling),
            end: end_fix(&self.request.end, axes, self.scaling),
        };
        solve_batch::<B, K, A>(&problem, &mut out)
    }
}

/// The one-dimensional problem: a piecewise polynomial of `degree` through
/// `values` at the knots, minimising `∫ (dᵏx/dtᵏ)² dt`, with derivatives
/// `1..k−1` at the ends given by `start` / `end` (`None` free), by the same
/// banded solve as [`solve`] (used for yaw).
///
/// Returns the coefficients `(m, degree + 1)` row-major, ascending in local
/// seconds, and the cost.
///
/// # Errors
/// As [`solve`].
pub fn solve_scalar(
    values: &[f64],
    durations: &[f64],
    derivative: usize,
    degree: usize,
    start: &[Option<f64>],
    end: &[Option<f64>],
) -> Result<(Vec<f64>, f64), PlanError> {
    check_shape(
        derivative,
        degree,
        values.len(),
        durations,
        [start.len(), end.len()],
    )?;
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(PlanError::invalid(format!("values[{i}]"), "must be finite"));
    }
    if start.iter().chain(end).flatten().any(|x| !x.is_finite()) {
        return Err(PlanError::invalid(
            "start",
            "fixed derivatives must be finite",
        ));
    }
    let origin = values[0];
    let length = values
        .iter()
        .map(|v| (v - origin).abs())
        .fold(0.0, f64::max);
    let time = durations.iter().sum::<f64>() / durations.len() as f64;
    let scaling = Scaling {
        origin: Vector3::new(origin, 0.0, 0.0),
        length: if length > 0.0 { length } else { 1.0 },
        time,
    };
    let mut coefficients = vec![0.0; durations.len() * (degree + 1)];
    let scaled_cost = with_band!(
        derivative - 1,
        solve_scalar_with(
            values,
            durations,
            degree,
            start,
            end,
            &scaling,
            &mut coefficients,
        )
    )?;
    let cost = scaling.cost(scaled_cost, derivative);
    if !cost.is_finite() || !coefficients.iter().all(|c| c.is_finite()) {
        return Err(PlanError::Singular {
            detail: "the solution is not finite".into(),
        });
    }
    Ok((coefficients, cost))
}

fn solve_scalar_with<const B: usize, const K: usize>(
    values: &[f64],
    durations: &[f64],
    degree: usize,
    start: &[Option<f64>],
    end: &[Option<f64>],
    scaling: &Scaling,
    coefficients: &mut [f64],
) -> Result<f64, PlanError> {
    let fix = |given: &[Option<f64>]| EndFix::<B, 1> {
        fixed: std::array::from_fn(|c| given[c].is_some()),
        values: SMatrix::from_fn(|c, _| given[c].map_or(0.0, |v| scaling.derivative(v, c + 1))),
    };
    let mut out = Output {
        coefficients,
        segment_stride: degree + 1,
        axis_offset: [0],
        scaling_axis: [0],
        degree,
        scaling,
    };
    let problem = Problem {
        constants: constants(B + 1),
        durations,
        inverse_time: 1.0 / scaling.time,
        position: |j: usize| {
            SVector::<f64, 1>::new((values[j] - scaling.origin[0]) / scaling.length)
        },
        start: fix(start),
        end: fix(end),
    };
    solve_batch::<B, K, 1>(&problem, &mut out)
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, Vector3};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    /// The Cholesky sweep's knots, collected from the segments it writes.
    fn cholesky_knots<const B: usize>(
        problem: &Problem<'_, B, 3, impl Fn(usize) -> SVector<f64, 3>>,
    ) -> Option<Vec<SMatrix<f64, B, 3>>> {
        let matrix = |x: &Rows<B, 3>| SMatrix::<f64, B, 3>::from_fn(|c, a| x[c][a]);
        let mut knots = vec![SMatrix::zeros(); problem.durations.len() + 1];
        cholesky_sweep(problem, |i, u_a, u_b| {
            knots[i] = matrix(u_a);
            knots[i + 1] = matrix(u_b);
            Ok(())
        })?
        .unwrap();
        Some(knots)
    }

    /// The optimality conditions of `problem` assembled densely from the whole
    /// Gram matrix `G` of every segment, independently of the sweeps' blocks:
    /// unknowns the derivatives `1..=B` at every knot (scaled), fixed ones
    /// substituted, solved by nalgebra's dense LU. Returns the knots, the
    /// residual `‖H u − b‖∞ / (‖H‖∞ ‖u‖∞ + ‖b‖∞)` of `candidate` in that system
    /// (its backward error) and the condition number of `H`.
    fn dense_knots<const B: usize>(
        problem: &Problem<'_, B, 3, impl Fn(usize) -> SVector<f64, 3>>,
        candidate: &[SMatrix<f64, B, 3>],
    ) -> (Vec<SMatrix<f64, B, 3>>, f64, f64) {
        let k = B + 1;
        let h = 2 * k;
        let m = problem.durations.len();
        let n = (m + 1) * B;
        let mut hessian = DMatrix::<f64>::zeros(n, n);
        let mut rhs = DMatrix::<f64>::zeros(n, 3);
        // Parameter `a` of segment `i`: a position (known) or an unknown's index.
        let unknown =
            |i: usize, a: usize| (!a.is_multiple_of(k)).then(|| (i + a / k) * B + a % k - 1);
        for (i, duration) in problem.durations.iter().enumerate() {
            let t = duration * problem.inverse_time;
            let scale = |a: usize| t.powi((a % k) as i32);
            let weight = 1.0 / t.powi(2 * k as i32 - 1);
            for a in 0..h {
                let Some(row) = unknown(i, a) else { continue };
                for b in 0..h {
                    let g = problem.constants.gram[a * h + b] * scale(a) * scale(b) * weight;
                    match unknown(i, b) {
                        Some(col) => hessian[(row, col)] += g,
                        None => {
                            let p = (problem.position)(i + b / k);
                            for axis in 0..3 {
                                rhs[(row, axis)] -= g * p[axis];
                            }
                        }
                    }
                }
            }
        }
        for (knot, fix) in [(0, &problem.start), (m, &problem.end)] {
            for c in 0..B {
                if fix.fixed[c] {
                    let g = knot * B + c;
                    for axis in 0..3 {
                        let v = fix.values[(c, axis)];
                        for row in 0..n {
                            rhs[(row, axis)] -= hessian[(row, g)] * v;
                        }
                    }
                    hessian.row_mut(g).fill(0.0);
                    hessian.column_mut(g).fill(0.0);
                    hessian[(g, g)] = 1.0;
                    for axis in 0..3 {
                        rhs[(g, axis)] = fix.values[(c, axis)];
                    }
                }
            }
        }
        let solution = hessian.clone().lu().solve(&rhs).unwrap();
        let knots = (0..=m)
            .map(|j| SMatrix::from_fn(|c, axis| solution[(j * B + c, axis)]))
            .collect();
        // The residual of the candidate in the reduced system (fixed rows exact).
        let u = DMatrix::from_fn(n, 3, |g, axis| candidate[g / B][(g % B, axis)]);
        let residual = (&hessian * &u - &rhs).amax();
        let norm = |a: &DMatrix<f64>| {
            a.row_iter()
                .map(|r| r.iter().map(|x| x.abs()).sum::<f64>())
                .fold(0.0, f64::max)
        };
        let singular = hessian.singular_values();
        let condition = singular.max() / singular.min();
        (
            knots,
            residual / (norm(&hessian) * u.amax() + rhs.amax()),
            condition,
        )
    }

    /// Random problems for `k = B + 1` within the Cholesky sweep's duration
    /// ratio, with random fixed and free end derivatives: the square-root-free
    /// block sweep solves its normal equations to rounding (backward error
    /// below `1e-14`) and agrees with the dense solve and the QR sweep to
    /// `1e-12` relative, or where the condition `κ` of the normal equations is
    /// too large for that (`k ≥ 4`), to `1e-15 κ`.
    fn check_against_dense<const B: usize>() {
        let mut rng = ChaCha8Rng::seed_from_u64(19 + B as u64);
        let ratio = CHOLESKY_MAX_RATIO[B].min(4.0);
        let mut worst_backward = 0.0_f64;
        for trial in 0..40 {
            let m = rng.random_range(B.max(2)..12);
            let durations: Vec<f64> = (0..m)
                .map(|_| 0.3 * (1.0 + rng.random::<f64>() * (ratio - 1.0)))
                .collect();
            let positions: Vec<SVector<f64, 3>> = (0..=m)
                .map(|_| Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0)))
                .collect();
            let mut fix = || EndFix::<B, 3> {
                fixed: std::array::from_fn(|_| rng.random_bool(0.7)),
                values: SMatrix::from_fn(|_, _| rng.random_range(-1.0..1.0)),
            };
            let (start, end) = (fix(), fix());
            let problem = Problem {
                constants: constants(B + 1),
                durations: &durations,
                inverse_time: 1.0 / 0.3,
                position: |j: usize| positions[j],
                start,
                end,
            };
            let Some(swept) = cholesky_knots(&problem) else {
                panic!("B={B} trial {trial}: the Cholesky sweep gave up");
            };
            let (dense, backward, condition) = dense_knots(&problem, &swept);
            let qr = qr_sweep(&problem).unwrap();
            let scale = dense.iter().fold(1.0_f64, |a, u| a.max(u.amax()));
            let mut forward = 0.0_f64;
            for ((a, b), c) in swept.iter().zip(&dense).zip(&qr) {
                forward = forward.max((a - b).amax().max((a - c).amax()) / scale);
            }
            let tolerance = (1e-15 * condition).max(1e-12);
            assert!(
                forward < tolerance,
                "B={B} trial {trial}: forward error {forward:e}, condition {condition:e}"
            );
            worst_backward = worst_backward.max(backward);
        }
        assert!(
            worst_backward < 1e-14,
            "B={B}: backward error {worst_backward:e}"
        );
    }

    /// Coefficients that overflow in seconds (a huge spread over a short
    /// segment, beyond what `PlanRequest` admits but not what `solve` is given)
    /// are refused as the writer stores them, on both sweeps.
    #[test]
    fn coefficients_that_overflow_in_seconds_are_refused() {
        for durations in [vec![1e-3], vec![1e-3, 1.0]] {
            let mut waypoints = vec![Vector3::zeros(), Vector3::new(1e300, 0.0, 0.0)];
            waypoints.truncate(durations.len() + 1);
            if durations.len() == 2 {
                waypoints.push(Vector3::zeros());
            }
            let request = PlanRequest::new(waypoints, durations.clone());
            let result = solve(&request, &durations);
            assert!(
                matches!(&result, Err(PlanError::Singular { detail }) if detail.contains("not finite")),
                "{durations:?}: {result:?}"
            );
        }
        // The same step at 1 m is planned.
        let request = PlanRequest::new(vec![Vector3::zeros(), Vector3::x()], vec![1e-3]);
        assert!(solve(&request, &[1e-3]).is_ok());
    }

    #[test]
    fn cholesky_sweep_matches_a_dense_solve_on_random_problems() {
        check_against_dense::<1>();
        check_against_dense::<2>();
        check_against_dense::<3>();
        check_against_dense::<4>();
        check_against_dense::<5>();
    }

    /// Both sweeps on one random problem with `B + 1 = k`; returns the knots.
    fn both_sweeps<const B: usize>(
        durations: &[f64],
        fixed: [bool; B],
    ) -> (Vec<SMatrix<f64, B, 3>>, Vec<SMatrix<f64, B, 3>>) {
        let k = B + 1;
        let constants = constants(k);
        let positions: Vec<SVector<f64, 3>> = (0..=durations.len())
            .map(|j| {
                SVector::<f64, 3>::new(
                    (j as f64 * 0.7).sin(),
                    (j as f64 * 1.3).cos(),
                    0.1 * j as f64,
                )
            })
            .collect();
        let fix = EndFix::<B, 3> {
            fixed,
            values: SMatrix::from_fn(|r, a| 0.1 * (r + a) as f64),
        };
        let problem = Problem {
            constants,
            durations,
            inverse_time: 1.0,
            position: |j: usize| positions[j],
            start: fix,
            end: fix,
        };
        let chol = cholesky_knots(&problem).unwrap();
        let qr = qr_sweep(&problem).unwrap();
        (chol, qr)
    }

    #[test]
    fn cholesky_and_qr_sweeps_agree_on_benign_problems() {
        fn check<const B: usize>(fixed: [bool; B]) {
            let durations = [1.0, 1.2, 0.9, 1.1, 1.0, 0.8, 1.3];
            let (chol, qr) = both_sweeps::<B>(&durations, fixed);
            let scale = chol.iter().fold(1.0_f64, |a, u| a.max(u.amax()));
            for (a, b) in chol.iter().zip(&qr) {
                assert!((a - b).amax() <= 1e-10 * scale, "B={B}: {a} vs {b}");
            }
        }
        check::<1>([true]);
        check::<1>([false]);
        check::<2>([true, false]);
        check::<3>([true, true, true]);
        check::<3>([false, true, false]);
        check::<4>([false; 4]);
        check::<5>([true; 5]);
    }
}
