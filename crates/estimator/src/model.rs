//! The identification model (thesis (3.6)-(3.13)) and its analytic Jacobians.
//!
//! ## Rotation (3.6), for a general rotor geometry
//! With rotor hubs `p_i`, unit axes `n_i`, reaction directions `d_i = ±1` and
//! per-rotor normalised thrust `f_i ∈ [0, 1]`, the body torque about the
//! centre of mass `c` is `A_F Σ f_i (p_i − c) × n_i + B_F Σ d_i f_i n_i`. With a
//! diagonal inertia and `β_x = A_F/I_xx`, `β_y = A_F/I_yy`, `β_z = A_F/I_zz`,
//! `β_ψ = B_F/I_zz`:
//!
//! ```text
//! ω̇ = C(γ) [ B T + G R ] + g(ω),   B = diag(β_x, β_y, β_z),   G = β_ψ diag(β_x/β_z, β_y/β_z, 1)
//! T = Σ f_i (p_i − c) × n_i,   R = Σ d_i f_i n_i,   c = [Δl_x, Δl_y, 0] + c₀(γ)
//! g(ω) = −C B (ω × B⁻¹ C⁻¹ ω)
//! ```
//!
//! `C(γ)` and `c₀(γ)` carry what the vehicle description knows about the cart
//! ([`CartCorrection`]); `C = 1` and `c₀ = [0, 0, c_z]` without it. `g` is the
//! gyroscopic term `−I⁻¹ ω × I ω` of (3.1) written in the parameters
//! (`I⁻¹ = C B / A_F`, `A_F` cancels); the thesis neglects it, here it is an
//! option ([`EkfConfig::gyroscopic`], on by default). For rotors along `e_z`
//! the torque rows do not depend on `β_z` (`R_x = R_y = 0`, `T_z = 0`): `β_z`
//! is then unobservable and stays at its guess (its Jacobian columns are
//! zero, although the gyroscopic term uses its value).
//!
//! ## Motors (3.7), (3.11) and the rate prediction (3.10)
//! Over a step `Δt` the command `u_in` is held (saturated into `[0, 1]`), and
//! with `e = exp(−Δt/τ)` the first-order lag has the exact solution
//! `x_k = s + (x_{k−1} − s) e`, where the state `x` and target `s` are `u` and
//! `u_in` ([`MotorModel::Exact`], `f = u²`) or `w` and `u_in²`
//! ([`MotorModel::Squared`], the thesis' (3.7), `f = w`). The rate prediction
//! integrates `ω̇` over the step with the exact integral of `f`, not with the
//! old motor state (Euler with `u_{k−1}`, as (3.10), lags the thrust by about
//! half a step, which a filter absorbs into `τ`):
//!
//! ```text
//! ω_k = ω_{k−1} + C [ B T(J) + G R(J) ] + Δt g(ω_{k−1}),   J_i = ∫ f_i dt over the step
//! Exact:   J = s² Δt + 2 s δ τ (1 − e) + δ² (τ/2)(1 − e²),   δ = u_{k−1} − s
//! Squared: J = s Δt + δ τ (1 − e),                            δ = w_{k−1} − s
//! ```
//!
//! The parameters are random walks (3.12), (3.13). The filter takes `C` and
//! `c₀` as the mean of their values at the two ends of the step.
//!
//! ## Measurements
//! The gyro measures `ω_k`; the accelerometer's body z measures the specific
//! force `β_m Σ n_{i,z} f_i` (the thesis' `e^{β_1} Σ u_i` with the square of
//! erratum 6), plus the lever-arm terms of an accelerometer at `r` away from
//! the centre of mass, `d = r − c` ([`LeverArm`]): the centripetal
//! `[ω × (ω × d)]_z` by default, and optionally the tangential `[ω̇ × d]_z`
//! with the model's `ω̇` (with the *Prometheus* cart forward, `c` is 42 mm
//! ahead of the frame centre and a pitch acceleration of 10 rad/s² adds
//! 0.4 m/s²).
//!
//! ## Jacobians
//! All derivatives are analytic and in the filter's coordinates
//! (`∂/∂ln β = β ∂/∂β`, `∂c/∂ξ = (L/2)(1 − tanh²(ξ/2))`), including the `τ`
//! column of the motor rows and of the rate rows that the printed `A_est`
//! misses (erratum 6); `docs/estimator.md` has the derivation and the
//! tests check them against central differences.

use nalgebra::{Matrix3, RowSVector, SMatrix, Vector3, Vector4};
use quadcart_core::cart::CartKinematics;
use quadcart_core::dynamics::Dynamics;
use quadcart_core::quaternion::skew;
use quadcart_core::{ROTOR_COUNT, Real, Vehicle};

use crate::config::{EkfConfig, LeverArm, MotorModel};
use crate::parameters::{PARAMETER_COUNT, STATE_DIM, StateVector, index};

/// Rotor axes with a horizontal component above this are "tilted".
const TILT_TOLERANCE: f64 = 1e-9;

/// `(axis, column of the parameter block)` of `ln β_x`, `ln β_y`, `ln β_z`.
const BETA_COLUMNS: [(usize, usize); 3] = [
    (0, index::LN_THRUST_OVER_IXX - index::PARAMETERS),
    (1, index::LN_THRUST_OVER_IYY - index::PARAMETERS),
    (2, index::LN_THRUST_OVER_IZZ - index::PARAMETERS),
];

/// An angular acceleration with its Jacobians (see [`Model::drift`]).
struct Drift<S> {
    /// rad/s².
    value: Vector3<S>,
    /// `∂/∂ω`.
    omega: Matrix3<S>,
    /// `∂/∂θ` for the 8 parameter coordinates.
    parameters: SMatrix<S, 3, PARAMETER_COUNT>,
}

/// What the vehicle description says about the cart at one angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartCorrection<S = f64> {
    /// `c₀(γ)`: the centre of mass without the identified offset, body frame, m.
    /// Cart-aware: `[0, 0, c_z(0)] + c(γ) − c(0)`; otherwise `[0, 0, c_z(0)]`.
    pub centre: Vector3<S>,
    /// `C(γ) = I(γ)⁻¹ diag(I(0))`: the known change of the inverse inertia
    /// relative to the diagonal inertia at angle 0 (with its products of
    /// inertia); the identity when not cart-aware.
    pub inertia: Matrix3<S>,
    /// `C(γ)⁻¹ = diag(I(0))⁻¹ I(γ)`, for the gyroscopic term.
    pub inertia_inverse: Matrix3<S>,
    /// `K`: the torque of the cart's motion relative to the body that is
    /// linear in the body rates, `2 m_c [r − c]× [ṙ]× + [I_c γ̇ n]× − İ_c`,
    /// N·m per rad/s (zero with the cart still or not cart-aware).
    pub torque_rate: Matrix3<S>,
    /// `k₀`: the rest of that torque, `−m_c (r − c) × r̈ − İ_c γ̇ n − I_c γ̈ n`, N·m.
    pub torque: Vector3<S>,
    /// `l`: the specific force the cart's motion adds along body z that is
    /// linear in the body rates, `−(2 m_c / M) [ṙ_y, −ṙ_x, 0]`, m/s² per rad/s.
    pub accel_rate: Vector3<S>,
    /// `l₀`: the rest of it, `−(m_c / M) r̈_z`, m/s².
    pub accel: S,
}

impl<S: Real> CartCorrection<S> {
    /// The mean of two corrections (the middle of a step, from its ends).
    #[must_use]
    pub fn midpoint(&self, other: &Self) -> Self {
        let half = S::lit(0.5);
        Self {
            centre: (self.centre + other.centre) * half,
            inertia: (self.inertia + other.inertia) * half,
            inertia_inverse: (self.inertia_inverse + other.inertia_inverse) * half,
            torque_rate: (self.torque_rate + other.torque_rate) * half,
            torque: (self.torque + other.torque) * half,
            accel_rate: (self.accel_rate + other.accel_rate) * half,
            accel: half * (self.accel + other.accel),
        }
    }

    /// Whether the cart moves relative to the body (any momentum term is not zero).
    #[must_use]
    pub fn moving(&self) -> bool {
        self.torque_rate != Matrix3::zeros()
            || self.torque != Vector3::zeros()
            || self.accel_rate != Vector3::zeros()
            || self.accel != S::zero()
    }
}

/// The Jacobian of one prediction step, by blocks (the rest of `F` is the
/// identity or zero, see [`Transition::dense`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition<S = f64> {
    /// `∂ω_k/∂ω_{k−1}`: the identity plus the gyroscopic term's Jacobian.
    pub omega_omega: Matrix3<S>,
    /// `∂ω_k/∂x_{k−1}` for the motor states.
    pub omega_motor: SMatrix<S, 3, ROTOR_COUNT>,
    /// `∂ω_k/∂θ` for the 8 parameter coordinates.
    pub omega_parameters: SMatrix<S, 3, PARAMETER_COUNT>,
    /// `∂x_k/∂x_{k−1}` for each motor: `e^{−Δt/τ}`.
    pub motor_motor: Vector4<S>,
    /// `∂x_k/∂ln τ` for each motor: `δ e Δt/τ`.
    pub motor_time_constant: Vector4<S>,
}

impl<S: Real> Transition<S> {
    /// The full 15 × 15 state-transition Jacobian `F`.
    #[must_use]
    pub fn dense(&self) -> SMatrix<S, STATE_DIM, STATE_DIM> {
        let mut f = SMatrix::<S, STATE_DIM, STATE_DIM>::identity();
        f.fixed_view_mut::<3, 3>(index::OMEGA, index::OMEGA)
            .copy_from(&self.omega_omega);
        f.fixed_view_mut::<3, 4>(index::OMEGA, index::MOTOR)
            .copy_from(&self.omega_motor);
        f.fixed_view_mut::<3, 8>(index::OMEGA, index::PARAMETERS)
            .copy_from(&self.omega_parameters);
        for i in 0..ROTOR_COUNT {
            f[(index::MOTOR + i, index::MOTOR + i)] = self.motor_motor[i];
            f[(index::MOTOR + i, index::LN_TIME_CONSTANT)] = self.motor_time_constant[i];
        }
        f
    }
}

/// The predicted measurement and its Jacobian.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement<S = f64> {
    /// `[ω_x, ω_y, ω_z, specific force z]` predicted from the state.
    pub predicted: Vector4<S>,
    /// The accelerometer row of `H`; the gyro rows are `[I₃ 0]`.
    pub accel_row: RowSVector<S, STATE_DIM>,
}

impl<S: Real> Measurement<S> {
    /// The full 4 × 15 measurement Jacobian `H`.
    #[must_use]
    pub fn dense(&self) -> SMatrix<S, 4, STATE_DIM> {
        let mut h = SMatrix::<S, 4, STATE_DIM>::zeros();
        for i in 0..3 {
            h[(i, index::OMEGA + i)] = S::one();
        }
        h.set_row(3, &self.accel_row);
        h
    }
}

/// The parameters decoded from the state, with what their derivatives need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Decoded<S> {
    pub(crate) beta_m: S,
    /// `[β_x, β_y, β_z]`.
    pub(crate) beta: Vector3<S>,
    /// The diagonal of `G`.
    pub(crate) g: Vector3<S>,
    /// `[Δl_x, Δl_y, 0]`.
    pub(crate) offset: Vector3<S>,
    /// The centre of mass `c` (set by [`Decoded::at`]).
    pub(crate) centre: Vector3<S>,
    /// `∂c_x/∂ξ_x`, `∂c_y/∂ξ_y`.
    pub(crate) slope: [S; 2],
    /// `τ`.
    pub(crate) tau: S,
}

impl<S: Real> Decoded<S> {
    /// The same parameters with the centre of mass of the cart correction `corr`.
    fn at(&self, corr: &CartCorrection<S>) -> Self {
        Self {
            centre: corr.centre + self.offset,
            ..*self
        }
    }
}

/// The motors over one step ([`Model::motors`]).
pub(crate) struct Motors<S> {
    /// `e = exp(−Δt/τ)`.
    pub decay: S,
    /// The motor states at the end of the step.
    pub next: Vector4<S>,
    /// `J_i = ∫ f_i dt` over the step, s.
    pub integral: Vector4<S>,
    /// `∂J_i/∂x_i`.
    pub d_integral: Vector4<S>,
    /// `∂J_i/∂ln τ`.
    pub tau_integral: Vector4<S>,
    /// `∂x_i/∂ln τ` at the end of the step.
    pub next_tau: Vector4<S>,
}

/// Per-rotor weighted sums `Σ T_i w_i`, `Σ R_i w_i`, `Σ n_i w_i`.
pub(crate) struct Sums<S> {
    /// `Σ w_i (p_i − c) × n_i`.
    pub t: Vector3<S>,
    /// `Σ w_i d_i n_i`.
    pub r: Vector3<S>,
    /// `Σ w_i n_i`.
    pub n: Vector3<S>,
}

/// The identification model of one vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model<S: Real = f64> {
    positions: [Vector3<S>; ROTOR_COUNT],
    axes: [Vector3<S>; ROTOR_COUNT],
    directions: [S; ROTOR_COUNT],
    arm_length: S,
    tilted: bool,
    motor_model: MotorModel,
    cart_aware: bool,
    gyroscopic: bool,
    lever_arm: LeverArm,
    imu_position: Vector3<S>,
    reference_centre: Vector3<S>,
    reference_diagonal: Vector3<S>,
    fixed: CartCorrection<S>,
    /// The vehicle description, with `quadcart_core`'s model of its cart.
    dynamics: Dynamics<S>,
}

impl<S: Real> Model<S> {
    /// The model of `vehicle`'s rotor geometry with the options of `config`:
    /// motor model, cart awareness (ignored without a cart), gyroscopic term,
    /// and the IMU position for the accelerometer's lever-arm terms.
    #[must_use]
    pub fn new(vehicle: &Vehicle<S>, config: &EkfConfig) -> Self {
        let motor_model = config.motor_model;
        let cart_aware = config.cart_aware;
        let imu_position = config.imu_position.map(S::lit);
        let rotors = vehicle.rotors();
        let positions = rotors.map(|r| r.position);
        let axes = rotors.map(|r| r.axis);
        let directions = rotors.map(|r| r.direction);
        let arm_length = positions
            .iter()
            .map(|p| (p.x * p.x + p.y * p.y).sqrt())
            .fold(S::zero(), S::max);
        let tilt = S::lit(TILT_TOLERANCE);
        let tilted = axes.iter().any(|n| n.x.abs() > tilt || n.y.abs() > tilt);
        let reference = vehicle.mass_properties(S::zero());
        let fixed = CartCorrection {
            centre: Vector3::new(S::zero(), S::zero(), reference.centre_of_mass.z),
            inertia: Matrix3::identity(),
            inertia_inverse: Matrix3::identity(),
            torque_rate: Matrix3::zeros(),
            torque: Vector3::zeros(),
            accel_rate: Vector3::zeros(),
            accel: S::zero(),
        };
        Self {
            positions,
            axes,
            directions,
            arm_length,
            tilted,
            motor_model,
            cart_aware: cart_aware && vehicle.cart().is_some(),
            gyroscopic: config.gyroscopic,
            lever_arm: config.lever_arm,
            imu_position,
            reference_centre: reference.centre_of_mass,
            reference_diagonal: reference.inertia.diagonal(),
            fixed,
            dynamics: Dynamics::new(*vehicle),
        }
    }

    /// `L`, the largest horizontal distance of a rotor hub from the frame
    /// origin, m: the bound of the offset logistic.
    #[must_use]
    pub fn arm_length(&self) -> S {
        self.arm_length
    }

    /// Whether any rotor axis has a horizontal component, which makes
    /// `max_thrust_over_izz` observable.
    #[must_use]
    pub fn tilted(&self) -> bool {
        self.tilted
    }

    /// The motor model.
    #[must_use]
    pub fn motor_model(&self) -> MotorModel {
        self.motor_model
    }

    /// Whether the gyroscopic term `−I⁻¹ ω × I ω` is modelled.
    #[must_use]
    pub fn gyroscopic(&self) -> bool {
        self.gyroscopic
    }

    /// Whether the cart's known effect is applied (cart-aware mode on a vehicle
    /// with a cart).
    #[must_use]
    pub fn cart_aware(&self) -> bool {
        self.cart_aware
    }

    /// The vehicle description.
    #[must_use]
    pub fn vehicle(&self) -> &Vehicle<S> {
        &self.dynamics.vehicle
    }

    /// The description's total mass `M`, kg (it scales the cart's momentum
    /// terms).
    #[must_use]
    pub fn mass(&self) -> S {
        self.dynamics.vehicle.total_mass()
    }

    /// `Σ n_{z,i} f_i` for the motor states `motor`: the normalised thrust
    /// along body z.
    pub(crate) fn thrust_z(&self, motor: &Vector4<S>) -> S {
        (0..ROTOR_COUNT)
            .map(|i| self.axes[i].z * self.thrust(motor[i]).0)
            .fold(-S::zero(), |a, b| a + b)
    }

    /// The cart correction with the cart moving as `cart` (angle rad, rate
    /// rad/s, acceleration rad/s²); the fixed one when not cart-aware. The
    /// momentum terms are those of `quadcart_core`'s full cart coupling
    /// ([`Dynamics::frame`]), about the description's centre of mass.
    #[must_use]
    pub fn correction(&self, cart: &CartKinematics<S>) -> CartCorrection<S> {
        if !self.cart_aware {
            return self.fixed;
        }
        let frame = self.dynamics.frame(cart);
        let mp = &frame.mass_properties;
        let shift = mp.centre_of_mass - self.reference_centre;
        let d0 = Matrix3::from_diagonal(&self.reference_diagonal);
        let d0_inv = Matrix3::from_diagonal(&self.reference_diagonal.map(|v| S::one() / v));
        // The frame carries the inverse inertia already (a validated vehicle's
        // inertia is never singular).
        let mut correction = CartCorrection {
            centre: self.fixed.centre + shift,
            inertia: frame.inverse_inertia * d0,
            inertia_inverse: d0_inv * mp.inertia,
            ..self.fixed
        };
        if let Some(t) = &frame.coupling {
            let m = t.cart_mass;
            let v = t.relative_velocity;
            correction.torque_rate =
                skew(&t.arm) * skew(&v) * (S::lit(2.0) * m) + skew(&t.spin_momentum) - t.own_dot;
            correction.torque = -(t.arm.cross(&t.relative_acceleration) * m) - t.fixed_torque;
            let ratio = m / mp.mass;
            correction.accel_rate = Vector3::new(v.y, -v.x, S::zero()) * (S::lit(-2.0) * ratio);
            correction.accel = -ratio * t.relative_acceleration.z;
        }
        correction
    }

    /// The command target of the motor lag: `u_in` or `u_in²`, saturated.
    fn target(&self, u_in: S) -> S {
        let u = u_in.clamp(S::zero(), S::one());
        match self.motor_model {
            MotorModel::Exact => u,
            MotorModel::Squared => u * u,
        }
    }

    /// Normalised thrust `f` of a motor state and `df/dx`.
    fn thrust(&self, x: S) -> (S, S) {
        match self.motor_model {
            MotorModel::Exact => (x * x, S::lit(2.0) * x),
            MotorModel::Squared => (x, S::one()),
        }
    }

    /// Decodes the parameters of `x` (the transcendental functions), once for a
    /// prediction and the update that follows it (a prediction does not change
    /// them).
    pub(crate) fn decode(&self, x: &StateVector<S>) -> Decoded<S> {
        let (zero, one, half) = (S::zero(), S::one(), S::lit(0.5));
        let beta_m = x[index::LN_THRUST_OVER_MASS].exp();
        let bx = x[index::LN_THRUST_OVER_IXX].exp();
        let by = x[index::LN_THRUST_OVER_IYY].exp();
        let bpsi = x[index::LN_TORQUE_OVER_IZZ].exp();
        let bz = x[index::LN_THRUST_OVER_IZZ].exp();
        let tx = (half * x[index::OFFSET_X]).tanh();
        let ty = (half * x[index::OFFSET_Y]).tanh();
        let l = self.arm_length;
        Decoded {
            beta_m,
            beta: Vector3::new(bx, by, bz),
            g: Vector3::new(bpsi * bx / bz, bpsi * by / bz, bpsi),
            offset: Vector3::new(l * tx, l * ty, zero),
            centre: Vector3::new(l * tx, l * ty, zero),
            slope: [half * l * (one - tx * tx), half * l * (one - ty * ty)],
            tau: x[index::LN_TIME_CONSTANT].exp(),
        }
    }

    /// `v_i = B (p_i − c) × n_i + G d_i n_i` for each rotor.
    fn rotor_vectors(&self, d: &Decoded<S>) -> [Vector3<S>; ROTOR_COUNT] {
        core::array::from_fn(|i| {
            let n = self.axes[i];
            let t = (self.positions[i] - d.centre).cross(&n);
            d.beta.component_mul(&t) + d.g.component_mul(&n) * self.directions[i]
        })
    }

    /// The weighted sums about the centre of mass `centre`.
    pub(crate) fn sums(&self, centre: &Vector3<S>, w: &Vector4<S>) -> Sums<S> {
        let mut s = Sums {
            t: Vector3::zeros(),
            r: Vector3::zeros(),
            n: Vector3::zeros(),
        };
        for i in 0..ROTOR_COUNT {
            let n = self.axes[i];
            s.t += (self.positions[i] - centre).cross(&n) * w[i];
            s.r += n * (self.directions[i] * w[i]);
            s.n += n * w[i];
        }
        s
    }

    /// `C (B T + G R)` for weighted sums.
    fn rate(d: &Decoded<S>, s: &Sums<S>, corr: &CartCorrection<S>) -> Vector3<S> {
        corr.inertia * (d.beta.component_mul(&s.t) + d.g.component_mul(&s.r))
    }

    /// `∂[C (B T + G R)]/∂θ`; the `ln β_m` and `ln τ` columns are zero.
    fn rate_parameters(
        &self,
        d: &Decoded<S>,
        s: &Sums<S>,
        corr: &CartCorrection<S>,
    ) -> SMatrix<S, 3, PARAMETER_COUNT> {
        let c = &corr.inertia;
        let (b, g) = (&d.beta, &d.g);
        let mut j = SMatrix::<S, 3, PARAMETER_COUNT>::zeros();
        j.set_column(1, &(c.column(0) * (b.x * s.t.x + g.x * s.r.x)));
        j.set_column(2, &(c.column(1) * (b.y * s.t.y + g.y * s.r.y)));
        j.set_column(3, &(c * g.component_mul(&s.r)));
        // ∂c/∂ξ_x = slope_x e_x, and ∂T/∂c = −(· × Σ n w).
        let ex_n = Vector3::x().cross(&s.n);
        let ey_n = Vector3::y().cross(&s.n);
        j.set_column(4, &(c * b.component_mul(&ex_n) * (-d.slope[0])));
        j.set_column(5, &(c * b.component_mul(&ey_n) * (-d.slope[1])));
        if self.tilted {
            let dz = Vector3::new(-g.x * s.r.x, -g.y * s.r.y, b.z * s.t.z);
            j.set_column(7, &(c * dz));
        }
        j
    }

    /// The angular acceleration that does not come from the rotors: the
    /// gyroscopic term and the cart's momentum exchange, with its Jacobians in
    /// `ω` and in the parameters.
    ///
    /// - Gyroscopic `−I⁻¹ (ω × I ω) = −C B (ω × B⁻¹ C⁻¹ ω)` (with
    ///   `I⁻¹ = C B / A_F`; `A_F` cancels), when [`EkfConfig::gyroscopic`].
    /// - Cart `I⁻¹ (K ω + k₀) = C B (K ω + k₀) / (β_m M)`: the momentum terms
    ///   `K`, `k₀` of the [`CartCorrection`] are in absolute units, so the
    ///   inertia needs `A_F = β_m M` with the description's total mass `M`.
    ///
    /// Both depend on `ln β_x`, `ln β_y`, `ln β_z` (and the cart term on
    /// `ln β_m`); `None` when neither applies.
    fn drift(&self, d: &Decoded<S>, w: &Vector3<S>, corr: &CartCorrection<S>) -> Option<Drift<S>> {
        let moving = corr.moving();
        if !self.gyroscopic && !moving {
            return None;
        }
        let b = &d.beta;
        let cb = corr.inertia * Matrix3::from_diagonal(b);
        let mut out = Drift {
            value: Vector3::zeros(),
            omega: Matrix3::zeros(),
            parameters: SMatrix::zeros(),
        };
        if self.gyroscopic {
            let b_inv = b.map(|v| S::one() / v);
            let v = (corr.inertia_inverse * w).component_mul(&b_inv);
            let h = w.cross(&v);
            out.value -= cb * h;
            out.omega +=
                cb * (skew(&v) - skew(w) * Matrix3::from_diagonal(&b_inv) * corr.inertia_inverse);
            for (a, col) in BETA_COLUMNS {
                let e = Vector3::ith(a, S::one());
                let c = -(corr.inertia.column(a) * (b[a] * h[a])) + cb * w.cross(&e) * v[a];
                out.parameters.set_column(col, &c);
            }
        }
        if moving {
            let scale = S::one() / (d.beta_m * self.mass());
            let v = corr.torque_rate * w + corr.torque;
            let a = cb * v * scale;
            out.value += a;
            out.omega += cb * corr.torque_rate * scale;
            for (k, col) in BETA_COLUMNS {
                let c = corr.inertia.column(k) * (b[k] * v[k] * scale);
                let mut column = out.parameters.column_mut(col);
                column += c;
            }
            let mut column = out
                .parameters
                .column_mut(index::LN_THRUST_OVER_MASS - index::PARAMETERS);
            column -= a;
        }
        Some(out)
    }

    /// The motor lag (3.7), (3.11) over one step of `dt` seconds with the
    /// commands `u_in` held, exactly: the next motor states, the interval
    /// integrals `J_i` of the normalised thrust and their derivatives.
    pub(crate) fn motors(&self, motor: &Vector4<S>, u_in: &Vector4<S>, dt: S, tau: S) -> Motors<S> {
        let (half, two) = (S::lit(0.5), S::lit(2.0));
        let e = (-dt / tau).exp();
        let one_e = S::one() - e;
        let one_e2 = S::one() - e * e;
        let mut out = Motors {
            decay: e,
            next: Vector4::zeros(),
            integral: Vector4::zeros(),
            d_integral: Vector4::zeros(),
            tau_integral: Vector4::zeros(),
            next_tau: Vector4::zeros(),
        };
        for i in 0..ROTOR_COUNT {
            let s = self.target(u_in[i]);
            let delta = motor[i] - s;
            out.next[i] = s + delta * e;
            out.next_tau[i] = delta * e * dt / tau;
            let a = tau * one_e - e * dt;
            match self.motor_model {
                MotorModel::Exact => {
                    out.integral[i] = s * s * dt
                        + two * s * delta * tau * one_e
                        + delta * delta * half * tau * one_e2;
                    out.d_integral[i] = two * s * tau * one_e + delta * tau * one_e2;
                    out.tau_integral[i] =
                        two * s * delta * a + delta * delta * (half * tau * one_e2 - e * e * dt);
                }
                MotorModel::Squared => {
                    out.integral[i] = s * dt + delta * tau * one_e;
                    out.d_integral[i] = tau * one_e;
                    out.tau_integral[i] = delta * a;
                }
            }
        }
        out
    }

    /// One prediction step (3.10)-(3.13): the state after `dt` seconds with the
    /// commands `u_in` held, and the Jacobian of the step.
    #[must_use]
    pub fn transition(
        &self,
        x: &StateVector<S>,
        u_in: &Vector4<S>,
        dt: S,
        corr: &CartCorrection<S>,
    ) -> (StateVector<S>, Transition<S>) {
        self.transition_decoded(x, &self.decode(x), u_in, dt, corr)
    }

    /// [`Self::transition`] with the parameters of `x` already decoded.
    pub(crate) fn transition_decoded(
        &self,
        x: &StateVector<S>,
        decoded: &Decoded<S>,
        u_in: &Vector4<S>,
        dt: S,
        corr: &CartCorrection<S>,
    ) -> (StateVector<S>, Transition<S>) {
        let tau = decoded.tau;
        let motor = x.fixed_rows::<4>(index::MOTOR).into_owned();
        let m = self.motors(&motor, u_in, dt, tau);
        let e = m.decay;
        let mut next = *x;
        for i in 0..ROTOR_COUNT {
            next[index::MOTOR + i] = m.next[i];
        }
        let (integral, d_integral, tau_integral, motor_tau) =
            (m.integral, m.d_integral, m.tau_integral, m.next_tau);
        let d = decoded.at(corr);
        let v = self.rotor_vectors(&d);
        let sums = self.sums(&d.centre, &integral);
        let w = Vector3::new(x[index::OMEGA], x[index::OMEGA + 1], x[index::OMEGA + 2]);
        let drift = self.drift(&d, &w, corr);
        let mut dw = Self::rate(&d, &sums, corr);
        if let Some(g) = &drift {
            dw += g.value * dt;
        }
        for k in 0..3 {
            next[index::OMEGA + k] += dw[k];
        }
        let mut omega_motor = SMatrix::<S, 3, ROTOR_COUNT>::zeros();
        let mut tau_column = Vector3::zeros();
        for i in 0..ROTOR_COUNT {
            let m = corr.inertia * v[i];
            omega_motor.set_column(i, &(m * d_integral[i]));
            tau_column += m * tau_integral[i];
        }
        let mut omega_parameters = self.rate_parameters(&d, &sums, corr);
        omega_parameters.set_column(index::LN_TIME_CONSTANT - index::PARAMETERS, &tau_column);
        let mut omega_omega = Matrix3::identity();
        if let Some(g) = &drift {
            omega_omega += g.omega * dt;
            omega_parameters += g.parameters * dt;
        }
        (
            next,
            Transition {
                omega_omega,
                omega_motor,
                omega_parameters,
                motor_motor: Vector4::repeat(e),
                motor_time_constant: motor_tau,
            },
        )
    }

    /// The predicted measurement `[ω, specific force z]` and its Jacobian.
    #[must_use]
    pub fn measurement(&self, x: &StateVector<S>, corr: &CartCorrection<S>) -> Measurement<S> {
        self.measurement_decoded(x, &self.decode(x), corr)
    }

    /// [`Self::measurement`] with the parameters of `x` already decoded.
    pub(crate) fn measurement_decoded(
        &self,
        x: &StateVector<S>,
        decoded: &Decoded<S>,
        corr: &CartCorrection<S>,
    ) -> Measurement<S> {
        let d = decoded.at(corr);
        let mut f = Vector4::zeros();
        let mut df = Vector4::zeros();
        for i in 0..ROTOR_COUNT {
            (f[i], df[i]) = self.thrust(x[index::MOTOR + i]);
        }
        let mut row = RowSVector::<S, STATE_DIM>::zeros();
        let mut thrust_z = S::zero();
        for i in 0..ROTOR_COUNT {
            let nz = self.axes[i].z;
            thrust_z += nz * f[i];
            row[index::MOTOR + i] = d.beta_m * nz * df[i];
        }
        let mut accel = d.beta_m * thrust_z;
        row[index::LN_THRUST_OVER_MASS] = accel;
        let w = Vector3::new(x[index::OMEGA], x[index::OMEGA + 1], x[index::OMEGA + 2]);
        // The cart's motion relative to the body: −(m_c/M)(2 ω × ṙ + r̈)_z.
        accel += corr.accel_rate.dot(&w) + corr.accel;
        for k in 0..3 {
            row[index::OMEGA + k] += corr.accel_rate[k];
        }
        if self.lever_arm != LeverArm::None {
            let lever = self.imu_position - d.centre;
            // Centripetal: [ω × (ω × d)]_z = ω_z (ω·d) − |ω|² d_z.
            let wd = w.dot(&lever);
            accel += w.z * wd - w.norm_squared() * lever.z;
            let d_omega = lever * w.z + Vector3::z() * wd - w * (S::lit(2.0) * lever.z);
            for k in 0..3 {
                row[index::OMEGA + k] += d_omega[k];
            }
            // ∂d/∂ξ = −slope e_x (e_y): ∂/∂d of the centripetal term is ω_z ω − |ω|² e_z.
            row[index::OFFSET_X] -= d.slope[0] * w.z * w.x;
            row[index::OFFSET_Y] -= d.slope[1] * w.z * w.y;
            if self.lever_arm == LeverArm::Full {
                // Tangential: [ω̇ × d]_z with the model's ω̇ at the sample.
                let v = self.rotor_vectors(&d);
                let sums = self.sums(&d.centre, &f);
                let mut wdot = Self::rate(&d, &sums, corr);
                let mut jp = self.rate_parameters(&d, &sums, corr);
                if let Some(g) = self.drift(&d, &w, corr) {
                    wdot += g.value;
                    jp += g.parameters;
                    for k in 0..3 {
                        row[index::OMEGA + k] += cross_z(&g.omega.column(k).into_owned(), &lever);
                    }
                }
                accel += cross_z(&wdot, &lever);
                for i in 0..ROTOR_COUNT {
                    let m = corr.inertia * v[i];
                    row[index::MOTOR + i] += cross_z(&m, &lever) * df[i];
                }
                for k in 0..PARAMETER_COUNT {
                    row[index::PARAMETERS + k] += cross_z(&jp.column(k).into_owned(), &lever);
                }
                row[index::OFFSET_X] += d.slope[0] * wdot.y;
                row[index::OFFSET_Y] -= d.slope[1] * wdot.x;
            }
        }
        Measurement {
            predicted: Vector4::new(w.x, w.y, w.z, accel),
            accel_row: row,
        }
    }
}

/// The z component of `a × b`.
fn cross_z<S: Real>(a: &Vector3<S>, b: &Vector3<S>) -> S {
    a.x * b.y - a.y * b.x
}
