//! From the knot derivatives to the trajectory: every segment's power
//! coefficients `c = M z` from its Hermite data `z` ([`super::constants`](mod@super::constants)), in SI
//! units and local seconds (the nondimensional time and length of (4.4) undone, as
//! [`Scaling::to_seconds`]), and the cost as `Σ_q w_q (x⁽ᵏ⁾(τ_q))²` with the
//! `k`-point Gauss-Legendre rule, exact for the degree `2k − 2` integrand and a sum
//! of squares, so that it keeps its relative accuracy where the quadratic form
//! `dᵀ G d` would cancel (nearly straight trajectories). An optimum that swings
//! more than [`MAX_SWING`] times the waypoint spread is refused.

use nalgebra::{SMatrix, SVector};
use quadcart_core::error::Sig;

use super::constants::MAX_PARAMETERS;
use super::{MAX_SWING, Problem};
use crate::PlanError;
use crate::request::MAX_DERIVATIVE;
use crate::scaling::Scaling;

/// Where the coefficients of a batch of axes go, and how to convert them.
pub(super) struct Output<'a, const A: usize> {
    /// The whole coefficient buffer.
    pub(super) coefficients: &'a mut [f64],
    /// Distance between the blocks of consecutive segments.
    pub(super) segment_stride: usize,
    /// Offset of each axis' `n + 1` coefficients inside a segment's block.
    pub(super) axis_offset: [usize; A],
    /// The axis of [`Scaling::origin`] for each axis of the batch.
    pub(super) scaling_axis: [usize; A],
    /// Polynomial degree `n`.
    pub(super) degree: usize,
    pub(super) scaling: &'a Scaling,
}

/// Rebuilds every segment's coefficients from its Hermite data, converts them to
/// seconds into `out` (`c_j = L c̃_j / Tᵢʲ` plus the origin on `c_0`, as
/// [`Scaling::to_seconds`], with multiplications) and returns the scaled cost.
pub(super) fn write_segments<const B: usize, const A: usize>(
    problem: &Problem<'_, B, A, impl Fn(usize) -> SVector<f64, A>>,
    knots: &[SMatrix<f64, B, A>],
    out: &mut Output<'_, A>,
) -> Result<f64, PlanError> {
    let &Problem {
        constants,
        durations,
        inverse_time,
        ref position,
        ..
    } = problem;
    let k = B + 1;
    let h = 2 * k;
    let n1 = out.degree + 1;
    // The rows r < k of M are z_r / r! (the Taylor coefficients at 0), so only
    // its rows k..2k (the upper coefficients c̃_k … c̃_{2k−1}) are applied, and
    // of those the columns of the derivatives and of the position step: a
    // constant has no upper coefficients, so the columns of x(0) and x(1) are
    // opposite there. Stored by column (`upper[0]` the step's) so that the
    // products vectorise over the rows.
    let mut upper = [[0.0; MAX_DERIVATIVE]; MAX_PARAMETERS - 1];
    let mut inverse_factorial = [1.0; MAX_DERIVATIVE];
    let mut nodal = [[0.0; MAX_DERIVATIVE]; MAX_DERIVATIVE];
    for r in 0..k {
        let row = &constants.to_power[(k + r) * h..(k + r + 1) * h];
        upper[0][r] = row[k];
        for c in 0..B {
            upper[1 + c][r] = row[1 + c];
            upper[1 + B + c][r] = row[k + 1 + c];
        }
        inverse_factorial[r] = constants.to_power[r * h + r];
        for q in 0..k {
            nodal[r][q] = constants.kth_from_upper[q * k + r];
        }
    }
    let length = out.scaling.length;
    let mut cost = 0.0;
    let mut p_a = position(0);
    // What depends on the duration alone, kept while durations repeat:
    // powers of the scaled duration, the cost's scale and L / Tʲ.
    let mut last_duration = f64::NAN;
    let mut powers = [1.0; MAX_DERIVATIVE];
    let mut cost_scale = 0.0;
    let mut to_si = [0.0; MAX_PARAMETERS];
    for (i, &duration) in durations.iter().enumerate() {
        let p_b = position(i + 1);
        if duration != last_duration {
            last_duration = duration;
            let t = duration * inverse_time;
            for r in 1..k {
                powers[r] = powers[r - 1] * t;
            }
            cost_scale = 1.0 / (powers[k - 1] * powers[k - 1] * t);
            let inverse_duration = 1.0 / duration;
            to_si[0] = length;
            for j in 1..h {
                to_si[j] = to_si[j - 1] * inverse_duration;
            }
        }
        let (u_a, u_b) = (&knots[i], &knots[i + 1]);
        // The derivatives of the Hermite data in τ, [x'(0) … x⁽ᵏ⁻¹⁾(0), x'(1) …].
        let mut z = [[0.0; 2 * MAX_DERIVATIVE]; A];
        for a in 0..A {
            for c in 0..B {
                z[a][c] = u_a[(c, a)] * powers[c + 1];
                z[a][B + c] = u_b[(c, a)] * powers[c + 1];
            }
        }
        // Upper coefficients c̃_k … c̃_{2k−1}, then √w_q x⁽ᵏ⁾(τ_q) from them.
        let mut mapped = [[0.0; MAX_DERIVATIVE]; A];
        let mut kth = [[0.0; MAX_DERIVATIVE]; A];
        for a in 0..A {
            let mut acc = [0.0; MAX_DERIVATIVE];
            let step = p_b[a] - p_a[a];
            for (sum, m) in acc.iter_mut().zip(&upper[0]).take(k) {
                *sum = m * step;
            }
            for col in 0..2 * B {
                let zc = z[a][col];
                for (sum, m) in acc.iter_mut().zip(&upper[1 + col]).take(k) {
                    *sum += m * zc;
                }
            }
            let mut at_nodes = [0.0; MAX_DERIVATIVE];
            for r in 0..k {
                for (sum, n) in at_nodes.iter_mut().zip(&nodal[r]).take(k) {
                    *sum += n * acc[r];
                }
            }
            mapped[a] = acc;
            kth[a] = at_nodes;
        }
        let mut squares = 0.0;
        for a in 0..A {
            let start = i * out.segment_stride + out.axis_offset[a];
            let target = &mut out.coefficients[start..start + n1];
            let mut swing = 0.0;
            for r in 0..k {
                let low = if r == 0 {
                    p_a[a]
                } else {
                    z[a][r - 1] * inverse_factorial[r]
                };
                let high = mapped[a][r];
                swing += low.abs() + high.abs();
                target[r] = low * to_si[r];
                target[k + r] = high * to_si[k + r];
                squares += kth[a][r] * kth[a][r];
            }
            target[0] += out.scaling.origin[out.scaling_axis[a]];
            target[h..].fill(0.0);
            if !swing.is_finite() {
                return Err(PlanError::Singular {
                    detail: format!(
                        "the optimum on segment {i} overflows (the fixed end derivatives are too large \
                         for the waypoint spread and durations)"
                    ),
                });
            }
            if swing > MAX_SWING {
                return Err(PlanError::Singular {
                    detail: format!(
                        "the optimum on segment {i} swings {} times the waypoint spread, too far to \
                         represent (adjacent segment durations differ too much)",
                        Sig(swing)
                    ),
                });
            }
        }
        cost += squares * cost_scale;
        p_a = p_b;
    }
    Ok(cost)
}
