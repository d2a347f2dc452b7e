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

    /// `x` rounded to this type: for constants and configuration values
    /// (identity for `f64`).
    fn lit(x: f64) -> Self;

    /// The value widened to `f64`, exactly: for errors, logs and comparisons
    /// against `f64` references.
    fn to_f64(self) -> f64;
}

impl Real for f64 {
    const EPS: Self = f64::EPSILON;

    #[inline]
    fn lit(x: f64) -> Self {
        x
    }

    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
}

impl Real for f32 {
    const EPS: Self = f32::EPSILON;

    #[inline]
    #[allow(clippy::cast_possible_truncation)]
    fn lit(x: f64) -> Self {
        x as f32
    }

    #[inline]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}
