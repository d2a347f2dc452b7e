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
//! [`polynomial::hermite_to_power`] and [`polynomial::hessian`] give for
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

use std::sync::OnceLock;

use nalgebra::{SMatrix, SVector, Vector3};
use quadcart_core::error::Sig;

use crate::polynomial;
use crate::request::{MAX_DEGREE, MAX_DERIVATIVE, check_duration};
use crate::scaling::Scaling;
use crate::{PlanError, PlanRequest, Trajectory};

/// Largest allowed ratio of a segment's `Σ|c̃ⱼ|` (scaled `τ`-coefficients) to the
/// spread of the waypoints: beyond it, evaluating the polynomial at the end of
/// the segment could miss the waypoint by more than about `1e-9` of the spread
/// (and the optimum flies a million times farther than the waypoints reach).
pub const MAX_SWING: f64 = 1e6;

/// The Cholesky sweep is used while the longest segment is at most this many
/// times the shortest (index `k − 1`); beyond, the QR sweep. Measured against
/// exact rational solves, the Cholesky sweep keeps the knot derivatives to
/// `1e-10` relative up to these ratios (`k ≤ 2` is diagonally dominant).
const CHOLESKY_MAX_RATIO: [f64; MAX_DERIVATIVE] =
    [f64::INFINITY, f64::INFINITY, 100.0, 10.0, 3.0, 1.5];

/// A Cholesky pivot below this fraction of the assembled diagonal means the
/// elimination cancelled more than ten digits: the QR sweep takes over.
const PIVOT_TOLERANCE: f64 = 1e-10;

/// The QR sweep refuses when a diagonal entry of its factor falls below this
/// fraction of its column's norm (index `k − 1`). Measured against exact
/// rational solves, the relative error of the knot derivatives is about `C_k / q`
/// for the smallest such ratio `q`, with `C_k ≈ 1e-13, 2e-12, 2e-11, 3e-10` for
/// `k ≤ 3, 4, 5, 6`; these bounds keep it to about `1e-6`.
const QR_TOLERANCE: [f64; MAX_DERIVATIVE] = [1e-7, 1e-7, 1e-7, 3e-6, 3e-5, 5e-4];

/// Most Hermite parameters of a segment, `2k` for `k = 6`.
const MAX_PARAMETERS: usize = 2 * MAX_DERIVATIVE;

/// The constants for one `k`, computed once (they depend on nothing else).
#[derive(Debug)]
struct Constants {
    /// `G`, `2k × 2k` row-major: the cost on `[0, 1]` of the Hermite parameters.
    gram: Vec<f64>,
    /// `M`, `2k × 2k` row-major: ascending `τ`-coefficients `c = M z` of the
    /// degree-`(2k−1)` polynomial with Hermite data `z`.
    to_power: Vec<f64>,
    /// `k × 2k` row-major: `√w_q x⁽ᵏ⁾(τ_q)` for Hermite data `z`, at the
    /// Gauss-Legendre nodes of `[0, 1]`; the cost is the squared norm.
    kth_at_nodes: Vec<f64>,
}

impl Constants {
    fn new(k: usize) -> Self {
        let h = 2 * k;
        let basis = hermite_basis(k);
        // Column a of M is the basis polynomial of Hermite parameter a, whose
        // derivative order is r = a mod k; `basis` holds r! times it.
        let order_factorial = |a: usize| polynomial::falling(a % k, a % k);
        let mut to_power = vec![0.0; h * h];
        for (a, p) in basis.iter().enumerate() {
            for (j, c) in p.iter().enumerate() {
                to_power[j * h + a] = *c as f64 / order_factorial(a);
            }
        }
        // k-th derivatives, still integer: d_i = p_{i+k} (i+k)!/i!.
        let kth: Vec<Vec<i128>> = basis
            .iter()
            .map(|p| {
                (k..h)
                    .map(|j| p[j] * polynomial::falling(j, k) as i128)
                    .collect()
            })
            .collect();
        // G_ab = ∫₀¹ h_a⁽ᵏ⁾ h_b⁽ᵏ⁾ dτ, exactly: Σ_ij d_i e_j / (i + j + 1) over the
        // common denominator lcm(1, …, 2k − 1).
        let denominator = (1..h as i128).fold(1_i128, |l, i| l / gcd(l, i) * i);
        let mut gram = vec![0.0; h * h];
        for a in 0..h {
            for b in 0..h {
                let mut numerator = 0_i128;
                for (i, x) in kth[a].iter().enumerate() {
                    for (j, y) in kth[b].iter().enumerate() {
                        numerator += x * y * (denominator / (i + j + 1) as i128);
                    }
                }
                gram[a * h + b] = numerator as f64
                    / (denominator as f64 * order_factorial(a) * order_factorial(b));
            }
        }
        let (nodes, weights) = gauss_legendre(k);
        let mut kth_at_nodes = vec![0.0; k * h];
        for q in 0..k {
            for a in 0..h {
                let value = kth[a]
                    .iter()
                    .rev()
                    .fold(0.0, |acc, c| acc * nodes[q] + *c as f64);
                kth_at_nodes[q * h + a] = weights[q].sqrt() * value / order_factorial(a);
            }
        }
        Self {
            gram,
            to_power,
            kth_at_nodes,
        }
    }
}

fn gcd(a: i128, b: i128) -> i128 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// The `2k` Hermite basis polynomials of degree `2k − 1` on `[0, 1]`, each times
/// `r!` (`r` its derivative order) so that the coefficients are integers, in the
/// parameter order `[x(0), …, x⁽ᵏ⁻¹⁾(0), x(1), …, x⁽ᵏ⁻¹⁾(1)]`.
///
/// Closed form: `r! h₀,ᵣ(τ) = τʳ (1 − τ)ᵏ Σ_{s<k−r} C(k−1+s, s) τˢ` (the truncated
/// series of `(1 − τ)⁻ᵏ` makes the derivatives `0..k−1` at 0 those of `τʳ`, the
/// factor `(1 − τ)ᵏ` clears them at 1) and `h₁,ᵣ(τ) = (−1)ʳ h₀,ᵣ(1 − τ)`. This is
/// the matrix of [`polynomial::hermite_to_power`] for `n = 2k − 1`, without the
/// rounding of a numerical inverse: that inverse (and `Mᵀ H M` after it) loses
/// up to `1e-10` relative for `k = 6`, which the ill-conditioned derivative
/// blocks (condition `~1e9` for `k = 6`) would amplify to visible errors.
fn hermite_basis(k: usize) -> Vec<Vec<i128>> {
    let h = 2 * k;
    let binomial = |n: usize, r: usize| polynomial::binomial(n, r) as i128;
    let mut at_zero = Vec::with_capacity(k);
    for r in 0..k {
        let mut p = vec![0_i128; h];
        // τʳ (1 − τ)ᵏ Σ_s C(k−1+s, s) τˢ
        for i in 0..=k {
            let sign = if i % 2 == 0 { 1 } else { -1 };
            for s in 0..(k - r) {
                p[r + i + s] += sign * binomial(k, i) * binomial(k - 1 + s, s);
            }
        }
        at_zero.push(p);
    }
    let mut basis = at_zero.clone();
    for (r, p) in at_zero.iter().enumerate() {
        // (−1)ʳ p(1 − τ) = (−1)ʳ Σ_j p_j Σ_i C(j, i) (−τ)ⁱ
        let mut q = vec![0_i128; h];
        for (j, c) in p.iter().enumerate() {
            for (i, slot) in q.iter_mut().enumerate().take(j + 1) {
                let sign = if (i + r) % 2 == 0 { 1 } else { -1 };
                *slot += sign * c * binomial(j, i);
            }
        }
        basis.push(q);
    }
    basis
}

/// The cached constants for `k` in `1..=MAX_DERIVATIVE` (checked by the callers).
fn constants(k: usize) -> &'static Constants {
    static CACHE: [OnceLock<Constants>; MAX_DERIVATIVE] =
        [const { OnceLock::new() }; MAX_DERIVATIVE];
    CACHE[k - 1].get_or_init(|| Constants::new(k))
}

/// The `k`-point Gauss-Legendre rule on `[0, 1]` (nodes, weights), by Newton
/// iteration on the Legendre polynomial `P_k`.
fn gauss_legendre(k: usize) -> (Vec<f64>, Vec<f64>) {
    let mut nodes = Vec::with_capacity(k);
    let mut weights = Vec::with_capacity(k);
    for i in 0..k {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (k as f64 + 0.5)).cos();
        let mut derivative = 1.0;
        for _ in 0..100 {
            let (mut before, mut current) = (1.0, x);
            for j in 2..=k {
                let next = ((2 * j - 1) as f64 * x * current - (j - 1) as f64 * before) / j as f64;
                before = current;
                current = next;
            }
            derivative = k as f64 * (x * current - before) / (x * x - 1.0);
            let step = current / derivative;
            x -= step;
            if step.abs() < 1e-16 {
                break;
            }
        }
        nodes.push(0.5 * (x + 1.0));
        weights.push(1.0 / ((1.0 - x * x) * derivative * derivative));
    }
    (nodes, weights)
}

/// Derivative conditions at one end in scaled units: which of derivatives
/// `1..=B` are fixed (the same for every axis of a batch) and their values.
#[derive(Debug, Clone, Copy)]
struct EndFix<const B: usize, const A: usize> {
    fixed: [bool; B],
    values: SMatrix<f64, B, A>,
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

/// Where the coefficients of a batch of axes go, and how to convert them.
struct Output<'a, const A: usize> {
    /// The whole coefficient buffer.
    coefficients: &'a mut [f64],
    /// Distance between the blocks of consecutive segments.
    segment_stride: usize,
    /// Offset of each axis' `n + 1` coefficients inside a segment's block.
    axis_offset: [usize; A],
    /// The axis of [`Scaling::origin`] for each axis of the batch.
    scaling_axis: [usize; A],
    /// Polynomial degree `n`.
    degree: usize,
    scaling: &'a Scaling,
}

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
        if B > 0 {
            // power[e] = t^(e − (2k − 3)), e = 0..=2B−2.
            let inverse = 1.0 / t;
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
            a_step: SVector::from_fn(|r, _| self.a_step[r] * power[r] / t),
            b_step: SVector::from_fn(|r, _| self.b_step[r] * power[r] / t),
        }
    }
}

/// A Cholesky factor `L Lᵀ` of a small SPD block.
#[derive(Clone, Copy)]
struct Cholesky<const B: usize> {
    l: SMatrix<f64, B, B>,
    inverse_diagonal: [f64; B],
}

impl<const B: usize> Cholesky<B> {
    #[inline]
    /// Factors `a`; `None` when a pivot is not above [`PIVOT_TOLERANCE`] times
    /// the corresponding entry of `reference` (the diagonal before cancellation).
    fn new(a: &SMatrix<f64, B, B>, reference: &SVector<f64, B>) -> Option<Self> {
        let mut l = SMatrix::<f64, B, B>::zeros();
        let mut inverse_diagonal = [0.0; B];
        for i in 0..B {
            for j in 0..=i {
                let mut s = a[(i, j)];
                for p in 0..j {
                    s -= l[(i, p)] * l[(j, p)];
                }
                if i == j {
                    if !(s > PIVOT_TOLERANCE * reference[i] && s.is_finite()) {
                        return None;
                    }
                    let root = s.sqrt();
                    l[(i, i)] = root;
                    inverse_diagonal[i] = 1.0 / root;
                } else {
                    l[(i, j)] = s * inverse_diagonal[j];
                }
            }
        }
        Some(Self {
            l,
            inverse_diagonal,
        })
    }

    /// `L⁻¹ rhs`.
    #[inline]
    fn forward<const C: usize>(&self, rhs: &SMatrix<f64, B, C>) -> SMatrix<f64, B, C> {
        let mut x = *rhs;
        for i in 0..B {
            for col in 0..C {
                let mut s = x[(i, col)];
                for p in 0..i {
                    s -= self.l[(i, p)] * x[(p, col)];
                }
                x[(i, col)] = s * self.inverse_diagonal[i];
            }
        }
        x
    }

    /// `L⁻ᵀ rhs`.
    #[inline]
    fn backward<const C: usize>(&self, rhs: &SMatrix<f64, B, C>) -> SMatrix<f64, B, C> {
        let mut x = *rhs;
        for i in (0..B).rev() {
            for col in 0..C {
                let mut s = x[(i, col)];
                for p in (i + 1)..B {
                    s -= self.l[(p, i)] * x[(p, col)];
                }
                x[(i, col)] = s * self.inverse_diagonal[i];
            }
        }
        x
    }

    /// `(L Lᵀ)⁻¹ rhs`.
    #[cfg(test)]
    fn solve<const C: usize>(&self, rhs: &SMatrix<f64, B, C>) -> SMatrix<f64, B, C> {
        self.backward(&self.forward(rhs))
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
/// `durations` are in seconds, `inverse_time = 1 / T₀`, `position(j)` is the
/// scaled position of knot `j`. Chooses the sweep: Cholesky on the normal
/// equations when the durations are close enough ([`CHOLESKY_MAX_RATIO`]) and
/// its pivots do not cancel, the square-root (QR) sweep otherwise.
fn solve_batch<const B: usize, const A: usize>(
    constants: &Constants,
    durations: &[f64],
    inverse_time: f64,
    position: impl Fn(usize) -> SVector<f64, A>,
    start: &EndFix<B, A>,
    end: &EndFix<B, A>,
    out: &mut Output<'_, A>,
) -> Result<f64, PlanError> {
    let (shortest, longest) = durations
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), t| {
            (lo.min(*t), hi.max(*t))
        });
    let knots = if longest <= CHOLESKY_MAX_RATIO[B] * shortest {
        cholesky_sweep(constants, durations, inverse_time, &position, start, end)
    } else {
        None
    };
    let knots = match knots {
        Some(knots) => knots,
        None => qr_sweep(constants, durations, inverse_time, &position, start, end)?,
    };
    write_segments(constants, durations, inverse_time, &position, &knots, out)
}

/// The block-tridiagonal normal equations by block Cholesky (block Thomas):
/// the fast sweep. `None` when a pivot cancels (see [`PIVOT_TOLERANCE`]).
fn cholesky_sweep<const B: usize, const A: usize>(
    constants: &Constants,
    durations: &[f64],
    inverse_time: f64,
    position: &impl Fn(usize) -> SVector<f64, A>,
    start: &EndFix<B, A>,
    end: &EndFix<B, A>,
) -> Option<Vec<SMatrix<f64, B, A>>> {
    let m = durations.len();
    let gram = GramBlocks::<B>::new(constants);
    // Forward sweep: W_j = D'_j⁻¹ U_j, y_j = D'_j⁻¹ r'_j.
    // Forward: L_j L_jᵀ = D_j − X_{j−1}ᵀ X_{j−1}, X_j = L_j⁻¹ U_j,
    // z_j = L_j⁻¹ (r_j − X_{j−1}ᵀ z_{j−1}).
    let mut factors: Vec<Cholesky<B>> = Vec::with_capacity(m + 1);
    let mut x_store: Vec<SMatrix<f64, B, B>> = Vec::with_capacity(m);
    let mut z_store: Vec<SMatrix<f64, B, A>> = Vec::with_capacity(m + 1);
    let mut carry_d = SMatrix::<f64, B, B>::zeros();
    let mut carry_r = SMatrix::<f64, B, A>::zeros();
    let mut carry_x = SMatrix::<f64, B, B>::zeros();
    let mut carry_z = SMatrix::<f64, B, A>::zeros();
    let mut p_prev = position(0);
    for j in 0..=m {
        let mut d = carry_d;
        let mut r = carry_r;
        let mut u = SMatrix::<f64, B, B>::zeros();
        let mut next_d = SMatrix::<f64, B, B>::zeros();
        let mut next_r = SMatrix::<f64, B, A>::zeros();
        if j < m {
            let blocks = gram.segment(durations[j] * inverse_time);
            let p_next = position(j + 1);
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
            d -= carry_x.transpose() * carry_x;
            r -= carry_x.transpose() * carry_z;
        }
        let factor = Cholesky::new(&d, &reference)?;
        carry_z = factor.forward(&r);
        z_store.push(carry_z);
        if j < m {
            carry_x = factor.forward(&u);
            x_store.push(carry_x);
        }
        factors.push(factor);
        carry_d = next_d;
        carry_r = next_r;
    }
    // Back: u_m = L_m⁻ᵀ z_m, u_j = L_j⁻ᵀ (z_j − X_j u_{j+1}) (in place of z).
    z_store[m] = factors[m].backward(&z_store[m]);
    for j in (0..m).rev() {
        let next = z_store[j + 1];
        z_store[j] = factors[j].backward(&(z_store[j] - x_store[j] * next));
    }
    restore_fixed_ends(&mut z_store, start, end);
    Some(z_store)
}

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

/// The same problem as [`cholesky_sweep`], as the least-squares problem
/// `min Σᵢ ‖Pᵢ uᵢ + Qᵢ uᵢ₊₁ + cᵢ‖²` (each segment's cost is the squared norm of
/// its k-th derivative at the Gauss nodes), solved by a sequential Householder QR
/// (square-root information form, heavy rows first as weighted least squares
/// needs). It never forms the normal matrix, so it loses only about half as
/// many digits: what disparate durations need, where a short segment between
/// long ones makes the normal equations cancel.
fn qr_sweep<const B: usize, const A: usize>(
    constants: &Constants,
    durations: &[f64],
    inverse_time: f64,
    position: &impl Fn(usize) -> SVector<f64, A>,
    start: &EndFix<B, A>,
    end: &EndFix<B, A>,
) -> Result<Vec<SMatrix<f64, B, A>>, PlanError> {
    let k = B + 1;
    let h = 2 * k;
    let m = durations.len();
    let mut kth = [[0.0; MAX_PARAMETERS]; MAX_DERIVATIVE];
    for (q, row) in kth.iter_mut().enumerate().take(k) {
        row[..h].copy_from_slice(&constants.kth_at_nodes[q * h..(q + 1) * h]);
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
    let mut p_prev = position(0);
    for i in 0..m {
        let last = i + 1 == m;
        let t = durations[i] * inverse_time;
        let p_next = position(i + 1);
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

/// Rebuilds every segment's coefficients from its Hermite data, converts them to
/// seconds into `out` (`c_j = L c̃_j / Tᵢʲ` plus the origin on `c_0`, as
/// [`Scaling::to_seconds`], with multiplications) and returns the scaled cost.
fn write_segments<const B: usize, const A: usize>(
    constants: &Constants,
    durations: &[f64],
    inverse_time: f64,
    position: &impl Fn(usize) -> SVector<f64, A>,
    knots: &[SMatrix<f64, B, A>],
    out: &mut Output<'_, A>,
) -> Result<f64, PlanError> {
    let k = B + 1;
    let h = 2 * k;
    let n1 = out.degree + 1;
    // Column `col` of the stacked map z ↦ [c̃_k … c̃_{2k−1}, √w_q x⁽ᵏ⁾(τ_q) …]: the
    // rows r < k of M are z_r / r! (the Taylor coefficients at 0), so only the
    // rows k..2k of M are needed, then the k-th derivative at the Gauss nodes.
    // Stored by column so that the products vectorise over the rows.
    let mut map = [[0.0; 2 * MAX_DERIVATIVE]; MAX_PARAMETERS];
    let mut inverse_factorial = [1.0; MAX_DERIVATIVE];
    for r in 0..k {
        for col in 0..h {
            map[col][r] = constants.to_power[(k + r) * h + col];
            map[col][k + r] = constants.kth_at_nodes[r * h + col];
        }
        inverse_factorial[r] = constants.to_power[r * h + r];
    }
    let length = out.scaling.length;
    let mut cost = 0.0;
    let mut p_a = position(0);
    for (i, &duration) in durations.iter().enumerate() {
        let p_b = position(i + 1);
        let t = duration * inverse_time;
        let mut powers = [1.0; MAX_DERIVATIVE];
        for r in 1..k {
            powers[r] = powers[r - 1] * t;
        }
        let cost_scale = 1.0 / (powers[k - 1] * powers[k - 1] * t);
        let inverse_duration = 1.0 / duration;
        let mut to_si = [0.0; MAX_PARAMETERS];
        to_si[0] = length;
        for j in 1..h {
            to_si[j] = to_si[j - 1] * inverse_duration;
        }
        let (u_a, u_b) = (&knots[i], &knots[i + 1]);
        // Hermite data in τ, z[axis][parameter].
        let mut z = [[0.0; MAX_PARAMETERS]; A];
        for a in 0..A {
            z[a][0] = p_a[a];
            z[a][k] = p_b[a];
            for c in 0..B {
                z[a][c + 1] = u_a[(c, a)] * powers[c + 1];
                z[a][k + c + 1] = u_b[(c, a)] * powers[c + 1];
            }
        }
        let mut mapped = [[0.0; 2 * MAX_DERIVATIVE]; A];
        for a in 0..A {
            let mut acc = [0.0; 2 * MAX_DERIVATIVE];
            for col in 0..h {
                let zc = z[a][col];
                for (sum, m) in acc.iter_mut().zip(&map[col]).take(h) {
                    *sum += m * zc;
                }
            }
            mapped[a] = acc;
        }
        let mut squares = 0.0;
        for a in 0..A {
            let start = i * out.segment_stride + out.axis_offset[a];
            let target = &mut out.coefficients[start..start + n1];
            let mut swing = 0.0;
            for r in 0..k {
                let low = z[a][r] * inverse_factorial[r];
                let upper = mapped[a][r];
                swing += low.abs() + upper.abs();
                target[r] = low * to_si[r];
                target[k + r] = upper * to_si[k + r];
                squares += mapped[a][k + r] * mapped[a][k + r];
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
    let mut coefficients = vec![0.0; m * 3 * n1];
    let scaled_cost = match k - 1 {
        0 => solve_request::<0>(request, durations, &scaling, &mut coefficients),
        1 => solve_request::<1>(request, durations, &scaling, &mut coefficients),
        2 => solve_request::<2>(request, durations, &scaling, &mut coefficients),
        3 => solve_request::<3>(request, durations, &scaling, &mut coefficients),
        4 => solve_request::<4>(request, durations, &scaling, &mut coefficients),
        _ => solve_request::<5>(request, durations, &scaling, &mut coefficients),
    }?;
    Trajectory::new(
        request.waypoints.clone(),
        durations.to_vec(),
        request.degree,
        k,
        coefficients,
        scaling.cost(scaled_cost, k),
        None,
    )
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

fn solve_request<const B: usize>(
    request: &PlanRequest,
    durations: &[f64],
    scaling: &Scaling,
    coefficients: &mut [f64],
) -> Result<f64, PlanError> {
    let constants = constants(B + 1);
    let n1 = request.degree + 1;
    let inverse_time = 1.0 / scaling.time;
    let waypoints = &request.waypoints;
    let pattern = |ends: &crate::EndConditions, axis: usize| -> [bool; B] {
        std::array::from_fn(|c| ends.get(c + 1, axis).is_some())
    };
    let shared = (1..3).all(|axis| {
        pattern(&request.start, axis) == pattern(&request.start, 0)
            && pattern(&request.end, axis) == pattern(&request.end, 0)
    });
    if shared {
        let axes = [0, 1, 2];
        let mut out = Output {
            coefficients,
            segment_stride: 3 * n1,
            axis_offset: [0, n1, 2 * n1],
            scaling_axis: axes,
            degree: request.degree,
            scaling,
        };
        solve_batch::<B, 3>(
            constants,
            durations,
            inverse_time,
            |j| scaling.position(&waypoints[j]),
            &end_fix(&request.start, axes, scaling),
            &end_fix(&request.end, axes, scaling),
            &mut out,
        )
    } else {
        let mut cost = 0.0;
        for axis in 0..3 {
            let mut out = Output {
                coefficients: &mut *coefficients,
                segment_stride: 3 * n1,
                axis_offset: [axis * n1],
                scaling_axis: [axis],
                degree: request.degree,
                scaling,
            };
            cost += solve_batch::<B, 1>(
                constants,
                durations,
                inverse_time,
                |j| {
                    SVector::<f64, 1>::new(
                        (waypoints[j][axis] - scaling.origin[axis]) / scaling.length,
                    )
                },
                &end_fix(&request.start, [axis], scaling),
                &end_fix(&request.end, [axis], scaling),
                &mut out,
            )?;
        }
        Ok(cost)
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
    let scaled_cost = match derivative - 1 {
        0 => solve_scalar_with::<0>(
            values,
            durations,
            degree,
            start,
            end,
            &scaling,
            &mut coefficients,
        ),
        1 => solve_scalar_with::<1>(
            values,
            durations,
            degree,
            start,
            end,
            &scaling,
            &mut coefficients,
        ),
        2 => solve_scalar_with::<2>(
            values,
            durations,
            degree,
            start,
            end,
            &scaling,
            &mut coefficients,
        ),
        3 => solve_scalar_with::<3>(
            values,
            durations,
            degree,
            start,
            end,
            &scaling,
            &mut coefficients,
        ),
        4 => solve_scalar_with::<4>(
            values,
            durations,
            degree,
            start,
            end,
            &scaling,
            &mut coefficients,
        ),
        _ => solve_scalar_with::<5>(
            values,
            durations,
            degree,
            start,
            end,
            &scaling,
            &mut coefficients,
        ),
    }?;
    let cost = scaling.cost(scaled_cost, derivative);
    if !cost.is_finite() || !coefficients.iter().all(|c| c.is_finite()) {
        return Err(PlanError::Singular {
            detail: "the solution is not finite".into(),
        });
    }
    Ok((coefficients, cost))
}

fn solve_scalar_with<const B: usize>(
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
    solve_batch::<B, 1>(
        constants(B + 1),
        durations,
        1.0 / scaling.time,
        |j| SVector::<f64, 1>::new((values[j] - scaling.origin[0]) / scaling.length),
        &fix(start),
        &fix(end),
        &mut out,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_rule_integrates_polynomials_of_degree_2k_minus_1() {
        for k in 1..=MAX_DERIVATIVE {
            let (x, w) = gauss_legendre(k);
            for p in 0..(2 * k) {
                let integral: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(p as i32)).sum();
                assert!(
                    (integral - 1.0 / (p + 1) as f64).abs() < 1e-14,
                    "k={k} p={p}"
                );
            }
        }
    }

    #[test]
    fn gram_matrix_is_the_factored_cost_and_translation_invariant() {
        for k in 1..=MAX_DERIVATIVE {
            let c = constants(k);
            let h = 2 * k;
            let scale = c.gram.iter().fold(0.0_f64, |a, g| a.max(g.abs()));
            for i in 0..h {
                for j in 0..h {
                    let factored: f64 = (0..k)
                        .map(|q| c.kth_at_nodes[q * h + i] * c.kth_at_nodes[q * h + j])
                        .sum();
                    assert!(
                        (factored - c.gram[i * h + j]).abs() < 1e-11 * scale,
                        "k={k}"
                    );
                }
                assert!(
                    (c.gram[i * h] + c.gram[i * h + k]).abs() < 1e-11 * scale,
                    "k={k}"
                );
            }
        }
    }

    #[test]
    fn exact_constants_match_the_numerical_hermite_map_and_hessian() {
        for k in 1..=MAX_DERIVATIVE {
            let h = 2 * k;
            let c = constants(k);
            let m = polynomial::hermite_to_power(h - 1, k);
            let g = m.transpose() * polynomial::hessian(h - 1, k) * &m;
            let (m_scale, g_scale) = (m.amax(), g.amax());
            for i in 0..h {
                for j in 0..h {
                    assert!(
                        (c.to_power[i * h + j] - m[(i, j)]).abs() < 1e-9 * m_scale,
                        "k={k}"
                    );
                    assert!(
                        (c.gram[i * h + j] - g[(i, j)]).abs() < 1e-8 * g_scale,
                        "k={k}"
                    );
                }
            }
        }
        // Two exact entries: k = 2, G = [[12, 6, −12, 6], …]; k = 4, G₀₀ = 100800.
        let c = constants(2);
        assert_eq!(&c.gram[..4], &[12.0, 6.0, -12.0, 6.0]);
        assert_eq!(constants(4).gram[0], 100_800.0);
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
        let position = |j: usize| positions[j];
        let chol = cholesky_sweep(constants, durations, 1.0, &position, &fix, &fix).unwrap();
        let qr = qr_sweep(constants, durations, 1.0, &position, &fix, &fix).unwrap();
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

    #[test]
    fn cholesky_solves_and_rejects_singular_blocks() {
        let a = SMatrix::<f64, 3, 3>::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
        let f = Cholesky::new(&a, &a.diagonal()).unwrap();
        let b = SMatrix::<f64, 3, 2>::new(1.0, 0.0, 2.0, 1.0, 3.0, -1.0);
        assert!((a * f.solve(&b) - b).norm() < 1e-14);
        let s = SMatrix::<f64, 2, 2>::new(1.0, 1.0, 1.0, 1.0);
        assert!(Cholesky::new(&s, &s.diagonal()).is_none());
    }
}
