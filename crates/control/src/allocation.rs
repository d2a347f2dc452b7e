//! Control allocation: from a wrench `[collective, τx, τy, τz]` to rotor
//! thrusts in `[0, max_thrust]`, with priority saturation.
//!
//! The effectiveness matrix `B(γ)` ([`Vehicle::effectiveness`]) maps rotor
//! thrusts to the wrench about the current combined centre of mass; with four
//! rotors it is square, so a feasible wrench has the one allocation
//! `T = B⁻¹ W`. When that leaves the box `0 ≤ T_i ≤ max_thrust_i`, something
//! must give, and what matters most for a multirotor is that the thrust
//! *direction* follows the command: roll and pitch torque first, then the
//! collective, then yaw (whose loss only turns the vehicle about its thrust
//! axis). With `c = B⁻¹e₁` (thrusts per newton of collective),
//! `r = B⁻¹[0, τx, τy, 0]` and `y = B⁻¹[0, 0, 0, τz]` every candidate is
//!
//! ```text
//! T(a, k, k_y) = a c + k r + k_y y,   a the collective (N), k, k_y ∈ [0, 1]
//! ```
//!
//! 1. **Roll/pitch.** For a given `k` each rotor bounds `a` on both sides,
//!    affinely in `k`: for `c_i > 0`, `−k r_i/c_i ≤ a ≤ (T̄_i − k r_i)/c_i`, for
//!    `c_i < 0` the same with the bounds swapped (a rotor with `c_i = 0` bounds
//!    `k` directly). Some `a` exists iff every lower bound lies below every
//!    upper bound; each pair is one linear inequality in `k`, true at `k = 0`
//!    (all thrusts zero), so the largest feasible `k` is the smallest root over
//!    the pairs, capped at 1. Closed form, 12 pairs for 4 rotors.
//! 2. **Collective.** `a` = the demanded collective clamped to that rotor
//!    interval at the chosen `k`.
//! 3. **Yaw.** The largest `k_y ∈ [0, 1]` that keeps every rotor in the box, one
//!    ratio per rotor.
//!
//! The torque direction about x-y is therefore kept exactly and only its size
//! shrinks; the collective is kept whenever the full roll/pitch torque leaves
//! room for it; a pure yaw overload never disturbs roll, pitch or collective.
//! Any rotor layout whose `B` is invertible works (tilted axes included), and
//! any sign of `c_i`.
//!
//! Generic over the scalar `S` of the vehicle (`f64` by default, `f32`
//! onboard): the closed form keeps its priorities in `f32` and only the
//! thrusts are rounded.

use nalgebra::{Matrix4, Vector3, Vector4};
use quadcart_core::{CoreError, ROTOR_COUNT, Real, Vehicle};

use crate::error::{ControlError, finite, finite_all};

/// Below this `|c_i|` (N per N of collective) a rotor is taken as not
/// contributing to the collective at all (in `f32`, `Real::tolerance` raises
/// it above rounding).
const NO_COLLECTIVE: f64 = 1e-12;

/// The result of one allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation<S = f64> {
    /// Rotor thrusts, N, each in `[0, max_thrust_i]`.
    pub thrusts: Vector4<S>,
    /// The wrench they produce, `B thrusts`.
    pub wrench: Vector4<S>,
    /// The fraction `k` of the roll/pitch torque kept, in `[0, 1]`.
    pub torque_scale: S,
    /// The fraction `k_y` of the yaw torque kept, in `[0, 1]`.
    pub yaw_scale: S,
    /// Whether anything was reduced (`k < 1`, `k_y < 1` or the collective changed).
    pub saturated: bool,
}

/// An effectiveness matrix, its inverse and the rotors' thrust limits.
///
/// ```
/// use nalgebra::Vector4;
/// use quadcart_control::Allocator;
/// use quadcart_core::{GRAVITY, Vehicle};
///
/// let vehicle = Vehicle::prometheus();
/// let allocator = Allocator::new(&vehicle, 0.3)?;
/// // A feasible wrench is met exactly.
/// let w = Vector4::new(vehicle.total_mass() * GRAVITY, 0.1, -0.2, 0.01);
/// let a = allocator.allocate(&w)?;
/// assert!(!a.saturated && (a.wrench - w).norm() < 1e-12);
/// // Too much yaw: roll, pitch and collective stay, yaw shrinks.
/// let w = Vector4::new(vehicle.total_mass() * GRAVITY, 0.1, -0.2, 5.0);
/// let a = allocator.allocate(&w)?;
/// assert!(a.saturated && a.yaw_scale < 1.0);
/// assert!((a.wrench.fixed_rows::<3>(0) - w.fixed_rows::<3>(0)).norm() < 1e-12);
/// # Ok::<(), quadcart_control::ControlError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocator<S = f64> {
    effectiveness: Matrix4<S>,
    inverse: Matrix4<S>,
    max_thrust: Vector4<S>,
}

impl<S: Real> Allocator<S> {
    /// The allocator of `vehicle` with its cart at `cart_angle` (rad).
    ///
    /// # Errors
    /// [`ControlError::NonFinite`] for a non-finite angle, as
    /// [`Self::from_effectiveness`] otherwise.
    pub fn new(vehicle: &Vehicle<S>, cart_angle: S) -> Result<Self, ControlError> {
        finite(cart_angle, "cart_angle")?;
        let rotors = vehicle.rotors();
        let max_thrust = Vector4::from_fn(|i, _| rotors[i].max_thrust);
        Self::from_effectiveness(&vehicle.effectiveness(cart_angle), &max_thrust)
    }

    /// The allocator of an effectiveness matrix (columns: rotors; rows:
    /// collective along body z, torque x, y, z) and the rotors' maximum thrusts.
    ///
    /// # Errors
    /// [`ControlError::NonFinite`] for non-finite entries,
    /// [`ControlError::NonPositive`] for a maximum thrust that is not positive,
    /// `ControlError::Core(CoreError::RotorsNotControllable)` if `B` cannot be
    /// inverted.
    pub fn from_effectiveness(
        effectiveness: &Matrix4<S>,
        max_thrust: &Vector4<S>,
    ) -> Result<Self, ControlError> {
        finite_all(effectiveness.iter(), "effectiveness")?;
        for t in max_thrust {
            crate::error::positive(*t, "max_thrust")?;
        }
        let inverse = effectiveness
            .try_inverse()
            .filter(|m| m.iter().all(|x| x.is_finite()))
            .ok_or(ControlError::Core(CoreError::RotorsNotControllable))?;
        Ok(Self {
            effectiveness: *effectiveness,
            inverse,
            max_thrust: *max_thrust,
        })
    }

    /// The effectiveness matrix `B`.
    #[must_use]
    pub fn effectiveness(&self) -> &Matrix4<S> {
        &self.effectiveness
    }

    /// The rotors' maximum thrusts, N.
    #[must_use]
    pub fn max_thrust(&self) -> &Vector4<S> {
        &self.max_thrust
    }

    /// Rotor thrusts for `wrench` = `[collective N, τx, τy, τz N·m]`, with
    /// priority saturation (module docs) when it is not feasible.
    ///
    /// # Errors
    /// [`ControlError::NonFinite`] for a non-finite wrench (`wrench`).
    pub fn allocate(&self, wrench: &Vector4<S>) -> Result<Allocation<S>, ControlError> {
        finite_all(wrench.iter(), "wrench")?;
        let exact = self.inverse * wrench;
        if self.in_box(&exact) {
            return Ok(Allocation {
                thrusts: exact,
                wrench: self.effectiveness * exact,
                torque_scale: S::one(),
                yaw_scale: S::one(),
                saturated: false,
            });
        }
        let c: Vector4<S> = self.inverse.column(0).into();
        let r: Vector4<S> = self.inverse.column(1) * wrench[1] + self.inverse.column(2) * wrench[2];
        let y: Vector4<S> = self.inverse.column(3) * wrench[3];

        let k = self.largest_torque_scale(&c, &r);
        let (lo, hi) = self.collective_interval(&c, &r, k);
        let collective = if lo <= hi {
            wrench[0].clamp(lo, hi)
        } else {
            // Only by rounding at the largest k: the interval is a point.
            S::lit(0.5) * (lo + hi)
        };
        let base = c * collective + r * k;
        let k_yaw = self.room(&base, &y).min(S::one());
        let thrusts =
            Vector4::from_fn(|i, _| (base[i] + k_yaw * y[i]).clamp(S::zero(), self.max_thrust[i]));
        Ok(Allocation {
            thrusts,
            wrench: self.effectiveness * thrusts,
            torque_scale: k,
            yaw_scale: k_yaw,
            saturated: k < S::one() || k_yaw < S::one() || collective != wrench[0],
        })
    }

    /// The largest torque magnitude about each body axis alone (the other
    /// torques zero) that keeps every rotor in the box at the collective
    /// `collective` (N, clamped into what the rotors can give), the smaller of
    /// the two signs, N·m. Zero for an axis if the collective alone already
    /// puts a rotor on a limit.
    ///
    /// ```
    /// use quadcart_control::Allocator;
    /// use quadcart_core::{GRAVITY, Vehicle};
    ///
    /// // The Prometheus hovering with its cart forward (γ = 0): the rear
    /// // rotors carry 3.1 N, so 2.2 N·m of roll or pitch, but only 0.19 N·m of
    /// // yaw (rotor reaction torque is 0.016 N·m per newton of thrust).
    /// let vehicle = Vehicle::prometheus();
    /// let allocator = Allocator::new(&vehicle, 0.0)?;
    /// let tau = allocator.torque_authority(vehicle.total_mass() * GRAVITY);
    /// assert!((tau.x - 2.178).abs() < 1e-3 && (tau.y - 2.178).abs() < 1e-3);
    /// assert!((tau.z - 0.1914).abs() < 1e-4);
    /// // No thrust, no torque.
    /// assert_eq!(allocator.torque_authority(0.0).norm(), 0.0);
    /// # Ok::<(), quadcart_control::ControlError>(())
    /// ```
    #[must_use]
    pub fn torque_authority(&self, collective: S) -> Vector3<S> {
        let c: Vector4<S> = self.inverse.column(0).into();
        let zero = Vector4::zeros();
        let (lo, hi) = self.collective_interval(&c, &zero, S::zero());
        let base = c * collective.clamp(lo.max(S::zero()), hi.max(S::zero()));
        Vector3::from_fn(|axis, _| {
            let b: Vector4<S> = self.inverse.column(axis + 1).into();
            self.room(&base, &b).min(self.room(&base, &-b))
        })
    }

    fn in_box(&self, t: &Vector4<S>) -> bool {
        t.iter()
            .zip(self.max_thrust.iter())
            .all(|(t, max)| *t >= S::zero() && *t <= *max)
    }

    /// The rotor `i`'s bounds on the collective `a` as affine functions of the
    /// roll/pitch scale `k`: `(lower, upper)` each as `(value at 0, slope)`,
    /// `None` for a rotor that does not contribute to the collective.
    fn bounds(&self, c: &Vector4<S>, r: &Vector4<S>, i: usize) -> Option<[(S, S); 2]> {
        if c[i].abs() <= S::tolerance(NO_COLLECTIVE) {
            return None;
        }
        let slope = -r[i] / c[i];
        let far = self.max_thrust[i] / c[i];
        Some(if c[i] > S::zero() {
            [(S::zero(), slope), (far, slope)]
        } else {
            [(far, slope), (S::zero(), slope)]
        })
    }

    /// The largest `k ∈ [0, 1]` for which some collective keeps `a c + k r` in the box.
    fn largest_torque_scale(&self, c: &Vector4<S>, r: &Vector4<S>) -> S {
        let mut k = S::one();
        for i in 0..ROTOR_COUNT {
            match self.bounds(c, r, i) {
                None => {
                    // 0 ≤ k r_i ≤ T̄_i directly.
                    if r[i] > S::zero() {
                        k = k.min(self.max_thrust[i] / r[i]);
                    } else if r[i] < S::zero() {
                        k = S::zero();
                    }
                }
                Some([(lower0, lower_slope), _]) => {
                    for j in 0..ROTOR_COUNT {
                        if j == i {
                            continue;
                        }
                        if let Some([_, (upper0, upper_slope)]) = self.bounds(c, r, j) {
                            // lower_i(k) ≤ upper_j(k), with lower0 ≤ 0 ≤ upper0.
                            let rate = lower_slope - upper_slope;
                            if rate > S::zero() {
                                k = k.min((upper0 - lower0) / rate);
                            }
                        }
                    }
                }
            }
        }
        k.max(S::zero())
    }

    /// The interval of collectives that keeps `a c + k r` in the box.
    fn collective_interval(&self, c: &Vector4<S>, r: &Vector4<S>, k: S) -> (S, S) {
        let (mut lo, mut hi) = (S::lit(f64::NEG_INFINITY), S::lit(f64::INFINITY));
        for i in 0..ROTOR_COUNT {
            if let Some([(l0, ls), (u0, us)]) = self.bounds(c, r, i) {
                lo = lo.max(l0 + ls * k);
                hi = hi.min(u0 + us * k);
            }
        }
        (lo, hi)
    }

    /// The largest `s ≥ 0` that keeps `base + s direction` in the box (`base`
    /// in it), infinite if no rotor limits it.
    fn room(&self, base: &Vector4<S>, direction: &Vector4<S>) -> S {
        let mut s = S::lit(f64::INFINITY);
        for i in 0..ROTOR_COUNT {
            if direction[i] > S::zero() {
                s = s.min((self.max_thrust[i] - base[i]) / direction[i]);
            } else if direction[i] < S::zero() {
                s = s.min(base[i] / -direction[i]);
            }
        }
        s.max(S::zero())
    }
}

/// One-off allocation for `vehicle` with the cart at `cart_angle`: builds the
/// [`Allocator`] and allocates `wrench`.
///
/// # Errors
/// As [`Allocator::new`] and [`Allocator::allocate`].
pub fn allocate<S: Real>(
    vehicle: &Vehicle<S>,
    cart_angle: S,
    wrench: &Vector4<S>,
) -> Result<Allocation<S>, ControlError> {
    Allocator::new(vehicle, cart_angle)?.allocate(wrench)
}
