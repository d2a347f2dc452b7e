//! Adaptive mode: the model vehicle rebuilt from identified parameters.
//!
//! The estimator (`quadcart-estimator`, thesis chapter 3) identifies ratios,
//! with the cart at angle 0 in its cart-aware mode: `β_m = A_F/M`,
//! `β_x = A_F/I_xx`, `β_y = A_F/I_yy`, `β_ψ = B_F/I_zz`, `β_z = A_F/I_zz`, the
//! centre of mass's x and y, and the motor time constant `τ` (`A_F`, `B_F` the
//! mean rotor thrust and reaction torque at full speed). Ratios fix everything
//! the controller computes up to one scale, so the nominal description's mean
//! `A_F` is kept as that scale and the model becomes
//!
//! ```text
//! M = A_F/β_m,   diag I(0) = [A_F/β_x, A_F/β_y, A_F/β_z],   B_F = β_ψ A_F/β_z
//! c(0) = [cog_offset_x, cog_offset_y, c_z,nominal(0)],   τ_i = τ
//! ```
//!
//! For rotors along body z, `β_z` is not observable and the estimator reports
//! the value of the vehicle it was given, so `I_zz` stays nominal and only the
//! ratio `B_F/I_zz` (what yaw control needs) is adapted. If the description's
//! `A_F` is off by a factor, the model is the true vehicle scaled by that
//! factor, which gives the same motor commands.
//!
//! The vehicle is rebuilt from its parts so that
//! [`Vehicle::mass_properties`]`(0)` matches: the cart keeps its share of the
//! total mass (its mass and own inertia scale with `M`), so the centre of mass
//! moves with the cart as the description says, `s(γ) = c(γ) − c(0)` (the shift
//! the cart-aware estimator assumes); the body takes the rest of the mass and a
//! centre of mass that puts the combined one at `c(0)`. The combined inertia at
//! angle 0 is affine in the body's inertia (parallel-axis theorem), so one
//! diagonal correction of the body's inertia (or of every row of a CAD inertia
//! table) after the shift is exact; the off-diagonal products of inertia are
//! those of the rebuilt mass distribution. Rotor thrusts are unchanged, rotor
//! torques scale by one common factor, every time constant becomes `τ`.
//!
//! In the controller's scalar `S` (`f64` by default, `f32` onboard): the
//! estimate is a `Parameters<S>`.

use nalgebra::{Matrix3, Vector3};
use quadcart_core::cart::{Cart, InertiaTable, MAX_INERTIA_ROWS};
use quadcart_core::vehicle::{Body, Rotor};
use quadcart_core::{CoreError, Parameters, ROTOR_COUNT, Real, Vehicle};

use crate::error::{ControlError, finite, positive};

/// The model vehicle with the identified `estimate` and `nominal`'s geometry
/// and thrust scale (module docs).
///
/// # Errors
/// [`ControlError::NonFinite`] or [`ControlError::NonPositive`] naming the
/// parameter (`estimate.max_thrust_over_mass`, …);
/// [`ControlError::NonPhysicalEstimate`] if the rebuilt vehicle is invalid
/// (e.g. a moment of inertia below the cart's own contribution, principal
/// moments that violate the triangle inequality).
pub(crate) fn adapted_vehicle<S: Real>(
    nominal: &Vehicle<S>,
    estimate: &Parameters<S>,
) -> Result<Vehicle<S>, ControlError> {
    let p = estimate;
    for (value, field) in [
        (p.max_thrust_over_mass, "estimate.max_thrust_over_mass"),
        (p.max_thrust_over_ixx, "estimate.max_thrust_over_ixx"),
        (p.max_thrust_over_iyy, "estimate.max_thrust_over_iyy"),
        (p.max_torque_over_izz, "estimate.max_torque_over_izz"),
        (p.motor_time_constant, "estimate.motor_time_constant"),
        (p.max_thrust_over_izz, "estimate.max_thrust_over_izz"),
    ] {
        positive(value, field)?;
    }
    finite(p.cog_offset_x, "estimate.cog_offset_x")?;
    finite(p.cog_offset_y, "estimate.cog_offset_y")?;
    let reject = |reason| ControlError::NonPhysicalEstimate { reason };

    let n = S::lit(ROTOR_COUNT as f64);
    let sum = |f: fn(&Rotor<S>) -> S| nominal.rotors().iter().map(f).fold(S::zero(), |a, b| a + b);
    let thrust_scale = sum(|r| r.max_thrust) / n;
    let torque_mean = sum(|r| r.max_torque) / n;
    let mass = thrust_scale / p.max_thrust_over_mass;
    let diagonal = Vector3::new(
        thrust_scale / p.max_thrust_over_ixx,
        thrust_scale / p.max_thrust_over_iyy,
        thrust_scale / p.max_thrust_over_izz,
    );
    let torque_factor = p.max_torque_over_izz * diagonal.z / torque_mean;
    let rotors: [Rotor<S>; ROTOR_COUNT] = nominal.rotors().map(|r| Rotor {
        max_torque: r.max_torque * torque_factor,
        time_constant: p.motor_time_constant,
        ..r
    });

    // Mass and centre of mass: the cart keeps its share, the body the rest.
    let lambda = mass / nominal.total_mass();
    let target_com = Vector3::new(
        p.cog_offset_x,
        p.cog_offset_y,
        nominal.mass_properties(S::zero()).centre_of_mass.z,
    );
    let cart = match nominal.cart() {
        Some(c) => Some(Cart {
            mass: c.mass * lambda,
            inertia: c.inertia * lambda,
            inertia_table: c
                .inertia_table
                .map(|t| mapped_table(&t, |m| m * lambda))
                .transpose()
                .map_err(reject)?,
            ..*c
        }),
        None => None,
    };
    let body = match &cart {
        Some(c) => {
            let body_mass = mass - c.mass;
            Body {
                mass: body_mass,
                inertia: nominal.body().inertia * lambda,
                centre_of_mass: (target_com * mass - c.position(S::zero()) * c.mass) / body_mass,
            }
        }
        None => Body {
            mass,
            inertia: nominal.body().inertia * lambda,
            centre_of_mass: target_com,
        },
    };
    // Inertia: one diagonal correction, exact because I(0) is affine in it.
    // The shifted vehicle's inertia at angle 0 needs no vehicle of its own:
    // the one built below is validated whole.
    let current = match &cart {
        Some(c) => c.combined_with(&body, &c.pose(S::zero())).inertia,
        None => body.inertia,
    };
    let correction = Matrix3::from_diagonal(&(diagonal - current.diagonal()));
    let (mut body, mut cart) = (body, cart);
    match cart.as_mut().and_then(|c| c.inertia_table.as_mut()) {
        Some(table) => *table = mapped_table(table, |m| m + correction).map_err(reject)?,
        None => body.inertia += correction,
    }
    Vehicle::new(body, rotors, cart).map_err(reject)
}

/// The table with `f` applied to every row's inertia.
fn mapped_table<S: Real>(
    table: &InertiaTable<S>,
    f: impl Fn(Matrix3<S>) -> Matrix3<S>,
) -> Result<InertiaTable<S>, CoreError> {
    let mut rows = [(S::zero(), Matrix3::zeros()); MAX_INERTIA_ROWS];
    let mut len = 0;
    for (row, (angle, inertia)) in rows.iter_mut().zip(table.rows()) {
        *row = (angle, f(inertia));
        len += 1;
    }
    InertiaTable::new(&rows[..len])
}
