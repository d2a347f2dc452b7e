//! Singular values of a small square matrix by one-sided (Hestenes) Jacobi
//! rotations, for the vehicle's checks: the principal moments of an inertia
//! (a positive definite matrix's singular values are its eigenvalues) and the
//! conditioning of the effectiveness matrix.
//!
//! Jacobi rotations find every singular value to about the rounding of the
//! largest, as nalgebra's `SymmetricEigen` and `SVD` do, in a few hundred
//! bytes of code instead of their 11 kB: a flight controller that adapts
//! re-validates its vehicle in flight, and has 128 kB of flash for everything
//! (`docs/onboard.md`).

use nalgebra::{SMatrix, SVector};

use crate::Real;

/// The most sweeps over all pairs of columns. Convergence is quadratic: a
/// 4 × 4 matrix reaches rounding in about six.
const MAX_SWEEPS: usize = 32;

/// The singular values of the `N × N` matrix `a`, in no particular order:
/// the column norms of `a V` once the rotations `V` have made its columns
/// orthogonal. All NaN if `a` has a non-finite entry.
///
/// The matrix is scaled by its largest entry first, so that neither squares
/// of huge entries overflow nor squares of tiny ones underflow.
///
/// ```
/// use nalgebra::Matrix2;
/// use quadcart_core::singular::singular_values;
///
/// // The singular values of [[3, 0], [4, 5]] are √45 and √5.
/// let mut sv = singular_values(&Matrix2::new(3.0, 0.0, 4.0, 5.0));
/// sv.as_mut_slice().sort_by(f64::total_cmp);
/// assert!((sv[0] - 5.0_f64.sqrt()).abs() < 1e-14);
/// assert!((sv[1] - 45.0_f64.sqrt()).abs() < 1e-14);
/// ```
#[must_use]
pub fn singular_values<S: Real, const N: usize>(a: &SMatrix<S, N, N>) -> SVector<S, N> {
    // The storage as a slice: nalgebra's strided iterator costs kilobytes of
    // code on a microcontroller.
    let entries = a.as_slice();
    if !entries.iter().all(|x| x.is_finite()) {
        return SVector::repeat(S::lit(f64::NAN));
    }
    let scale = entries.iter().fold(S::zero(), |m, x| m.max(x.abs()));
    if scale == S::zero() {
        return SVector::zeros();
    }
    let mut u = a / scale;
    for _ in 0..MAX_SWEEPS {
        let mut rotated = false;
        for p in 0..N {
            for q in p + 1..N {
                rotated |= rotate(&mut u, p, q);
            }
        }
        if !rotated {
            break;
        }
    }
    SVector::from_fn(|i, _| u.column(i).norm() * scale)
}

/// Rotates columns `p` and `q` of `u` in their plane so that they become
/// orthogonal; `false` if they already are, to rounding. Never inlined: the
/// sweeps' pairs would otherwise each get a copy (5 kB for a 4 × 4 matrix on
/// a Cortex-M4), and the checks that call it are not on a hot path.
#[inline(never)]
fn rotate<S: Real, const N: usize>(u: &mut SMatrix<S, N, N>, p: usize, q: usize) -> bool {
    let alpha = u.column(p).norm_squared();
    let beta = u.column(q).norm_squared();
    let gamma = u.column(p).dot(&u.column(q));
    // The columns are scaled to entries of at most 1, so these squares
    // cannot overflow (one that underflows only ends the rotations early).
    if gamma * gamma <= S::EPS * S::EPS * alpha * beta {
        return false;
    }
    // tan θ of the smaller of the two angles that zero the inner product,
    // `sign(ζ) / (|ζ| + √(1 + ζ²))`, which is `1 / 2ζ` to rounding where ζ²
    // would overflow.
    let zeta = (beta - alpha) / (gamma + gamma);
    let t = if zeta.abs() * S::EPS > S::one() {
        S::one() / (zeta + zeta)
    } else {
        let sign = if zeta < S::zero() {
            -S::one()
        } else {
            S::one()
        };
        sign / (zeta.abs() + (S::one() + zeta * zeta).sqrt())
    };
    let c = S::one() / (S::one() + t * t).sqrt();
    let s = c * t;
    for k in 0..N {
        let (x, y) = (u[(k, p)], u[(k, q)]);
        u[(k, p)] = c * x - s * y;
        u[(k, q)] = s * x + c * y;
    }
    true
}

#[cfg(test)]
mod tests {
    use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3};

    use super::*;

    fn sorted<const N: usize>(mut v: SVector<f64, N>) -> SVector<f64, N> {
        v.as_mut_slice().sort_by(f64::total_cmp);
        v
    }

    /// A deterministic pseudo-random matrix with entries in [-1, 1).
    fn matrix<const N: usize>(seed: u64) -> SMatrix<f64, N, N> {
        let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        SMatrix::from_fn(|_, _| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
    }

    #[test]
    fn agrees_with_nalgebras_svd() {
        for seed in 0..200 {
            let a: Matrix4<f64> = matrix(seed);
            let ours = sorted(singular_values(&a));
            let theirs = sorted(a.singular_values());
            assert!(
                (ours - theirs).amax() <= 1e-13 * theirs.max(),
                "seed {seed}: {ours} against {theirs}"
            );
        }
    }

    #[test]
    fn a_rotated_diagonal_gives_its_diagonal() {
        // U diag(d) Vᵀ with a spread of 1e12 between the largest and smallest.
        let u = Rotation3::from_euler_angles(0.3, -1.1, 2.0);
        let v = Rotation3::from_euler_angles(-0.7, 0.4, 0.9);
        let d = Vector3::new(2.0, 3e-6, 5e-12);
        let a = u.matrix() * Matrix3::from_diagonal(&d) * v.matrix().transpose();
        let sv = sorted(singular_values(&a));
        let expected = sorted(d);
        assert!((sv[2] - expected[2]).abs() <= 1e-14 * expected[2]);
        // The smaller ones to the rounding of the largest.
        assert!((sv[1] - expected[1]).abs() <= 1e-14 * expected[2]);
        assert!((sv[0] - expected[0]).abs() <= 1e-14 * expected[2]);
    }

    #[test]
    fn a_symmetric_positive_definite_matrix_gives_its_eigenvalues() {
        for seed in 0..50 {
            let b: Matrix3<f64> = matrix(seed);
            let m = b * b.transpose() + Matrix3::identity() * 0.1;
            let ours = sorted(singular_values(&m));
            let eigen = sorted(nalgebra::SymmetricEigen::new(m).eigenvalues);
            assert!((ours - eigen).amax() <= 1e-13 * eigen.max(), "seed {seed}");
        }
    }

    #[test]
    fn invariants_hold_the_frobenius_norm_and_determinant() {
        for seed in 0..50 {
            let a: Matrix4<f64> = matrix(1000 + seed);
            let sv = singular_values(&a);
            let frobenius = a.norm_squared();
            assert!((sv.norm_squared() - frobenius).abs() <= 1e-14 * frobenius);
            let det = a.determinant().abs();
            assert!((sv.product() - det).abs() <= 1e-12 * sv.max().powi(4));
        }
    }

    #[test]
    fn scale_does_not_overflow_or_underflow() {
        let a: Matrix3<f64> = matrix(7);
        let base = sorted(singular_values(&a));
        for scale in [1e150, 1e-150] {
            let sv = sorted(singular_values(&(a * scale)));
            assert!(((sv / scale) - base).amax() <= 1e-14 * base.max());
        }
        let a32: Matrix3<f32> = a.cast::<f32>() * 1e30;
        let sv32 = singular_values(&a32);
        assert!(sv32.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn f32_agrees_with_f64_to_its_rounding() {
        for seed in 0..50 {
            let a: Matrix4<f64> = matrix(2000 + seed);
            let sv64 = sorted(singular_values(&a));
            let sv32 = singular_values(&a.cast::<f32>()).map(f64::from);
            let sv32 = sorted(sv32);
            assert!((sv32 - sv64).amax() <= 1e-6 * sv64.max(), "seed {seed}");
        }
    }

    #[test]
    fn zero_rank_deficient_and_non_finite_matrices() {
        assert_eq!(singular_values(&Matrix3::<f64>::zeros()), Vector3::zeros());
        let mut rank2 = matrix::<3>(3);
        let col = rank2.column(0) + rank2.column(1) * 2.0;
        rank2.set_column(2, &col);
        let sv = sorted(singular_values(&rank2));
        assert!(sv[0] <= 1e-15 * sv[2]);
        let mut bad = Matrix3::<f64>::identity();
        bad[(1, 2)] = f64::INFINITY;
        assert!(singular_values(&bad).iter().all(|x| x.is_nan()));
        bad[(1, 2)] = f64::NAN;
        assert!(singular_values(&bad).iter().all(|x| x.is_nan()));
    }
}
