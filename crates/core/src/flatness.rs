//! Differential flatness: from a trajectory of the centre of mass and yaw to the
//! attitude, body rates, angular acceleration, thrust, torques and rotor thrusts
//! that fly it.
//!
//! A multirotor whose rotors all push along body z is differentially flat in the
//! position of its centre of mass and its yaw (Mellinger & Kumar): every state
//! and input follows algebraically from those four outputs and their
//! derivatives, up to snap for position and the second derivative for yaw. The
//! planner uses the map to check that a trajectory is flyable
//! ([`flat_to_state`] at every sample), and the controller for its feed-forward
//! (desired attitude, rates and angular acceleration).
//!
//! # Derivation
//! The flat outputs are the **combined** centre of mass `p(t)` (world frame) and
//! yaw `ψ(t)`. With the rotor axes along body z the net rotor force is
//! `F = T z_B`, and Newton's law for the whole vehicle is `M p̈ = T z_B − M g e₃`
//! (this holds for the centre of mass even while the cart moves, because the
//! cart's push on the body is internal). With `f = p̈ + g e₃` (thrust per unit
//! mass), the heading `x_C = [cos ψ, sin ψ, 0]` and `y_C = [−sin ψ, cos ψ, 0]`:
//!
//! ```text
//! T = M |f|,   z_B = f / |f|
//! x_B = y_C × z_B / |y_C × z_B|,   y_B = z_B × x_B,   R = [x_B y_B z_B]   (body to world)
//! ```
//!
//! The constraint is `x_B · y_C = 0`: the body x axis lies in the vertical plane
//! of the heading and, upright, projects onto `+x_C`. So `ψ` is exactly the ZYX
//! (yaw-pitch-roll) yaw of `R`, the project's Euler convention
//! ([`Quaternion::to_euler_zyx`]), at any tilt short of upside down.
//!
//! This is **not** the construction of Mellinger & Kumar or of Lee et al.'s `b₁d`,
//! `y_B = z_B × x_C / |z_B × x_C|`, `x_B = y_B × z_B`: that one keeps `y_B · x_C = 0`,
//! which makes `ψ` the ZXY yaw; the ZYX yaw of that attitude is
//! `ψ + atan2(sin φ sin θ, cos θ) ≈ ψ + φ θ` (`φ`, `θ` its ZXY roll and pitch),
//! 11° off at 25° of both. A controller should take its desired attitude from
//! [`FlatAttitude::rotation`] so that attitude and feed-forward rates belong to
//! the same convention.
//!
//! Differentiating `Ṙ = R [ω]×` column by column gives `ẋ_B = ω_z y_B − ω_y z_B`
//! and `ż_B = ω_y x_B − ω_x y_B`. From `|f| ż_B = (1 − z_B z_Bᵀ) ḟ` (`ḟ` the jerk)
//! and `d/dt (x_B · y_C) = 0`:
//!
//! ```text
//! ω_x = −ż_B · y_B,   ω_y = ż_B · x_B,   ω_z = (ω_y (z_B · y_C) + ψ̇ (x_B · x_C)) / s
//! ```
//!
//! with `s = y_B · y_C = |y_C × z_B|`. This is exact; the common `ω_z ≈ ψ̇` is its
//! small-angle form. Once more with the snap `f̈`:
//! `z̈_B = (f̈ − 2 ż_B (z_B · ḟ) − z_B (ż_B · ḟ + z_B · f̈)) / |f|` and, from
//! `d²/dt² (x_B · y_C) = 0`,
//!
//! ```text
//! ω̇_x = −z̈_B · y_B + ω_y ω_z,   ω̇_y = z̈_B · x_B − ω_x ω_z
//! ω̇_z = (−ω_x ω_y s + (ω̇_y − ω_x ω_z)(z_B · y_C)
//!        + 2 ψ̇ (ω_z (y_B · x_C) − ω_y (z_B · x_C)) + ψ̈ (x_B · x_C)) / s
//! ```
//!
//! The torque about the combined centre of mass is Euler's `τ = I ω̇ + ω × I ω`
//! with `I = I(γ)` the inertia about it at the cart angle (plus the cart's
//! reaction in [`flat_to_state_with_cart`]), and the rotor thrusts solve
//! `B(γ) T_rotors = [T, τ]` with `B` the effectiveness matrix
//! ([`Vehicle::effectiveness`]). The body-frame origin, which the dynamics
//! state tracks, is at `p − R c(γ)`.
//!
//! # Assumptions and singularities
//! - **Net rotor force along body z.** True when every rotor axis is body z. With
//!   tilted rotors the effectiveness matrix's first row takes only the axes' z
//!   components, so the rotor thrusts returned give the right thrust along body z
//!   and the right torques, but they also produce a body x-y force that the map
//!   assumes is zero; it is returned as [`FlatState::residual_force`], and flying
//!   the feed-forward then accelerates the centre of mass off the trajectory by
//!   `R residual_force / M`. (An exact map for tilted rotors couples attitude and
//!   allocation and has no closed form.)
//! - **The cart.** [`flat_to_state`] holds the cart at `cart_angle` (the thesis'
//!   quasi-static model, [`crate::dynamics::CartCoupling::QuasiStatic`] with the
//!   cart fixed). [`flat_to_state_with_cart`] takes the cart's rate and acceleration
//!   too and adds its reaction torque, which makes it exact for a moving cart under
//!   [`crate::dynamics::CartCoupling::Full`].
//! - **Free fall** (`p̈ = −g e₃`, `T = 0`) leaves `z_B` undefined:
//!   [`CoreError::FlatnessSingular`]. A thrust vector pointing down is not an
//!   error: the map returns an inverted attitude with positive thrust (rotors only
//!   push along `+z_B`, so the collective thrust `T` is never negative, though
//!   single rotor thrusts can be when the torques ask for it). Upside down, `x_B`
//!   stays in the heading's vertical plane but points backwards (the continuation
//!   of a forward flip), so the ZYX yaw of `R` is then `ψ + π`.
//! - **Thrust horizontal and perpendicular to the heading** (`z_B ∥ y_C`, rolled
//!   ±90°): the yaw no longer fixes the attitude, [`CoreError::FlatnessSingular`].
//!   Pitching through ±90° (`z_B ∥ x_C`) is regular.
//!
//! Everything is fixed-size and allocation-free, works without `std`, and is
//! generic over the scalar `S` (`f64` by default, `f32` onboard). In `f32` the
//! two singularity tests use [`Real::tolerance`] (`7.6e-6` rather than `1e-9`),
//! so that rounding alone does not pass for a defined attitude.
//!
//! # Example
//! ```
//! use nalgebra::Vector3;
//! use quadcart_core::{GRAVITY, Quaternion, Vehicle};
//! use quadcart_core::dynamics::Dynamics;
//! use quadcart_core::flatness::{FlatOutput, flat_to_state};
//!
//! let vehicle = Vehicle::prometheus();
//! let hover = FlatOutput::hover(Vector3::new(1.0, 2.0, 3.0), 0.0);
//! let state = flat_to_state(&vehicle, 0.5, GRAVITY, &hover)?;
//! assert!(state.attitude.angle_to(&Quaternion::IDENTITY) < 1e-12);
//! assert!((state.thrust - vehicle.total_mass() * GRAVITY).abs() < 1e-12);
//! let hover_thrusts = Dynamics::new(vehicle).hover_thrusts(0.5)?;
//! assert!((state.rotor_thrusts - hover_thrusts).norm() < 1e-12);
//!
//! // Accelerating along +x at 2 m/s² pitches the body nose down (positive pitch).
//! let forward = FlatOutput { acceleration: Vector3::new(2.0, 0.0, 0.0), ..hover };
//! let state = flat_to_state(&vehicle, 0.5, GRAVITY, &forward)?;
//! let pitch = state.attitude.to_euler_zyx().y;
//! assert!((pitch - (2.0 / GRAVITY).atan()).abs() < 1e-12);
//! # Ok::<(), quadcart_core::CoreError>(())
//! ```

use nalgebra::{Matrix3, Vector3, Vector4};

use crate::Real;
use crate::cart::CartKinematics;
use crate::error::{CoreError, Field};
use crate::quaternion::{Quaternion, skew};
use crate::vehicle::Vehicle;

/// Below this ratio of `|p̈ + g e₃|` to `|p̈| + |g|` the vehicle is in free fall.
const FREE_FALL_RATIO: f64 = 1e-9;

/// Below this `|z_B × x_C|` the thrust direction is along the heading.
const HEADING_RATIO: f64 = 1e-9;

/// The flat outputs at one instant: the combined centre of mass and yaw with their
/// derivatives, world frame, SI units.
///
/// `Default` is at rest at the origin with zero yaw.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlatOutput<S: Real = f64> {
    /// Position of the combined centre of mass, m.
    pub position: Vector3<S>,
    /// Its velocity, m/s.
    pub velocity: Vector3<S>,
    /// Its acceleration, m/s².
    pub acceleration: Vector3<S>,
    /// Its jerk, m/s³.
    pub jerk: Vector3<S>,
    /// Its snap, m/s⁴.
    pub snap: Vector3<S>,
    /// Yaw `ψ` (ZYX), rad.
    pub yaw: S,
    /// `ψ̇`, rad/s.
    pub yaw_rate: S,
    /// `ψ̈`, rad/s².
    pub yaw_acceleration: S,
}

impl<S: Real> FlatOutput<S> {
    /// At rest at `position` with yaw `yaw`, all derivatives zero.
    #[must_use]
    pub fn hover(position: Vector3<S>, yaw: S) -> Self {
        Self {
            position,
            yaw,
            ..Self::default()
        }
    }

    /// From the position and its first four derivatives `[p, v, a, j, s]`
    /// (m, m/s, m/s², m/s³, m/s⁴) and the yaw with its first two
    /// `[ψ, ψ̇, ψ̈]` (rad, rad/s, rad/s²), as a trajectory evaluates them.
    #[must_use]
    pub fn from_derivatives(position: [Vector3<S>; 5], yaw: [S; 3]) -> Self {
        let [position, velocity, acceleration, jerk, snap] = position;
        let [yaw, yaw_rate, yaw_acceleration] = yaw;
        Self {
            position,
            velocity,
            acceleration,
            jerk,
            snap,
            yaw,
            yaw_rate,
            yaw_acceleration,
        }
    }

    /// Checks that every component is finite.
    ///
    /// # Errors
    /// [`CoreError::NonFinite`] naming the first non-finite field (`flat.position`, …).
    pub fn validate(&self) -> Result<(), CoreError> {
        let vectors = [
            (&self.position, "flat.position"),
            (&self.velocity, "flat.velocity"),
            (&self.acceleration, "flat.acceleration"),
            (&self.jerk, "flat.jerk"),
            (&self.snap, "flat.snap"),
        ];
        for (v, name) in vectors {
            if !v.iter().all(|x| x.is_finite()) {
                return Err(CoreError::NonFinite {
                    field: Field::new(name),
                });
            }
        }
        let scalars = [
            (self.yaw, "flat.yaw"),
            (self.yaw_rate, "flat.yaw_rate"),
            (self.yaw_acceleration, "flat.yaw_acceleration"),
        ];
        for (x, name) in scalars {
            if !x.is_finite() {
                return Err(CoreError::NonFinite {
                    field: Field::new(name),
                });
            }
        }
        Ok(())
    }

    /// The same flat outputs in another scalar type (rounded to `f32`, exact to `f64`).
    #[must_use]
    pub fn cast<T: Real>(&self) -> FlatOutput<T> {
        FlatOutput {
            position: self.position.map(Real::cast),
            velocity: self.velocity.map(Real::cast),
            acceleration: self.acceleration.map(Real::cast),
            jerk: self.jerk.map(Real::cast),
            snap: self.snap.map(Real::cast),
            yaw: self.yaw.cast(),
            yaw_rate: self.yaw_rate.cast(),
            yaw_acceleration: self.yaw_acceleration.cast(),
        }
    }
}

/// The rotational part of the map, which depends on neither mass nor inertia:
/// attitude, rates and angular acceleration, and the thrust per unit mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatAttitude<S: Real = f64> {
    /// Attitude, body to world (scalar first, `w ≥ 0`).
    pub attitude: Quaternion<S>,
    /// The same attitude as the body-to-world matrix `[x_B y_B z_B]`.
    pub rotation: Matrix3<S>,
    /// Body rates `ω`, body axes, rad/s.
    pub omega: Vector3<S>,
    /// Angular acceleration `ω̇` (the derivative of the body-axes components), rad/s².
    pub omega_dot: Vector3<S>,
    /// `|p̈ + g e₃|`, the collective thrust divided by the total mass, m/s².
    pub specific_thrust: S,
}

/// Attitude, body rates and angular acceleration from the flat outputs, for
/// gravity `gravity` (m/s², world `[0, 0, −g]`). Mass-free: any vehicle whose
/// rotors push along body z flies `flat` with this attitude history.
///
/// # Errors
/// [`CoreError::NonFinite`] for a non-finite input, [`CoreError::Overflow`]
/// when an acceleration, jerk or snap is so large that the thrust, the body
/// rates or the angular acceleration overflow, [`CoreError::FlatnessSingular`]
/// in free fall or with the thrust direction along the heading.
///
/// ```
/// use nalgebra::Vector3;
/// use quadcart_core::flatness::{FlatOutput, flat_attitude};
/// // Level, turning at 0.5 rad/s: the body rate is the yaw rate.
/// let flat = FlatOutput { yaw_rate: 0.5, ..FlatOutput::default() };
/// let a = flat_attitude(9.81, &flat)?;
/// assert!((a.omega - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-15);
/// # Ok::<(), quadcart_core::CoreError>(())
/// ```
pub fn flat_attitude<S: Real>(
    gravity: S,
    flat: &FlatOutput<S>,
) -> Result<FlatAttitude<S>, CoreError> {
    flat.validate()?;
    if !gravity.is_finite() {
        return Err(CoreError::NonFinite {
            field: Field::new("gravity"),
        });
    }
    let f = flat.acceleration + Vector3::z() * gravity;
    let f_norm = f.norm();
    if !f_norm.is_finite() {
        return Err(CoreError::Overflow {
            field: Field::new("flat.acceleration"),
            quantity: "the specific thrust",
        });
    }
    if f_norm <= S::tolerance(FREE_FALL_RATIO) * (flat.acceleration.norm() + gravity.abs())
        || f_norm == S::zero()
    {
        return Err(CoreError::FlatnessSingular {
            reason: "free fall: the trajectory asks for zero thrust, so the attitude is undefined",
        });
    }
    let z_b = f / f_norm;
    let (sin_yaw, cos_yaw) = (flat.yaw.sine(), flat.yaw.cosine());
    let x_c = Vector3::new(cos_yaw, sin_yaw, S::zero());
    let y_c = Vector3::new(-sin_yaw, cos_yaw, S::zero());
    let normal = y_c.cross(&z_b);
    let s = normal.norm();
    if s <= S::tolerance(HEADING_RATIO) {
        return Err(CoreError::FlatnessSingular {
            reason: "the thrust direction is horizontal and perpendicular to the heading (rolled ±90°), so the yaw does not fix the attitude",
        });
    }
    let x_b = normal / s;
    let y_b = z_b.cross(&x_b);
    let rotation = Matrix3::from_columns(&[x_b, y_b, z_b]);
    let attitude = Quaternion::from_rotation_matrix(&rotation);

    // Projections that the yaw constraint x_B · y_C = 0 needs; y_B · y_C = s.
    let (zx, zy, xx, yx) = (z_b.dot(&x_c), z_b.dot(&y_c), x_b.dot(&x_c), y_b.dot(&x_c));
    let (yaw_rate, yaw_acc) = (flat.yaw_rate, flat.yaw_acceleration);

    // First derivative: ż_B = (1 − z zᵀ) ḟ / |f|.
    let jerk = flat.jerk;
    let f_norm_dot = z_b.dot(&jerk);
    let z_dot = (jerk - z_b * f_norm_dot) / f_norm;
    let wx = -z_dot.dot(&y_b);
    let wy = z_dot.dot(&x_b);
    let wz = (wy * zy + yaw_rate * xx) / s;
    let omega = Vector3::new(wx, wy, wz);

    // Second derivative.
    let snap = flat.snap;
    let f_norm_ddot = z_dot.dot(&jerk) + z_b.dot(&snap);
    let two = S::lit(2.0);
    let z_ddot = (snap - z_dot * (two * f_norm_dot) - z_b * f_norm_ddot) / f_norm;
    let wx_dot = -z_ddot.dot(&y_b) + wy * wz;
    let wy_dot = z_ddot.dot(&x_b) - wx * wz;
    let wz_dot = (-wx * wy * s
        + (wy_dot - wx * wz) * zy
        + two * yaw_rate * (wz * yx - wy * zx)
        + yaw_acc * xx)
        / s;
    let omega_dot = Vector3::new(wx_dot, wy_dot, wz_dot);
    if !omega.iter().all(|x| x.is_finite()) {
        return Err(CoreError::Overflow {
            field: Field::new("flat.jerk"),
            quantity: "the body rates",
        });
    }
    if !omega_dot.iter().all(|x| x.is_finite()) {
        // Products of body rates overflow first when the jerk is to blame.
        let largest = omega.amax();
        let cause = if (largest * largest).is_finite() {
            "flat.snap"
        } else {
            "flat.jerk"
        };
        return Err(CoreError::Overflow {
            field: Field::new(cause),
            quantity: "the angular acceleration",
        });
    }
    Ok(FlatAttitude {
        attitude,
        rotation,
        omega,
        omega_dot,
        specific_thrust: f_norm,
    })
}

/// Everything the vehicle does while it flies a flat output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatState<S: Real = f64> {
    /// Attitude, body to world (scalar first, `w ≥ 0`).
    pub attitude: Quaternion<S>,
    /// Body rates, body axes, rad/s.
    pub omega: Vector3<S>,
    /// Angular acceleration, body axes, rad/s².
    pub omega_dot: Vector3<S>,
    /// Collective thrust along body z, N (never negative).
    pub thrust: S,
    /// Torque about the combined centre of mass, body axes, N·m.
    pub torque: Vector3<S>,
    /// Rotor thrusts `B(γ)⁻¹ [thrust, torque]`, N. They may lie outside
    /// `[0, max_thrust]`: checking that is the caller's business (the planner's
    /// feasibility check does it).
    pub rotor_thrusts: Vector4<S>,
    /// World position of the body-frame origin, `position − R c(γ)`, m.
    pub body_origin: Vector3<S>,
    /// World velocity of the body-frame origin, `velocity − R (ω × c + ċ)`, m/s
    /// (`ċ` the centre of mass's motion in the body from a moving cart).
    pub body_velocity: Vector3<S>,
    /// The body x-y force (z component 0) the rotor thrusts produce besides the
    /// thrust along body z, N: zero for rotors along body z; for tilted rotors the
    /// part of the force the map cannot account for (see the module docs).
    pub residual_force: Vector3<S>,
}

impl<S: Real> FlatState<S> {
    /// Motor commands `u_in = sqrt(T_i / max_thrust_i)` for the rotor thrusts
    /// (negative thrusts give 0; values above 1 are left for the caller to saturate).
    #[must_use]
    pub fn motor_commands(&self, vehicle: &Vehicle<S>) -> Vector4<S> {
        let rotors = vehicle.rotors();
        Vector4::from_fn(|i, _| rotors[i].speed_for_thrust(self.rotor_thrusts[i]))
    }

    /// The dynamics state at time `time` with the cart at `cart_angle` and the motors
    /// spinning at [`Self::motor_commands`] (the steady state of the motor lag).
    #[must_use]
    pub fn to_state(
        &self,
        vehicle: &Vehicle<S>,
        time: S,
        cart_angle: S,
    ) -> crate::dynamics::State<S> {
        crate::dynamics::State {
            time,
            position: self.body_origin,
            velocity: self.body_velocity,
            attitude: self.attitude,
            omega: self.omega,
            motor: self.motor_commands(vehicle),
            cart_angle,
        }
    }
}

/// The flatness map with the cart held at `cart_angle` (rad): attitude, rates,
/// angular acceleration, thrust, torque, rotor thrusts and the body-frame origin
/// that fly `flat`, for gravity `gravity` (m/s², world `[0, 0, −g]`).
///
/// Exact for [`crate::dynamics::Dynamics`] with rotors along body z and the cart
/// fixed (either coupling). See the module docs for the derivation.
///
/// # Errors
/// As [`flat_attitude`]; also [`CoreError::NonFinite`] for a non-finite
/// `cart_angle` and [`CoreError::RotorsNotControllable`] if the effectiveness
/// matrix cannot be inverted.
pub fn flat_to_state<S: Real>(
    vehicle: &Vehicle<S>,
    cart_angle: S,
    gravity: S,
    flat: &FlatOutput<S>,
) -> Result<FlatState<S>, CoreError> {
    flat_to_state_with_cart(vehicle, &CartKinematics::held(cart_angle), gravity, flat)
}

/// The flatness map with the cart moving: as [`flat_to_state`], plus the reaction
/// torque of the cart's motion relative to the body (its Coriolis and tangential
/// forces and its spin) and the centre of mass's drift in the body. Exact for
/// [`crate::dynamics::CartCoupling::Full`] (the default model); with the cart at
/// rest (`rate = acceleration = 0`) it equals [`flat_to_state`].
///
/// # Errors
/// As [`flat_to_state`], for any non-finite cart kinematics too.
pub fn flat_to_state_with_cart<S: Real>(
    vehicle: &Vehicle<S>,
    cart: &CartKinematics<S>,
    gravity: S,
    flat: &FlatOutput<S>,
) -> Result<FlatState<S>, CoreError> {
    for (x, name) in [
        (cart.angle, "cart_angle"),
        (cart.rate, "cart_rate"),
        (cart.acceleration, "cart_acceleration"),
    ] {
        if !x.is_finite() {
            return Err(CoreError::NonFinite {
                field: Field::new(name),
            });
        }
    }
    let kin = flat_attitude(gravity, flat)?;
    let mp = vehicle.mass_properties(cart.angle);
    let (w, w_dot) = (kin.omega, kin.omega_dot);
    let thrust = mp.mass * kin.specific_thrust;

    let mut torque = mp.inertia * w_dot + w.cross(&(mp.inertia * w));
    let mut com_drift = Vector3::zeros();
    if let Some(c) = vehicle.cart() {
        // The torque the body must apply on top of Euler's to keep the cart moving
        // as prescribed (the terms Dynamics::accelerations subtracts under Full).
        let (rel_v, rel_a) = c.relative_motion(&c.pose(cart.angle), cart);
        let push = (w.cross(&rel_v) * S::lit(2.0) + rel_a) * c.mass;
        let n = c.normal();
        let own = c.own_inertia(cart.angle);
        let spin = n * cart.rate;
        let k = skew(&n);
        let own_dot = (k * own - own * k) * cart.rate;
        torque += (c.position(cart.angle) - mp.centre_of_mass).cross(&push)
            + own_dot * (w + spin)
            + own * (n * cart.acceleration)
            + w.cross(&(own * spin));
        com_drift = rel_v * (c.mass / mp.mass);
    }

    let b = vehicle.effectiveness(cart.angle);
    let wrench = Vector4::new(thrust, torque.x, torque.y, torque.z);
    let rotor_thrusts = b
        .lu()
        .solve(&wrench)
        .ok_or(CoreError::RotorsNotControllable)?;
    let mut residual_force = Vector3::zeros();
    for (rotor, t) in vehicle.rotors().iter().zip(rotor_thrusts.iter()) {
        residual_force += Vector3::new(rotor.axis.x, rotor.axis.y, S::zero()) * *t;
    }

    let r = kin.rotation;
    let com = mp.centre_of_mass;
    Ok(FlatState {
        attitude: kin.attitude,
        omega: w,
        omega_dot: w_dot,
        thrust,
        torque,
        rotor_thrusts,
        body_origin: flat.position - r * com,
        body_velocity: flat.velocity - r * (w.cross(&com) + com_drift),
        residual_force,
    })
}
