//! Evaluating polynomials in ascending powers, `c[0] + c[1] x + … + c[n] xⁿ`,
//! and their derivatives, without an allocator.
//!
//! One evaluator for the whole project: the planner's
//! `Trajectory::derivatives` and the onboard [`Reference`](crate::reference::Reference)
//! both call [`evaluate_derivatives`], so a trajectory evaluated on the flight
//! controller gives the companion computer's numbers bit for bit (in `f64`; the
//! functions are generic over the scalar `S`, and run in `f32` onboard).
//!
//! ```
//! use quadcart_core::polynomial::{evaluate, evaluate_derivatives};
//!
//! // 1 − 2x + 3x³ at x = 2: value 21, slope 34, curvature 36, third derivative 18.
//! let c = [1.0, -2.0, 0.0, 3.0];
//! let mut d = [0.0; 5];
//! evaluate_derivatives(&c, 2.0, &mut d);
//! assert_eq!(d, [21.0, 34.0, 36.0, 18.0, 0.0]);
//! assert_eq!(evaluate(&c, 2.0, 1), 34.0);
//! ```

use crate::Real;

/// Highest polynomial degree the planner plans and [`evaluate_derivatives`]
/// handles with one pass of synthetic division (higher degrees fall back to
/// [`evaluate`] per order).
pub const MAX_DEGREE: usize = 15;

/// The falling factorial `j (j−1) … (j−r+1) = j! / (j−r)!`, 0 when `r > j`.
#[inline]
#[must_use]
pub fn falling<S: Real>(j: usize, r: usize) -> S {
    if r > j {
        return S::zero();
    }
    ((j - r + 1)..=j).fold(S::one(), |acc, f| acc * S::lit(f as f64))
}

/// The `r`-th derivative of `Σ c_j x^j` at `x` (Horner).
#[inline]
#[must_use]
pub fn evaluate<S: Real>(coefficients: &[S], x: S, r: usize) -> S {
    let n = coefficients.len();
    if r >= n {
        return S::zero();
    }
    let mut acc = S::zero();
    for j in (r..n).rev() {
        acc = acc * x + coefficients[j] * falling::<S>(j, r);
    }
    acc
}

/// The derivatives `0, 1, …, out.len() − 1` of `Σ c_j x^j` at `x` at once
/// (repeated synthetic division: pass `r` leaves the `r`-th Taylor coefficient
/// at `x`, which times `r!` is the derivative); orders above the degree are 0.
#[inline]
pub fn evaluate_derivatives<S: Real>(coefficients: &[S], x: S, out: &mut [S]) {
    let n = coefficients.len();
    let mut b = [S::zero(); MAX_DEGREE + 1];
    if n > b.len() {
        for (r, o) in out.iter_mut().enumerate() {
            *o = evaluate(coefficients, x, r);
        }
        return;
    }
    b[..n].copy_from_slice(coefficients);
    let mut factorial = S::one();
    for (r, o) in out.iter_mut().enumerate() {
        if r >= n {
            *o = S::zero();
            continue;
        }
        for j in (r..n - 1).rev() {
            b[j] += x * b[j + 1];
        }
        if r > 0 {
            factorial *= S::lit(r as f64);
        }
        *o = b[r] * factorial;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_division_matches_horner_and_the_fallback() {
        let c: [f64; 20] = core::array::from_fn(|j| ((j as f64) * 0.37).sin());
        for n in [0, 1, 4, 8, 16, 17, 20] {
            let mut d = [0.0; 6];
            evaluate_derivatives(&c[..n], 0.83, &mut d);
            for (r, v) in d.iter().enumerate() {
                let h = evaluate(&c[..n], 0.83, r);
                assert!((v - h).abs() <= 1e-12 * h.abs().max(1.0), "n {n} r {r}");
            }
        }
    }
}
