//! The cart on its ring (thesis 2.2.3).
//!
//! The lidar cart runs on a circle of radius `r` around `ring_centre`, in the
//! plane spanned by the orthonormal `ring_axes` `[a₁, a₂]`: at angle `γ` its
//! centre of mass is `p(γ) = c + r (cos γ a₁ + sin γ a₂)` and the cart is turned
//! by `γ` about the ring normal `n = a₁ × a₂` (its own inertia is given at
//! `γ = 0`). The combined centre of mass is the mass-weighted mean (2.32); the
//! combined inertia follows from the parallel-axis theorem, or from a table
//! `I(γ)` of CAD values interpolated linearly and periodically, as the thesis
//! suggests.
//!
//! [`CartProfile`] describes how the cart moves over time: fixed, at a constant
//! rate, or sweeping back and forth (smoothly, so that its acceleration is finite).
//!
//! Everything here is generic over the scalar `S` (`f64` by default, `f32`
//! onboard); a profile read from a scenario file is `f64`, and
//! [`CartProfile::cast`] rounds it for an `f32` loop.

use nalgebra::{Matrix3, Vector3};

use crate::Real;
use crate::error::{CoreError, Field};
use crate::quaternion::skew;
use crate::vehicle::{Body, finite_vector, positive, validate_inertia};

/// Largest number of rows of an [`InertiaTable`].
pub const MAX_INERTIA_ROWS: usize = 32;

/// Mass, centre of mass and inertia of the vehicle at one cart angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties<S: Real = f64> {
    /// Total mass, kg.
    pub mass: S,
    /// Combined centre of mass in the body frame (2.32), m.
    pub centre_of_mass: Vector3<S>,
    /// Inertia about the combined centre of mass, body axes, kg·m².
    pub inertia: Matrix3<S>,
}

/// A table of combined inertias `I(γ)` about the combined centre of mass, from CAD.
///
/// Angles are in `[0, 2π)`, strictly increasing; interpolation is linear and wraps
/// around the turn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertiaTable<S: Real = f64> {
    angles: [S; MAX_INERTIA_ROWS],
    inertias: [Matrix3<S>; MAX_INERTIA_ROWS],
    len: usize,
}

impl<S: Real> InertiaTable<S> {
    /// Builds a table from `(angle, inertia)` rows.
    ///
    /// # Errors
    /// [`CoreError::InvalidInertiaTable`] for fewer than 2 or more than
    /// [`MAX_INERTIA_ROWS`] rows or angles not strictly increasing within
    /// `[0, 2π)`; an inertia error for any row that is not a physical inertia.
    pub fn new(rows: &[(S, Matrix3<S>)]) -> Result<Self, CoreError> {
        if rows.len() < 2 || rows.len() > MAX_INERTIA_ROWS {
            return Err(CoreError::InvalidInertiaTable);
        }
        let mut table = Self {
            angles: [S::zero(); MAX_INERTIA_ROWS],
            inertias: [Matrix3::zeros(); MAX_INERTIA_ROWS],
            len: rows.len(),
        };
        let mut previous = -S::one();
        for (i, (angle, inertia)) in rows.iter().enumerate() {
            if !angle.is_finite()
                || *angle < S::zero()
                || *angle >= S::two_pi()
                || *angle <= previous
            {
                return Err(CoreError::InvalidInertiaTable);
            }
            validate_inertia(inertia, Field::indexed("cart.inertia_table.inertia", i))?;
            previous = *angle;
            table.angles[i] = *angle;
            table.inertias[i] = *inertia;
        }
        Ok(table)
    }

    /// The rows as `(angle, inertia)`.
    pub fn rows(&self) -> impl Iterator<Item = (S, Matrix3<S>)> + '_ {
        self.angles[..self.len]
            .iter()
            .copied()
            .zip(self.inertias[..self.len].iter().copied())
    }

    /// The interpolated inertia at `angle` (any real angle, rad).
    #[must_use]
    pub fn at(&self, angle: S) -> Matrix3<S> {
        let two_pi = S::two_pi();
        let a = angle - two_pi * (angle / two_pi).floor();
        let n = self.len;
        let upper = self.angles[..n].iter().position(|&x| x > a).unwrap_or(n);
        let (lo, hi) = if upper == 0 || upper == n {
            (n - 1, 0)
        } else {
            (upper - 1, upper)
        };
        let mut span = self.angles[hi] - self.angles[lo];
        let mut offset = a - self.angles[lo];
        if span <= S::zero() {
            span += two_pi;
        }
        if offset < S::zero() {
            offset += two_pi;
        }
        let w = offset / span;
        self.inertias[lo] * (S::one() - w) + self.inertias[hi] * w
    }

    /// The same table in another scalar type (rounded to `f32`, exact to `f64`).
    #[must_use]
    pub fn cast<T: Real>(&self) -> InertiaTable<T> {
        InertiaTable {
            angles: self.angles.map(Real::cast),
            inertias: self.inertias.map(|m| m.map(Real::cast)),
            len: self.len,
        }
    }
}

/// The cart and its ring.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cart<S: Real = f64> {
    /// Cart mass (with the lidar), kg.
    pub mass: S,
    /// Inertia about the cart's own centre of mass at `γ = 0`, body axes, kg·m²;
    /// all zeros for a point mass.
    pub inertia: Matrix3<S>,
    /// Centre of the ring in the body frame, m.
    pub ring_centre: Vector3<S>,
    /// Orthonormal pair `[a₁, a₂]` spanning the ring's plane; `γ = 0` is along `a₁`.
    pub ring_axes: [Vector3<S>; 2],
    /// Ring radius to the cart's centre of mass, m.
    pub radius: S,
    /// CAD inertias of the whole vehicle `I(γ)`; when present they replace the
    /// parallel-axis inertia.
    pub inertia_table: Option<InertiaTable<S>>,
}

impl<S: Real> Cart<S> {
    /// Checks every field; called by [`crate::Vehicle::new`].
    ///
    /// # Errors
    /// A [`CoreError`] naming the invalid `cart.*` field.
    pub fn validate(&self) -> Result<(), CoreError> {
        positive(self.mass, Field::new("cart.mass"))?;
        if self.inertia != Matrix3::zeros() {
            validate_inertia(&self.inertia, Field::new("cart.inertia"))?;
        }
        finite_vector(&self.ring_centre, Field::new("cart.ring_centre"))?;
        finite_vector(&self.ring_axes[0], Field::new("cart.ring_axes"))?;
        finite_vector(&self.ring_axes[1], Field::new("cart.ring_axes"))?;
        let [a1, a2] = self.ring_axes;
        let tolerance = S::lit(1e-6);
        if (a1.norm() - S::one()).abs() > tolerance
            || (a2.norm() - S::one()).abs() > tolerance
            || a1.dot(&a2).abs() > tolerance
        {
            return Err(CoreError::RingAxesNotOrthonormal);
        }
        positive(self.radius, Field::new("cart.radius"))?;
        Ok(())
    }

    /// The same cart in another scalar type (rounded to `f32`, exact to `f64`).
    #[must_use]
    pub fn cast<T: Real>(&self) -> Cart<T> {
        Cart {
            mass: self.mass.cast(),
            inertia: self.inertia.map(Real::cast),
            ring_centre: self.ring_centre.map(Real::cast),
            ring_axes: self.ring_axes.map(|a| a.map(Real::cast)),
            radius: self.radius.cast(),
            inertia_table: self.inertia_table.map(|t| t.cast()),
        }
    }

    /// The ring normal `n = a₁ × a₂` (the axis the cart turns about).
    #[inline]
    #[must_use]
    pub fn normal(&self) -> Vector3<S> {
        self.ring_axes[0].cross(&self.ring_axes[1])
    }

    /// The cart's centre of mass at angle `γ`, body frame, m.
    #[must_use]
    pub fn position(&self, angle: S) -> Vector3<S> {
        let [a1, a2] = self.ring_axes;
        self.ring_centre + (a1 * angle.cosine() + a2 * angle.sine()) * self.radius
    }

    /// `∂p/∂γ`, m/rad.
    #[must_use]
    pub fn position_tangent(&self, angle: S) -> Vector3<S> {
        let [a1, a2] = self.ring_axes;
        (a2 * angle.cosine() - a1 * angle.sine()) * self.radius
    }

    /// The cart's own inertia about its centre of mass at angle `γ`, body axes:
    /// `R_n(γ) I₀ R_n(γ)ᵀ`.
    #[must_use]
    pub fn own_inertia(&self, angle: S) -> Matrix3<S> {
        self.pose(angle).own_inertia
    }

    /// Everything about the cart at angle `γ` at once, with one sine and one
    /// cosine (the simulator's inner loop asks for all of it at every stage).
    #[inline]
    #[must_use]
    pub fn pose(&self, angle: S) -> CartPose<S> {
        let (s, c) = angle.sine_cosine();
        let [a1, a2] = self.ring_axes;
        let own_inertia = if self.has_isotropic_inertia() {
            self.inertia
        } else {
            let k = skew(&self.normal());
            let r = Matrix3::identity() + k * s + k * k * (S::one() - c);
            r * self.inertia * r.transpose()
        };
        CartPose {
            angle,
            position: self.ring_centre + (a1 * c + a2 * s) * self.radius,
            tangent: (a2 * c - a1 * s) * self.radius,
            own_inertia,
        }
    }

    /// Whether the cart's own inertia is the same in any axes (a point mass, a
    /// sphere), so that turning on the ring leaves it unchanged.
    #[inline]
    #[must_use]
    pub fn has_isotropic_inertia(&self) -> bool {
        let i = &self.inertia;
        let zero = S::zero();
        i.m12 == zero
            && i.m13 == zero
            && i.m23 == zero
            && i.m21 == zero
            && i.m31 == zero
            && i.m32 == zero
            && i.m11 == i.m22
            && i.m22 == i.m33
    }

    /// The combined mass properties of `body` and this cart at `pose`
    /// ([`Self::pose`] of the cart angle `γ`).
    #[inline]
    #[must_use]
    pub fn combined_with(&self, body: &Body<S>, pose: &CartPose<S>) -> MassProperties<S> {
        let mass = body.mass + self.mass;
        let p = pose.position;
        let com = (body.centre_of_mass * body.mass + p * self.mass) / mass;
        let inertia = match &self.inertia_table {
            Some(table) => table.at(pose.angle),
            // Both parallel-axis shifts to the combined centre of mass in one:
            // they sum to the reduced mass `m_b m_c / M` over `p − c_b`.
            None => {
                body.inertia
                    + pose.own_inertia
                    + inertia_shift(body.mass * self.mass / mass, &(p - body.centre_of_mass))
            }
        };
        MassProperties {
            mass,
            centre_of_mass: com,
            inertia,
        }
    }

    /// The cart's velocity and acceleration relative to the body frame at
    /// `pose` ([`Self::pose`] of `k.angle`) moving as `k`, m/s and m/s².
    #[inline]
    #[must_use]
    pub fn relative_motion(
        &self,
        pose: &CartPose<S>,
        k: &CartKinematics<S>,
    ) -> (Vector3<S>, Vector3<S>) {
        let centripetal = self.ring_centre - pose.position;
        (
            pose.tangent * k.rate,
            centripetal * (k.rate * k.rate) + pose.tangent * k.acceleration,
        )
    }
}

/// The cart at one angle: where it is, where it moves, how it is turned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPose<S: Real = f64> {
    /// `γ`, rad.
    pub angle: S,
    /// Centre of mass, body frame, m.
    pub position: Vector3<S>,
    /// `∂position/∂γ`, m/rad.
    pub tangent: Vector3<S>,
    /// Own inertia about its centre of mass, body axes, kg·m².
    pub own_inertia: Matrix3<S>,
}

/// The parallel-axis term `m (|d|² 1 - d dᵀ)`, kg·m².
#[inline]
#[must_use]
pub fn inertia_shift<S: Real>(mass: S, d: &Vector3<S>) -> Matrix3<S> {
    (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mass
}

/// Cart angle, rate and acceleration at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CartKinematics<S = f64> {
    /// Angle on the ring `γ`, rad.
    pub angle: S,
    /// `γ̇`, rad/s.
    pub rate: S,
    /// `γ̈`, rad/s².
    pub acceleration: S,
}

impl<S: Real> CartKinematics<S> {
    /// Held at `angle` (rad): rate and acceleration zero.
    #[must_use]
    pub fn held(angle: S) -> Self {
        Self {
            angle,
            rate: S::zero(),
            acceleration: S::zero(),
        }
    }

    /// The same kinematics in another scalar type (rounded to `f32`, exact to `f64`).
    #[must_use]
    pub fn cast<T: Real>(&self) -> CartKinematics<T> {
        CartKinematics {
            angle: self.angle.cast(),
            rate: self.rate.cast(),
            acceleration: self.acceleration.cast(),
        }
    }
}

/// The fastest cart a [`CartProfile`] may drive, rad/s: sixteen turns a
/// second, beyond any cart drive on a ring, while the simulator's physics
/// steps (1 ms by default) still resolve it at 0.1 rad per step. `1e300`
/// rad/s ended the first step with a non-finite state.
pub const MAX_CART_RATE: f64 = 100.0;

/// How the cart moves over time `t` (s, from the start of the flight).
///
/// With `std`, it reads and writes as a table tagged by `profile`
/// (`{ profile = "sweep", from = 0.0, to = 3.1, rate = 1.0 }`), the schema of
/// the scenario files' `[cart]` section.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "std",
    derive(serde::Serialize, serde::Deserialize),
    serde(tag = "profile", rename_all = "snake_case", deny_unknown_fields)
)]
pub enum CartProfile<S = f64> {
    /// Held at `angle` (rad).
    Fixed {
        /// Angle, rad.
        angle: S,
    },
    /// `γ(t) = initial_angle + rate · t`.
    ConstantRate {
        /// Angle at `t = 0`, rad.
        initial_angle: S,
        /// Rate, rad/s (either sign).
        rate: S,
    },
    /// Back and forth between `from` and `to`, starting at `from` at rest:
    /// `γ(t) = m - a cos(ω t)` with `m` the mid angle, `a` the half range and
    /// `ω = rate / a`, so `rate` (rad/s, positive) is the peak rate and the motion
    /// is smooth (finite acceleration `rate²/a` at the ends).
    Sweep {
        /// Start (and one end) of the sweep, rad.
        from: S,
        /// The other end, rad.
        to: S,
        /// Peak rate, rad/s.
        rate: S,
    },
}

impl<S: Real> Default for CartProfile<S> {
    fn default() -> Self {
        Self::Fixed { angle: S::zero() }
    }
}

impl<S: Real> CartProfile<S> {
    /// Checks the profile's numbers.
    ///
    /// # Errors
    /// Non-finite numbers, a sweep with equal ends or a non-positive rate.
    pub fn validate(&self) -> Result<(), CoreError> {
        let all_finite = match *self {
            Self::Fixed { angle } => angle.is_finite(),
            Self::ConstantRate {
                initial_angle,
                rate,
            } => initial_angle.is_finite() && rate.is_finite(),
            Self::Sweep { from, to, rate } => {
                from.is_finite() && to.is_finite() && rate.is_finite()
            }
        };
        if !all_finite {
            return Err(CoreError::InvalidCartProfile {
                reason: "angles and rates must be finite",
            });
        }
        if let Self::ConstantRate { rate, .. } | Self::Sweep { rate, .. } = *self
            && rate.abs() > S::lit(MAX_CART_RATE)
        {
            return Err(CoreError::InvalidCartProfile {
                reason: "the rate must be within ±100 rad/s (MAX_CART_RATE, docs/limits.md)",
            });
        }
        if let Self::Sweep { from, to, rate } = *self {
            if from == to {
                return Err(CoreError::InvalidCartProfile {
                    reason: "a sweep needs `to` different from `from`",
                });
            }
            if rate <= S::zero() {
                return Err(CoreError::InvalidCartProfile {
                    reason: "a sweep needs a positive rate",
                });
            }
        }
        Ok(())
    }

    /// Angle, rate and acceleration at time `t` (s).
    #[must_use]
    pub fn at(&self, t: S) -> CartKinematics<S> {
        match *self {
            Self::Fixed { angle } => CartKinematics::held(angle),
            Self::ConstantRate {
                initial_angle,
                rate,
            } => CartKinematics {
                angle: initial_angle + rate * t,
                rate,
                acceleration: S::zero(),
            },
            Self::Sweep { from, to, rate } => {
                let mid = S::lit(0.5) * (from + to);
                let half = S::lit(0.5) * (to - from);
                let w = rate / half.abs();
                let (s, c) = (w * t).sine_cosine();
                CartKinematics {
                    angle: mid - half * c,
                    rate: half * w * s,
                    acceleration: half * w * w * c,
                }
            }
        }
    }

    /// The angle at time `t`, rad.
    #[must_use]
    pub fn angle(&self, t: S) -> S {
        self.at(t).angle
    }

    /// The rate at time `t`, rad/s.
    #[must_use]
    pub fn rate(&self, t: S) -> S {
        self.at(t).rate
    }

    /// The acceleration at time `t`, rad/s².
    #[must_use]
    pub fn acceleration(&self, t: S) -> S {
        self.at(t).acceleration
    }

    /// The same profile in another scalar type (rounded to `f32`, exact to `f64`).
    #[must_use]
    pub fn cast<T: Real>(&self) -> CartProfile<T> {
        match *self {
            Self::Fixed { angle } => CartProfile::Fixed {
                angle: angle.cast(),
            },
            Self::ConstantRate {
                initial_angle,
                rate,
            } => CartProfile::ConstantRate {
                initial_angle: initial_angle.cast(),
                rate: rate.cast(),
            },
            Self::Sweep { from, to, rate } => CartProfile::Sweep {
                from: from.cast(),
                to: to.cast(),
                rate: rate.cast(),
            },
        }
    }
}
