//! The exact constants of the Hermite parametrisation for one `k`, computed once:
//! the map `M` from Hermite data to ascending power coefficients on `[0, 1]`
//! ([`polynomial::hermite_to_power`] for `n = 2k − 1`), the cost `G = Mᵀ H M` of
//! the Hermite parameters on `[0, 1]` ((4.9), [`polynomial::hessian`]), and the
//! `k`-th derivative of the basis at the nodes of a `k`-point Gauss-Legendre rule,
//! whose weighted squares give the same cost (4.7) as a sum of squares.
//!
//! `M` and `G` come from the closed form of the Hermite basis in exact integer
//! arithmetic ([`hermite_basis`]): the numerical inverse behind
//! [`polynomial::hermite_to_power`] (and `Mᵀ H M` after it) loses up to `1e-10`
//! relative for `k = 6`, which the ill-conditioned derivative blocks would amplify.

use std::sync::OnceLock;

use crate::polynomial;
use crate::request::MAX_DERIVATIVE;

/// Most Hermite parameters of a segment, `2k` for `k = 6`.
pub(super) const MAX_PARAMETERS: usize = 2 * MAX_DERIVATIVE;

/// The constants for one `k`, computed once (they depend on nothing else).
#[derive(Debug)]
pub(super) struct Constants {
    /// `G`, `2k × 2k` row-major: the cost on `[0, 1]` of the Hermite parameters.
    pub(super) gram: Vec<f64>,
    /// `M`, `2k × 2k` row-major: ascending `τ`-coefficients `c = M z` of the
    /// degree-`(2k−1)` polynomial with Hermite data `z`.
    pub(super) to_power: Vec<f64>,
    /// `k × 2k` row-major: `√w_q x⁽ᵏ⁾(τ_q)` for Hermite data `z`, at the
    /// Gauss-Legendre nodes of `[0, 1]`; the cost is the squared norm.
    pub(super) kth_at_nodes: Vec<f64>,
    /// `k × k` row-major: the same `√w_q x⁽ᵏ⁾(τ_q)` from the upper power
    /// coefficients `c_k … c_{2k−1}` (the lower ones do not reach the `k`-th
    /// derivative): `√w_q (k + r)!/r! τ_qʳ`.
    pub(super) kth_from_upper: Vec<f64>,
}

impl Constants {
    fn new(k: usize) -> Self {
        let h = 2 * k;
        let basis = hermite_basis(k);
        // Column a of M is the basis polynomial of Hermite parameter a, whose
        // derivative order is r = a mod k; `basis` holds r! times it.
        let order_factorial = |a: usize| polynomial::falling::<f64>(a % k, a % k);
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
                    .map(|j| p[j] * polynomial::falling::<f64>(j, k) as i128)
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
        let mut kth_from_upper = vec![0.0; k * k];
        for q in 0..k {
            for r in 0..k {
                kth_from_upper[q * k + r] = weights[q].sqrt()
                    * polynomial::falling::<f64>(k + r, k)
                    * nodes[q].powi(r as i32);
            }
        }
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
            kth_from_upper,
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
pub(super) fn constants(k: usize) -> &'static Constants {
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
            // The k-th derivative at the nodes from the upper coefficients of M.
            let nodal_scale = c.kth_at_nodes.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            for q in 0..k {
                for col in 0..h {
                    let via_upper: f64 = (0..k)
                        .map(|r| c.kth_from_upper[q * k + r] * c.to_power[(k + r) * h + col])
                        .sum();
                    assert!(
                        (via_upper - c.kth_at_nodes[q * h + col]).abs() < 1e-12 * nodal_scale,
                        "k={k} q={q} col={col}"
                    );
                }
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
}
