//! Quaternion algebra for the attitude: thesis section 2.2.1, equations (2.1)-(2.19).
//!
//! A [`Quaternion`] is stored scalar first, `[w, x, y, z]` (the thesis'
//! `[q0, q1, q2, q3]`, (2.1)), and multiplied with the Hamilton product (`i j = k`).
//! A unit quaternion `q` is the attitude of the body: it maps body-frame vectors to
//! the world frame (z up), `v_world = q ⊗ [0, v_body] ⊗ q*`. Angles are radians.
//! The type is a plain `Copy` struct built on nalgebra's fixed-size vectors,
//! generic over the scalar `S` ([`Real`]: `f64` by default, `f32` onboard), and
//! its float functions are `S`'s own (std on the host, `libm` without it), so it
//! works without `std`.
//!
//! It covers the products and their matrices (2.2)-(2.4), norm, conjugate and
//! inverse (2.5)-(2.7), the rate kinematics (2.8)-(2.9), rotation of vectors and
//! rotation matrices (2.10)-(2.17), ZYX Euler angles (2.18)-(2.19), and, beyond
//! the thesis, the exponential and logarithmic maps used to integrate body rates
//! exactly and to measure attitude errors.
//!
//! # Where this module departs from the printed thesis
//! With the Hamilton product and `q` the body-to-world attitude:
//! - **(2.2)** is the quaternion (Hamilton) product, not a Kronecker product as the
//!   text says. The printed components are those of the Hamilton product and are
//!   used as printed ([`Quaternion::multiply`]). (2.3) and (2.4) are correct:
//!   `p ⊗ q = Q(p) q = Q̄(q) p` ([`Quaternion::left_matrix`],
//!   [`Quaternion::right_matrix`]).
//! - **(2.8)/(2.9)** have the frames swapped. `q̇ = ½ q ⊗ [0, ω] = ½ Q(q) [0, ω]`
//!   takes the rate `ω` in the **body** frame, and `q̇ = ½ [0, ω] ⊗ q = ½ Q̄(q) [0, ω]`
//!   takes it in the **world** frame ([`Quaternion::derivative_from_body_rate`],
//!   [`Quaternion::derivative_from_world_rate`]).
//! - **(2.10)/(2.11)**: the text says the sandwich `q ⊗ [0, v] ⊗ q*` takes `v` from
//!   the world to the body frame, and (2.11) writes `[0, v'] = q ⊗ [0, v] ⊗ q*` with
//!   `v'` in body coordinates. For a body-to-world `q` it goes the other way:
//!   `[0, v_world] = q ⊗ [0, v_body] ⊗ q*`, and `[0, v_body] = q* ⊗ [0, v_world] ⊗ q`
//!   ([`Quaternion::rotate`], [`Quaternion::inverse_rotate`]). The `ω` on the left of
//!   (2.10) is the rotated vector, not an angular rate, and `·` in (2.11) and (2.17)
//!   is `⊗`.
//! - **(2.12)-(2.13)** are right: `Q̄(q)ᵀ Q(q) = diag(1, R(q))` for a unit `q`, where
//!   `R(q)` is the body-to-world matrix of [`Quaternion::rotation_matrix`].
//! - **(2.14)** prints `R(q)ᵀ`, the **world-to-body** matrix
//!   ([`Quaternion::world_to_body_matrix`]); it is the block of `Q(q)ᵀ Q̄(q)`, i.e.
//!   of `q* ⊗ [0, v] ⊗ q`. (2.15)-(2.16) agree with it when read as
//!   `v_body = R(q)ᵀ v_world` and `v_world = R(q) v_body`.
//! - **(2.17)** holds for the body-to-world matrices, `R(q ⊗ p) = R(q) R(p)`; for the
//!   printed (2.14) matrices the order reverses, `R(q ⊗ p)ᵀ = R(p)ᵀ R(q)ᵀ`.
//! - **(2.18)** is used as printed: intrinsic ZYX, `R = R_z(yaw) R_y(pitch) R_x(roll)`,
//!   i.e. `q = q_z(yaw) ⊗ q_y(pitch) ⊗ q_x(roll)` (the same as nalgebra's
//!   `UnitQuaternion::from_euler_angles(roll, pitch, yaw)`).
//! - **(2.19)** is computed by an equivalent formula that stays accurate near
//!   `±90°` pitch, where the printed `asin` loses half the digits and leaves roll
//!   and yaw undefined; see [`Quaternion::to_euler_zyx`].
//!
//! # Example
//! ```
//! use nalgebra::Vector3;
//! use quadcart_core::Quaternion;
//!
//! // Yawed by 90°: the body x axis points along world y.
//! let q = Quaternion::from_euler_zyx(0.0, 0.0, core::f64::consts::FRAC_PI_2);
//! let v_world = q.rotate(&Vector3::x());
//! assert!((v_world - Vector3::y()).norm() < 1e-15);
//! assert!((q.inverse_rotate(&v_world) - Vector3::x()).norm() < 1e-15);
//! assert!((q.rotation_matrix() * Vector3::x() - v_world).norm() < 1e-15);
//! ```

use core::ops::{Add, Mul, Neg, Sub};

use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

use crate::math::wrap_angle;
use crate::{CoreError, Real};

/// [`Quaternion::to_euler_zyx`] treats the attitude as gimbal locked when
/// `|cos b ∓ sin b| <= ratio · |cos b ± sin b|` (`b` half the pitch), i.e. when
/// `tan(π/4 - |pitch|/2) <= ratio`, `|pitch|` within `2e-10` rad of `π/2` (in
/// `f32` the ratio is [`Real::tolerance`]'s `7.6e-6`, `1.5e-5` rad).
const GIMBAL_LOCK_RATIO: f64 = 1e-10;

/// Below this argument the series of `sin(x)/x` is used (its error is below `x⁶/5040`).
const SINC_SERIES_BELOW: f64 = 1e-4;

/// Below this ratio `s/c` the series of `atan(s/c)/s` is used (error below `(s/c)⁴/5`).
const ATAN_SERIES_BELOW: f64 = 1e-6;

/// Above this `|q|²` (and below infinity) no square of a component has lost digits to
/// underflow: in `f64` a square rounded as a subnormal is off by at most `2⁻¹⁰⁷⁵`,
/// which is below `2⁻¹⁰⁵ |q|²` (in `f32`, `2⁻¹⁵⁰` below `2⁻⁴⁸ |q|²`). Outside
/// `[squares_exact_above(), ∞)` the norm and everything divided by it are computed
/// on a copy rescaled by a power of two (see [`Quaternion::well_scaled`]), which is
/// exact, so they agree with the direct formula wherever that one does not over- or
/// underflow.
#[inline]
fn squares_exact_above<S: Real>() -> S {
    S::MIN_POSITIVE / S::EPS
}

/// A quaternion `w + x i + y j + z k`, scalar first, Hamilton product.
///
/// As an attitude it is a unit quaternion that maps body-frame vectors to the world
/// frame, `v_world = q ⊗ [0, v_body] ⊗ q*`; `q` and `-q` are the same attitude.
/// Methods that treat `self` as a rotation say so and assume `|q| = 1` (they do not
/// normalise); the algebra (products, norm, inverse, `exp`, `log`) works for any
/// quaternion.
///
/// The components are of type `S` (`f64` by default, `f32` onboard).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quaternion<S = f64> {
    /// Scalar part (the thesis' `q0`).
    pub w: S,
    /// Coefficient of `i` (the thesis' `q1`).
    pub x: S,
    /// Coefficient of `j` (the thesis' `q2`).
    pub y: S,
    /// Coefficient of `k` (the thesis' `q3`).
    pub z: S,
}

impl<S: Real> Default for Quaternion<S> {
    /// The identity rotation, [`Quaternion::identity`].
    fn default() -> Self {
        Self::identity()
    }
}

impl Quaternion {
    /// The identity `[1, 0, 0, 0]` in `f64`: no rotation, body axes aligned with
    /// the world's ([`Quaternion::identity`] for any `S`).
    pub const IDENTITY: Self = Self::new(1.0, 0.0, 0.0, 0.0);
}

impl<S: Real> Quaternion<S> {
    /// Builds `w + x i + y j + z k` (scalar first, as everywhere in this crate).
    #[inline]
    #[must_use]
    pub const fn new(w: S, x: S, y: S, z: S) -> Self {
        Self { w, x, y, z }
    }

    /// The identity `[1, 0, 0, 0]`: no rotation, body axes aligned with the world's.
    #[inline]
    #[must_use]
    pub fn identity() -> Self {
        Self::new(S::one(), S::zero(), S::zero(), S::zero())
    }

    /// The same quaternion in another scalar type (rounded to `f32`, exact to `f64`).
    #[inline]
    #[must_use]
    pub fn cast<T: Real>(&self) -> Quaternion<T> {
        Quaternion::new(self.w.cast(), self.x.cast(), self.y.cast(), self.z.cast())
    }

    /// Builds a quaternion from a vector `[w, x, y, z]` (scalar first, (2.1)).
    ///
    /// Note that nalgebra's `Quaternion::coords` is ordered `[x, y, z, w]`; this is not.
    #[inline]
    #[must_use]
    pub fn from_vector(v: &Vector4<S>) -> Self {
        Self::new(v[0], v[1], v[2], v[3])
    }

    /// The components as a vector `[w, x, y, z]` (scalar first, (2.1)).
    #[inline]
    #[must_use]
    pub fn to_vector(&self) -> Vector4<S> {
        Vector4::new(self.w, self.x, self.y, self.z)
    }

    /// The pure quaternion `[0, v]` that embeds a 3-vector, as in (2.8)-(2.11).
    #[inline]
    #[must_use]
    pub fn pure(v: &Vector3<S>) -> Self {
        Self::new(S::zero(), v.x, v.y, v.z)
    }

    /// The scalar part `w` (`q0`).
    #[inline]
    #[must_use]
    pub fn scalar(&self) -> S {
        self.w
    }

    /// The vector part `[x, y, z]` (`q1..q3`).
    #[inline]
    #[must_use]
    pub fn vector(&self) -> Vector3<S> {
        Vector3::new(self.x, self.y, self.z)
    }

    /// The Hamilton product `self ⊗ rhs` of (2.2) (the thesis calls it a Kronecker
    /// product; it is not). Not commutative. For attitudes, `q ⊗ p` applies `p` first
    /// in the body frame of `q`: `R(q ⊗ p) = R(q) R(p)`. Also available as `*`.
    ///
    /// ```
    /// use quadcart_core::Quaternion;
    /// let (i, j, k) = (
    ///     Quaternion::new(0.0, 1.0, 0.0, 0.0),
    ///     Quaternion::new(0.0, 0.0, 1.0, 0.0),
    ///     Quaternion::new(0.0, 0.0, 0.0, 1.0),
    /// );
    /// assert_eq!(i.multiply(&j), k);
    /// assert_eq!(j * i, -k);
    /// ```
    ///
    /// Components as large as `1e300` do not overflow unless the product itself is
    /// beyond `f64::MAX` (then those components are `±∞`): when the direct formula
    /// overflows, both factors are rescaled by powers of two to a largest component
    /// in `[1, 2)`, multiplied, and the product scaled back, all exactly.
    ///
    /// ```
    /// use quadcart_core::Quaternion;
    /// let p = Quaternion::new(1e300, 1e300, 0.0, 0.0);
    /// let q = Quaternion::new(1e-300, 0.0, -1e-300, 0.0);
    /// let r = Quaternion::new(1.0, 1.0, -1.0, -1.0);
    /// assert_eq!(p.multiply(&q), r); // 1e300 · 1e-300 = 1 exactly in each term
    /// assert_eq!(p.multiply(&p.conjugate()), Quaternion::new(f64::INFINITY, 0.0, 0.0, 0.0));
    /// ```
    #[inline]
    #[must_use]
    pub fn multiply(&self, rhs: &Self) -> Self {
        let r = hamilton(self, rhs);
        if r.is_finite() {
            return r;
        }
        self.multiply_rescaled(rhs, r)
    }

    /// [`Self::multiply`] when the direct product `r` is not finite: the
    /// factors rescaled by powers of two, or `r` for a non-finite factor. Out
    /// of line, so that the direct product inlines into the integrator's stages.
    #[cold]
    #[inline(never)]
    fn multiply_rescaled(&self, rhs: &Self, r: Self) -> Self {
        match (self.split_exponent(), rhs.split_exponent()) {
            (Some((p, ep)), Some((q, eq))) => {
                // Beyond these bounds the rescaled product, of components at most 4,
                // overflows or underflows to zero anyway.
                let e = (ep + eq).clamp(2 * S::MIN_EXPONENT, 2 * S::MAX_EXPONENT);
                hamilton(&p, &q).map(|c| times_pow2(c, e))
            }
            // A non-finite factor: the direct result is the IEEE answer.
            _ => r,
        }
    }

    /// Whether all four components are finite.
    #[inline]
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.w.is_finite() && self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }

    /// Every component mapped by `f`.
    #[inline]
    fn map(&self, f: impl Fn(S) -> S) -> Self {
        Self::new(f(self.w), f(self.x), f(self.y), f(self.z))
    }

    /// `(self · 2⁻ᵉ, e)` with `e` the binary exponent of the largest `|component|`,
    /// so that the largest rescaled component is in `[1, 2)`; exact. `None` for the
    /// zero quaternion and for non-finite components.
    fn split_exponent(&self) -> Option<(Self, i32)> {
        if !self.is_finite() {
            return None;
        }
        let m = self
            .w
            .abs()
            .max(self.x.abs())
            .max(self.y.abs())
            .max(self.z.abs());
        if m == S::zero() {
            return None;
        }
        let e = m.exponent();
        Some((self.map(|c| times_pow2(c, -e)), e))
    }

    /// `self`, or, when `|q|²` would overflow or lose digits to underflow, `self`
    /// rescaled exactly by a power of two so that its largest component is in
    /// `[1, 2)`, with the binary exponent `e` it was divided by (`self = 2ᵉ q`).
    #[inline]
    fn well_scaled(&self) -> (Self, i32) {
        let n2 = self.norm_squared();
        if n2.is_finite() && n2 >= squares_exact_above() {
            return (*self, 0);
        }
        self.rescaled()
    }

    /// [`Self::well_scaled`] when `|q|²` overflows or underflows: out of line,
    /// so that the common case inlines into every rotation of an RK4 stage.
    #[cold]
    #[inline(never)]
    fn rescaled(&self) -> (Self, i32) {
        self.split_exponent().unwrap_or((*self, 0))
    }

    /// The left-multiplication matrix `Q(p)` of (2.3), with `p = self`:
    /// `(p ⊗ q).to_vector() == Q(p) * q.to_vector()`.
    #[must_use]
    pub fn left_matrix(&self) -> Matrix4<S> {
        let Self { w, x, y, z } = *self;
        #[rustfmt::skip]
        let m = Matrix4::new(
            w, -x, -y, -z,
            x,  w, -z,  y,
            y,  z,  w, -x,
            z, -y,  x,  w,
        );
        m
    }

    /// The right-multiplication matrix `Q̄(q)` of (2.4), with `q = self`:
    /// `(p ⊗ q).to_vector() == Q̄(q) * p.to_vector()`.
    #[must_use]
    pub fn right_matrix(&self) -> Matrix4<S> {
        let Self { w, x, y, z } = *self;
        #[rustfmt::skip]
        let m = Matrix4::new(
            w, -x, -y, -z,
            x,  w,  z, -y,
            y, -z,  w,  x,
            z,  y, -x,  w,
        );
        m
    }

    /// The conjugate `q* = [w, -x, -y, -z]` of (2.6). For a unit quaternion it is the
    /// inverse rotation (world to body).
    #[inline]
    #[must_use]
    pub fn conjugate(&self) -> Self {
        Self::new(self.w, -self.x, -self.y, -self.z)
    }

    /// The Euclidean norm `|q|` of (2.5). Multiplicative: `|p ⊗ q| = |p| |q|`.
    ///
    /// Does not overflow or underflow in the squares: `|[1e300, 1e300, 0, 0]|` is
    /// `√2 · 1e300` and `|[1e-300, 0, 0, 0]|` is `1e-300`.
    #[inline]
    #[must_use]
    pub fn norm(&self) -> S {
        let (q, e) = self.well_scaled();
        times_pow2(q.norm_squared().sqrt(), e)
    }

    /// The squared norm `w² + x² + y² + z²`, computed directly: it overflows for
    /// components beyond about `1e154` and underflows below about `1e-154` (the
    /// functions that divide by it rescale first).
    #[inline]
    #[must_use]
    pub fn norm_squared(&self) -> S {
        self.dot(self)
    }

    /// The multiplicative inverse `q⁻¹ = q* / |q|²` of (2.7), so that
    /// `q ⊗ q⁻¹ = q⁻¹ ⊗ q = 1`. For a unit quaternion prefer [`Quaternion::conjugate`].
    ///
    /// # Errors
    /// [`CoreError::ZeroQuaternion`] for the zero quaternion. `|q|²` does not
    /// overflow or underflow (the quaternion is rescaled exactly first), so the inverse
    /// of `1e300 q` is `1e-300 q⁻¹`; below `|q| ≈ 5.6e-309` it overflows to `±∞`.
    ///
    /// ```
    /// use quadcart_core::{CoreError, Quaternion};
    /// let q = Quaternion::new(0.0, 2.0, 0.0, 0.0);
    /// assert_eq!(q.inverse()?, Quaternion::new(0.0, -0.5, 0.0, 0.0));
    /// assert_eq!(Quaternion::new(0.0, 0.0, 0.0, 0.0).inverse(), Err(CoreError::ZeroQuaternion));
    /// # Ok::<(), CoreError>(())
    /// ```
    pub fn inverse(&self) -> Result<Self, CoreError> {
        // self = 2ᵉ q, so self⁻¹ = 2⁻ᵉ q* / |q|².
        let (q, e) = self.well_scaled();
        let n2 = q.norm_squared();
        if n2 <= S::zero() {
            return Err(CoreError::ZeroQuaternion);
        }
        let c = q.conjugate();
        Ok(Self::new(c.w / n2, c.x / n2, c.y / n2, c.z / n2).map(|c| times_pow2(c, -e)))
    }

    /// `q / |q|`, the unit quaternion of the same rotation. Any finite non-zero `q`
    /// works, `[1e300, 1e300, 0, 0]` and `[1e-300, 0, 0, 0]` included: a quaternion
    /// whose `|q|²` would overflow or underflow is first rescaled exactly by a power
    /// of two.
    ///
    /// # Errors
    /// [`CoreError::ZeroQuaternion`] for the zero quaternion.
    ///
    /// ```
    /// use quadcart_core::Quaternion;
    /// let q = Quaternion::new(1e300, 1e300, 0.0, 0.0).normalize()?;
    /// let h = core::f64::consts::FRAC_1_SQRT_2;
    /// assert!((q.w - h).abs() < 1e-15 && (q.x - h).abs() < 1e-15);
    /// # Ok::<(), quadcart_core::CoreError>(())
    /// ```
    pub fn normalize(&self) -> Result<Self, CoreError> {
        let (q, _) = self.well_scaled();
        let n = q.norm_squared().sqrt();
        if n <= S::zero() {
            return Err(CoreError::ZeroQuaternion);
        }
        Ok(q.scale(S::one() / n))
    }

    /// Every component multiplied by `s`. Also available as `q * s` and `s * q`.
    #[inline]
    #[must_use]
    pub fn scale(&self, s: S) -> Self {
        Self::new(self.w * s, self.x * s, self.y * s, self.z * s)
    }

    /// The component-wise sum `self + o`. Also available as `+`.
    #[inline]
    #[must_use]
    pub fn add(&self, o: &Self) -> Self {
        Self::new(self.w + o.w, self.x + o.x, self.y + o.y, self.z + o.z)
    }

    /// The 4-vector dot product `w₁w₂ + x₁x₂ + y₁y₂ + z₁z₂`. For unit quaternions it
    /// is `±cos(θ/2)`, with `θ` the angle between the two rotations.
    #[inline]
    #[must_use]
    pub fn dot(&self, o: &Self) -> S {
        self.w * o.w + self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// Rotates a body-frame vector into the world frame: `q ⊗ [0, v] ⊗ q*` of (2.10)
    /// (see the module docs for the printed text's frames), i.e. `R(q) v`.
    ///
    /// Uses `v + w t + u × t` with `u = vec(q)`, `t = 2 u × v` (18 multiplications
    /// instead of two full products). Assumes `|q| = 1`.
    #[inline]
    #[must_use]
    pub fn rotate(&self, v: &Vector3<S>) -> Vector3<S> {
        let u = self.vector();
        let t = u.cross(v) * S::lit(2.0);
        v + t * self.w + u.cross(&t)
    }

    /// [`Self::rotate`] by `q / |q|` for a quaternion that is not exactly unit
    /// (an RK4 stage): `t = 2 u × v / |q|²`, one division and no square root;
    /// `v` itself for the zero quaternion. A quaternion whose `|q|²` would overflow
    /// or underflow is rescaled exactly by a power of two first.
    ///
    /// ```
    /// use quadcart_core::Quaternion;
    /// use nalgebra::Vector3;
    /// let q = Quaternion::from_axis_angle(&Vector3::new(0.3, -1.0, 0.5), 0.8)?;
    /// let v = Vector3::new(1.0, 2.0, -0.5);
    /// let scaled = q.scale(1.7);
    /// assert!((scaled.rotate_non_unit(&v) - q.rotate(&v)).norm() < 1e-14);
    /// # Ok::<(), quadcart_core::CoreError>(())
    /// ```
    #[inline]
    #[must_use]
    pub fn rotate_non_unit(&self, v: &Vector3<S>) -> Vector3<S> {
        let (q, _) = self.well_scaled();
        let n2 = q.norm_squared();
        if n2.is_nan() || n2 <= S::zero() {
            return *v;
        }
        let u = q.vector();
        let t = u.cross(v) * (S::lit(2.0) / n2);
        v + t * q.w + u.cross(&t)
    }

    /// Rotates a world-frame vector into the body frame: `q* ⊗ [0, v] ⊗ q`, i.e.
    /// `R(q)ᵀ v`. Assumes `|q| = 1`.
    #[inline]
    #[must_use]
    pub fn inverse_rotate(&self, v: &Vector3<S>) -> Vector3<S> {
        self.conjugate().rotate(v)
    }

    /// The body-to-world rotation matrix `R(q)`, `v_world = R(q) v_body`, the
    /// transpose of the matrix printed in (2.14). It is the lower-right block of
    /// `Q̄(q)ᵀ Q(q)` of (2.12)-(2.13) and satisfies (2.17), `R(q ⊗ p) = R(q) R(p)`.
    /// Assumes `|q| = 1` (otherwise the result is `|q|²` times a rotation); for any
    /// other quaternion call [`Quaternion::normalize`] first, which neither overflows
    /// nor underflows.
    #[must_use]
    pub fn rotation_matrix(&self) -> Matrix3<S> {
        let Self { w, x, y, z } = *self;
        let (ww, xx, yy, zz) = (w * w, x * x, y * y, z * z);
        let (xy, xz, yz) = (x * y, x * z, y * z);
        let (wx, wy, wz) = (w * x, w * y, w * z);
        let two = S::lit(2.0);
        Matrix3::new(
            ww + xx - yy - zz,
            two * (xy - wz),
            two * (xz + wy),
            two * (xy + wz),
            ww - xx + yy - zz,
            two * (yz - wx),
            two * (xz - wy),
            two * (yz + wx),
            ww - xx - yy + zz,
        )
    }

    /// The world-to-body matrix `R(q)ᵀ`, `v_body = R(q)ᵀ v_world`: this is the matrix
    /// printed in (2.14) and used in (2.15). Assumes `|q| = 1`.
    #[must_use]
    pub fn world_to_body_matrix(&self) -> Matrix3<S> {
        self.rotation_matrix().transpose()
    }

    /// The unit quaternion of a body-to-world rotation matrix (the inverse of
    /// [`Quaternion::rotation_matrix`]), by Shepperd's method: the largest of
    /// `|w|, |x|, |y|, |z|` is taken from the diagonal, the other three from the
    /// off-diagonal sums and differences, so no branch divides by a small number.
    ///
    /// The result is canonicalised to `w >= 0` and normalised, so a matrix that is
    /// slightly off orthonormal still gives a unit quaternion. `m` should be a proper
    /// rotation (`mᵀ m = 1`, `det m = 1`); for other matrices the result is a unit
    /// quaternion with no particular meaning.
    #[must_use]
    pub fn from_rotation_matrix(m: &Matrix3<S>) -> Self {
        let (m00, m11, m22) = (m[(0, 0)], m[(1, 1)], m[(2, 2)]);
        let trace = m00 + m11 + m22;
        let (half, one, two) = (S::lit(0.5), S::one(), S::lit(2.0));
        // 4w² = 1 + tr, 4x² = 1 + 2 m00 - tr, ...; these four sum to 4, so the
        // largest is at least 1 and its square root at least 1.
        let q = if trace >= m00 && trace >= m11 && trace >= m22 {
            let s = (one + trace).sqrt();
            let f = half / s;
            Self::new(
                half * s,
                (m[(2, 1)] - m[(1, 2)]) * f,
                (m[(0, 2)] - m[(2, 0)]) * f,
                (m[(1, 0)] - m[(0, 1)]) * f,
            )
        } else if m00 >= m11 && m00 >= m22 {
            let s = (one + two * m00 - trace).sqrt();
            let f = half / s;
            Self::new(
                (m[(2, 1)] - m[(1, 2)]) * f,
                half * s,
                (m[(1, 0)] + m[(0, 1)]) * f,
                (m[(0, 2)] + m[(2, 0)]) * f,
            )
        } else if m11 >= m22 {
            let s = (one + two * m11 - trace).sqrt();
            let f = half / s;
            Self::new(
                (m[(0, 2)] - m[(2, 0)]) * f,
                (m[(1, 0)] + m[(0, 1)]) * f,
                half * s,
                (m[(2, 1)] + m[(1, 2)]) * f,
            )
        } else {
            let s = (one + two * m22 - trace).sqrt();
            let f = half / s;
            Self::new(
                (m[(1, 0)] - m[(0, 1)]) * f,
                (m[(0, 2)] + m[(2, 0)]) * f,
                (m[(2, 1)] + m[(1, 2)]) * f,
                half * s,
            )
        };
        let q = if q.w < S::zero() { -q } else { q };
        // The chosen component is at least 1/2, so the norm is not zero (NaN input
        // propagates as NaN).
        let n = q.norm();
        Self::new(q.w / n, q.x / n, q.y / n, q.z / n)
    }

    /// The quaternion rate `q̇ = ½ q ⊗ [0, ω_body] = ½ Q(q) [0, ω_body]` for the
    /// angular velocity in the **body** frame (printed as (2.8), labelled there as the
    /// world-frame case; see the module docs).
    #[inline]
    #[must_use]
    pub fn derivative_from_body_rate(&self, omega_body: &Vector3<S>) -> Self {
        // `q ⊗ [0, ω]` without the products with the zero scalar (`q_w · 0`
        // and its kin add a signed zero: the same bits for finite factors,
        // up to the sign of a zero component).
        let (q, w) = (self, omega_body);
        let r = Self::new(
            -(q.x * w.x) - q.y * w.y - q.z * w.z,
            q.w * w.x + q.y * w.z - q.z * w.y,
            q.w * w.y - q.x * w.z + q.z * w.x,
            q.w * w.z + q.x * w.y - q.y * w.x,
        );
        let r = if r.is_finite() {
            r
        } else {
            self.multiply(&Self::pure(omega_body))
        };
        r.scale(S::lit(0.5))
    }

    /// The quaternion rate `q̇ = ½ [0, ω_world] ⊗ q = ½ Q̄(q) [0, ω_world]` for the
    /// angular velocity in the **world** frame (printed as (2.9), labelled there as
    /// the body-frame case; see the module docs).
    #[inline]
    #[must_use]
    pub fn derivative_from_world_rate(&self, omega_world: &Vector3<S>) -> Self {
        Self::pure(omega_world).multiply(self).scale(S::lit(0.5))
    }

    /// The body-frame angular velocity `ω_body = 2 vec(q* ⊗ q̇)` from a quaternion rate,
    /// the inverse of [`Quaternion::derivative_from_body_rate`]. Assumes `|q| = 1`;
    /// the component of `q̇` along `q` (a change of norm) is ignored.
    #[inline]
    #[must_use]
    pub fn body_rate_from_derivative(&self, q_dot: &Self) -> Vector3<S> {
        self.conjugate().multiply(q_dot).vector() * S::lit(2.0)
    }

    /// The world-frame angular velocity `ω_world = 2 vec(q̇ ⊗ q*)` from a quaternion
    /// rate, the inverse of [`Quaternion::derivative_from_world_rate`]. Assumes
    /// `|q| = 1`. Equals `R(q) ω_body`.
    #[inline]
    #[must_use]
    pub fn world_rate_from_derivative(&self, q_dot: &Self) -> Vector3<S> {
        q_dot.multiply(&self.conjugate()).vector() * S::lit(2.0)
    }

    /// The attitude of ZYX (yaw-pitch-roll) Euler angles, (2.18):
    /// `R = R_z(yaw) R_y(pitch) R_x(roll)`, i.e.
    /// `q = q_z(yaw) ⊗ q_y(pitch) ⊗ q_x(roll)`: yaw about world z, then pitch about
    /// the new y, then roll about the new x. Radians.
    ///
    /// ```
    /// use quadcart_core::Quaternion;
    /// let q = Quaternion::from_euler_zyx(0.1, -0.2, 3.0);
    /// let rpy = q.to_euler_zyx();
    /// assert!((rpy - nalgebra::Vector3::new(0.1, -0.2, 3.0)).norm() < 1e-14);
    /// ```
    #[must_use]
    pub fn from_euler_zyx(roll: S, pitch: S, yaw: S) -> Self {
        let half = S::lit(0.5);
        let (sr, cr) = ((half * roll).sine(), (half * roll).cosine());
        let (sp, cp) = ((half * pitch).sine(), (half * pitch).cosine());
        let (sy, cy) = ((half * yaw).sine(), (half * yaw).cosine());
        Self::new(
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        )
    }

    /// The ZYX Euler angles `[roll, pitch, yaw]` of the attitude, (2.19), with roll
    /// and yaw in `(-π, π]` and pitch in `[-π/2, π/2]`. The inverse of
    /// [`Quaternion::from_euler_zyx`]: `from_euler_zyx(to_euler_zyx(q)) == ±q` for
    /// every unit `q`, to rounding. `q` need not be normalised (it must not be zero).
    ///
    /// Equivalent to (2.19), but computed from the half-angle identities (with
    /// `a, b, c` half of roll, pitch, yaw)
    /// `w + y = (cos b + sin b) cos(c - a)`, `z - x = (cos b + sin b) sin(c - a)`,
    /// `w - y = (cos b - sin b) cos(c + a)`, `z + x = (cos b - sin b) sin(c + a)`:
    /// pitch is `atan2(sin, cos)` rather than an `asin` (which near `±90°` loses
    /// half the digits), and the combination of roll and yaw that the attitude
    /// determines is computed from the components that do not vanish.
    ///
    /// **Gimbal lock**: within `2e-10` rad of pitch `±90°` only `yaw - roll`
    /// (at `+90°`) or `yaw + roll` (at `-90°`) is defined. Then roll is set to 0,
    /// pitch to exactly `±π/2`, and yaw to the angle that reproduces the rotation.
    ///
    /// ```
    /// use quadcart_core::Quaternion;
    /// use core::f64::consts::FRAC_PI_2;
    /// let q = Quaternion::from_euler_zyx(0.3, FRAC_PI_2, 0.5);
    /// let rpy = q.to_euler_zyx();
    /// assert_eq!((rpy.x, rpy.y), (0.0, FRAC_PI_2));
    /// assert!((rpy.z - 0.2).abs() < 1e-12); // yaw - roll is what is defined
    /// assert!(q.angle_to(&Quaternion::from_euler_zyx(rpy.x, rpy.y, rpy.z)) < 1e-12);
    /// ```
    #[must_use]
    pub fn to_euler_zyx(&self) -> Vector3<S> {
        let Self { w, x, y, z } = *self;
        let (plus_cos, plus_sin) = (w + y, z - x);
        let (minus_cos, minus_sin) = (w - y, z + x);
        // |q| |cos b + sin b| and |q| |cos b - sin b|.
        let r_plus = (plus_cos * plus_cos + plus_sin * plus_sin).sqrt();
        let r_minus = (minus_cos * minus_cos + minus_sin * minus_sin).sqrt();
        // c - a and c + a, each up to a multiple of π (the sign of q).
        let half_diff = plus_sin.atan2(plus_cos);
        let half_sum = minus_sin.atan2(minus_cos);
        let (ratio, two) = (S::tolerance(GIMBAL_LOCK_RATIO), S::lit(2.0));
        if r_minus <= ratio * r_plus {
            Vector3::new(S::zero(), S::frac_pi_2(), wrap_angle(two * half_diff))
        } else if r_plus <= ratio * r_minus {
            Vector3::new(S::zero(), -S::frac_pi_2(), wrap_angle(two * half_sum))
        } else {
            // |q|² sin(pitch) = 2 (w y - x z), |q|² cos(pitch) = r_plus r_minus.
            let pitch = (two * (w * y - x * z)).atan2(r_plus * r_minus);
            Vector3::new(
                wrap_angle(half_sum - half_diff),
                pitch,
                wrap_angle(half_sum + half_diff),
            )
        }
    }

    /// The rotation by `angle` (right-handed, radians) about `axis`:
    /// `[cos(angle/2), sin(angle/2) axis/|axis|]`. `axis` need not be a unit vector.
    ///
    /// # Errors
    /// [`CoreError::ZeroQuaternion`] if `axis` is the zero vector.
    pub fn from_axis_angle(axis: &Vector3<S>, angle: S) -> Result<Self, CoreError> {
        let n = axis.dot(axis).sqrt();
        if n <= S::zero() {
            return Err(CoreError::ZeroQuaternion);
        }
        let half = S::lit(0.5);
        let s = (half * angle).sine() / n;
        Ok(Self::new(
            (half * angle).cosine(),
            axis.x * s,
            axis.y * s,
            axis.z * s,
        ))
    }

    /// The quaternion exponential, for any quaternion:
    /// `exp([w, v]) = e^w [cos|v|, sin(|v|) v/|v|]` (a series is used for small `|v|`).
    /// For a pure quaternion `[0, θ/2]` it is the rotation by the rotation vector `θ`
    /// ([`Quaternion::from_rotation_vector`]).
    #[must_use]
    pub fn exp(&self) -> Self {
        let v = self.vector();
        let angle = v.dot(&v).sqrt();
        let e = self.w.exp();
        let s = e * sinc(angle);
        Self::new(e * angle.cosine(), v.x * s, v.y * s, v.z * s)
    }

    /// The quaternion logarithm, principal branch:
    /// `log q = [ln|q|, atan2(|v|, w) v/|v|]`, with the vector part of norm in `[0, π]`.
    /// For a unit quaternion the result is pure, `[0, θ/2]` with `θ` the rotation
    /// vector of `q` (not canonicalised: `log(-q) ≠ log(q)`), and
    /// `exp(log q) = q`. `log(exp p) = p` when `|vec p| < π`.
    ///
    /// Edge cases: a negative real `q` (where the axis is undefined) gets its vector
    /// part along x, `[ln|q|, π, 0, 0]`; the zero quaternion gives `[-∞, 0, 0, 0]`.
    #[must_use]
    pub fn log(&self) -> Self {
        let v = self.vector();
        let vn = v.dot(&v).sqrt();
        let scalar = self.norm().ln();
        let f = if self.w >= S::zero() {
            atan2_over(vn, self.w)
        } else if vn > S::zero() {
            vn.atan2(self.w) / vn
        } else {
            return Self::new(scalar, S::pi(), S::zero(), S::zero());
        };
        Self::new(scalar, v.x * f, v.y * f, v.z * f)
    }

    /// The exponential map from a rotation vector `θ` (axis times angle, radians):
    /// `[cos(|θ|/2), sin(|θ|/2) θ/|θ|]`, with a Taylor series near `θ = 0` so it is
    /// exact to rounding for tiny angles. Always a unit quaternion.
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use quadcart_core::Quaternion;
    /// let theta = Vector3::new(1e-9, -2e-9, 0.5e-9);
    /// let q = Quaternion::from_rotation_vector(&theta);
    /// assert!((q.to_rotation_vector() - theta).norm() < 1e-24);
    /// ```
    #[must_use]
    pub fn from_rotation_vector(theta: &Vector3<S>) -> Self {
        let half = S::lit(0.5) * theta.dot(theta).sqrt();
        // sin(|θ|/2) / |θ| = ½ sinc(|θ|/2).
        let s = S::lit(0.5) * sinc(half);
        Self::new(half.cosine(), theta.x * s, theta.y * s, theta.z * s)
    }

    /// The logarithmic map: the rotation vector (axis times angle) of the attitude,
    /// with angle in `[0, π]` (`q` is first canonicalised to `w >= 0`, so `q` and `-q`
    /// give the same vector). Accurate near 0 (series) and near `π` (uses `atan2`, not
    /// `acos`). The inverse of [`Quaternion::from_rotation_vector`] for `|θ| < π`.
    /// `q` need not be normalised; the zero quaternion gives the zero vector.
    #[must_use]
    pub fn to_rotation_vector(&self) -> Vector3<S> {
        let q = if self.w < S::zero() { -*self } else { *self };
        let v = q.vector();
        let vn = v.dot(&v).sqrt();
        v * (S::lit(2.0) * atan2_over(vn, q.w))
    }

    /// Propagates the attitude over `dt` at the constant body rate `ω_body`:
    /// `q ⊗ from_rotation_vector(ω_body dt)`, the exact solution of
    /// `q̇ = ½ q ⊗ [0, ω_body]` (i.e. `q ⊗ exp([0, ω_body dt / 2])`). Keeps `|q|` to
    /// rounding; it does not renormalise.
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use quadcart_core::Quaternion;
    /// // Half a turn a second about body z, for one second.
    /// let omega = Vector3::new(0.0, 0.0, core::f64::consts::PI);
    /// let q = Quaternion::IDENTITY.integrate_body_rate(&omega, 1.0);
    /// assert!((q.rotate(&Vector3::x()) + Vector3::x()).norm() < 1e-15);
    /// ```
    #[must_use]
    pub fn integrate_body_rate(&self, omega_body: &Vector3<S>, dt: S) -> Self {
        self.multiply(&Self::from_rotation_vector(&(omega_body * dt)))
    }

    /// The angle in `[0, π]` of the rotation that takes `self` to `other`, i.e. of
    /// `self* ⊗ other`. Invariant to the sign of either quaternion; computed with
    /// `atan2`, so accurate for small angles. Assumes unit quaternions (else it is the
    /// angle between `self/|self|` and `other/|other|`).
    #[must_use]
    pub fn angle_to(&self, other: &Self) -> S {
        let d = self.conjugate().multiply(other);
        let v = d.vector();
        S::lit(2.0) * v.dot(&v).sqrt().atan2(d.w.abs())
    }
}

/// The Hamilton product of (2.2), computed directly.
#[inline]
fn hamilton<S: Real>(p: &Quaternion<S>, q: &Quaternion<S>) -> Quaternion<S> {
    Quaternion::new(
        p.w * q.w - p.x * q.x - p.y * q.y - p.z * q.z,
        p.w * q.x + p.x * q.w + p.y * q.z - p.z * q.y,
        p.w * q.y - p.x * q.z + p.y * q.w + p.z * q.x,
        p.w * q.z + p.x * q.y - p.y * q.x + p.z * q.w,
    )
}

/// `x · 2ᵏ` for `k` in `[2 MIN_EXPONENT, 2 MAX_EXPONENT]` (`[-2044, 2046]` in
/// `f64`), in two steps of at most `2^MAX_EXPONENT` each ([`Real::pow2`]), so exact
/// unless the result itself overflows or underflows.
#[inline]
fn times_pow2<S: Real>(x: S, k: i32) -> S {
    let half = k / 2;
    x * S::pow2(half) * S::pow2(k - half)
}

/// `sin(x) / x`, with its Taylor series for small `|x|` (finite at 0).
fn sinc<S: Real>(x: S) -> S {
    if x.abs() < S::lit(SINC_SERIES_BELOW) {
        let x2 = x * x;
        S::one() - x2 / S::lit(6.0) * (S::one() - x2 / S::lit(20.0))
    } else {
        x.sine() / x
    }
}

/// `atan2(s, c) / s` for `s >= 0` and `c >= 0`, with the series of `atan(r)/r` when
/// `s` is small against `c`; 0 when both are 0.
fn atan2_over<S: Real>(s: S, c: S) -> S {
    if s > S::lit(ATAN_SERIES_BELOW) * c {
        s.atan2(c) / s
    } else if c > S::zero() {
        let r = s / c;
        (S::one() - r * r / S::lit(3.0)) / c
    } else {
        S::zero()
    }
}

/// The cross-product (skew-symmetric) matrix of `v`: `skew(a) * b == a × b`.
///
/// ```
/// use nalgebra::Vector3;
/// use quadcart_core::quaternion::skew;
/// let (a, b) = (Vector3::new(1.0, 2.0, 3.0), Vector3::new(-4.0, 0.5, 2.0));
/// assert_eq!(skew(&a) * b, a.cross(&b));
/// ```
#[must_use]
pub fn skew<S: Real>(v: &Vector3<S>) -> Matrix3<S> {
    let o = S::zero();
    #[rustfmt::skip]
    let m = Matrix3::new(
        o, -v.z, v.y,
        v.z, o, -v.x,
        -v.y, v.x, o,
    );
    m
}

/// Implements a binary operator for the four owned/borrowed operand combinations
/// by calling `$f(&Quaternion<S>, &Quaternion<S>) -> Quaternion<S>`.
macro_rules! binary_op {
    ($trait:ident, $method:ident, $f:path, $doc:literal) => {
        impl<S: Real> $trait<Quaternion<S>> for Quaternion<S> {
            type Output = Quaternion<S>;
            #[doc = $doc]
            #[inline]
            fn $method(self, rhs: Quaternion<S>) -> Quaternion<S> {
                $f(&self, &rhs)
            }
        }
        impl<S: Real> $trait<&Quaternion<S>> for Quaternion<S> {
            type Output = Quaternion<S>;
            #[doc = $doc]
            #[inline]
            fn $method(self, rhs: &Quaternion<S>) -> Quaternion<S> {
                $f(&self, rhs)
            }
        }
        impl<S: Real> $trait<Quaternion<S>> for &Quaternion<S> {
            type Output = Quaternion<S>;
            #[doc = $doc]
            #[inline]
            fn $method(self, rhs: Quaternion<S>) -> Quaternion<S> {
                $f(self, &rhs)
            }
        }
        impl<S: Real> $trait<&Quaternion<S>> for &Quaternion<S> {
            type Output = Quaternion<S>;
            #[doc = $doc]
            #[inline]
            fn $method(self, rhs: &Quaternion<S>) -> Quaternion<S> {
                $f(self, rhs)
            }
        }
    };
}

/// The component-wise difference `a - b`.
#[inline]
fn difference<S: Real>(a: &Quaternion<S>, b: &Quaternion<S>) -> Quaternion<S> {
    Quaternion::new(a.w - b.w, a.x - b.x, a.y - b.y, a.z - b.z)
}

binary_op!(
    Mul,
    mul,
    Quaternion::multiply,
    "The Hamilton product, [`Quaternion::multiply`]."
);
binary_op!(
    Add,
    add,
    Quaternion::add,
    "The component-wise sum, [`Quaternion::add`]."
);
binary_op!(Sub, sub, difference, "The component-wise difference.");

impl<S: Real> Mul<S> for Quaternion<S> {
    type Output = Quaternion<S>;
    /// Every component times `s`, [`Quaternion::scale`].
    #[inline]
    fn mul(self, s: S) -> Quaternion<S> {
        self.scale(s)
    }
}

/// `s * q` for each scalar type (a foreign type on the left cannot be generic).
macro_rules! scalar_times_quaternion {
    ($($s:ty),*) => {$(
        impl Mul<Quaternion<$s>> for $s {
            type Output = Quaternion<$s>;
            /// Every component times `self`, [`Quaternion::scale`].
            #[inline]
            fn mul(self, q: Quaternion<$s>) -> Quaternion<$s> {
                q.scale(self)
            }
        }
    )*};
}
scalar_times_quaternion!(f32, f64);

impl<S: Real> Neg for Quaternion<S> {
    type Output = Quaternion<S>;
    /// Every component negated: the same rotation as `self`.
    #[inline]
    fn neg(self) -> Quaternion<S> {
        Quaternion::new(-self.w, -self.x, -self.y, -self.z)
    }
}

impl<S: Real> Neg for &Quaternion<S> {
    type Output = Quaternion<S>;
    /// Every component negated: the same rotation as `self`.
    #[inline]
    fn neg(self) -> Quaternion<S> {
        -*self
    }
}

impl<S: Real> From<nalgebra::UnitQuaternion<S>> for Quaternion<S> {
    /// Converts from nalgebra, whose storage order is `[x, y, z, w]`; the rotation is
    /// the same (nalgebra is also Hamilton, and `transform_vector` is `q v q*`).
    fn from(q: nalgebra::UnitQuaternion<S>) -> Self {
        Self::new(q.w, q.i, q.j, q.k)
    }
}

impl<S: Real> From<Quaternion<S>> for nalgebra::Quaternion<S> {
    /// Converts to nalgebra's quaternion (not renormalised).
    fn from(q: Quaternion<S>) -> Self {
        nalgebra::Quaternion::new(q.w, q.x, q.y, q.z)
    }
}
