//! Scalar float functions that build with and without `std`.
//!
//! With the `std` feature these call the platform's `f64` methods; without it they
//! route to [`libm`], so the same code runs on a flight controller. `f64`-only code
//! of the crates that must build `no_std` (core, estimator, control) uses these
//! instead of the inherent `f64` methods; code generic over the scalar `S`
//! ([`Real`]) calls `S`'s own methods (`x.sqrt()`, which route the same way), and
//! finds here what nalgebra has no method for ([`wrap_angle`]).

use crate::Real;

macro_rules! unary {
    ($($(#[$doc:meta])* $name:ident),* $(,)?) => {$(
        $(#[$doc])*
        #[inline]
        #[must_use]
        pub fn $name(x: f64) -> f64 {
            #[cfg(feature = "std")]
            {
                x.$name()
            }
            #[cfg(not(feature = "std"))]
            {
                libm::$name(x)
            }
        }
    )*};
}

unary!(
    /// Square root.
    sqrt,
    /// Sine of an angle in radians.
    sin,
    /// Cosine of an angle in radians.
    cos,
    /// Tangent of an angle in radians.
    tan,
    /// Arcsine in radians, in `[-π/2, π/2]`.
    asin,
    /// Arccosine in radians, in `[0, π]`.
    acos,
    /// Arctangent in radians.
    atan,
    /// Natural exponential.
    exp,
    /// Hyperbolic tangent.
    tanh,
    /// Largest integer not greater than `x`.
    floor,
);

/// Natural logarithm (`ln`).
#[inline]
#[must_use]
pub fn ln(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.ln()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::log(x)
    }
}

/// Four-quadrant arctangent of `y / x` in radians, in `(-π, π]`.
#[inline]
#[must_use]
pub fn atan2(y: f64, x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        y.atan2(x)
    }
    #[cfg(not(feature = "std"))]
    {
        libm::atan2(y, x)
    }
}

/// `x` raised to the real power `p`.
#[inline]
#[must_use]
pub fn powf(x: f64, p: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.powf(p)
    }
    #[cfg(not(feature = "std"))]
    {
        libm::pow(x, p)
    }
}

/// `x` raised to an integer power.
#[inline]
#[must_use]
pub fn powi(x: f64, n: i32) -> f64 {
    #[cfg(feature = "std")]
    {
        x.powi(n)
    }
    #[cfg(not(feature = "std"))]
    {
        libm::pow(x, f64::from(n))
    }
}

/// Wraps an angle in radians into `(-π, π]`, in any scalar `S`.
#[must_use]
pub fn wrap_angle<S: Real>(angle: S) -> S {
    let pi = S::pi();
    let two_pi = S::lit(2.0) * pi;
    let wrapped = angle - two_pi * ((angle + pi) / two_pi).floor();
    if wrapped <= -pi {
        wrapped + two_pi
    } else {
        wrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_lands_in_half_open_interval() {
        let pi = core::f64::consts::PI;
        for k in -5..=5 {
            let a = 0.3 + f64::from(k) * 2.0 * pi;
            assert!((wrap_angle(a) - 0.3).abs() < 1e-12);
        }
        assert!((wrap_angle(pi) - pi).abs() < 1e-15);
        assert!((wrap_angle(-pi) - pi).abs() < 1e-15);
    }
}
