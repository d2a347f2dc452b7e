//! The attitude law: a tilt-prioritised attitude error and the angular
//! acceleration it demands.
//!
//! # Error
//! Lee, Leok & McClamroch (2010) use `e_R = ½ (R_dᵀ R − Rᵀ R_d)^∨ = sin θ · n`
//! (θ the angle, `n` the axis of `R_dᵀ R`). Its restoring action vanishes like
//! `sin θ` at θ = π and peaks at 90°: from 170° of tilt it demands a sixth of
//! what it demands at 90°, so a recovery from near inverted starts slowly, and
//! it weighs tilt and yaw alike. This crate splits the error quaternion into
//! tilt and yaw (Brescianini, Hehn & D'Andrea 2013; PX4's reduced-attitude
//! controller does the same) and uses the rotation vector of each part. With
//! `q_e = q* ⊗ q_d` (the rotation from the measured to the desired attitude, in
//! body axes, sign chosen so that `w ≥ 0`, the shorter way round) and
//! `q_e = q_xy ⊗ q_z`,
//!
//! ```text
//! q_xy = [w² + z², w x − y z, w y + x z, 0] / √(w² + z²)    (tilt: axis in the body x-y plane)
//! q_z  = [w, 0, 0, z] / √(w² + z²)                            (then yaw about the desired z)
//! e_R  = −[log(q_xy)_x, log(q_xy)_y, log(q_z)_z]                (rotation vectors, rad)
//! ```
//!
//! `q_xy` is the shortest rotation that takes the measured thrust axis onto the
//! desired one, so the x-y part of `e_R` is the tilt angle `θ_tilt ∈ [0, π]`
//! times its axis: it grows linearly up to 180° (2.97 rad at 170°, where Lee's
//! is 0.17), and near zero `e_R` equals Lee's to first order. Roll/pitch and
//! yaw have their own gains and bounds, and the allocation sacrifices yaw
//! first, so at large errors the vehicle first rights its thrust axis and then
//! turns about it. The angles are also the distances the square-root approach
//! ([`crate::shaping`]) brakes over. The only discontinuity is at exactly 180°
//! of tilt, where no axis is preferred (the topological obstruction of any
//! continuous law on SO(3)); the split then puts all the error into tilt.
//!
//! # Law
//! With the rate error `e_Ω = Ω − Rᵀ R_d Ω_d` and gains
//! `k_R = diag(ωₐ², ωₐ², ω_ψ²)`, `k_Ω = diag(2ζₐωₐ, 2ζₐωₐ, 2ζ_ψω_ψ)`, Lee's law
//! divided by the inertia (the gyroscopic term comes with the model's drift,
//! see [`crate::model`]) is
//!
//! ```text
//! α = −k_R e_R − k_Ω e_Ω + Rᵀ R_d Ω̇_d − Ω × Rᵀ R_d Ω_d
//! ```
//!
//! whose feed-forward makes `e_Ω` obey the same second-order dynamics as `e_R`
//! when the attitude tracks a moving `R_d`. It is evaluated in cascade form,
//! `−k_Ω (e_Ω − Ω_sp)` with `Ω_sp = −(k_R/k_Ω) e_R`, which is the same for
//! small errors; for large ones:
//!
//! - **Bounded feedback.** The feedback part is bounded per body axis by what
//!   the rotors can give ([`crate::model`]: roll and pitch at the hover
//!   collective, the x-y part scaled as a vector so the torque keeps its
//!   direction; yaw 80 % of what the collective leaves, clamped), and `Ω_sp`
//!   follows the square-root braking curve ([`crate::shaping`]) at half that
//!   bound: the vehicle rights itself as fast as the rotors allow and stops
//!   without overshoot, instead of a PD law that saturates for the whole
//!   manoeuvre.
//! - **Yaw last.** Past the tilt bound of tracking (`gains.max_tilt`) the yaw
//!   channel's demand fades as `cos θ_tilt / cos θ_max` towards the model's
//!   drift (zero at 90°): turning over about a non-principal axis makes a
//!   gyroscopic yaw torque `(I_yy − I_xx) Ω_x Ω_y` (0.7 N·m on the *Prometheus*
//!   flipping at 8 rad/s, four times what its rotors can give about z), which
//!   would otherwise hold the allocation in saturation for the whole flip.
//!   The vehicle is let spin while it rights itself and brakes the spin after.
//!
//! In the controller's scalar `S` (`f64` by default, `f32` onboard).

use nalgebra::Vector3;
use quadcart_core::{Quaternion, Real};

use crate::gains::LoopGains;
use crate::shaping::approach_speed;

/// Below this `√(w² + z²)` of the error quaternion the tilt error is taken as
/// exactly 180° (no yaw part); in `f32`, `Real::tolerance` raises it above
/// rounding.
const INVERTED: f64 = 1e-9;

/// The tilt-prioritised attitude error `e_R` (module docs) of the measured
/// attitude `q` against the desired `q_d`, body axes, rad: x and y are the tilt
/// angle times its axis, z the yaw angle about the desired thrust axis (both
/// measured minus desired). Both quaternions must be unit.
///
/// ```
/// use nalgebra::Vector3;
/// use quadcart_control::attitude::attitude_error;
/// use quadcart_core::Quaternion;
///
/// // Rolled by 0.1 rad (measured minus desired): e_R = [0.1, 0, 0].
/// let q = Quaternion::from_euler_zyx(0.1, 0.0, 0.0);
/// let e = attitude_error(&q, &Quaternion::IDENTITY);
/// assert!((e - Vector3::new(0.1, 0.0, 0.0)).norm() < 1e-15);
/// // 170° of tilt: the error is the angle, it does not fade towards 180°.
/// let q = Quaternion::from_euler_zyx(170.0_f64.to_radians(), 0.0, 0.0);
/// assert!((attitude_error(&q, &Quaternion::IDENTITY).x - 170.0_f64.to_radians()).abs() < 1e-12);
/// // Tilt and yaw apart: pitched 0.2 rad, yawed 0.5 rad.
/// let q = Quaternion::from_euler_zyx(0.0, 0.2, 0.5);
/// let e = attitude_error(&q, &Quaternion::IDENTITY);
/// assert!((e.xy().norm() - 0.2).abs() < 1e-12 && (e.z - 0.5).abs() < 1e-12);
/// ```
#[must_use]
pub fn attitude_error<S: Real>(q: &Quaternion<S>, q_d: &Quaternion<S>) -> Vector3<S> {
    let mut e = q.conjugate().multiply(q_d);
    if e.w < S::zero() {
        e = -e;
    }
    let s = (e.w * e.w + e.z * e.z).sqrt();
    if s <= S::tolerance(INVERTED) {
        // Exactly inverted: e is [0, x, y, 0], all tilt.
        let tilt = Quaternion::new(S::zero(), e.x, e.y, S::zero()).to_rotation_vector();
        return Vector3::new(-tilt.x, -tilt.y, S::zero());
    }
    let tilt = Quaternion::new(
        s,
        (e.w * e.x - e.y * e.z) / s,
        (e.w * e.y + e.x * e.z) / s,
        S::zero(),
    )
    .to_rotation_vector();
    let yaw = S::lit(2.0) * e.z.atan2(e.w);
    Vector3::new(-tilt.x, -tilt.y, -yaw)
}

/// What bounds the attitude feedback, from the model's rotor authority.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Limits<S> {
    /// Bound of the feedback angular acceleration per body axis, rad/s².
    pub acceleration: Vector3<S>,
    /// The model's drift (angular acceleration without rotors), rad/s².
    pub drift: Vector3<S>,
}

/// What the attitude law is asked to follow.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AttitudeTarget<S> {
    /// Desired attitude `q_d` (unit).
    pub attitude: Quaternion<S>,
    /// Desired body rates `Ω_d`, desired body axes.
    pub omega: Vector3<S>,
    /// Desired angular acceleration `Ω̇_d`, desired body axes.
    pub omega_dot: Vector3<S>,
}

/// The demanded angular acceleration `α` (module docs) at the measured unit
/// attitude `q` and body rates `omega`, the feedback bounded per body axis by
/// `limits`, the yaw demand faded to the drift at large tilt errors.
pub(crate) fn angular_acceleration<S: Real>(
    gains: &LoopGains<S>,
    q: &Quaternion<S>,
    omega: &Vector3<S>,
    target: &AttitudeTarget<S>,
    limits: &Limits<S>,
) -> Vector3<S> {
    let e_r = attitude_error(q, &target.attitude);
    // Rᵀ R_d maps desired body axes to measured body axes.
    let relative = q.conjugate().multiply(&target.attitude);
    let omega_d = relative.rotate(&target.omega);
    let e_w = omega - omega_d;
    let feed_forward = relative.rotate(&target.omega_dot) - omega.cross(&omega_d);
    let rates = rate_setpoint(gains, &e_r, limits);
    let mut alpha = feed_forward
        + bounded(
            &(-gains.attitude_damping.component_mul(&(e_w - rates))),
            &limits.acceleration,
        );
    let weight = yaw_weight(gains, (e_r.x * e_r.x + e_r.y * e_r.y).sqrt());
    alpha.z = weight * alpha.z + (S::one() - weight) * limits.drift.z;
    alpha
}

/// How much the yaw channel controls, by the tilt error `tilt` (rad): 1 up to
/// the tilt bound of tracking (`gains.max_tilt`), then `cos θ / cos θ_max`, 0
/// from 90° on, where the yaw acceleration is left to the drift.
fn yaw_weight<S: Real>(gains: &LoopGains<S>, tilt: S) -> S {
    (tilt.cosine() / gains.cos_max_tilt).clamp(S::zero(), S::one())
}

/// The angular acceleration of rate mode, `α = −k_Ω (Ω − Ω_d)`, bounded by
/// `bound` as in [`angular_acceleration`].
pub(crate) fn rate_acceleration<S: Real>(
    gains: &LoopGains<S>,
    omega: &Vector3<S>,
    omega_d: &Vector3<S>,
    bound: &Vector3<S>,
) -> Vector3<S> {
    bounded(
        &(-gains.attitude_damping.component_mul(&(omega - omega_d))),
        bound,
    )
}

/// The rate-error setpoint `−(k_R/k_Ω) e_R` with the square-root approach
/// ([`crate::shaping`]) for large errors: tilt along its own direction,
/// braking at half of what the bound allows along it, yaw likewise.
fn rate_setpoint<S: Real>(
    gains: &LoopGains<S>,
    e_r: &Vector3<S>,
    limits: &Limits<S>,
) -> Vector3<S> {
    let bound = &limits.acceleration;
    let kp = &gains.attitude_approach;
    let tilt = (e_r.x * e_r.x + e_r.y * e_r.y).sqrt();
    let mut rates = Vector3::zeros();
    if tilt > S::zero() {
        let (nx, ny) = (e_r.x / tilt, e_r.y / tilt);
        let along = (bound.x / nx.abs()).min(bound.y / ny.abs());
        let (speed, _) = approach_speed(tilt, kp.x, S::lit(0.5) * along);
        rates.x = -nx * speed;
        rates.y = -ny * speed;
    }
    let (speed, _) = approach_speed(e_r.z.abs(), kp.z, S::lit(0.5) * bound.z);
    rates.z = -e_r.z.signum() * speed;
    rates
}

/// `alpha` with its x-y part scaled (direction kept) into `|α_x| ≤ b_x`,
/// `|α_y| ≤ b_y`, and its z part clamped into `±b_z`.
fn bounded<S: Real>(alpha: &Vector3<S>, bound: &Vector3<S>) -> Vector3<S> {
    let scale = (bound.x / alpha.x.abs())
        .min(bound.y / alpha.y.abs())
        .min(S::one());
    Vector3::new(
        alpha.x * scale,
        alpha.y * scale,
        alpha.z.clamp(-bound.z, bound.z),
    )
}
