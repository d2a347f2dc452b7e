//! The fast sweep: the optimality conditions of the unconstrained problem, the
//! gradient of the cost (4.7) in the free knot derivatives, form a symmetric
//! positive definite block-tridiagonal system (continuity (4.18)-(4.21) holds by
//! construction), solved here by block Cholesky (block Thomas) in its
//! square-root-free form `L Δ Lᵀ` (the same pivots, no square roots on the
//! serial chain from knot to knot), `O(m)`. Each
//! segment of scaled duration `T̃` adds the blocks of `G` ([`super::constants`](mod@super::constants))
//! scaled by powers of `T̃`, with the exponent `2k − 1` of erratum 8
//! ([`GramBlocks::segment`]); fixed end derivatives move to the right-hand side.
//!
//! The normal equations square the condition of the problem: this sweep is used
//! only while the durations are close enough ([`CHOLESKY_MAX_RATIO`]) and gives up
//! when a pivot cancels ([`PIVOT_TOLERANCE`]), leaving the problem to the QR sweep
//! ([`super::qr`]).

use nalgebra::{SMatrix, SVector};

use super::constants::Constants;
use super::{EndFix, Problem, restore_fixed_ends};
use crate::request::MAX_DERIVATIVE;

/// The Cholesky sweep is used while the longest segment is at most this many
/// times the shortest (index `k − 1`); beyond, the QR sweep. Measured against
/// exact rational solves, the Cholesky sweep keeps the knot derivatives to
/// `1e-10` relative up to these ratios (`k ≤ 2` is diagonally dominant).
pub(super) const CHOLESKY_MAX_RATIO: [f64; MAX_DERIVATIVE] =
    [f64::INFINITY, f64::INFINITY, 100.0, 10.0, 3.0, 1.5];

/// A Cholesky pivot below this fraction of the assembled diagonal means the
/// elimination cancelled more than ten digits: the QR sweep takes over.
const PIVOT_TOLERANCE: f64 = 1e-10;

/// The Gram blocks of one `k = B + 1`: unknown derivatives at the start (`a`)
/// and end (`b`) of a segment, and their coupling to the position step.
struct GramBlocks<const B: usize> {
    aa: SMatrix<f64, B, B>,
    ab: SMatrix<f64, B, B>,
    bb: SMatrix<f64, B, B>,
    a_step: SVector<f64, B>,
    b_step: SVector<f64, B>,
}

impl<const B: usize> GramBlocks<B> {
    fn new(c: &Constants) -> Self {
        let k = B + 1;
        let h = 2 * k;
        let g = |i: usize, j: usize| c.gram[i * h + j];
        Self {
            aa: SMatrix::from_fn(|r, s| g(1 + r, 1 + s)),
            ab: SMatrix::from_fn(|r, s| g(1 + r, k + 1 + s)),
            bb: SMatrix::from_fn(|r, s| g(k + 1 + r, k + 1 + s)),
            // G e₀ = −G e_k (a constant costs nothing), so the positions enter
            // only through their difference, exactly translation invariant.
            a_step: SVector::from_fn(|r, _| g(1 + r, k)),
            b_step: SVector::from_fn(|r, _| g(k + 1 + r, k)),
        }
    }

    /// The blocks of a segment of scaled duration `t`: entry `(r, s)` (derivative
    /// orders `r + 1`, `s + 1`) scales by `t^(r + s + 2 − (2k − 1))`.
    fn segment(&self, t: f64) -> GramBlocks<B> {
        let mut power = [0.0; 2 * MAX_DERIVATIVE];
        let inverse = 1.0 / t;
        if B > 0 {
            // power[e] = t^(e − (2k − 3)), e = 0..=2B−2.
            let mut p = inverse;
            for _ in 1..(2 * B - 1) {
                p *= inverse;
            }
            for slot in power.iter_mut().take(2 * B - 1) {
                *slot = p;
                p *= t;
            }
        }
        let scale = |m: &SMatrix<f64, B, B>| SMatrix::from_fn(|r, s| m[(r, s)] * power[r + s]);
        GramBlocks {
            aa: scale(&self.aa),
            ab: scale(&self.ab),
            bb: scale(&self.bb),
            a_step: SVector::from_fn(|r, _| self.a_step[r] * power[r] * inverse),
            b_step: SVector::from_fn(|r, _| self.b_step[r] * power[r] * inverse),
        }
    }
}

/// A square-root-free Cholesky factor `L Δ Lᵀ` of a small SPD block (`L` unit
/// lower triangular, `Δ` diagonal): the same pivots as `L Lᵀ` without the square
/// roots, which would sit on the sweep's serial chain from knot to knot.
#[derive(Clone, Copy)]
struct Ldl<const B: usize> {
    /// `lower[i][j]`, `j < i`: the entries of `L` below the diagonal.
    lower: [[f64; B]; B],
    /// `1 / Δᵢ`.
    inverse_pivot: [f64; B],
}

impl<const B: usize> Ldl<B> {
    /// Factors `a`; `None` when a pivot is not above [`PIVOT_TOLERANCE`] times
    /// the corresponding entry of `reference` (the diagonal before cancellation).
    #[inline]
    fn new(a: &SMatrix<f64, B, B>, reference: &SVector<f64, B>) -> Option<Self> {
        let mut lower = [[0.0; B]; B];
        // scaled[i][p] = L_ip Δ_p, kept to save a multiplication per update.
        let mut scaled = [[0.0; B]; B];
        let mut inverse_pivot = [0.0; B];
        for j in 0..B {
            let mut pivot = a[(j, j)];
            for p in 0..j {
                pivot -= scaled[j][p] * lower[j][p];
            }
            if !(pivot > PIVOT_TOLERANCE * reference[j] && pivot.is_finite()) {
                return None;
            }
            let inverse = 1.0 / pivot;
            inverse_pivot[j] = inverse;
            for i in (j + 1)..B {
                let mut s = a[(i, j)];
                for p in 0..j {
                    s -= scaled[i][p] * lower[j][p];
                }
                scaled[i][j] = s;
                lower[i][j] = s * inverse;
            }
        }
        Some(Self {
            lower,
            inverse_pivot,
        })
    }

    /// `L⁻¹ rhs` and `Δ⁻¹ L⁻¹ rhs`.
    #[inline]
    fn forward<const C: usize>(
        &self,
        rhs: &SMatrix<f64, B, C>,
    ) -> (SMatrix<f64, B, C>, SMatrix<f64, B, C>) {
        let mut x = [[0.0; B]; C];
        let mut scaled = *rhs;
        for col in 0..C {
            for i in 0..B {
                let mut s = rhs[(i, col)];
                for p in 0..i {
                    s -= self.lower[i][p] * x[col][p];
                }
                x[col][i] = s;
                scaled[(i, col)] = s * self.inverse_pivot[i];
            }
        }
        (SMatrix::from_fn(|i, col| x[col][i]), scaled)
    }

    /// `L⁻ᵀ rhs`.
    #[inline]
    fn backward<const C: usize>(&self, rhs: &SMatrix<f64, B, C>) -> SMatrix<f64, B, C> {
        let mut x = *rhs;
        for col in 0..C {
            for i in (0..B).rev() {
                let mut s = x[(i, col)];
                for p in (i + 1)..B {
                    s -= self.lower[p][i] * x[(p, col)];
                }
                x[(i, col)] = s;
            }
        }
        x
    }

    /// `(L Δ Lᵀ)⁻¹ rhs`.
    #[cfg(test)]
    fn solve<const C: usize>(&self, rhs: &SMatrix<f64, B, C>) -> SMatrix<f64, B, C> {
        self.backward(&self.forward(rhs).1)
    }
}

/// Moves the fixed components `fixed` of the unknowns at this knot (values
/// `values`) out of the diagonal block `d`: their columns go to `rhs`, their
/// rows and columns become identity and their right-hand side the value.
fn fix_knot<const B: usize, const A: usize>(
    d: &mut SMatrix<f64, B, B>,
    rhs: &mut SMatrix<f64, B, A>,
    end: &EndFix<B, A>,
) {
    for c in 0..B {
        if end.fixed[c] {
            *rhs -= d.column(c) * end.values.row(c);
        }
    }
    for c in 0..B {
        if end.fixed[c] {
            d.row_mut(c).fill(0.0);
            d.column_mut(c).fill(0.0);
            d[(c, c)] = 1.0;
            rhs.row_mut(c).copy_from(&end.values.row(c));
        }
    }
}

/// One knot of the forward sweep: its factor `L_j Δ_j L_jᵀ`, `Ŷ_j = Δ_j⁻¹ L_j⁻¹ U_j`
/// (the coupling to the next knot) and `ŵ_j = Δ_j⁻¹ L_j⁻¹ r'_j`.
#[derive(Clone, Copy)]
struct Eliminated<const B: usize, const A: usize> {
    factor: Ldl<B>,
    coupling: SMatrix<f64, B, B>,
    rhs: SMatrix<f64, B, A>,
}

/// The block-tridiagonal normal equations by block `L Δ Lᵀ` (block Thomas):
/// the fast sweep. `None` when a pivot cancels (see [`PIVOT_TOLERANCE`]).
pub(super) fn cholesky_sweep<const B: usize, const A: usize>(
    problem: &Problem<'_, B, A, impl Fn(usize) -> SVector<f64, A>>,
) -> Option<Vec<SMatrix<f64, B, A>>> {
    let (start, end) = (&problem.start, &problem.end);
    let m = problem.durations.len();
    let gram = GramBlocks::<B>::new(problem.constants);
    // Forward: L_j Δ_j L_jᵀ = S_j = D_j − Y_{j−1}ᵀ Ŷ_{j−1} with Y = L⁻¹ U, Ŷ = Δ⁻¹ Y
    // (so Y_{j−1}ᵀ Ŷ_{j−1} = U_{j−1}ᵀ S_{j−1}⁻¹ U_{j−1}), and the right-hand side
    // r'_j = r_j − Y_{j−1}ᵀ ŵ_{j−1}, ŵ = Δ⁻¹ L⁻¹ r'.
    let mut eliminated: Vec<Eliminated<B, A>> = Vec::with_capacity(m + 1);
    let mut carry_d = SMatrix::<f64, B, B>::zeros();
    let mut carry_r = SMatrix::<f64, B, A>::zeros();
    let mut carry_y = SMatrix::<f64, B, B>::zeros();
    let mut carry_w = SMatrix::<f64, B, A>::zeros();
    let mut p_prev = (problem.position)(0);
    // A segment as long as the one before reuses its blocks (uniform timing).
    let mut blocks = gram.segment(problem.durations[0] * problem.inverse_time);
    let mut blocks_duration = problem.durations[0];
    for j in 0..=m {
        let mut d = carry_d;
        let mut r = carry_r;
        let mut u = SMatrix::<f64, B, B>::zeros();
        let mut next_d = SMatrix::<f64, B, B>::zeros();
        let mut next_r = SMatrix::<f64, B, A>::zeros();
        if j < m {
            if problem.durations[j] != blocks_duration {
                blocks_duration = problem.durations[j];
                blocks = gram.segment(blocks_duration * problem.inverse_time);
            }
            let p_next = (problem.position)(j + 1);
            let step = (p_next - p_prev).transpose();
            d += blocks.aa;
            r -= blocks.a_step * step;
            u = blocks.ab;
            next_d = blocks.bb;
            next_r -= blocks.b_step * step;
            p_prev = p_next;
            if j + 1 == m {
                // Fixed end derivatives: move their columns of U_{m−1} to this rhs.
                for c in 0..B {
                    if end.fixed[c] {
                        r -= u.column(c) * end.values.row(c);
                        u.column_mut(c).fill(0.0);
                    }
                }
            }
        }
        if j == 0 {
            // Fixed start derivatives: their coupling to knot 1 (L₁ = U₀ᵀ) goes to its rhs.
            for c in 0..B {
                if start.fixed[c] {
                    next_r -= u.row(c).transpose() * start.values.row(c);
                    u.row_mut(c).fill(0.0);
                }
            }
            fix_knot(&mut d, &mut r, start);
        }
        if j == m {
            fix_knot(&mut d, &mut r, end);
        }
        let reference = d.diagonal();
        if j > 0 {
            let (y, y_scaled) = (carry_y, eliminated[j - 1].coupling);
            d -= y.transpose() * y_scaled;
            r -= y.transpose() * carry_w;
        }
        let factor = Ldl::new(&d, &reference)?;
        let (_, w_scaled) = factor.forward(&r);
        let (y, y_scaled) = factor.forward(&u);
        eliminated.push(Eliminated {
            factor,
            coupling: y_scaled,
            rhs: w_scaled,
        });
        carry_y = y;
        carry_w = w_scaled;
        carry_d = next_d;
        carry_r = next_r;
    }
    // Back: u_m = L_m⁻ᵀ ŵ_m, u_j = L_j⁻ᵀ (ŵ_j − Ŷ_j u_{j+1}).
    let mut knots = vec![SMatrix::<f64, B, A>::zeros(); m + 1];
    let mut next = eliminated[m].factor.backward(&eliminated[m].rhs);
    knots[m] = next;
    for j in (0..m).rev() {
        let knot = &eliminated[j];
        next = knot.factor.backward(&(knot.rhs - knot.coupling * next));
        knots[j] = next;
    }
    restore_fixed_ends(&mut knots, start, end);
    Some(knots)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_and_rejects_singular_blocks() {
        let a = SMatrix::<f64, 3, 3>::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
        let f = Ldl::new(&a, &a.diagonal()).unwrap();
        let b = SMatrix::<f64, 3, 2>::new(1.0, 0.0, 2.0, 1.0, 3.0, -1.0);
        assert!((a * f.solve(&b) - b).norm() < 1e-14);
        let s = SMatrix::<f64, 2, 2>::new(1.0, 1.0, 1.0, 1.0);
        assert!(Ldl::new(&s, &s.diagonal()).is_none());
    }
}
