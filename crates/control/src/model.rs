//! The controller's model of the vehicle at one instant: where the centre of
//! mass is and how fast it moves, the inertia about it, the drift the rotors
//! must cancel, and the allocation.
//!
//! # Centre of mass
//! The observation is of the body-frame origin `O`; the loops act on the
//! combined centre of mass `c(γ)` (body frame), which moves as the cart runs:
//!
//! ```text
//! p_c = p + R c,    v_c = v + R (Ω × c + ċ),    ċ = (m_cart / M) ṙ_cart
//! ```
//!
//! with `ṙ_cart` the cart's velocity relative to the body
//! ([`Dynamics::centre_of_mass_velocity`]). Only about the centre of mass is
//! Newton's law `M p̈_c = R F − M g e₃` free of the cart's internal push.
//!
//! # Drift
//! [`Dynamics::accelerations`] is affine in the rotor thrusts; with every motor
//! at 0 it gives the angular acceleration the vehicle has without rotors, the
//! drift `α₀ = −I⁻¹ (Ω × I Ω + τ_cart)` (gyroscopic term and, with the full
//! cart coupling, the reaction of the cart's Coriolis and tangential forces and
//! of its spin). The torque that gives the demanded `α` about the combined
//! centre of mass is then, exactly for the model,
//!
//! ```text
//! τ = I(γ) (α − α₀)
//! ```
//!
//! # Authority
//! The attitude feedback is bounded by what the rotors can give about each
//! body axis alone ([`Allocator::torque_authority`] divided by the inertia's
//! diagonal): roll and pitch at the hover collective `M g`, yaw at the
//! demanded collective. On the *Prometheus* hovering with the cart at 0 that
//! is about 100 rad/s² in roll, 50 in pitch and only 3.3 in yaw, because the
//! rotors' reaction torque is small.
//!
//! # Cart awareness
//! Cart-aware, all of this is evaluated at the cart's measured angle, rate and
//! acceleration. Cart-unaware, at angle 0 with the cart standing still, for
//! the centre of mass, its velocity, the inertia, the drift and the
//! effectiveness matrix alike: the baseline that ignores the cart.
//!
//! Evaluated in the controller's scalar `S` (`f64` by default, `f32` onboard).

use nalgebra::{Matrix3, Vector3, Vector4};
use quadcart_core::cart::CartKinematics;
use quadcart_core::dynamics::{CartCoupling, Dynamics, State};
use quadcart_core::{Quaternion, Real, Vehicle};

use crate::allocation::Allocator;
use crate::attitude::Limits;
use crate::error::ControlError;

/// The share of the yaw authority the yaw feedback may ask for: the rest is
/// left for the roll and pitch feedback, which share the rotors' room, so that
/// a yaw correction alone does not saturate the allocation.
pub(crate) const YAW_SHARE: f64 = 0.8;

/// The model evaluated at one instant.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ModelPoint<S> {
    /// Total mass, kg.
    pub mass: S,
    /// The centre of mass from the body origin in world axes, `R c`, m (the
    /// position error is formed as `(p − p_r) + R c`, the difference of two
    /// nearby positions first, which loses nothing far from the origin in
    /// `f32`).
    pub com_offset: Vector3<S>,
    /// Its world velocity, m/s.
    pub com_velocity: Vector3<S>,
    /// Inertia about the centre of mass, body axes, kg·m².
    pub inertia: Matrix3<S>,
    /// Angular acceleration without rotors, rad/s².
    pub drift: Vector3<S>,
    /// Roll and pitch: the angular acceleration each axis alone can get at
    /// the hover collective `M g` (both signs), rad/s², infinite for an axis
    /// the hover leaves no room on (the allocation alone then limits it).
    pub tilt_authority: [S; 2],
    /// The allocation at the modelled cart angle.
    pub allocator: Allocator<S>,
}

impl<S: Real> ModelPoint<S> {
    /// What bounds the attitude feedback at the collective `collective` (N):
    /// roll and pitch [`Self::tilt_authority`] (the allocation may raise the
    /// collective for them, so the hover value stands for what they can get),
    /// yaw [`YAW_SHARE`] of what the rotors can give about z alone at this
    /// collective (the allocation never changes the collective for yaw; zero
    /// without thrust); and the drift, which the yaw channel is left to at
    /// large tilt errors.
    pub fn limits(&self, collective: S) -> Limits<S> {
        let yaw = self.allocator.torque_authority(collective).z / self.inertia[(2, 2)];
        Limits {
            acceleration: Vector3::new(
                self.tilt_authority[0],
                self.tilt_authority[1],
                S::lit(YAW_SHARE) * yaw,
            ),
            drift: self.drift,
        }
    }

    /// The torque about the centre of mass that gives angular acceleration `alpha`.
    pub fn torque_for(&self, alpha: &Vector3<S>) -> Vector3<S> {
        self.inertia * (alpha - self.drift)
    }
}

/// The cart kinematics the model uses: the measured ones cart-aware, the cart
/// at rest at angle 0 otherwise.
pub(crate) fn modelled_cart<S: Real>(
    cart: &CartKinematics<S>,
    cart_aware: bool,
) -> CartKinematics<S> {
    if cart_aware {
        *cart
    } else {
        CartKinematics::default()
    }
}

/// Evaluates `dynamics` (the model, full cart coupling) at the observed body
/// origin `position`, `velocity`, unit attitude `q` and rates `omega` with the
/// cart at `cart` (already the modelled kinematics).
pub(crate) fn evaluate<S: Real>(
    dynamics: &Dynamics<S>,
    position: &Vector3<S>,
    velocity: &Vector3<S>,
    q: &Quaternion<S>,
    omega: &Vector3<S>,
    cart: &CartKinematics<S>,
) -> Result<ModelPoint<S>, ControlError> {
    let vehicle = &dynamics.vehicle;
    let frame = dynamics.frame(cart);
    let mp = frame.mass_properties;
    let state = State {
        time: S::zero(),
        position: *position,
        velocity: *velocity,
        attitude: *q,
        omega: *omega,
        motor: Vector4::zeros(),
        cart_angle: cart.angle,
    };
    let drift = dynamics.accelerations(&state, &frame).omega_dot;
    // ċ = (m_cart / M) ṙ_cart, as Dynamics::centre_of_mass_velocity, with the
    // cart's pose and the mass properties already at hand.
    let com_drift = match (vehicle.cart(), &frame.pose) {
        (Some(c), Some(pose)) => c.relative_motion(pose, cart).0 * (c.mass / mp.mass),
        _ => Vector3::zeros(),
    };
    let com_velocity = velocity + q.rotate(&(omega.cross(&mp.centre_of_mass) + com_drift));
    let max_thrust = Vector4::from_fn(|i, _| vehicle.rotors()[i].max_thrust);
    let allocator = Allocator::from_effectiveness(
        &vehicle.effectiveness_about(&mp.centre_of_mass),
        &max_thrust,
    )?;
    let torque = allocator.torque_authority(mp.mass * dynamics.gravity);
    let tilt_authority = [0, 1].map(|i| {
        let alpha = torque[i] / mp.inertia[(i, i)];
        if alpha > S::zero() {
            alpha
        } else {
            S::lit(f64::INFINITY)
        }
    });
    Ok(ModelPoint {
        mass: mp.mass,
        com_offset: q.rotate(&mp.centre_of_mass),
        com_velocity,
        inertia: mp.inertia,
        drift,
        tilt_authority,
        allocator,
    })
}

/// The model's dynamics: `vehicle` with the full cart coupling and `gravity`.
pub(crate) fn dynamics<S: Real>(vehicle: &Vehicle<S>, gravity: S) -> Dynamics<S> {
    Dynamics {
        vehicle: *vehicle,
        coupling: CartCoupling::Full,
        gravity,
    }
}
