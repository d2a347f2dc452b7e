//! The nonlinear model of the vehicle with its moving cart (thesis (2.20)-(2.31), 2.2.3).
//!
//! State: position `p` and velocity `v` of the body-frame origin `O` in the world,
//! attitude `q` (body to world), body rates `ω`, motor states `u`, and the cart
//! angle `γ` (prescribed by a [`CartProfile`] as a function of time).
//!
//! Newton-Euler for the whole vehicle, written about `O` in body axes and solved
//! for `(a_O, ω̇)`. With `c` the combined centre of mass, `I` the inertia about
//! it, `r` the cart's position and `ṙ`, `r̈` its velocity and acceleration
//! relative to the body:
//!
//! ```text
//! I ω̇ = τ_c − ω × I ω − m_cart (r − c) × (2 ω × ṙ + r̈) − [İ_cart (ω + γ̇ n) + I_cart γ̈ n + ω × I_cart γ̇ n]
//! a_O = (F − M ω × (ω × c) − m_cart (2 ω × ṙ + r̈)) / M + c × ω̇ + Rᵀ g
//! ```
//!
//! where `F = Σ max_thrust_i u_i² n_i` and `τ_c = Σ l_i × F_i + direction_i max_torque_i u_i² n_i`
//! about the combined centre of mass (2.26). Position and velocity integrate in
//! the world frame (`ṗ = v`, `v̇ = R a_O`), which avoids the `ω × v` term that
//! (2.29)/(2.30) drop (erratum 4); `q̇ = ½ q ⊗ [0, ω]` (erratum 2, not (2.31) as
//! printed); the thrust is quadratic in `u` (erratum 3, not (2.23) as printed).
//!
//! [`CartCoupling::QuasiStatic`] is the thesis' model: only the centre of mass and
//! the inertia change with `γ`; the cart's relative velocity and acceleration
//! (the bracketed and `ṙ`, `r̈` terms above) are dropped, so a moving cart does not
//! push the body and total momentum is not conserved. [`CartCoupling::Full`]
//! keeps them: with the rotors off, the combined centre of mass falls on a
//! parabola and the angular momentum about it is constant while the cart moves.
//!
//! Every type is generic over the scalar `S` (`f64` by default, `f32` onboard):
//! [`Dynamics::new`] of an `f32` vehicle ([`Vehicle::cast`]) is a model whose
//! evaluation does no double-precision arithmetic.

use nalgebra::{Matrix3, SVector, Vector3, Vector4};

use crate::cart::{CartKinematics, CartPose, CartProfile, MassProperties, inertia_shift};
use crate::error::CoreError;
use crate::quaternion::Quaternion;
use crate::vehicle::Vehicle;
use crate::{GRAVITY, ROTOR_COUNT, Real};

/// How the moving cart acts on the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CartCoupling {
    /// The thesis' model: the cart only moves the centre of mass and changes the inertia.
    QuasiStatic,
    /// The cart's motion relative to the body (its velocity, acceleration and spin)
    /// also acts on the body, so momentum is conserved. The default.
    #[default]
    Full,
}

/// The full state of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State<S: Real = f64> {
    /// Time since the start, s.
    pub time: S,
    /// Position of the body-frame origin in the world, m.
    pub position: Vector3<S>,
    /// Velocity of the body-frame origin in the world, m/s.
    pub velocity: Vector3<S>,
    /// Attitude, body to world.
    pub attitude: Quaternion<S>,
    /// Body rates, rad/s.
    pub omega: Vector3<S>,
    /// Motor states `u_i ∈ [0, 1]` (normalised rotor speeds).
    pub motor: Vector4<S>,
    /// Cart angle on the ring, rad (set from the cart profile at `time`).
    pub cart_angle: S,
}

impl<S: Real> State<S> {
    /// At rest at the origin, level, motors at `motor`, cart at `cart_angle`.
    #[must_use]
    pub fn at_rest(motor: Vector4<S>, cart_angle: S) -> Self {
        Self {
            time: S::zero(),
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            attitude: Quaternion::identity(),
            omega: Vector3::zeros(),
            motor,
            cart_angle,
        }
    }

    /// At rest at the origin with the motors spinning at the hover command for
    /// the cart held at `cart_angle`.
    ///
    /// # Errors
    /// As [`Dynamics::hover_command`].
    pub fn hover(dynamics: &Dynamics<S>, cart_angle: S) -> Result<Self, CoreError> {
        Ok(Self::at_rest(
            dynamics.hover_command(cart_angle)?,
            cart_angle,
        ))
    }

    /// Whether every component is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.time.is_finite()
            && self.position.iter().all(|x| x.is_finite())
            && self.velocity.iter().all(|x| x.is_finite())
            && self.attitude.to_vector().iter().all(|x| x.is_finite())
            && self.omega.iter().all(|x| x.is_finite())
            && self.motor.iter().all(|x| x.is_finite())
            && self.cart_angle.is_finite()
    }

    /// The same state in another scalar type (rounded to `f32`, exact to `f64`).
    #[must_use]
    pub fn cast<T: Real>(&self) -> State<T> {
        State {
            time: self.time.cast(),
            position: self.position.map(Real::cast),
            velocity: self.velocity.map(Real::cast),
            attitude: self.attitude.cast(),
            omega: self.omega.map(Real::cast),
            motor: self.motor.map(Real::cast),
            cart_angle: self.cart_angle.cast(),
        }
    }
}

/// What drives the vehicle over one step: motor commands (held) and the cart profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Input<S: Real = f64> {
    /// Motor commands `u_in ∈ [0, 1]`; values outside saturate and are reported.
    pub u_in: Vector4<S>,
    /// How the cart moves.
    pub cart: CartProfile<S>,
}

impl<S: Real> Input<S> {
    /// Commands `u_in` with the cart held at angle 0.
    #[must_use]
    pub fn held(u_in: Vector4<S>) -> Self {
        Self {
            u_in,
            cart: CartProfile::default(),
        }
    }

    /// Commands `u_in` with the cart following `cart`.
    #[must_use]
    pub fn new(u_in: Vector4<S>, cart: CartProfile<S>) -> Self {
        Self { u_in, cart }
    }
}

/// Linear and angular acceleration at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accelerations<S: Real = f64> {
    /// Specific force of the body-frame origin (acceleration minus gravity), body axes, m/s².
    pub specific_force: Vector3<S>,
    /// World acceleration of the body-frame origin, m/s².
    pub acceleration: Vector3<S>,
    /// Angular acceleration `ω̇`, body axes, rad/s².
    pub omega_dot: Vector3<S>,
}

/// Number of integrated state components `[p, v, q, ω, u]`.
pub(crate) const STATE_DIM: usize = 17;

/// The model: a vehicle, how its cart couples to the body, and gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics<S: Real = f64> {
    /// The vehicle.
    pub vehicle: Vehicle<S>,
    /// Cart coupling, [`CartCoupling::Full`] by default.
    pub coupling: CartCoupling,
    /// Gravity magnitude, m/s² (world `[0, 0, -g]`).
    pub gravity: S,
}

impl<S: Real> Dynamics<S> {
    /// The model of `vehicle` with full cart coupling and `g = 9.81 m/s²`.
    #[must_use]
    pub fn new(vehicle: Vehicle<S>) -> Self {
        Self {
            vehicle,
            coupling: CartCoupling::Full,
            gravity: S::lit(GRAVITY),
        }
    }

    /// The same model in another scalar type (rounded to `f32`, exact to `f64`).
    #[must_use]
    pub fn cast<T: Real>(&self) -> Dynamics<T> {
        Dynamics {
            vehicle: self.vehicle.cast(),
            coupling: self.coupling,
            gravity: self.gravity.cast(),
        }
    }

    /// The same model with another cart coupling.
    #[must_use]
    pub fn with_coupling(mut self, coupling: CartCoupling) -> Self {
        self.coupling = coupling;
        self
    }

    /// Rotor thrusts (N) that hold the vehicle still and level with the cart
    /// fixed at `cart_angle`: collective `M g` along world z and zero torque about
    /// the combined centre of mass. Asymmetric when the cart moves the centre of mass.
    ///
    /// # Errors
    /// [`CoreError::NotLevelHoverable`] if tilted rotors leave a horizontal force,
    /// [`CoreError::HoverInfeasible`] if a rotor would need a thrust outside `[0, max_thrust]`.
    pub fn hover_thrusts(&self, cart_angle: S) -> Result<Vector4<S>, CoreError> {
        let mass = self.vehicle.total_mass();
        let b = self.vehicle.effectiveness(cart_angle);
        let wrench = Vector4::new(mass * self.gravity, S::zero(), S::zero(), S::zero());
        let thrusts = b
            .lu()
            .solve(&wrench)
            .ok_or(CoreError::RotorsNotControllable)?;
        let mut horizontal = Vector3::zeros();
        for (rotor, t) in self.vehicle.rotors().iter().zip(thrusts.iter()) {
            horizontal += rotor.axis * *t;
        }
        let residual = horizontal.xy().norm();
        if residual > S::tolerance(1e-9) * mass * self.gravity {
            return Err(CoreError::NotLevelHoverable {
                residual: residual.to_f64(),
            });
        }
        for (i, (rotor, t)) in self.vehicle.rotors().iter().zip(thrusts.iter()).enumerate() {
            if t.is_nan() || *t < S::zero() || *t > rotor.max_thrust {
                return Err(CoreError::HoverInfeasible {
                    rotor: i,
                    thrust: t.to_f64(),
                    max_thrust: rotor.max_thrust.to_f64(),
                });
            }
        }
        Ok(thrusts)
    }

    /// Motor commands `u_in = sqrt(T_i / max_thrust_i)` for [`Self::hover_thrusts`].
    ///
    /// # Errors
    /// As [`Self::hover_thrusts`].
    pub fn hover_command(&self, cart_angle: S) -> Result<Vector4<S>, CoreError> {
        let thrusts = self.hover_thrusts(cart_angle)?;
        let rotors = self.vehicle.rotors();
        Ok(Vector4::from_fn(|i, _| {
            rotors[i].speed_for_thrust(thrusts[i])
        }))
    }

    /// What the model needs of the cart at one instant (its pose, the mass
    /// properties and the inverse inertia), computed once and shared by every
    /// evaluation at that instant (RK4's two midpoint stages).
    #[must_use]
    pub fn frame(&self, cart: &CartKinematics<S>) -> CartFrame<S> {
        let pose = self.vehicle.cart().map(|c| c.pose(cart.angle));
        let mass_properties = match (self.vehicle.cart(), &pose) {
            (Some(c), Some(pose)) => c.combined_with(self.vehicle.body(), pose),
            _ => self.vehicle.mass_properties(cart.angle),
        };
        let coupling = match (self.vehicle.cart(), &pose, self.coupling) {
            (Some(c), Some(pose), CartCoupling::Full) => {
                let (relative_velocity, relative_acceleration) = c.relative_motion(pose, cart);
                let n = c.normal();
                let own = pose.own_inertia;
                let spin = n * cart.rate;
                let spun = own * (n * cart.acceleration);
                // `İ = γ̇ [n]× I − I γ̇ [n]×`, zero for an isotropic cart (whose
                // `İ γ̇ n` is then left out of the fixed torque: it adds zeros).
                let (own_dot, fixed_torque) = if c.has_isotropic_inertia() {
                    (Matrix3::zeros(), spun)
                } else {
                    let k = crate::quaternion::skew(&n);
                    let own_dot = (k * own - own * k) * cart.rate;
                    (own_dot, own_dot * spin + spun)
                };
                Some(CouplingTerms {
                    cart_mass: c.mass,
                    relative_velocity,
                    relative_acceleration,
                    arm: pose.position - mass_properties.centre_of_mass,
                    own_dot,
                    spin_momentum: own * spin,
                    fixed_torque,
                })
            }
            _ => None,
        };
        CartFrame {
            kinematics: *cart,
            pose,
            inverse_inertia: inverse_spd(&mass_properties.inertia),
            mass_properties,
            coupling,
        }
    }

    /// Linear and angular accelerations at `state` with the cart as `frame`
    /// says ([`Self::frame`] of its kinematics at that instant).
    #[must_use]
    pub fn accelerations(&self, state: &State<S>, frame: &CartFrame<S>) -> Accelerations<S> {
        let w = state.omega;
        let mp = &frame.mass_properties;
        let (mass, com, inertia) = (mp.mass, &mp.centre_of_mass, &mp.inertia);

        let (a, b) = self.vehicle.rotor_wrench_matrices();
        let u2 = state.motor.component_mul(&state.motor);
        let force = a * u2;
        let mut torque = b * u2 - com.cross(&force);

        let mut lin_extra = Vector3::zeros();
        if let Some(t) = &frame.coupling {
            let coriolis = (w.cross(&t.relative_velocity) * S::lit(2.0) + t.relative_acceleration)
                * t.cart_mass;
            lin_extra = coriolis;
            torque -=
                t.arm.cross(&coriolis) + t.own_dot * w + t.fixed_torque + w.cross(&t.spin_momentum);
        }
        torque -= w.cross(&(inertia * w));
        let omega_dot = frame.inverse_inertia * torque;
        let specific_force =
            (force - w.cross(&w.cross(com)) * mass - lin_extra) / mass + com.cross(&omega_dot);
        let acceleration =
            state.attitude.rotate_non_unit(&specific_force) - Vector3::z() * self.gravity;
        Accelerations {
            specific_force,
            acceleration,
            omega_dot,
        }
    }

    /// The time derivative of the packed state `[p, v, q, ω, u]` for saturated commands `u_in`.
    pub(crate) fn derivative(
        &self,
        state: &State<S>,
        u_in: &Vector4<S>,
        frame: &CartFrame<S>,
    ) -> SVector<S, STATE_DIM> {
        let acc = self.accelerations(state, frame);
        let q_dot = state.attitude.derivative_from_body_rate(&state.omega);
        let rotors = self.vehicle.rotors();
        let mut d = SVector::<S, STATE_DIM>::zeros();
        d.fixed_rows_mut::<3>(0).copy_from(&state.velocity);
        d.fixed_rows_mut::<3>(3).copy_from(&acc.acceleration);
        d.fixed_rows_mut::<4>(6).copy_from(&q_dot.to_vector());
        d.fixed_rows_mut::<3>(10).copy_from(&acc.omega_dot);
        for i in 0..ROTOR_COUNT {
            d[13 + i] = (u_in[i] - state.motor[i]) / rotors[i].time_constant;
        }
        d
    }

    /// The combined centre of mass in the world, m.
    #[must_use]
    pub fn centre_of_mass_world(&self, state: &State<S>) -> Vector3<S> {
        let c = self
            .vehicle
            .mass_properties(state.cart_angle)
            .centre_of_mass;
        state.position + state.attitude.rotate(&c)
    }

    /// World velocity of the combined centre of mass, m/s, with the cart moving as `cart`.
    #[must_use]
    pub fn centre_of_mass_velocity(
        &self,
        state: &State<S>,
        cart: &CartKinematics<S>,
    ) -> Vector3<S> {
        let c = self.vehicle.mass_properties(cart.angle).centre_of_mass;
        let c_dot = self.vehicle.cart().map_or(Vector3::zeros(), |k| {
            k.relative_motion(&k.pose(cart.angle), cart).0 * (k.mass / self.vehicle.total_mass())
        });
        state.velocity + state.attitude.rotate(&(state.omega.cross(&c) + c_dot))
    }

    /// Total angular momentum about the combined centre of mass, world axes, kg·m²/s:
    /// `R (I ω + m_cart (r − c) × ṙ + I_cart γ̇ n)`.
    #[must_use]
    pub fn angular_momentum(&self, state: &State<S>, cart: &CartKinematics<S>) -> Vector3<S> {
        let mp = self.vehicle.mass_properties(cart.angle);
        let mut h = mp.inertia * state.omega;
        if let Some(c) = self.vehicle.cart() {
            let (rel_v, _) = c.relative_motion(&c.pose(cart.angle), cart);
            h += (c.position(cart.angle) - mp.centre_of_mass).cross(&rel_v) * c.mass
                + c.own_inertia(cart.angle) * (c.normal() * cart.rate);
        }
        state.attitude.rotate(&h)
    }

    /// Total kinetic energy (translation, rotation and the cart's relative motion), J.
    #[must_use]
    pub fn kinetic_energy(&self, state: &State<S>, cart: &CartKinematics<S>) -> S {
        let body = self.vehicle.body();
        let v = state.attitude.inverse_rotate(&state.velocity);
        let w = state.omega;
        let vb = v + w.cross(&body.centre_of_mass);
        let half = S::lit(0.5);
        let mut energy = half * body.mass * vb.norm_squared() + half * w.dot(&(body.inertia * w));
        if let Some(c) = self.vehicle.cart() {
            let (rel_v, _) = c.relative_motion(&c.pose(cart.angle), cart);
            let vc = v + w.cross(&c.position(cart.angle)) + rel_v;
            let wc = w + c.normal() * cart.rate;
            energy += half * c.mass * vc.norm_squared()
                + half * wc.dot(&(c.own_inertia(cart.angle) * wc));
        }
        energy
    }

    /// Inertia of the whole vehicle about the body-frame origin at cart angle `γ`, kg·m².
    #[must_use]
    pub fn inertia_about_origin(&self, cart_angle: S) -> Matrix3<S> {
        let mp = self.vehicle.mass_properties(cart_angle);
        mp.inertia + inertia_shift(mp.mass, &mp.centre_of_mass)
    }
}

/// The cart at one instant as the model sees it ([`Dynamics::frame`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartFrame<S: Real = f64> {
    /// The cart's angle, rate and acceleration.
    pub kinematics: CartKinematics<S>,
    /// Its pose (`None` without a cart).
    pub pose: Option<CartPose<S>>,
    /// The whole vehicle's mass properties at that angle.
    pub mass_properties: MassProperties<S>,
    /// The inverse of their inertia, 1/(kg·m²).
    pub inverse_inertia: Matrix3<S>,
    /// The state-independent parts of the cart's push on the body
    /// ([`CartCoupling::Full`] with a cart; `None` otherwise).
    pub coupling: Option<CouplingTerms<S>>,
}

/// What the cart's motion relative to the body contributes at one instant
/// (the `ṙ`, `r̈` and bracketed terms of the module docs), apart from the body
/// rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingTerms<S: Real = f64> {
    /// The cart's mass, kg.
    pub cart_mass: S,
    /// `ṙ`, m/s, body frame.
    pub relative_velocity: Vector3<S>,
    /// `r̈`, m/s², body frame.
    pub relative_acceleration: Vector3<S>,
    /// `r − c`, from the combined centre of mass to the cart, m.
    pub arm: Vector3<S>,
    /// `İ_cart`, kg·m²/s.
    pub own_dot: Matrix3<S>,
    /// `I_cart γ̇ n`, kg·m²/s.
    pub spin_momentum: Vector3<S>,
    /// `İ_cart γ̇ n + I_cart γ̈ n`, N·m.
    pub fixed_torque: Vector3<S>,
}

/// The inverse of a symmetric positive definite 3×3 `A`: its six distinct
/// cofactors times the reciprocal of the determinant (one division instead
/// of nine; zero if singular, which a validated vehicle's inertia never is).
fn inverse_spd<S: Real>(a: &Matrix3<S>) -> Matrix3<S> {
    let (a11, a12, a13, a22, a23, a33) = (a.m11, a.m12, a.m13, a.m22, a.m23, a.m33);
    let c11 = a22 * a33 - a23 * a23;
    let c12 = a13 * a23 - a12 * a33;
    let c13 = a12 * a23 - a13 * a22;
    let det = a11 * c11 + a12 * c12 + a13 * c13;
    if !(det > S::zero() && det.is_finite()) {
        return Matrix3::zeros();
    }
    let c22 = a11 * a33 - a13 * a13;
    let c23 = a12 * a13 - a11 * a23;
    let c33 = a11 * a22 - a12 * a12;
    Matrix3::new(c11, c12, c13, c12, c22, c23, c13, c23, c33) * (S::one() / det)
}
