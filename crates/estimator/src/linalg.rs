//! Allocation-free kernels of the filter on the 15 × 15 covariance, written
//! on plain arrays so that they exploit the structure of `F` and `H` and
//! compile to tight loops: every inner product runs along a contiguous column
//! (the covariance is symmetric, so a column is a row), with its terms
//! spelled out, so that even a size-optimised build for a microcontroller
//! keeps the operands in registers (`docs/benchmarks.md`, "Onboard").
//!
//! Storage is nalgebra's column-major `[[S; 15]; 15]` (`a[column][row]`);
//! every matrix handled here is symmetric, so `a[i][j]` reads either way.
//! The scalar `S` is the filter's (`f64` by default, `f32` onboard).

// Index loops mirror the formulas (and the blocks of F and H) one to one.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Cholesky, Matrix4, U4, Vector4};
use quadcart_core::Real;

use crate::model::Transition;
use crate::parameters::{STATE_DIM, index};

/// A symmetric 15 × 15 matrix as arrays.
pub(crate) type Sym<S> = [[S; STATE_DIM]; STATE_DIM];

const N: usize = STATE_DIM;
const W: usize = index::OMEGA;
const U: usize = index::MOTOR;
const TAU: usize = index::LN_TIME_CONSTANT;

/// `F P Fᵀ` by blocks, with `F = [[Ω, A_u, A_θ], [0, D, g e_τᵀ], [0, 0, I]]`
/// (`ω`, motors, parameters): the parameter block of `P` is unchanged, the
/// motor rows are a diagonal scaling plus the `ln τ` row, and only the three
/// `ω` rows need the dense `∂ω/∂(u, θ)` block. About 800 multiply-adds
/// instead of the 6750 of two dense products.
pub(crate) fn propagate<S: Real>(p: &Sym<S>, jac: &Transition<S>, out: &mut Sym<S>) {
    let zero = S::zero();
    // A = ∂ω_k/∂x_{k−1} on the states 3..15.
    let mut a = [[zero; N - 3]; 3];
    for (w, row) in a.iter_mut().enumerate() {
        for k in 0..4 {
            row[k] = jac.omega_motor[(w, k)];
        }
        for k in 0..8 {
            row[4 + k] = jac.omega_parameters[(w, k)];
        }
    }
    let d = jac.motor_motor;
    let g = jac.motor_time_constant;
    // M = F P: rows ω and motors (the parameter rows are those of P). Row w
    // of F over all 15 states is [Ω_w, A_w]; with P symmetric, (F P)_wj is
    // that row against P's (contiguous) column j.
    let o = &jac.omega_omega;
    let f: [[S; N]; 3] = core::array::from_fn(|w| {
        core::array::from_fn(|k| if k < 3 { o[(w, k)] } else { a[w][k - 3] })
    });
    let mut m_w = [[zero; N]; 3];
    for j in 0..N {
        let [x, y, z] = dot3(&f, &p[j]);
        m_w[0][j] = x;
        m_w[1][j] = y;
        m_w[2][j] = z;
    }
    let mut m_u = [[zero; N]; 4];
    for i in 0..4 {
        let (pu, pt) = (&p[U + i], &p[TAU]);
        for j in 0..N {
            m_u[i][j] = d[i] * pu[j] + g[i] * pt[j];
        }
    }
    // P' = M Fᵀ, filled symmetrically; the parameter block is that of P.
    for t in index::PARAMETERS..N {
        out[t][index::PARAMETERS..].copy_from_slice(&p[t][index::PARAMETERS..]);
        for w in 0..3 {
            out[t][W + w] = m_w[w][t];
            out[W + w][t] = m_w[w][t];
        }
        for i in 0..4 {
            out[t][U + i] = m_u[i][t];
            out[U + i][t] = m_u[i][t];
        }
    }
    for i in 0..4 {
        for j in 0..4 {
            out[U + j][U + i] = d[j] * m_u[i][U + j] + g[j] * m_u[i][TAU];
        }
        for w in 0..3 {
            let v = d[i] * m_w[w][U + i] + g[i] * m_w[w][TAU];
            out[U + i][W + w] = v;
            out[W + w][U + i] = v;
        }
    }
    for w in 0..3 {
        for v in 0..3 {
            let mut s = zero;
            for u in 0..3 {
                s += o[(v, u)] * m_w[w][W + u];
            }
            for k in 0..N - 3 {
                s += a[v][k] * m_w[w][3 + k];
            }
            out[W + v][W + w] = s;
        }
    }
    // Only the ω and motor diagonal blocks are not symmetric by construction.
    for (lo, n) in [(W, 3), (U, 4)] {
        for i in lo..lo + n {
            for j in (i + 1)..lo + n {
                let m = S::lit(0.5) * (out[i][j] + out[j][i]);
                out[i][j] = m;
                out[j][i] = m;
            }
        }
    }
}

/// `[f₀ · c, f₁ · c, f₂ · c]`: three rows against one column, which is
/// loaded once.
fn dot3<S: Real>(f: &[[S; N]; 3], c: &[S; N]) -> [S; 3] {
    let mut acc = [S::zero(); 3];
    for i in 0..N {
        let v = c[i];
        acc[0] += f[0][i] * v;
        acc[1] += f[1][i] * v;
        acc[2] += f[2][i] * v;
    }
    acc
}

/// `a · b`, in three interleaved partial sums.
fn dot<S: Real>(a: &[S; N], b: &[S; N]) -> S {
    let mut acc = [S::zero(); 3];
    for k in 0..N / 3 {
        let i = 3 * k;
        acc[0] += a[i] * b[i];
        acc[1] += a[i + 1] * b[i + 1];
        acc[2] += a[i + 2] * b[i + 2];
    }
    acc[0] + acc[1] + acc[2]
}

/// `m v` for the 4 × 4 `m`.
fn times4<S: Real>(m: &Matrix4<S>, v: [S; 4]) -> [S; 4] {
    core::array::from_fn(|r| {
        m[(r, 0)] * v[0] + m[(r, 1)] * v[1] + m[(r, 2)] * v[2] + m[(r, 3)] * v[3]
    })
}

/// The measurement update's linear algebra for `H = [[I₃, 0], [h]]`.
pub(crate) struct Innovation<S: Real> {
    /// `H P` by rows.
    pub hp: [[S; N]; 4],
    /// `S = H P Hᵀ + R`.
    pub s: Matrix4<S>,
    /// `S = L Lᵀ`.
    pub cholesky: Cholesky<S, U4>,
}

impl<S: Real> Innovation<S> {
    /// `L⁻¹ v`, whose squared norm is `vᵀ S⁻¹ v`.
    pub fn whiten(&self, v: &Vector4<S>) -> Vector4<S> {
        self.cholesky.l_dirty().solve_lower_triangular_unchecked(v)
    }
}

/// `H P`, `S` and its Cholesky factor; `None` if `S` is not positive definite
/// (or a pivot is infinite).
pub(crate) fn innovation<S: Real>(p: &Sym<S>, h: &[S; N], r: &Vector4<S>) -> Option<Innovation<S>> {
    // Rows of P are its columns (symmetric).
    let mut hp = [p[W], p[W + 1], p[W + 2], [S::zero(); N]];
    for j in 0..N {
        hp[3][j] = dot(h, &p[j]);
    }
    let mut s = Matrix4::zeros();
    for a in 0..4 {
        for b in 0..3 {
            s[(a, b)] = hp[a][W + b];
        }
        s[(a, 3)] = dot(&hp[a], h);
    }
    // Symmetric by construction up to rounding: use the upper triangle.
    for a in 0..4 {
        for b in 0..a {
            s[(a, b)] = s[(b, a)];
        }
        s[(a, a)] += r[a];
    }
    // nalgebra accepts an infinite pivot (from an overflowing `P⁻`), which
    // is divergence here.
    let cholesky = Cholesky::new(s)?;
    if !cholesky.l_dirty().diagonal().iter().all(|d| d.is_finite()) {
        return None;
    }
    Some(Innovation { hp, s, cholesky })
}

/// The gain `Kᵀ = S⁻¹ H P` (4 × 15, by rows).
pub(crate) fn gain<S: Real>(inn: &Innovation<S>) -> [[S; N]; 4] {
    // `S⁻¹ = L⁻ᵀ L⁻¹` as `L⁻¹` times its transpose: nalgebra's
    // `Cholesky::inverse` (two triangular solves) rounds otherwise and
    // changes every later step of the default simulation.
    let l_inv = inn
        .cholesky
        .l_dirty()
        .solve_lower_triangular_unchecked(&Matrix4::identity());
    let s_inv = l_inv.transpose() * l_inv;
    times_columns(&s_inv, &inn.hp)
}

/// `m x` for the 4 × 4 `m` and the 4 × 15 `x` (by rows), a column at a time.
fn times_columns<S: Real>(m: &Matrix4<S>, x: &[[S; N]; 4]) -> [[S; N]; 4] {
    let mut out = [[S::zero(); N]; 4];
    for j in 0..N {
        let column = times4(m, [x[0][j], x[1][j], x[2][j], x[3][j]]);
        for (row, v) in out.iter_mut().zip(column) {
            row[j] = v;
        }
    }
    out
}

/// The Joseph-form covariance update
/// `(I − K H) P (I − K H)ᵀ + K R Kᵀ = P − K (H P) − (K (H P))ᵀ + K S Kᵀ`,
/// grouped as `P − K E − (K H P)ᵀ` with `E = H P − S Kᵀ` (distributivity;
/// `E` is the residual of the gain equation, zero in exact arithmetic), about
/// 1000 multiply-adds in vectorisable loops on the upper triangle, mirrored
/// (exactly symmetric).
pub(crate) fn joseph<S: Real>(p: &Sym<S>, inn: &Innovation<S>, kt: &[[S; N]; 4], out: &mut Sym<S>) {
    let hp = &inn.hp;
    let skt = times_columns(&inn.s, kt);
    let mut e = *hp;
    for (row, sk) in e.iter_mut().zip(&skt) {
        for (v, d) in row.iter_mut().zip(sk) {
            *v -= *d;
        }
    }
    // Row i of the result (stored as column i: the result is symmetric), from
    // the diagonal on; the lower part is the mirror image.
    let ([k0, k1, k2, k3], [e0, e1, e2, e3]) = (kt, &e);
    for i in 0..N {
        let k = [k0[i], k1[i], k2[i], k3[i]];
        let h = [hp[0][i], hp[1][i], hp[2][i], hp[3][i]];
        let (src, row) = (&p[i], &mut out[i]);
        for j in i..N {
            let ke = k[0] * e0[j] + k[1] * e1[j] + k[2] * e2[j] + k[3] * e3[j];
            let kh = k0[j] * h[0] + k1[j] * h[1] + k2[j] * h[2] + k3[j] * h[3];
            row[j] = src[j] - (ke + kh);
        }
    }
    for i in 0..N {
        for j in (i + 1)..N {
            out[j][i] = out[i][j];
        }
    }
}

/// The covariance update of the optimal gain `Kᵀ = S⁻¹ H P` ([`gain`]):
/// `P − K (H P)`, on the upper triangle and mirrored (exactly symmetric),
/// about 500 multiply-adds. It is the Joseph form in exact arithmetic (its
/// `K E` term is zero with `E = H P − S Kᵀ`); in floating point the two differ
/// by the rounding of the gain, to first order here and to second order in
/// [`joseph`], which is what any other gain needs.
pub(crate) fn optimal_update<S: Real>(
    p: &Sym<S>,
    inn: &Innovation<S>,
    kt: &[[S; N]; 4],
    out: &mut Sym<S>,
) {
    let [h0, h1, h2, h3] = &inn.hp;
    for i in 0..N {
        let k = [kt[0][i], kt[1][i], kt[2][i], kt[3][i]];
        let element =
            |j: usize| p[i][j] - (k[0] * h0[j] + k[1] * h1[j] + k[2] * h2[j] + k[3] * h3[j]);
        // Row i from the diagonal on: its first element alone when an odd
        // number remain, then pairs of neighbours (which vectorise).
        let start = i + (N - i) % 2;
        if start > i {
            out[i][i] = element(i);
        }
        let (rows, _) = out[i][start..].as_chunks_mut::<2>();
        for (pair, j) in rows.iter_mut().zip((start..N).step_by(2)) {
            *pair = [element(j), element(j + 1)];
        }
    }
    for i in 0..N {
        for j in (i + 1)..N {
            out[j][i] = out[i][j];
        }
    }
}

/// The cheap checks of every step, in one pass over the upper triangle (the
/// covariance is symmetric bit for bit, [`propagate`] and [`joseph`] fill it
/// so): every element finite, every variance positive, every correlation
/// `P_ij / √(P_ii P_jj)` within `±(1 + 1e-9)` (every 2 × 2 principal minor
/// non-negative; `1 + 64 ε` in `f32`, [`Real::tolerance`]). No early exit and
/// no branch per element: `0 · c` is NaN exactly for a non-finite `c`, so one
/// sum of them tells, and the correlation's excess is a running maximum.
pub(crate) fn cheap_check<S: Real>(a: &Sym<S>) -> Result<(), crate::error::Divergence> {
    use crate::error::Divergence;
    let zero = S::zero();
    let diag: [S; N] = core::array::from_fn(|i| a[i][i]);
    let slack = S::one() + S::tolerance(1e-9);
    let (mut not_finite, mut excess) = (zero, zero);
    for j in 0..N {
        let (col, dj) = (&a[j], diag[j] * slack);
        for i in 0..=j {
            let c = col[i];
            not_finite += zero * c;
            let e = c * c - diag[i] * dj;
            excess = if e > excess { e } else { excess };
        }
    }
    if not_finite.is_nan() {
        Err(Divergence::NonFinite)
    } else if diag.iter().any(|d| *d <= zero) {
        Err(Divergence::NonPositiveVariance)
    } else if excess > zero {
        Err(Divergence::Correlation)
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    //! The kernels against the dense products they stand for, and the cheap
    //! check's verdicts.
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use nalgebra::{SMatrix, Vector4};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::{Sym, cheap_check, gain, innovation, joseph, optimal_update, propagate};
    use crate::error::Divergence;
    use crate::model::Transition;
    use crate::parameters::STATE_DIM as N;

    type Dense = SMatrix<f64, N, N>;

    fn random_spd(rng: &mut ChaCha8Rng) -> Dense {
        let a = Dense::from_fn(|_, _| rng.random_range(-1.0..1.0));
        a * a.transpose() + Dense::identity() * 0.1
    }

    fn sym(d: &Dense) -> Sym<f64> {
        d.data.0
    }

    fn worst(a: &Sym<f64>, b: &Dense) -> f64 {
        let scale = b.abs().max();
        (Dense::from_data(nalgebra::ArrayStorage(*a)) - b)
            .abs()
            .max()
            / scale
    }

    #[test]
    fn propagate_is_f_p_f_transposed_and_symmetric() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        for _ in 0..20 {
            let p = random_spd(&mut rng);
            let mut r = || rng.random_range(-2.0..2.0);
            let jac = Transition {
                omega_omega: SMatrix::from_fn(|_, _| r()),
                omega_motor: SMatrix::from_fn(|_, _| r()),
                omega_parameters: SMatrix::from_fn(|_, _| r()),
                motor_motor: Vector4::from_fn(|_, _| r()),
                motor_time_constant: Vector4::from_fn(|_, _| r()),
            };
            let f = jac.dense();
            let mut out = [[0.0; N]; N];
            propagate(&sym(&p), &jac, &mut out);
            assert!(worst(&out, &(f * p * f.transpose())) < 1e-14);
            assert!((0..N).all(|i| (0..N).all(|j| out[i][j] == out[j][i])));
        }
    }

    #[test]
    fn the_joseph_kernels_are_the_dense_joseph_form_and_symmetric() {
        let mut rng = ChaCha8Rng::seed_from_u64(18);
        for _ in 0..20 {
            let p = random_spd(&mut rng);
            let h_row: [f64; N] = core::array::from_fn(|_| rng.random_range(-3.0..3.0));
            let r = Vector4::from_fn(|_, _| rng.random_range(0.01..1.0));
            let mut h = SMatrix::<f64, 4, N>::zeros();
            for i in 0..3 {
                h[(i, i)] = 1.0;
            }
            for (j, v) in h_row.iter().enumerate() {
                h[(3, j)] = *v;
            }
            let inn = innovation(&sym(&p), &h_row, &r).unwrap();
            let s = h * p * h.transpose() + nalgebra::Matrix4::from_diagonal(&r);
            assert!((inn.s - s).abs().max() < 1e-12 * s.abs().max());
            let kt = gain(&inn);
            let k = p * h.transpose() * s.try_inverse().unwrap();
            let kt_dense = SMatrix::<f64, 4, N>::from_fn(|m, j| kt[m][j]);
            assert!((kt_dense - k.transpose()).abs().max() < 1e-10 * k.abs().max());
            let mut out = [[0.0; N]; N];
            joseph(&sym(&p), &inn, &kt, &mut out);
            let i_kh = Dense::identity() - k * h;
            let dense = i_kh * p * i_kh.transpose()
                + k * nalgebra::Matrix4::from_diagonal(&r) * k.transpose();
            assert!(worst(&out, &dense) < 1e-10);
            assert!((0..N).all(|i| (0..N).all(|j| out[i][j] == out[j][i])));
            // The optimal gain's short form is the same update.
            let mut short = [[0.0; N]; N];
            optimal_update(&sym(&p), &inn, &kt, &mut short);
            assert!(worst(&short, &dense) < 1e-10);
            assert!(worst(&short, &Dense::from_data(nalgebra::ArrayStorage(out))) < 1e-12);
            assert!((0..N).all(|i| (0..N).all(|j| short[i][j] == short[j][i])));
        }
    }

    #[test]
    fn the_cheap_check_tells_non_finite_non_positive_and_over_correlated() {
        let mut rng = ChaCha8Rng::seed_from_u64(19);
        let p = sym(&random_spd(&mut rng));
        assert_eq!(cheap_check(&p), Ok(()));
        // Fully correlated (rank one) is still a covariance.
        let v: [f64; N] = core::array::from_fn(|i| 1.0 + i as f64);
        let rank_one: Sym<f64> = core::array::from_fn(|j| core::array::from_fn(|i| v[i] * v[j]));
        assert_eq!(cheap_check(&rank_one), Ok(()));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut q = p;
            (q[9][4], q[4][9]) = (bad, bad);
            assert_eq!(cheap_check(&q), Err(Divergence::NonFinite));
        }
        let mut q = p;
        q[6][6] = 0.0;
        assert_eq!(cheap_check(&q), Err(Divergence::NonPositiveVariance));
        let mut q = p;
        let c = 1.001 * (p[2][2] * p[11][11]).sqrt();
        (q[11][2], q[2][11]) = (c, c);
        assert_eq!(cheap_check(&q), Err(Divergence::Correlation));
        let mut single: Sym<f32> =
            core::array::from_fn(|j| core::array::from_fn(|i| p[j][i] as f32));
        assert_eq!(cheap_check(&single), Ok(()));
        single[3][3] = -1.0;
        assert_eq!(cheap_check(&single), Err(Divergence::NonPositiveVariance));
    }

    #[test]
    fn the_short_form_by_pairs_is_the_elementwise_update_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(20);
        for _ in 0..50 {
            let p = sym(&random_spd(&mut rng));
            let h: [f64; N] = core::array::from_fn(|_| rng.random_range(-3.0..3.0));
            let inn = innovation(&p, &h, &Vector4::repeat(0.5)).unwrap();
            let kt = gain(&inn);
            let mut short = [[0.0; N]; N];
            optimal_update(&p, &inn, &kt, &mut short);
            for i in 0..N {
                for j in i..N {
                    let k = [kt[0][i], kt[1][i], kt[2][i], kt[3][i]];
                    let hp = &inn.hp;
                    let v = p[i][j]
                        - (k[0] * hp[0][j] + k[1] * hp[1][j] + k[2] * hp[2][j] + k[3] * hp[3][j]);
                    assert_eq!(short[i][j].to_bits(), v.to_bits());
                    assert_eq!(short[j][i].to_bits(), v.to_bits());
                }
            }
        }
    }
}
