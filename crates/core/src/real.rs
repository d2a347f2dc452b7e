//! The floating-point type the onboard crates are generic over.
//!
//! `core`, `estimator` and `control` run in `f64` on the host (the default of
//! every generic type, so host code and the Python bindings never name it) and
//! in `f32` on a flight controller, whose FPU is single precision. [`Real`] is
//! nalgebra's [`RealField`] (the algebra, and `sqrt`, `sin`, `atan2`, … that
//! route to `libm` without `std`) plus what generic numerical code needs on
//! top: `Copy`, and a conversion of `f64` constants and configuration values.
//!
//! Why a trait of our own over bare `RealField`: `RealField` alone is not
//! `Copy` (it also covers SIMD and dual numbers), and its own conversion,
//! `nalgebra::convert`, is spelled at every constant; `S::lit(0.5)` reads as
//! the number it is. A literal converted this way is folded at compile time,
//! so an `f32` build does no double-precision arithmetic for it.
//!
//! The trait also carries what nalgebra has no generic form of: the range of
//! normal numbers and exact scaling by powers of two, read from the bits
//! (the quaternion norm rescales through them so that it neither overflows nor
//! underflows), a NaN test, [`Real::cast`] between the two widths, and
//! [`Real::tolerance`], which keeps an `f64` threshold above a narrower type's
//! rounding.

use nalgebra::RealField;

/// A scalar for the onboard crates: `f64` (the default) or `f32`.
///
/// ```
/// use quadcart_core::Real;
///
/// fn half<S: Real>(x: S) -> S {
///     S::lit(0.5) * x
/// }
/// assert_eq!(half(3.0_f64), 1.5);
/// assert_eq!(half(3.0_f32), 1.5);
/// assert_eq!(f32::EPS, f32::EPSILON);
/// ```
pub trait Real: RealField + Copy + Default + core::fmt::Debug + 'static {
    /// Machine epsilon, the gap between 1 and the next number.
    const EPS: Self;

    /// The smallest positive normal number (`f64::MIN_POSITIVE`).
    const MIN_POSITIVE: Self;

    /// The binary exponent of [`Real::MIN_POSITIVE`]: `-1022` for `f64`, `-126` for `f32`.
    const MIN_EXPONENT: i32;

    /// The binary exponent of the largest finite number: `1023` for `f64`, `127` for `f32`.
    const MAX_EXPONENT: i32;

    /// `x` rounded to this type: for constants and configuration values
    /// (identity for `f64`).
    fn lit(x: f64) -> Self;

    /// The value widened to `f64`, exactly: for errors, logs and comparisons
    /// against `f64` references.
    fn to_f64(self) -> f64;

    /// `2ᵏ`, exactly, for `k` in `[MIN_EXPONENT, MAX_EXPONENT]` (built from its bits,
    /// so it needs neither `std` nor `libm`).
    fn pow2(k: i32) -> Self;

    /// The binary exponent `e` of a finite non-zero `self`, `2ᵉ <= |self| < 2ᵉ⁺¹`,
    /// read from its bits (subnormals included).
    fn exponent(self) -> i32;

    /// A relative tolerance written for `f64`, `x`, in this type: `x` itself,
    /// or `64 EPS` where that is larger (`7.6e-6` in `f32`), so that the
    /// threshold of a singular case lies above what this type's rounding alone
    /// produces: rounding noise neither passes for a defined quantity nor trips
    /// an error. In `f64` it is `x` for every `x >= 1.5e-14`.
    #[inline]
    fn tolerance(x: f64) -> Self {
        Self::lit(x).max(Self::EPS * Self::lit(64.0))
    }

    /// Whether `self` is NaN (nalgebra's traits have `is_finite` only).
    #[inline]
    fn is_nan(self) -> bool {
        self.partial_cmp(&self).is_none()
    }

    /// The value rounded to `T` (exact when `T` is at least as wide): how an
    /// `f32` model is made from an `f64` description.
    #[inline]
    fn cast<T: Real>(self) -> T {
        T::lit(self.to_f64())
    }
}

impl Real for f64 {
    const EPS: Self = f64::EPSILON;
    const MIN_POSITIVE: Self = f64::MIN_POSITIVE;
    const MIN_EXPONENT: i32 = -1022;
    const MAX_EXPONENT: i32 = 1023;

    #[inline]
    fn lit(x: f64) -> Self {
        x
    }

    #[inline]
    fn to_f64(self) -> f64 {
        self
    }

    #[inline]
    fn pow2(k: i32) -> Self {
        debug_assert!((Self::MIN_EXPONENT..=Self::MAX_EXPONENT).contains(&k));
        // The biased exponent `k + 1023` is in [1, 2046]; the mantissa is zero.
        f64::from_bits(u64::from((k + 1023).unsigned_abs()) << 52)
    }

    fn exponent(self) -> i32 {
        let bits = self.abs().to_bits();
        // At most 0x7ff, and a highest set bit at most 51: both fit an i32.
        let biased = i32::from(u16::try_from(bits >> 52).unwrap_or(0));
        if biased == 0 {
            let highest = 63 - i32::try_from(bits.leading_zeros()).unwrap_or(0);
            highest - 1074
        } else {
            biased - 1023
        }
    }
}

impl Real for f32 {
    const EPS: Self = f32::EPSILON;
    const MIN_POSITIVE: Self = f32::MIN_POSITIVE;
    const MIN_EXPONENT: i32 = -126;
    const MAX_EXPONENT: i32 = 127;

    #[inline]
    #[allow(clippy::cast_possible_truncation)]
    fn lit(x: f64) -> Self {
        x as f32
    }

    #[inline]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline]
    fn pow2(k: i32) -> Self {
        debug_assert!((Self::MIN_EXPONENT..=Self::MAX_EXPONENT).contains(&k));
        // The biased exponent `k + 127` is in [1, 254]; the mantissa is zero.
        f32::from_bits((k + 127).unsigned_abs() << 23)
    }

    fn exponent(self) -> i32 {
        let bits = self.abs().to_bits();
        // At most 0xff, and a highest set bit at most 22: both fit an i32.
        let biased = i32::from(u8::try_from(bits >> 23).unwrap_or(0));
        if biased == 0 {
            let highest = 31 - i32::try_from(bits.leading_zeros()).unwrap_or(0);
            highest - 149
        } else {
            biased - 127
        }
    }
}
