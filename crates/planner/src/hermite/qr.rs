//! The square-root sweep: the same optimum as [`super::cholesky`], as the
//! least-squares problem `min Σᵢ ‖Fᵢ dᵢ‖²`, where `Fᵢ dᵢ` is segment `i`'s `k`-th
//! derivative at the Gauss nodes (the cost (4.7) as a sum of squares,
//! [`super::constants`](mod@super::constants)), eliminated knot by knot with Householder reflections,
//! `O(m)`. A segment much shorter than its neighbours makes the normal equations
//! cancel (their condition grows like the duration ratio to the power `2k − 3`);
//! working on the factor needs only about the square root of that. The sweep
//! refuses ([`QR_TOLERANCE`]) where fewer than about six digits of the knot
//! derivatives would be left.

use nalgebra::{SMatrix, SVector};

use super::constants::MAX_PARAMETERS;
use super::{Problem, restore_fixed_ends, singular};
use crate::PlanError;
use crate::request::MAX_DERIVATIVE;

/// The QR sweep refuses when a diagonal entry of its factor falls below this
/// fraction of its column's norm (index `k − 1`). Measured against exact
/// rational solves, the relative error of the knot derivatives is about `C_k / q`
/// for the smallest such ratio `q`, with `C_k ≈ 1e-13, 2e-12, 2e-11, 3e-10` for
/// `k ≤ 3, 4, 5, 6`; these bounds keep it to about `1e-6`.
const QR_TOLERANCE: [f64; MAX_DERIVATIVE] = [1e-7, 1e-7, 1e-7, 3e-6, 3e-5, 5e-4];

/// Rows of the largest stacked least-squares block: `B` carried + `k` segment + `B` fixed.
const MAX_ROWS: usize = 3 * MAX_DERIVATIVE - 2;
/// Columns of the largest stacked block: `2B` unknowns + 3 right-hand sides.
const MAX_COLUMNS: usize = 2 * (MAX_DERIVATIVE - 1) + 3;

/// One eliminated knot of the square-root sweep: `R u_i + S u_{i+1} + g = 0`.
#[derive(Clone, Copy)]
struct Eliminated<const B: usize, const A: usize> {
    r: SMatrix<f64, B, B>,
    s: SMatrix<f64, B, B>,
    g: SMatrix<f64, B, A>,
}

/// The same problem as [`cholesky_sweep`](super::cholesky::cholesky_sweep), as the least-squares problem
/// `min Σᵢ ‖Pᵢ uᵢ + Qᵢ uᵢ₊₁ + cᵢ‖²` (each segment's cost is the squared norm of
/// its k-th derivative at the Gauss nodes), solved by a sequential Householder QR
/// (square-root information form, heavy rows first as weighted least squares
/// needs). It never forms the normal matrix, so it loses only about half as
/// many digits: what disparate durations need, where a short segment between
/// long ones makes the normal equations cancel.
pub(super) fn qr_sweep<const B: usize, const A: usize>(
    problem: &Problem<'_, B, A, impl Fn(usize) -> SVector<f64, A>>,
) -> Result<Vec<SMatrix<f64, B, A>>, PlanError> {
    let (start, end) = (&problem.start, &problem.end);
    let k = B + 1;
    let h = 2 * k;
    let m = problem.durations.len();
    let mut kth = [[0.0; MAX_PARAMETERS]; MAX_DERIVATIVE];
    for (q, row) in kth.iter_mut().enumerate().take(k) {
        row[..h].copy_from_slice(&problem.constants.kth_at_nodes[q * h..(q + 1) * h]);
    }
    let mut eliminated: Vec<Eliminated<B, A>> = Vec::with_capacity(m);
    // Carried information on the current knot, rows [R | g], column-major.
    let mut carry = [[0.0; MAX_DERIVATIVE]; MAX_COLUMNS];
    for c in 0..B {
        if start.fixed[c] {
            carry[c][c] = 1.0;
            for a in 0..A {
                carry[2 * B + a][c] = -start.values[(c, a)];
            }
        }
    }
    let mut p_prev = (problem.position)(0);
    for i in 0..m {
        let last = i + 1 == m;
        let t = problem.durations[i] * problem.inverse_time;
        let p_next = (problem.position)(i + 1);
        let step = p_next - p_prev;
        p_prev = p_next;
        // √(t^−(2k−1)) t^r for derivative r.
        let root = 1.0 / (t.powi(2 * k as i32 - 1)).sqrt();
        let mut powers = [0.0; MAX_DERIVATIVE];
        powers[0] = root;
        for r in 1..k {
            powers[r] = powers[r - 1] * t;
        }
        // The segment's k rows [P | Q | c].
        let mut segment = [[0.0; MAX_DERIVATIVE]; MAX_COLUMNS];
        for (q, f) in kth.iter().enumerate().take(k) {
            for c in 0..B {
                segment[c][q] = f[1 + c] * powers[c + 1];
                segment[B + c][q] = f[k + 1 + c] * powers[c + 1];
            }
            for a in 0..A {
                segment[2 * B + a][q] = f[k] * root * step[a];
            }
        }
        if i == 0 {
            for c in 0..B {
                if start.fixed[c] {
                    for q in 0..k {
                        for a in 0..A {
                            segment[2 * B + a][q] += segment[c][q] * start.values[(c, a)];
                        }
                        segment[c][q] = 0.0;
                    }
                }
            }
        }
        if last {
            for c in 0..B {
                if end.fixed[c] {
                    for q in 0..k {
                        for a in 0..A {
                            segment[2 * B + a][q] += segment[B + c][q] * end.values[(c, a)];
                        }
                        segment[B + c][q] = 0.0;
                    }
                }
            }
        }
        // Stack: the heavier block first (Householder QR of a weighted problem
        // is accurate when the heavy rows lead).
        let weight = |block: &[[f64; MAX_DERIVATIVE]; MAX_COLUMNS], rows: usize| -> f64 {
            block
                .iter()
                .take(2 * B)
                .map(|col| col.iter().take(rows).map(|x| x * x).sum::<f64>())
                .sum()
        };
        let (carry_at, segment_at) = if weight(&segment, k) > weight(&carry, B) {
            (k, 0)
        } else {
            (0, B)
        };
        let mut stack = [[0.0; MAX_ROWS]; MAX_COLUMNS];
        for (column, (c, s)) in stack
            .iter_mut()
            .zip(carry.iter().zip(&segment))
            .take(2 * B + A)
        {
            column[carry_at..carry_at + B].copy_from_slice(&c[..B]);
            column[segment_at..segment_at + k].copy_from_slice(&s[..k]);
        }
        let mut n = B + k;
        if last {
            for c in 0..B {
                if end.fixed[c] {
                    stack[B + c][n] = 1.0;
                    for a in 0..A {
                        stack[2 * B + a][n] = -end.values[(c, a)];
                    }
                    n += 1;
                }
            }
        }
        let factored = if last {
            householder::<B, A>(&mut stack, n, true)
        } else {
            householder::<B, A>(&mut stack, 2 * B + 1, false)
        };
        factored.map_err(|column| singular(if column < B { i } else { i + 1 }))?;
        eliminated.push(Eliminated {
            r: SMatrix::from_fn(|a, b| stack[b][a]),
            s: SMatrix::from_fn(|a, b| stack[B + b][a]),
            g: SMatrix::from_fn(|a, b| stack[2 * B + b][a]),
        });
        for column in carry.iter_mut().take(2 * B + A) {
            column.fill(0.0);
        }
        for b in 0..B {
            for c in 0..B {
                carry[b][c] = stack[B + b][B + c];
            }
        }
        for a in 0..A {
            for c in 0..B {
                carry[2 * B + a][c] = stack[2 * B + a][B + c];
            }
        }
    }
    // The last knot: R u_m = −g.
    let mut knots = vec![SMatrix::<f64, B, A>::zeros(); m + 1];
    let r_last = SMatrix::<f64, B, B>::from_fn(|a, b| carry[b][a]);
    let g_last = SMatrix::<f64, B, A>::from_fn(|a, b| -carry[2 * B + b][a]);
    knots[m] = upper_solve(&r_last, &g_last);
    for i in (0..m).rev() {
        let e = &eliminated[i];
        let rhs = -(e.g + e.s * knots[i + 1]);
        knots[i] = upper_solve(&e.r, &rhs);
    }
    restore_fixed_ends(&mut knots, start, end);
    Ok(knots)
}

/// Householder QR of the first `2B` columns of the column-major `stack` (`n`
/// rows), applied to all `2B + A` columns. The columns of `u_i` (the first `B`)
/// must keep a diagonal above [`QR_TOLERANCE`] (for this `k`) times their norm, and so must
/// those of `u_{i+1}` when `last`; elsewhere rank-deficient `u_{i+1}` columns
/// (free start derivatives) are left for the next segments. `Err(column)` names
/// the failing column.
#[inline(always)]
fn householder<const B: usize, const A: usize>(
    stack: &mut [[f64; MAX_ROWS]; MAX_COLUMNS],
    n: usize,
    last: bool,
) -> Result<(), usize> {
    let n = n.min(MAX_ROWS);
    for c in 0..(2 * B) {
        let required = c < B || last;
        if c >= n {
            return if required { Err(c) } else { Ok(()) };
        }
        let (head, tail) = stack.split_at_mut(c + 1);
        let pivot = &mut head[c];
        let mut sigma2 = 0.0;
        for x in &pivot[c..n] {
            sigma2 += x * x;
        }
        let sigma = sigma2.sqrt();
        let mut column_norm2 = sigma2;
        for x in &pivot[..c] {
            column_norm2 += x * x;
        }
        // (NaN-safe: a NaN column fails too.)
        if required && (sigma.is_nan() || sigma <= QR_TOLERANCE[B] * column_norm2.sqrt()) {
            return Err(c);
        }
        if sigma.is_nan() || sigma <= 0.0 {
            continue;
        }
        let x0 = pivot[c];
        let alpha = if x0 >= 0.0 { -sigma } else { sigma };
        // v = [x0 − α, x_{c+1}, …], 2 / vᵀv = 1 / (σ (σ + |x0|)).
        pivot[c] = x0 - alpha;
        let beta = 1.0 / (sigma * (sigma + x0.abs()));
        let v = &pivot[c..n];
        for column in tail.iter_mut().take(2 * B + A - c - 1) {
            let target = &mut column[c..n];
            let mut dot = 0.0;
            for (x, y) in v.iter().zip(target.iter()) {
                dot += x * y;
            }
            let f = beta * dot;
            for (x, y) in v.iter().zip(target.iter_mut()) {
                *y -= f * x;
            }
        }
        pivot[c] = alpha;
        pivot[c + 1..n].fill(0.0);
    }
    Ok(())
}

fn upper_solve<const B: usize, const A: usize>(
    r: &SMatrix<f64, B, B>,
    rhs: &SMatrix<f64, B, A>,
) -> SMatrix<f64, B, A> {
    let mut x = *rhs;
    for a in 0..A {
        for i in (0..B).rev() {
            let mut s = x[(i, a)];
            for j in (i + 1)..B {
                s -= r[(i, j)] * x[(j, a)];
            }
            x[(i, a)] = s / r[(i, i)];
        }
    }
    x
}
