//! Vehicle parameters, validated at construction (thesis 2.2.2).
//!
//! A [`Vehicle`] is a rigid [`Body`], four [`Rotor`]s and an optional [`Cart`]
//! riding a ring fixed to the frame. All lengths are in the body frame, whose
//! origin is the frame's geometric centre (not the centre of mass, which moves
//! with the cart). [`Vehicle::new`] rejects anything unphysical with a
//! [`CoreError`] naming the field, so every `Vehicle` that exists is valid.
//!
//! The numbers are of the scalar `S` (`f64` by default, `f32` onboard). A
//! description is `f64` (the [`Vehicle::prometheus`] preset, the TOML files);
//! [`Vehicle::cast`] rounds it once into the `f32` model a flight controller
//! steps, so the per-step path does no double-precision arithmetic.
//!
//! With `std`, vehicles load from TOML (see `docs/vehicle.md`) through
//! [`VehicleConfig`], the serde mirror of the schema.

use nalgebra::{Cholesky, Matrix3, Matrix3x4, Matrix4, Vector3, Vector4};

use crate::cart::{Cart, MassProperties, inertia_shift};
use crate::error::{CoreError, Field};
use crate::singular::singular_values;
use crate::{ROTOR_COUNT, Real};

#[cfg(feature = "std")]
mod config;
#[cfg(feature = "std")]
pub use config::{
    BodyConfig, CartConfig, InertiaRowConfig, RotorConfig, VehicleConfig, VehicleFileError,
    toml_error_line,
};

/// The rigid frame without the cart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body<S: Real = f64> {
    /// Mass without the cart, kg.
    pub mass: S,
    /// Inertia about the body's own centre of mass, body axes, kg·m².
    pub inertia: Matrix3<S>,
    /// The body's centre of mass in the body frame, m.
    pub centre_of_mass: Vector3<S>,
}

impl<S: Real> Body<S> {
    /// The same body in another scalar type (rounded to `f32`, exact to `f64`).
    #[must_use]
    pub fn cast<T: Real>(&self) -> Body<T> {
        Body {
            mass: self.mass.cast(),
            inertia: self.inertia.map(Real::cast),
            centre_of_mass: self.centre_of_mass.map(Real::cast),
        }
    }
}

/// One motor-propeller pair (thesis (2.21)-(2.25)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotor<S: Real = f64> {
    /// Hub position in the body frame, m.
    pub position: Vector3<S>,
    /// Unit thrust direction `n_i` in the body frame (2.24); may be tilted.
    pub axis: Vector3<S>,
    /// `+1` or `-1`: the reaction torque is `direction · max_torque · u²` along `+axis`.
    pub direction: S,
    /// Thrust at full speed `A_F Ω_max²`, N.
    pub max_thrust: S,
    /// Reaction torque at full speed `B_F Ω_max²`, N·m.
    pub max_torque: S,
    /// Motor time constant `τ_i` of the first-order lag (2.22), s.
    pub time_constant: S,
}

impl<S: Real> Rotor<S> {
    /// Thrust magnitude at normalised speed `u`, `max_thrust · u²` (2.21), N.
    #[must_use]
    pub fn thrust(&self, u: S) -> S {
        self.max_thrust * u * u
    }

    /// Reaction torque along `+axis` at normalised speed `u`,
    /// `direction · max_torque · u²` (2.25), N·m.
    #[must_use]
    pub fn reaction_torque(&self, u: S) -> S {
        self.direction * self.max_torque * u * u
    }

    /// The normalised speed that gives `thrust` newtons, `sqrt(T / max_thrust)`.
    #[must_use]
    pub fn speed_for_thrust(&self, thrust: S) -> S {
        (thrust.max(S::zero()) / self.max_thrust).sqrt()
    }

    /// The same rotor in another scalar type (rounded to `f32`, exact to `f64`).
    #[must_use]
    pub fn cast<T: Real>(&self) -> Rotor<T> {
        Rotor {
            position: self.position.map(Real::cast),
            axis: self.axis.map(Real::cast),
            direction: self.direction.cast(),
            max_thrust: self.max_thrust.cast(),
            max_torque: self.max_torque.cast(),
            time_constant: self.time_constant.cast(),
        }
    }
}

/// A validated vehicle: body, four rotors and an optional cart.
///
/// ```
/// use quadcart_core::Vehicle;
/// let v = Vehicle::prometheus();
/// assert!((v.total_mass() - 1.65).abs() < 1e-12);
/// assert_eq!(v.rotors().len(), 4);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle<S: Real = f64> {
    body: Body<S>,
    rotors: [Rotor<S>; ROTOR_COUNT],
    cart: Option<Cart<S>>,
    rotor_force: Matrix3x4<S>,
    rotor_torque: Matrix3x4<S>,
}

/// Relative tolerance for symmetry and unit-norm checks.
const TOLERANCE: f64 = 1e-6;

impl Vehicle {
    /// The *Prometheus* preset: a 1.45 kg quad X with 0.25 m arms, 9 N rotors and a
    /// 0.2 kg lidar cart on a 0.35 m ring in the body x-z plane.
    ///
    /// The values are plausible estimates for the thesis vehicle (a 450-class frame
    /// with 10" propellers, a 2D lidar of about 0.2 kg), the same as
    /// `examples/prometheus.toml`. Hover needs about 45 % of full thrust.
    #[must_use]
    pub fn prometheus() -> Self {
        let arm = 0.177;
        let rotor = |x: f64, y: f64, direction: f64| Rotor {
            position: Vector3::new(x, y, 0.0),
            axis: Vector3::z(),
            direction,
            max_thrust: 9.0,
            max_torque: 0.14,
            time_constant: 0.04,
        };
        Self::assemble(
            Body {
                mass: 1.45,
                inertia: Matrix3::from_diagonal(&Vector3::new(0.021, 0.021, 0.037)),
                centre_of_mass: Vector3::zeros(),
            },
            [
                rotor(arm, arm, 1.0),
                rotor(arm, -arm, -1.0),
                rotor(-arm, -arm, 1.0),
                rotor(-arm, arm, -1.0),
            ],
            Some(Cart {
                mass: 0.2,
                inertia: Matrix3::from_diagonal(&Vector3::new(1.5e-4, 1.5e-4, 1.5e-4)),
                ring_centre: Vector3::zeros(),
                ring_axes: [Vector3::x(), Vector3::z()],
                radius: 0.35,
                inertia_table: None,
            }),
        )
    }
}

impl<S: Real> Vehicle<S> {
    /// Validates and builds a vehicle (in the scalar of its parts).
    ///
    /// # Errors
    /// A [`CoreError`] naming the first invalid field: non-finite numbers,
    /// non-positive mass, thrust, torque or time constant, an inertia that is not
    /// symmetric positive definite, a zero or non-unit rotor axis, a direction
    /// other than ±1, an invalid cart, finite inputs so large that a derived
    /// quantity (the rotor wrench matrices, the mass properties at the cart's
    /// angles, the effectiveness) overflows ([`CoreError::Overflow`], naming the
    /// input), a cart so far out that the combined inertia loses its smallest
    /// principal moment in rounding ([`CoreError::IllConditioned`]), or rotors
    /// that cannot produce collective thrust plus three independent torques.
    pub fn new(
        body: Body<S>,
        rotors: [Rotor<S>; ROTOR_COUNT],
        cart: Option<Cart<S>>,
    ) -> Result<Self, CoreError> {
        positive(body.mass, Field::new("body.mass"))?;
        validate_inertia(&body.inertia, Field::new("body.inertia"))?;
        finite_vector(&body.centre_of_mass, Field::new("body.centre_of_mass"))?;
        for (i, rotor) in rotors.iter().enumerate() {
            validate_rotor(rotor, i)?;
        }
        if let Some(cart) = &cart {
            cart.validate()?;
        }
        let vehicle = Self::assemble(body, rotors, cart);
        vehicle.check_finite()?;
        vehicle.check_conditioning()?;
        vehicle.check_controllable()?;
        Ok(vehicle)
    }

    /// The same vehicle in another scalar type: every number rounded to `T`
    /// (exact for `f64`), how a flight controller's `f32` model is made from an
    /// `f64` description. A vehicle validated in `f64` stays valid in `f32`
    /// unless its numbers are beyond `f32`'s range or its checks were passed
    /// by less than `f32`'s rounding; to validate in `T`, pass the cast parts
    /// to [`Vehicle::new`].
    #[must_use]
    pub fn cast<T: Real>(&self) -> Vehicle<T> {
        Vehicle {
            body: self.body.cast(),
            rotors: self.rotors.map(|r| r.cast()),
            cart: self.cart.map(|c| c.cast()),
            rotor_force: self.rotor_force.map(Real::cast),
            rotor_torque: self.rotor_torque.map(Real::cast),
        }
    }

    /// The vehicle of already validated parts, with its rotor matrices.
    fn assemble(body: Body<S>, rotors: [Rotor<S>; ROTOR_COUNT], cart: Option<Cart<S>>) -> Self {
        let mut rotor_force = Matrix3x4::zeros();
        let mut rotor_torque = Matrix3x4::zeros();
        for (i, r) in rotors.iter().enumerate() {
            let force = r.axis * r.max_thrust;
            rotor_force.set_column(i, &force);
            rotor_torque.set_column(
                i,
                &(r.position.cross(&force) + r.axis * (r.direction * r.max_torque)),
            );
        }
        Self {
            body,
            rotors,
            cart,
            rotor_force,
            rotor_torque,
        }
    }

    /// The body without the cart.
    #[must_use]
    pub fn body(&self) -> &Body<S> {
        &self.body
    }

    /// The four rotors.
    #[must_use]
    pub fn rotors(&self) -> &[Rotor<S>; ROTOR_COUNT] {
        &self.rotors
    }

    /// The cart, if the vehicle has one.
    #[must_use]
    pub fn cart(&self) -> Option<&Cart<S>> {
        self.cart.as_ref()
    }

    /// Body plus cart mass, kg.
    #[must_use]
    pub fn total_mass(&self) -> S {
        self.body.mass + self.cart.map_or(S::zero(), |c| c.mass)
    }

    /// Mass, combined centre of mass (2.32) and inertia about it with the cart at
    /// angle `cart_angle` (rad). Without a cart the angle is ignored.
    #[must_use]
    pub fn mass_properties(&self, cart_angle: S) -> MassProperties<S> {
        match &self.cart {
            None => MassProperties {
                mass: self.body.mass,
                centre_of_mass: self.body.centre_of_mass,
                inertia: self.body.inertia,
            },
            Some(cart) => cart.combined_with(&self.body, &cart.pose(cart_angle)),
        }
    }

    /// The rotors' force and their torque about the body-frame origin (thrust
    /// and reaction) per unit `u_i²`, body axes, N and N·m: `F = A u²` and
    /// `τ_O = B u²` (2.25)-(2.26); about a centre of mass `c`, `τ_c = τ_O − c × F`.
    #[must_use]
    pub fn rotor_wrench_matrices(&self) -> (&Matrix3x4<S>, &Matrix3x4<S>) {
        (&self.rotor_force, &self.rotor_torque)
    }

    /// Arm vectors `l_i(γ)` from the combined centre of mass to each rotor hub
    /// (thesis 2.2.3), body frame, m.
    #[must_use]
    pub fn arm_vectors(&self, cart_angle: S) -> [Vector3<S>; ROTOR_COUNT] {
        let c = self.mass_properties(cart_angle).centre_of_mass;
        self.rotors.map(|r| r.position - c)
    }

    /// The effectiveness matrix at cart angle `γ`: column `i` maps rotor `i`'s
    /// thrust (N) to `[force along body z, torque x, y, z about the combined centre of mass]`.
    /// Tilted axes contribute their z component to the first row.
    #[must_use]
    pub fn effectiveness(&self, cart_angle: S) -> Matrix4<S> {
        self.effectiveness_about(&self.mass_properties(cart_angle).centre_of_mass)
    }

    /// [`Self::effectiveness`] about the point `com` (body frame, m), for a
    /// caller that already has the centre of mass.
    #[must_use]
    pub fn effectiveness_about(&self, com: &Vector3<S>) -> Matrix4<S> {
        let mut b = Matrix4::zeros();
        for (i, rotor) in self.rotors.iter().enumerate() {
            let torque = (rotor.position - com).cross(&rotor.axis)
                + rotor.axis * (rotor.direction * rotor.max_torque / rotor.max_thrust);
            b.set_column(i, &Vector4::new(rotor.axis.z, torque.x, torque.y, torque.z));
        }
        b
    }

    /// Rejects a cart whose parallel-axis term is so much larger than the
    /// smallest principal moment that rounding swamps that moment: every
    /// principal moment must be at least [`MIN_INERTIA_RATIO`] of the largest,
    /// checked every `π/4` of the cart angle (the rounding of the terms that
    /// mix two axes is largest at the odd multiples of `π/4`). A 3.5e8 m ring
    /// on the Prometheus passed and left a combined inertia with a zero
    /// eigenvalue at 45°, a 2e9 m one an eigenvalue of −156 kg·m².
    fn check_conditioning(&self) -> Result<(), CoreError> {
        let Some(cart) = &self.cart else {
            return Ok(());
        };
        let ratio = min_inertia_ratio::<S>();
        for k in 0..8 {
            let angle = S::lit(f64::from(k)) * S::frac_pi_4();
            let moments = principal_moments(&self.mass_properties(angle).inertia);
            if moments.is_none_or(|m| m.min() <= ratio * m.max()) {
                return Err(CoreError::IllConditioned {
                    field: blame_lengths(&self.body, cart),
                    quantity: "the smallest principal moment of the combined inertia",
                });
            }
        }
        Ok(())
    }

    /// Rejects finite inputs whose derived quantities overflow, naming the input
    /// that makes them: the rotor wrench matrices, and the mass properties and
    /// effectiveness with the cart at `0, π/2, π, 3π/2`. Each of their entries is
    /// affine or quadratic in `cos γ` and `sin γ`, so its largest magnitude over
    /// these four angles is at least about half its largest over all angles: a
    /// vehicle that passes could overflow at another angle only within a factor
    /// of about 2 of `f64::MAX`.
    fn check_finite(&self) -> Result<(), CoreError> {
        for (i, r) in self.rotors.iter().enumerate() {
            let thrust = (r.max_thrust, Field::indexed("rotor.max_thrust", i));
            let torque = (r.max_torque, Field::indexed("rotor.max_torque", i));
            let position = (
                max_abs(r.position.iter()),
                Field::indexed("rotor.position", i),
            );
            if !all_finite(self.rotor_force.column(i).iter()) {
                return Err(overflow(thrust.1, "the rotor force matrix"));
            }
            let moment = r.position.cross(&(r.axis * r.max_thrust));
            let moment_blame = product_blame(position, thrust);
            if !all_finite(moment.iter()) {
                return Err(overflow(moment_blame, "the rotor torque matrix"));
            }
            if !all_finite(self.rotor_torque.column(i).iter()) {
                let field = sum_blame((max_abs(moment.iter()), moment_blame), torque);
                return Err(overflow(field, "the rotor torque matrix"));
            }
            if !(r.max_torque / r.max_thrust).is_finite() {
                let field = product_blame(torque, (S::one() / r.max_thrust, thrust.1));
                return Err(overflow(field, "the effectiveness matrix"));
            }
        }
        for k in 0..4 {
            let angle = S::lit(f64::from(k)) * S::frac_pi_2();
            let mp = self.mass_properties(angle);
            let finite_mp = mp.mass.is_finite()
                && all_finite(mp.centre_of_mass.iter())
                && all_finite(mp.inertia.iter());
            if let (false, Some(cart)) = (finite_mp, &self.cart) {
                return Err(overflow(
                    blame_mass_properties(&self.body, cart, angle),
                    "the combined mass, centre of mass or inertia",
                ));
            }
            let com = (
                max_abs(mp.centre_of_mass.iter()),
                self.cart
                    .as_ref()
                    .map_or(Field::new("body.centre_of_mass"), |cart| {
                        blame_lengths(&self.body, cart)
                    }),
            );
            let b = self.effectiveness_about(&mp.centre_of_mass);
            for (i, r) in self.rotors.iter().enumerate() {
                if !all_finite(b.column(i).iter()) {
                    let position = (
                        max_abs(r.position.iter()),
                        Field::indexed("rotor.position", i),
                    );
                    return Err(overflow(
                        sum_blame(position, com),
                        "the effectiveness matrix",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Rejects rotor layouts whose (scaled) effectiveness matrix is singular.
    fn check_controllable(&self) -> Result<(), CoreError> {
        let c = self.body.centre_of_mass;
        let arm_scale = self
            .rotors
            .iter()
            .map(|r| (r.position - c).norm())
            .fold(S::zero(), S::max)
            .max(S::lit(1e-3));
        let mut direction = Vector3::zeros();
        for r in &self.rotors {
            direction += r.axis * r.max_thrust;
        }
        let Some(direction) = direction.try_normalize(S::lit(1e-9)) else {
            return Err(CoreError::RotorsNotControllable);
        };
        let mut b = Matrix4::zeros();
        for (i, r) in self.rotors.iter().enumerate() {
            let torque = ((r.position - c).cross(&r.axis)
                + r.axis * (r.direction * r.max_torque / r.max_thrust))
                / arm_scale;
            b.set_column(
                i,
                &Vector4::new(r.axis.dot(&direction), torque.x, torque.y, torque.z),
            );
        }
        let sv = singular_values(&b);
        let (lo, hi) = (sv.min(), sv.max());
        if sv.as_slice().iter().any(|x| x.is_nan()) || hi <= S::zero() || lo / hi <= S::lit(1e-6) {
            return Err(CoreError::RotorsNotControllable);
        }
        Ok(())
    }
}

/// A value paired with the input field that dominates its size.
type Blamed<S> = (S, Field);

fn overflow(field: Field, quantity: &'static str) -> CoreError {
    CoreError::Overflow { field, quantity }
}

fn all_finite<'a, S: Real>(mut values: impl Iterator<Item = &'a S>) -> bool {
    values.all(|x| x.is_finite())
}

fn max_abs<'a, S: Real>(values: impl Iterator<Item = &'a S>) -> S {
    values.fold(S::zero(), |m, x| m.max(x.abs()))
}

/// The culprit of an overflowing sum: the larger term.
fn sum_blame<S: Real>(a: Blamed<S>, b: Blamed<S>) -> Field {
    if a.0.abs() >= b.0.abs() { a.1 } else { b.1 }
}

/// The culprit of an overflowing product: the factor farther from 1 on a log
/// scale (masses, lengths and inertias of a vehicle are all near 1 in SI units).
fn product_blame<S: Real>(a: Blamed<S>, b: Blamed<S>) -> Field {
    let log_size = |x: S| x.abs().max(S::one() / x.abs());
    if log_size(a.0) >= log_size(b.0) {
        a.1
    } else {
        b.1
    }
}

/// The smallest accepted ratio of the smallest to the largest principal moment
/// of the combined inertia in `f64`: rounding perturbs the moments by about
/// `1e-16` of the largest, so `1e-12` keeps four digits of the smallest. A 1 km
/// ring on the Prometheus has `1e-7`. A vehicle in another scalar type needs the
/// same four digits: the ratio scales with its epsilon (`5.4e-4` in `f32`).
pub const MIN_INERTIA_RATIO: f64 = 1e-12;

/// [`MIN_INERTIA_RATIO`] for the scalar `S`: times `S::EPS / f64::EPSILON`, a
/// power of two, so exactly `1e-12` in `f64`.
fn min_inertia_ratio<S: Real>() -> S {
    S::lit(MIN_INERTIA_RATIO * (S::EPS.to_f64() / f64::EPSILON))
}

/// The longest of the lengths that place the cart relative to the body's centre of
/// mass: the cart's radius, its ring centre and the body's centre of mass.
fn blame_lengths<S: Real>(body: &Body<S>, cart: &Cart<S>) -> Field {
    let centre = (
        max_abs(cart.ring_centre.iter()),
        Field::new("cart.ring_centre"),
    );
    let body_com = (
        max_abs(body.centre_of_mass.iter()),
        Field::new("body.centre_of_mass"),
    );
    let radius = (cart.radius, Field::new("cart.radius"));
    sum_blame(
        radius,
        (centre.0.max(body_com.0), sum_blame(centre, body_com)),
    )
}

/// The input that makes [`Cart::combined_with`] overflow at `angle`, found by
/// retracing its steps (2.32) and the parallel-axis shift.
fn blame_mass_properties<S: Real>(body: &Body<S>, cart: &Cart<S>, angle: S) -> Field {
    let body_mass = (body.mass, Field::new("body.mass"));
    let cart_mass = (cart.mass, Field::new("cart.mass"));
    let total = body.mass + cart.mass;
    if !total.is_finite() {
        return sum_blame(body_mass, cart_mass);
    }
    let pose = cart.pose(angle);
    let radius = (cart.radius, Field::new("cart.radius"));
    let centre = (
        max_abs(cart.ring_centre.iter()),
        Field::new("cart.ring_centre"),
    );
    if !all_finite(pose.position.iter()) {
        return sum_blame(radius, centre);
    }
    let position = (max_abs(pose.position.iter()), sum_blame(radius, centre));
    let body_com = (
        max_abs(body.centre_of_mass.iter()),
        Field::new("body.centre_of_mass"),
    );
    let body_moment = body.centre_of_mass * body.mass;
    let cart_moment = pose.position * cart.mass;
    if !all_finite(body_moment.iter()) {
        return product_blame(body_com, body_mass);
    }
    if !all_finite(cart_moment.iter()) {
        return product_blame(position, cart_mass);
    }
    if !all_finite((body_moment + cart_moment).iter()) {
        return sum_blame(
            (
                max_abs(body_moment.iter()),
                product_blame(body_com, body_mass),
            ),
            (
                max_abs(cart_moment.iter()),
                product_blame(position, cart_mass),
            ),
        );
    }
    let own = (max_abs(pose.own_inertia.iter()), Field::new("cart.inertia"));
    if !own.0.is_finite() {
        return own.1;
    }
    let d = pose.position - body.centre_of_mass;
    if !all_finite(d.iter()) {
        return sum_blame(position, body_com);
    }
    let arm = sum_blame(position, body_com);
    let product = body.mass * cart.mass;
    if !product.is_finite() {
        return product_blame(body_mass, cart_mass);
    }
    let reduced = (
        product / total,
        sum_blame(
            (S::one() / body.mass, body_mass.1),
            (S::one() / cart.mass, cart_mass.1),
        ),
    );
    let d2 = d.norm_squared();
    if !d2.is_finite() {
        return arm;
    }
    let shift = inertia_shift(reduced.0, &d);
    let shift = (max_abs(shift.iter()), product_blame((d2, arm), reduced));
    if !shift.0.is_finite() {
        return shift.1;
    }
    let body_inertia = (max_abs(body.inertia.iter()), Field::new("body.inertia"));
    let largest = if own.0 >= body_inertia.0 {
        own
    } else {
        body_inertia
    };
    sum_blame(largest, shift)
}

fn finite<S: Real>(x: S, field: Field) -> Result<(), CoreError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(CoreError::NonFinite { field })
    }
}

pub(crate) fn positive<S: Real>(x: S, field: Field) -> Result<(), CoreError> {
    finite(x, field)?;
    if x > S::zero() {
        Ok(())
    } else {
        Err(CoreError::NonPositive {
            field,
            value: x.to_f64(),
        })
    }
}

pub(crate) fn finite_vector<S: Real>(v: &Vector3<S>, field: Field) -> Result<(), CoreError> {
    if v.as_slice().iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(CoreError::NonFinite { field })
    }
}

/// Checks that `m` is a physical inertia: finite, symmetric, positive definite,
/// and its principal moments obey the triangle inequality `I1 + I2 ≥ I3`.
pub(crate) fn validate_inertia<S: Real>(m: &Matrix3<S>, field: Field) -> Result<(), CoreError> {
    if !m.as_slice().iter().all(|x| x.is_finite()) {
        return Err(CoreError::NonFinite { field });
    }
    // Above this type's rounding: an f32 estimate of a flat frame, whose
    // I_zz is nearly I_xx + I_yy, must not fail on rounding alone.
    let tolerance = S::tolerance(TOLERANCE);
    let scale = m.abs().max();
    if (m - m.transpose()).abs().max() > tolerance * scale {
        return Err(CoreError::InertiaNotSymmetric { field });
    }
    let Some(moments) = principal_moments(m) else {
        return Err(CoreError::InertiaNotPositiveDefinite { field });
    };
    let (lo, sum) = (moments.min(), moments.sum());
    let hi = moments.max();
    if lo <= S::zero() || hi > sum - hi + tolerance * scale {
        return Err(CoreError::InertiaNotPositiveDefinite { field });
    }
    Ok(())
}

/// The principal moments (eigenvalues) of the symmetric inertia `m`, or
/// `None` if it is not positive definite (or not finite): for a positive
/// definite matrix they are its singular values.
fn principal_moments<S: Real>(m: &Matrix3<S>) -> Option<Vector3<S>> {
    Cholesky::new(*m)?;
    let moments = singular_values(m);
    moments
        .as_slice()
        .iter()
        .all(|x| !x.is_nan())
        .then_some(moments)
}

fn validate_rotor<S: Real>(r: &Rotor<S>, i: usize) -> Result<(), CoreError> {
    finite_vector(&r.position, Field::indexed("rotor.position", i))?;
    finite_vector(&r.axis, Field::indexed("rotor.axis", i))?;
    let norm = r.axis.norm();
    if norm == S::zero() {
        return Err(CoreError::ZeroAxis { rotor: i });
    }
    if (norm - S::one()).abs() > S::tolerance(TOLERANCE) {
        return Err(CoreError::NonUnitAxis {
            rotor: i,
            norm: norm.to_f64(),
        });
    }
    if r.direction != S::one() && r.direction != -S::one() {
        return Err(CoreError::InvalidDirection {
            rotor: i,
            value: r.direction.to_f64(),
        });
    }
    positive(r.max_thrust, Field::indexed("rotor.max_thrust", i))?;
    positive(r.max_torque, Field::indexed("rotor.max_torque", i))?;
    positive(r.time_constant, Field::indexed("rotor.time_constant", i))?;
    Ok(())
}

/// The inertia of a rigid body about a point offset by `d` from its centre of
/// mass: `I + m (|d|² 1 - d dᵀ)` (parallel-axis theorem).
#[must_use]
pub fn parallel_axis<S: Real>(inertia: &Matrix3<S>, mass: S, d: &Vector3<S>) -> Matrix3<S> {
    inertia + inertia_shift(mass, d)
}
