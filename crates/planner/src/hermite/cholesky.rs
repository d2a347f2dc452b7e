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

use nalgebra::SVector;

use super::constants::Constants;
use super::{EndFix, Problem};
use crate::PlanError;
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

/// A block of `R` rows of `C` entries (`block[row][column]`): the sweep's own
/// layout, so that every row operation runs over contiguous entries (the axes
/// of a right-hand side, the columns of a coupling) and the compiler unrolls it
/// for the constant sizes.
pub(super) type Rows<const R: usize, const C: usize> = [[f64; C]; R];

/// `a -= Σ_p x[p] · b[p]` for the rows `b[p]` and the weights `x[p]`.
#[inline(always)]
fn subtract_combination<const C: usize>(
    a: &mut [f64; C],
    x: impl Iterator<Item = f64>,
    b: &[[f64; C]],
) {
    for (weight, row) in x.zip(b) {
        for (entry, value) in a.iter_mut().zip(row) {
            *entry -= weight * value;
        }
    }
}

/// The Gram blocks of one `k = B + 1`: unknown derivatives at the start (`a`)
/// and end (`b`) of a segment, and their coupling to the position step.
#[derive(Clone, Copy)]
struct GramBlocks<const B: usize> {
    aa: Rows<B, B>,
    ab: Rows<B, B>,
    bb: Rows<B, B>,
    a_step: [f64; B],
    b_step: [f64; B],
}

impl<const B: usize> GramBlocks<B> {
    fn new(c: &Constants) -> Self {
        let k = B + 1;
        let h = 2 * k;
        let g = |i: usize, j: usize| c.gram[i * h + j];
        Self {
            aa: core::array::from_fn(|r| core::array::from_fn(|s| g(1 + r, 1 + s))),
            ab: core::array::from_fn(|r| core::array::from_fn(|s| g(1 + r, k + 1 + s))),
            bb: core::array::from_fn(|r| core::array::from_fn(|s| g(k + 1 + r, k + 1 + s))),
            // G e₀ = −G e_k (a constant costs nothing), so the positions enter
            // only through their difference, exactly translation invariant.
            a_step: core::array::from_fn(|r| g(1 + r, k)),
            b_step: core::array::from_fn(|r| g(k + 1 + r, k)),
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
        let scale = |m: &Rows<B, B>| -> Rows<B, B> {
            core::array::from_fn(|r| core::array::from_fn(|s| m[r][s] * power[r + s]))
        };
        GramBlocks {
            aa: scale(&self.aa),
            ab: scale(&self.ab),
            bb: scale(&self.bb),
            a_step: core::array::from_fn(|r| self.a_step[r] * power[r] * inverse),
            b_step: core::array::from_fn(|r| self.b_step[r] * power[r] * inverse),
        }
    }
}

/// A square-root-free Cholesky factor `L Δ Lᵀ` of a small SPD block (`L` unit
/// lower triangular, `Δ` diagonal): the same pivots as `L Lᵀ` without the square
/// roots, which would sit on the sweep's serial chain from knot to knot.
#[derive(Clone, Copy)]
struct Ldl<const B: usize> {
    /// `lower[i][j]`, `j < i`: the entries of `L` below the diagonal.
    lower: Rows<B, B>,
    /// `1 / Δᵢ`.
    inverse_pivot: [f64; B],
}

impl<const B: usize> Ldl<B> {
    /// Factors the symmetric `a` from its lower triangle; `None` when a pivot is
    /// not above [`PIVOT_TOLERANCE`] times the corresponding entry of `reference`
    /// (the diagonal before cancellation).
    #[inline]
    fn new(a: &Rows<B, B>, reference: &[f64; B]) -> Option<Self> {
        let mut lower = [[0.0; B]; B];
        // scaled[i][p] = L_ip Δ_p, kept to save a multiplication per update.
        let mut scaled = [[0.0; B]; B];
        let mut inverse_pivot = [0.0; B];
        for j in 0..B {
            let mut pivot = a[j][j];
            for p in 0..j {
                pivot -= scaled[j][p] * lower[j][p];
            }
            if !(pivot > PIVOT_TOLERANCE * reference[j] && pivot.is_finite()) {
                return None;
            }
            let inverse = 1.0 / pivot;
            inverse_pivot[j] = inverse;
            for i in (j + 1)..B {
                let mut s = a[i][j];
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

    /// `L⁻¹ rhs` and `Δ⁻¹ L⁻¹ rhs`, row by row.
    #[inline]
    fn forward<const C: usize>(&self, rhs: &Rows<B, C>) -> (Rows<B, C>, Rows<B, C>) {
        let mut x = *rhs;
        let mut scaled = *rhs;
        for i in 0..B {
            let (solved, rest) = x.split_at_mut(i);
            subtract_combination(&mut rest[0], self.lower[i][..i].iter().copied(), solved);
            for (s, v) in scaled[i].iter_mut().zip(&rest[0]) {
                *s = v * self.inverse_pivot[i];
            }
        }
        (x, scaled)
    }

    /// `L⁻ᵀ rhs`, row by row from the last.
    #[inline]
    fn backward<const C: usize>(&self, rhs: &Rows<B, C>) -> Rows<B, C> {
        let mut x = *rhs;
        for i in (0..B).rev() {
            let (head, solved) = x.split_at_mut(i + 1);
            subtract_combination(
                &mut head[i],
                self.lower[i + 1..].iter().map(|row| row[i]),
                solved,
            );
        }
        x
    }

    /// `(L Δ Lᵀ)⁻¹ rhs`.
    #[cfg(test)]
    fn solve<const C: usize>(&self, rhs: &Rows<B, C>) -> Rows<B, C> {
        self.backward(&self.forward(rhs).1)
    }
}

/// `rhs -= column valuesᵀ`: a fixed unknown's column (of a diagonal block or a
/// coupling, `column[i]` for row `i`) moved to the right-hand side with its
/// values (one per axis).
fn move_to_rhs<const B: usize, const A: usize>(
    rhs: &mut Rows<B, A>,
    column: impl Iterator<Item = f64>,
    values: &[f64; A],
) {
    for (row, coefficient) in rhs.iter_mut().zip(column) {
        for (entry, value) in row.iter_mut().zip(values) {
            *entry -= coefficient * value;
        }
    }
}

/// Moves the fixed components `fixed` of the unknowns at this knot (values
/// `values`) out of the diagonal block `d`: their columns go to `rhs`, their
/// rows and columns become identity and their right-hand side the value.
fn fix_knot<const B: usize, const A: usize>(
    d: &mut Rows<B, B>,
    rhs: &mut Rows<B, A>,
    fixed: &[bool; B],
    values: &Rows<B, A>,
) {
    for c in 0..B {
        if fixed[c] {
            move_to_rhs(rhs, d.iter().map(|row| row[c]), &values[c]);
        }
    }
    for c in 0..B {
        if fixed[c] {
            d[c] = [0.0; B];
            for row in d.iter_mut() {
                row[c] = 0.0;
            }
            d[c][c] = 1.0;
            rhs[c] = values[c];
        }
    }
}

/// An end's fixed values by rows.
fn value_rows<const B: usize, const A: usize>(end: &EndFix<B, A>) -> Rows<B, A> {
    core::array::from_fn(|c| core::array::from_fn(|a| end.values[(c, a)]))
}

/// One knot of the forward sweep: its factor `L_j Δ_j L_jᵀ`, `Ŷ_j = Δ_j⁻¹ L_j⁻¹ U_j`
/// (the coupling to the next knot) and `ŵ_j = Δ_j⁻¹ L_j⁻¹ r'_j`.
#[derive(Clone, Copy)]
struct Eliminated<const B: usize, const A: usize> {
    factor: Ldl<B>,
    coupling: Rows<B, B>,
    rhs: Rows<B, A>,
}

/// The block-tridiagonal normal equations by block `L Δ Lᵀ` (block Thomas):
/// the fast sweep. `None` when a pivot cancels (see [`PIVOT_TOLERANCE`]);
/// otherwise hands each segment `i` to `write(i, u_i, u_{i+1})` as the back
/// substitution reaches it (from the last segment to the first, the fixed end
/// derivatives exact) and returns the first error `write` gives.
pub(super) fn cholesky_sweep<const B: usize, const A: usize>(
    problem: &Problem<'_, B, A, impl Fn(usize) -> SVector<f64, A>>,
    mut write: impl FnMut(usize, &Rows<B, A>, &Rows<B, A>) -> Result<(), PlanError>,
) -> Option<Result<(), PlanError>> {
    let (start, end) = (&problem.start, &problem.end);
    let (start_values, end_values) = (value_rows(start), value_rows(end));
    let m = problem.durations.len();
    let gram = GramBlocks::<B>::new(problem.constants);
    // Forward: L_j Δ_j L_jᵀ = S_j = D_j − Y_{j−1}ᵀ Ŷ_{j−1} with Y = L⁻¹ U, Ŷ = Δ⁻¹ Y
    // (so Y_{j−1}ᵀ Ŷ_{j−1} = U_{j−1}ᵀ S_{j−1}⁻¹ U_{j−1}), and the right-hand side
    // r'_j = r_j − Y_{j−1}ᵀ ŵ_{j−1}, ŵ = Δ⁻¹ L⁻¹ r'.
    let mut eliminated: Vec<Eliminated<B, A>> = Vec::with_capacity(m + 1);
    let mut carry_d = [[0.0; B]; B];
    let mut carry_r = [[0.0; A]; B];
    let mut carry_y = [[0.0; B]; B];
    let mut carry_y_scaled = [[0.0; B]; B];
    let mut carry_w = [[0.0; A]; B];
    let mut p_prev = (problem.position)(0);
    // A segment as long as the one before reuses its blocks (uniform timing).
    let mut blocks = gram.segment(problem.durations[0] * problem.inverse_time);
    let mut blocks_duration = problem.durations[0];
    for j in 0..=m {
        let mut d = carry_d;
        let mut r = carry_r;
        let mut u = [[0.0; B]; B];
        if j < m {
            if problem.durations[j] != blocks_duration {
                blocks_duration = problem.durations[j];
                blocks = gram.segment(blocks_duration * problem.inverse_time);
            }
            let p_next = (problem.position)(j + 1);
            let step: [f64; A] = core::array::from_fn(|a| p_next[a] - p_prev[a]);
            p_prev = p_next;
            for i in 0..B {
                for c in 0..B {
                    d[i][c] += blocks.aa[i][c];
                }
                for a in 0..A {
                    r[i][a] -= blocks.a_step[i] * step[a];
                    carry_r[i][a] = -(blocks.b_step[i] * step[a]);
                }
            }
            u = blocks.ab;
            carry_d = blocks.bb;
            if j + 1 == m {
                // Fixed end derivatives: move their columns of U_{m−1} to this rhs.
                for c in 0..B {
                    if end.fixed[c] {
                        move_to_rhs(&mut r, u.iter().map(|row| row[c]), &end_values[c]);
                        for row in &mut u {
                            row[c] = 0.0;
                        }
                    }
                }
            }
        }
        if j == 0 {
            // Fixed start derivatives: their coupling to knot 1 (L₁ = U₀ᵀ) goes to its rhs.
            for c in 0..B {
                if start.fixed[c] {
                    move_to_rhs(&mut carry_r, u[c].iter().copied(), &start_values[c]);
                    u[c] = [0.0; B];
                }
            }
            fix_knot(&mut d, &mut r, &start.fixed, &start_values);
        }
        if j == m {
            fix_knot(&mut d, &mut r, &end.fixed, &end_values);
        }
        let reference: [f64; B] = core::array::from_fn(|i| d[i][i]);
        if j > 0 {
            // The lower triangle of Yᵀ Ŷ (symmetric) and Yᵀ ŵ.
            for i in 0..B {
                for l in 0..=i {
                    let mut s = 0.0;
                    for p in 0..B {
                        s += carry_y[p][i] * carry_y_scaled[p][l];
                    }
                    d[i][l] -= s;
                }
                subtract_combination(&mut r[i], carry_y.iter().map(|row| row[i]), &carry_w);
            }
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
        carry_y_scaled = y_scaled;
        carry_w = w_scaled;
    }
    // Back: u_m = L_m⁻ᵀ ŵ_m, u_j = L_j⁻ᵀ (ŵ_j − Ŷ_j u_{j+1}). The sweep solves for
    // the fixed end derivatives too, only to within rounding: they are written
    // back (their columns of Ŷ_{m−1} are zero, so u_{m−1} does not change).
    let mut next = eliminated[m].factor.backward(&eliminated[m].rhs);
    restore_fixed(&mut next, &end.fixed, &end_values);
    for j in (0..m).rev() {
        let knot = &eliminated[j];
        let mut rhs = knot.rhs;
        for (row, coupling) in rhs.iter_mut().zip(&knot.coupling) {
            subtract_combination(row, coupling.iter().copied(), &next);
        }
        let mut current = knot.factor.backward(&rhs);
        if j == 0 {
            restore_fixed(&mut current, &start.fixed, &start_values);
        }
        if let Err(error) = write(j, &current, &next) {
            return Some(Err(error));
        }
        next = current;
    }
    Some(Ok(()))
}

/// Writes the fixed rows of an end's values into `knot`.
fn restore_fixed<const B: usize, const A: usize>(
    knot: &mut Rows<B, A>,
    fixed: &[bool; B],
    values: &Rows<B, A>,
) {
    for c in 0..B {
        if fixed[c] {
            knot[c] = values[c];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_and_rejects_singular_blocks() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let f = Ldl::new(&a, &[4.0, 3.0, 2.0]).unwrap();
        let b = [[1.0, 0.0], [2.0, 1.0], [3.0, -1.0]];
        let x = f.solve(&b);
        for i in 0..3 {
            for c in 0..2 {
                let product: f64 = (0..3).map(|p| a[i][p] * x[p][c]).sum();
                assert!((product - b[i][c]).abs() < 1e-14);
            }
        }
        let s = [[1.0, 1.0], [1.0, 1.0]];
        assert!(Ldl::new(&s, &[1.0, 1.0]).is_none());
    }
}
