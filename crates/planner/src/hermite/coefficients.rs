//! From the knot derivatives to the trajectory: every segment's power
//! coefficients `c = M z` from its Hermite data `z` ([`super::constants`](mod@super::constants)), in SI
//! units and local seconds (the nondimensional time and length of (4.4) undone, as
//! [`Scaling::to_seconds`]), and the cost as `Σ_q w_q (x⁽ᵏ⁾(τ_q))²` with the
//! `k`-point Gauss-Legendre rule, exact for the degree `2k − 2` integrand and a sum
//! of squares, so that it keeps its relative accuracy where the quadratic form
//! `dᵀ G d` would cancel (nearly straight trajectories). An optimum that swings
//! more than [`MAX_SWING`] times the waypoint spread is refused.

use nalgebra::SVector;
use quadcart_core::error::Sig;

use super::{MAX_SWING, Problem};
use crate::PlanError;
use crate::scaling::Scaling;
use crate::trajectory::not_finite;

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
/// [`Scaling::to_seconds`], with multiplications) and sums the scaled cost, one
/// segment at a time in any order ([`SegmentWriter::write`]), so that a sweep
/// can write each segment as soon as it has the derivatives at both its knots.
/// `K = B + 1` is the derivative order `k` (a constant of its own: array
/// lengths cannot be `B + 1` in stable Rust), so that every loop has a constant
/// length.
pub(super) struct SegmentWriter<'p, 'o, const B: usize, const K: usize, const A: usize, P> {
    problem: &'p Problem<'p, B, A, P>,
    out: &'p mut Output<'o, A>,
    /// Rows `k..2k` of `M`: the rows `r < k` are `z_r / r!` (the Taylor
    /// coefficients at 0), and a constant has no upper coefficients, so the
    /// columns of `x(0)` and `x(1)` are opposite there and only the position
    /// step's column (`upper_step`) and the derivatives' (`upper_start`,
    /// `upper_end`, one array per column so that the products vectorise over
    /// the rows) are applied.
    upper_step: [f64; K],
    upper_start: [[f64; K]; B],
    upper_end: [[f64; K]; B],
    /// `1 / r!` for derivative `r + 1`.
    inverse_factorial: [f64; B],
    /// `√w_q x⁽ᵏ⁾(τ_q)` from the upper coefficients, by row of those.
    nodal: [[f64; K]; K],
    /// What depends on the duration alone, kept while durations repeat: the
    /// duration, the powers `T̃¹ … T̃ᴮ` of the scaled duration, the cost's scale
    /// and `L / Tʲ` for the lower (`j < k`) and upper coefficients.
    last_duration: f64,
    powers: [f64; B],
    cost_scale: f64,
    to_si_low: [f64; K],
    to_si_high: [f64; K],
    cost: f64,
}

impl<'p, 'o, const B: usize, const K: usize, const A: usize, P: Fn(usize) -> SVector<f64, A>>
    SegmentWriter<'p, 'o, B, K, A, P>
{
    pub(super) fn new(problem: &'p Problem<'p, B, A, P>, out: &'p mut Output<'o, A>) -> Self {
        debug_assert_eq!(K, B + 1);
        let constants = problem.constants;
        let h = 2 * K;
        let upper = |r: usize, column: usize| constants.to_power[(K + r) * h + column];
        Self {
            problem,
            out,
            upper_step: core::array::from_fn(|r| upper(r, K)),
            upper_start: core::array::from_fn(|c| core::array::from_fn(|r| upper(r, 1 + c))),
            upper_end: core::array::from_fn(|c| core::array::from_fn(|r| upper(r, K + 1 + c))),
            inverse_factorial: core::array::from_fn(|c| constants.to_power[(c + 1) * (h + 1)]),
            nodal: core::array::from_fn(|r| {
                core::array::from_fn(|q| constants.kth_from_upper[q * K + r])
            }),
            last_duration: f64::NAN,
            powers: [0.0; B],
            cost_scale: 0.0,
            to_si_low: [0.0; K],
            to_si_high: [0.0; K],
            cost: 0.0,
        }
    }

    /// Segment `i`'s scaled `τ`-coefficients per axis, lower (`c̃_0 … c̃_{k−1}`,
    /// the Taylor coefficients at its start) and upper (`c̃_k … c̃_{2k−1}`), and
    /// `Σ_q w_q (x⁽ᵏ⁾(τ_q))²` over its axes; computed in locals only, so that
    /// nothing stored to the coefficient buffer can alias what it reads.
    #[inline(always)]
    fn scaled(
        &self,
        u_a: &[[f64; A]; B],
        u_b: &[[f64; A]; B],
        p_a: &SVector<f64, A>,
        p_b: &SVector<f64, A>,
    ) -> ([[f64; K]; A], [[f64; K]; A], f64) {
        let mut low = [[0.0; K]; A];
        let mut high = [[0.0; K]; A];
        let mut squares = 0.0;
        for a in 0..A {
            // The derivatives of the Hermite data in τ, at the start and the end.
            let z_a: [f64; B] = core::array::from_fn(|c| u_a[c][a] * self.powers[c]);
            let z_b: [f64; B] = core::array::from_fn(|c| u_b[c][a] * self.powers[c]);
            low[a][0] = p_a[a];
            for c in 0..B {
                low[a][c + 1] = z_a[c] * self.inverse_factorial[c];
            }
            let step = p_b[a] - p_a[a];
            let mut upper: [f64; K] = core::array::from_fn(|r| self.upper_step[r] * step);
            for c in 0..B {
                for r in 0..K {
                    upper[r] += self.upper_start[c][r] * z_a[c] + self.upper_end[c][r] * z_b[c];
                }
            }
            // √w_q x⁽ᵏ⁾(τ_q) from the upper coefficients.
            let mut at_nodes = [0.0; K];
            for (row, value) in self.nodal.iter().zip(&upper) {
                for (sum, n) in at_nodes.iter_mut().zip(row) {
                    *sum += n * value;
                }
            }
            squares += at_nodes.iter().map(|x| x * x).sum::<f64>();
            high[a] = upper;
        }
        (low, high, squares)
    }

    /// The scaled cost of the segments written so far.
    pub(super) fn cost(&self) -> f64 {
        self.cost
    }

    /// Writes segment `i` from the scaled derivatives `1..=B` at its knots
    /// (`u_a[c][axis]` at the start, `u_b` at the end).
    ///
    /// # Errors
    /// [`PlanError::Singular`] when the segment overflows, swings more than
    /// [`MAX_SWING`] times the waypoint spread, or a coefficient in seconds is
    /// not finite (so that the trajectory need not check them again).
    #[inline(always)]
    pub(super) fn write(
        &mut self,
        i: usize,
        u_a: &[[f64; A]; B],
        u_b: &[[f64; A]; B],
    ) -> Result<(), PlanError> {
        let n1 = self.out.degree + 1;
        let duration = self.problem.durations[i];
        if duration != self.last_duration {
            self.last_duration = duration;
            let t = duration * self.problem.inverse_time;
            let mut power = 1.0;
            for slot in &mut self.powers {
                power *= t;
                *slot = power;
            }
            // t^(2k − 1) = (t^(k−1))² t.
            self.cost_scale = 1.0 / (power * power * t);
            let inverse_duration = 1.0 / duration;
            let mut scale = self.out.scaling.length;
            for slot in self.to_si_low.iter_mut().chain(&mut self.to_si_high) {
                *slot = scale;
                scale *= inverse_duration;
            }
        }
        let p_a = (self.problem.position)(i);
        let p_b = (self.problem.position)(i + 1);
        let (low, high, squares) = self.scaled(u_a, u_b, &p_a, &p_b);
        for a in 0..A {
            let swing = low[a].iter().chain(&high[a]).fold(0.0, |s, c| s + c.abs());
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
            let start = i * self.out.segment_stride + self.out.axis_offset[a];
            let target = &mut self.out.coefficients[start..start + n1];
            let (lower, rest) = target.split_at_mut(K);
            let (upper, zeros) = rest.split_at_mut(K);
            for ((slot, c), scale) in lower.iter_mut().zip(&low[a]).zip(&self.to_si_low) {
                *slot = c * scale;
            }
            lower[0] += self.out.scaling.origin[self.out.scaling_axis[a]];
            for ((slot, c), scale) in upper.iter_mut().zip(&high[a]).zip(&self.to_si_high) {
                *slot = c * scale;
            }
            zeros.fill(0.0);
            // `x · 0` is zero exactly when `x` is finite (NaN for ±∞ and NaN),
            // a test without branches that vectorises.
            let probe = lower
                .iter()
                .chain(upper.iter())
                .fold(0.0, |sum, c| sum + c * 0.0);
            if probe != 0.0 {
                return Err(not_finite());
            }
        }
        self.cost += squares * self.cost_scale;
        Ok(())
    }
}
