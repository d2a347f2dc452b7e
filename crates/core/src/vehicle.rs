//! Vehicle parameters, validated at construction (thesis 2.2.2).
//!
//! A [`Vehicle`] is a rigid [`Body`], four [`Rotor`]s and an optional [`Cart`]
//! riding a ring fixed to the frame. All lengths are in the body frame, whose
//! origin is the frame's geometric centre (not the centre of mass, which moves
//! with the cart). [`Vehicle::new`] rejects anything unphysical with a
//! [`CoreError`] naming the field, so every `Vehicle` that exists is valid.
//!
//! With `std`, vehicles load from TOML (see `docs/vehicle.md`) through
//! [`VehicleConfig`], the serde mirror of the schema.

use nalgebra::{Matrix3, Matrix3x4, Matrix4, SymmetricEigen, Vector3, Vector4};

use crate::cart::{Cart, MassProperties, inertia_shift};
use crate::error::{CoreError, Field};
use crate::{ROTOR_COUNT, math};

#[cfg(feature = "std")]
mod config;
#[cfg(feature = "std")]
pub use config::{
    BodyConfig, CartConfig, InertiaRowConfig, RotorConfig, VehicleConfig, VehicleFileError,
    toml_error_line,
};

/// The rigid frame without the cart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Mass without the cart, kg.
    pub mass: f64,
    /// Inertia about the body's own centre of mass, body axes, kg·m².
    pub inertia: Matrix3<f64>,
    /// The body's centre of mass in the body frame, m.
    pub centre_of_mass: Vector3<f64>,
}

/// One motor-propeller pair (thesis (2.21)-(2.25)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotor {
    /// Hub position in the body frame, m.
    pub position: Vector3<f64>,
    /// Unit thrust direction `n_i` in the body frame (2.24); may be tilted.
    pub axis: Vector3<f64>,
    /// `+1` or `-1`: the reaction torque is `direction · max_torque · u²` along `+axis`.
    pub direction: f64,
    /// Thrust at full speed `A_F Ω_max²`, N.
    pub max_thrust: f64,
    /// Reaction torque at full speed `B_F Ω_max²`, N·m.
    pub max_torque: f64,
    /// Motor time constant `τ_i` of the first-order lag (2.22), s.
    pub time_constant: f64,
}

impl Rotor {
    /// Thrust magnitude at normalised speed `u`, `max_thrust · u²` (2.21), N.
    #[must_use]
    pub fn thrust(&self, u: f64) -> f64 {
        self.max_thrust * u * u
    }

    /// Reaction torque along `+axis` at normalised speed `u`,
    /// `direction · max_torque · u²` (2.25), N·m.
    #[must_use]
    pub fn reaction_torque(&self, u: f64) -> f64 {
        self.direction * self.max_torque * u * u
    }

    /// The normalised speed that gives `thrust` newtons, `sqrt(T / max_thrust)`.
    #[must_use]
    pub fn speed_for_thrust(&self, thrust: f64) -> f64 {
        math::sqrt(thrust.max(0.0) / self.max_thrust)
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
pub struct Vehicle {
    body: Body,
    rotors: [Rotor; ROTOR_COUNT],
    cart: Option<Cart>,
    rotor_force: Matrix3x4<f64>,
    rotor_torque: Matrix3x4<f64>,
}

/// Relative tolerance for symmetry and unit-norm checks.
const TOLERANCE: f64 = 1e-6;

impl Vehicle {
    /// Validates and builds a vehicle.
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
        body: Body,
        rotors: [Rotor; ROTOR_COUNT],
        cart: Option<Cart>,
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

    /// The vehicle of already validated parts, with its rotor matrices.
    fn assemble(body: Body, rotors: [Rotor; ROTOR_COUNT], cart: Option<Cart>) -> Self {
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
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// The four rotors.
    #[must_use]
    pub fn rotors(&self) -> &[Rotor; ROTOR_COUNT] {
        &self.rotors
    }

    /// The cart, if the vehicle has one.
    #[must_use]
    pub fn cart(&self) -> Option<&Cart> {
        self.cart.as_ref()
    }

    /// Body plus cart mass, kg.
    #[must_use]
    pub fn total_mass(&self) -> f64 {
        self.body.mass + self.cart.map_or(0.0, |c| c.mass)
    }

    /// Mass, combined centre of mass (2.32) and inertia about it with the cart at
    /// angle `cart_angle` (rad). Without a cart the angle is ignored.
    #[must_use]
    pub fn mass_properties(&self, cart_angle: f64) -> MassProperties {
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
    pub fn rotor_wrench_matrices(&self) -> (&Matrix3x4<f64>, &Matrix3x4<f64>) {
        (&self.rotor_force, &self.rotor_torque)
    }

    /// Arm vectors `l_i(γ)` from the combined centre of mass to each rotor hub
    /// (thesis 2.2.3), body frame, m.
    #[must_use]
    pub fn arm_vectors(&self, cart_angle: f64) -> [Vector3<f64>; ROTOR_COUNT] {
        let c = self.mass_properties(cart_angle).centre_of_mass;
        self.rotors.map(|r| r.position - c)
    }

    /// The effectiveness matrix at cart angle `γ`: column `i` maps rotor `i`'s
    /// thrust (N) to `[force along body z, torque x, y, z about the combined centre of mass]`.
    /// Tilted axes contribute their z component to the first row.
    #[must_use]
    pub fn effectiveness(&self, cart_angle: f64) -> Matrix4<f64> {
        self.effectiveness_about(&self.mass_properties(cart_angle).centre_of_mass)
    }

    /// [`Self::effectiveness`] about the point `com` (body frame, m), for a
    /// caller that already has the centre of mass.
    #[must_use]
    pub fn effectiveness_about(&self, com: &Vector3<f64>) -> Matrix4<f64> {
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
        for k in 0..8 {
            let angle = f64::from(k) * core::f64::consts::FRAC_PI_4;
            let moments = SymmetricEigen::new(self.mass_properties(angle).inertia).eigenvalues;
            if moments.min().is_nan() || moments.min() <= MIN_INERTIA_RATIO * moments.max() {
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
                let field = product_blame(torque, (1.0 / r.max_thrust, thrust.1));
                return Err(overflow(field, "the effectiveness matrix"));
            }
        }
        for k in 0..4 {
            let angle = f64::from(k) * core::f64::consts::FRAC_PI_2;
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
            .fold(0.0, f64::max)
            .max(1e-3);
        let mut direction = Vector3::zeros();
        for r in &self.rotors {
            direction += r.axis * r.max_thrust;
        }
        let Some(direction) = direction.try_normalize(1e-9) else {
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
        let sv = b.singular_values();
        let (lo, hi) = (sv.min(), sv.max());
        if sv.iter().any(|x| x.is_nan()) || hi <= 0.0 || lo / hi <= 1e-6 {
            return Err(CoreError::RotorsNotControllable);
        }
        Ok(())
    }
}

/// A value paired with the input field that dominates its size.
type Blamed = (f64, Field);

fn overflow(field: Field, quantity: &'static str) -> CoreError {
    CoreError::Overflow { field, quantity }
}

fn all_finite<'a>(mut values: impl Iterator<Item = &'a f64>) -> bool {
    values.all(|x| x.is_finite())
}

fn max_abs<'a>(values: impl Iterator<Item = &'a f64>) -> f64 {
    values.fold(0.0, |m, x| m.max(x.abs()))
}

/// The culprit of an overflowing sum: the larger term.
fn sum_blame(a: Blamed, b: Blamed) -> Field {
    if a.0.abs() >= b.0.abs() { a.1 } else { b.1 }
}

/// The culprit of an overflowing product: the factor farther from 1 on a log
/// scale (masses, lengths and inertias of a vehicle are all near 1 in SI units).
fn product_blame(a: Blamed, b: Blamed) -> Field {
    let log_size = |x: f64| x.abs().max(1.0 / x.abs());
    if log_size(a.0) >= log_size(b.0) {
        a.1
    } else {
        b.1
    }
}

/// The smallest accepted ratio of the smallest to the largest principal moment
/// of the combined inertia: rounding perturbs the moments by about `1e-16` of
/// the largest, so `1e-12` keeps four digits of the smallest. A 1 km ring on
/// the Prometheus has `1e-7`.
pub const MIN_INERTIA_RATIO: f64 = 1e-12;

/// The longest of the lengths that place the cart relative to the body's centre of
/// mass: the cart's radius, its ring centre and the body's centre of mass.
fn blame_lengths(body: &Body, cart: &Cart) -> Field {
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
fn blame_mass_properties(body: &Body, cart: &Cart, angle: f64) -> Field {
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
            (1.0 / body.mass, body_mass.1),
            (1.0 / cart.mass, cart_mass.1),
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

fn finite(x: f64, field: Field) -> Result<(), CoreError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(CoreError::NonFinite { field })
    }
}

pub(crate) fn positive(x: f64, field: Field) -> Result<(), CoreError> {
    finite(x, field)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(CoreError::NonPositive { field, value: x })
    }
}

pub(crate) fn finite_vector(v: &Vector3<f64>, field: Field) -> Result<(), CoreError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(CoreError::NonFinite { field })
    }
}

/// Checks that `m` is a physical inertia: finite, symmetric, positive definite,
/// and its principal moments obey the triangle inequality `I1 + I2 ≥ I3`.
pub(crate) fn validate_inertia(m: &Matrix3<f64>, field: Field) -> Result<(), CoreError> {
    if !m.iter().all(|x| x.is_finite()) {
        return Err(CoreError::NonFinite { field });
    }
    let scale = m.abs().max();
    if (m - m.transpose()).abs().max() > TOLERANCE * scale {
        return Err(CoreError::InertiaNotSymmetric { field });
    }
    let eig = SymmetricEigen::new(*m).eigenvalues;
    let (lo, sum) = (eig.min(), eig.sum());
    let hi = eig.max();
    if lo.is_nan() || lo <= 0.0 || hi > sum - hi + TOLERANCE * scale {
        return Err(CoreError::InertiaNotPositiveDefinite { field });
    }
    Ok(())
}

fn validate_rotor(r: &Rotor, i: usize) -> Result<(), CoreError> {
    finite_vector(&r.position, Field::indexed("rotor.position", i))?;
    finite_vector(&r.axis, Field::indexed("rotor.axis", i))?;
    let norm = r.axis.norm();
    if norm == 0.0 {
        return Err(CoreError::ZeroAxis { rotor: i });
    }
    if (norm - 1.0).abs() > TOLERANCE {
        return Err(CoreError::NonUnitAxis { rotor: i, norm });
    }
    if r.direction != 1.0 && r.direction != -1.0 {
        return Err(CoreError::InvalidDirection {
            rotor: i,
            value: r.direction,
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
pub fn parallel_axis(inertia: &Matrix3<f64>, mass: f64, d: &Vector3<f64>) -> Matrix3<f64> {
    inertia + inertia_shift(mass, d)
}
