//! Allocation-free kernels of the filter on the 15 × 15 covariance, written
//! on plain arrays so that they exploit the structure of `F` and `H` and
//! compile to tight loops.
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
    // M = F P: rows ω and motors (the parameter rows are those of P). With P
    // symmetric, row k of P is its (contiguous) column k.
    let o = &jac.omega_omega;
    let mut m_w = [[zero; N]; 3];
    for w in 0..3 {
        let mut row = [zero; N];
        for v in 0..3 {
            let c = o[(w, v)];
            let src = &p[W + v];
            for j in 0..N {
                row[j] += c * src[j];
            }
        }
        for k in 0..N - 3 {
            let c = a[w][k];
            let src = &p[3 + k];
            for j in 0..N {
                row[j] += c * src[j];
            }
        }
        m_w[w] = row;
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
    for i in 0..N {
        let c = h[i];
        let src = &p[i];
        for j in 0..N {
            hp[3][j] += c * src[j];
        }
    }
    let mut s = Matrix4::zeros();
    for a in 0..4 {
        for b in 0..3 {
            s[(a, b)] = hp[a][W + b];
        }
        let mut v = S::zero();
        for j in 0..N {
            v += hp[a][j] * h[j];
        }
        s[(a, 3)] = v;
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
    let mut kt = [[S::zero(); N]; 4];
    for m in 0..4 {
        for n in 0..4 {
            let c = s_inv[(m, n)];
            for j in 0..N {
                kt[m][j] += c * inn.hp[n][j];
            }
        }
    }
    kt
}

/// The Joseph-form covariance update
/// `(I − K H) P (I − K H)ᵀ + K R Kᵀ = P − K (H P) − (K (H P))ᵀ + K S Kᵀ`,
/// grouped as `P − K E − (K H P)ᵀ` with `E = H P − S Kᵀ` (distributivity;
/// `E` is the residual of the gain equation, zero in exact arithmetic), about
/// 1000 multiply-adds in vectorisable loops on the upper triangle, mirrored
/// (exactly symmetric).
pub(crate) fn joseph<S: Real>(p: &Sym<S>, inn: &Innovation<S>, kt: &[[S; N]; 4], out: &mut Sym<S>) {
    let hp = &inn.hp;
    let mut e = *hp;
    for m in 0..4 {
        for n in 0..4 {
            let c = inn.s[(m, n)];
            for j in 0..N {
                e[m][j] -= c * kt[n][j];
            }
        }
    }
    // Row i of the result (stored as column i: the result is symmetric), from
    // the diagonal on; the lower part is the mirror image.
    for i in 0..N {
        let k_i = [kt[0][i], kt[1][i], kt[2][i], kt[3][i]];
        let hp_i = [hp[0][i], hp[1][i], hp[2][i], hp[3][i]];
        let (src, row) = (&p[i], &mut out[i]);
        for j in i..N {
            let mut v = src[j];
            for m in 0..4 {
                v -= k_i[m] * e[m][j] + kt[m][j] * hp_i[m];
            }
            row[j] = v;
        }
    }
    for i in 0..N {
        for j in (i + 1)..N {
            out[j][i] = out[i][j];
        }
    }
}

/// The cheap checks of every step, in one pass over the columns: every
/// element finite, every variance positive, every correlation
/// `P_ij / √(P_ii P_jj)` within `±(1 + 1e-9)` (every 2 × 2 principal minor
/// non-negative; `1 + 64 ε` in `f32`, [`Real::tolerance`]). No early exit,
/// so the loops vectorise.
pub(crate) fn cheap_check<S: Real>(a: &Sym<S>) -> Result<(), crate::error::Divergence> {
    use crate::error::Divergence;
    let mut diag = [S::zero(); N];
    for i in 0..N {
        diag[i] = a[i][i];
    }
    // Per-row flags (independent lanes, no early exit, so the loops vectorise).
    let mut non_finite = [false; N];
    let mut correlation = [false; N];
    for j in 0..N {
        let col = &a[j];
        let dj = diag[j] * (S::one() + S::tolerance(1e-9));
        for i in 0..N {
            let c = col[i];
            non_finite[i] |= !c.is_finite();
            correlation[i] |= c * c > diag[i] * dj;
        }
    }
    if non_finite.iter().any(|b| *b) {
        Err(Divergence::NonFinite)
    } else if diag.iter().any(|d| *d <= S::zero()) {
        Err(Divergence::NonPositiveVariance)
    } else if correlation.iter().any(|b| *b) {
        Err(Divergence::Correlation)
    } else {
        Ok(())
    }
}
