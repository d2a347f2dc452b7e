//! Polynomials in ascending powers: evaluation, the snap Hessian (4.9), and the
//! Bernstein form used by guaranteed corridors.
//!
//! Coefficients are `c[0] + c[1] x + … + c[n] xⁿ` (ascending, unlike the thesis'
//! descending `c = [c_n … c_0]`, which only reverses rows and columns of (4.9)).
//!
//! Evaluation ([`evaluate`], [`evaluate_derivatives`], [`falling`]) lives in
//! [`quadcart_core::polynomial`], re-exported here, so that the onboard
//! [`quadcart_core::reference::Reference`] evaluates with the same arithmetic.

use nalgebra::DMatrix;

pub use quadcart_core::polynomial::{evaluate, evaluate_derivatives, falling};

/// `H[i][j] = ∫₀¹ (dᵏ τⁱ/dτᵏ)(dᵏ τʲ/dτᵏ) dτ` for degree `n` (thesis (4.9) on
/// `[0, 1]`, ascending order): the cost of one segment in nondimensional time is
/// `cᵀ H c`, and in seconds `cᵀ H c / Tᵢ^(2k−1)` (erratum 8).
#[must_use]
pub fn hessian(degree: usize, k: usize) -> DMatrix<f64> {
    DMatrix::from_fn(degree + 1, degree + 1, |i, j| {
        if i < k || j < k {
            0.0
        } else {
            falling::<f64>(i, k) * falling::<f64>(j, k) / (i + j + 1 - 2 * k) as f64
        }
    })
}

/// The matrix `B` with `b = B a`: power coefficients `a` on `[0, 1]` to Bernstein
/// control points `b_i = Σ_{j≤i} C(i,j)/C(n,j) a_j`. Every value of the polynomial
/// on `[0, 1]` lies in the convex hull of its control points.
#[must_use]
pub fn power_to_bernstein(degree: usize) -> DMatrix<f64> {
    DMatrix::from_fn(degree + 1, degree + 1, |i, j| {
        if j > i {
            0.0
        } else {
            binomial(i, j) / binomial(degree, j)
        }
    })
}

/// The map from Hermite data to power coefficients on `[0, 1]` for degree `n ≥ 2k − 1`.
///
/// The parameter vector is `z = [x(0), x'(0), …, x⁽ᵏ⁻¹⁾(0), x(1), …, x⁽ᵏ⁻¹⁾(1), b₀, …, b_{n−2k}]`
/// (derivatives with respect to `τ`) and the polynomial is
/// `Σ hᵢ(τ) zᵢ + τᵏ (1 − τ)ᵏ Σⱼ bⱼ τʲ`, where the `hᵢ` are the degree-`2k−1`
/// Hermite basis polynomials. The returned `(n+1) × (n+1)` matrix `M` gives the
/// ascending coefficients `c = M z`. Every polynomial of degree `n` has exactly one
/// such `z`; the extra "bubble" terms vanish with their first `k − 1` derivatives
/// at both ends, so they never touch the equality constraints.
/// For `k ≥ 1` and `n ≥ 2k − 1` the endpoint matrix is always invertible.
#[must_use]
pub fn hermite_to_power(degree: usize, k: usize) -> DMatrix<f64> {
    let h = 2 * k;
    // Rows: derivative r of τʲ (j < 2k) at τ = 0 (rows 0..k) and τ = 1 (rows k..2k).
    let endpoint = DMatrix::from_fn(h, h, |row, j| {
        let (r, at_one) = if row < k {
            (row, false)
        } else {
            (row - k, true)
        };
        if at_one || j == r { falling(j, r) } else { 0.0 }
    });
    let inverse = endpoint
        .try_inverse()
        .unwrap_or_else(|| DMatrix::zeros(h, h));
    let mut m = DMatrix::zeros(degree + 1, degree + 1);
    m.view_mut((0, 0), (h, h)).copy_from(&inverse);
    // Bubble j: τ^(k+j) (1 − τ)^k = Σ_i C(k, i) (−1)^i τ^(k+j+i).
    for j in 0..(degree + 1 - h) {
        for i in 0..=k {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            m[(k + j + i, h + j)] += sign * binomial(k, i);
        }
    }
    m
}

/// The binomial coefficient `C(n, k)` as a float.
#[must_use]
pub fn binomial(n: usize, k: usize) -> f64 {
    if k > n {
        return 0.0;
    }
    falling::<f64>(n, k) / falling::<f64>(k, k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horner_derivatives_match_the_closed_form() {
        let c = [1.0, -2.0, 0.5, 3.0];
        let x: f64 = 0.7;
        assert!(
            (evaluate(&c, x, 0) - (1.0 - 2.0 * x + 0.5 * x * x + 3.0 * x.powi(3))).abs() < 1e-15
        );
        assert!((evaluate(&c, x, 1) - (-2.0 + x + 9.0 * x * x)).abs() < 1e-15);
        assert!((evaluate(&c, x, 3) - 18.0).abs() < 1e-15);
        assert_eq!(evaluate(&c, x, 4), 0.0);
    }

    #[test]
    fn hessian_integrates_the_squared_derivative() {
        // x(τ) = τ⁴: snap 24, cost 576.
        let h = hessian(7, 4);
        assert!((h[(4, 4)] - 576.0).abs() < 1e-12);
        assert_eq!(h[(3, 5)], 0.0);
        assert!((&h - h.transpose()).norm() == 0.0);
    }

    #[test]
    fn hermite_map_reproduces_end_derivatives_and_spans_all_polynomials() {
        for (n, k) in [(7, 4), (9, 4), (3, 2), (5, 2), (5, 3)] {
            let m = hermite_to_power(n, k);
            assert!(m.clone().try_inverse().is_some(), "n = {n}, k = {k}");
            let z = nalgebra::DVector::from_fn(n + 1, |i, _| (i as f64 * 0.37).sin());
            let c = m * &z;
            let c = c.as_slice();
            for r in 0..k {
                assert!(
                    (evaluate(c, 0.0, r) - z[r]).abs() < 1e-10,
                    "n={n} k={k} r={r}"
                );
                assert!(
                    (evaluate(c, 1.0, r) - z[k + r]).abs() < 1e-10,
                    "n={n} k={k} r={r}"
                );
            }
        }
    }

    #[test]
    fn bernstein_control_points_reproduce_the_end_values() {
        let a = nalgebra::DVector::from_vec(vec![0.3, -1.0, 2.0, 0.5]);
        let b = power_to_bernstein(3) * &a;
        assert!((b[0] - 0.3).abs() < 1e-15);
        assert!((b[3] - a.sum()).abs() < 1e-15);
    }
}
