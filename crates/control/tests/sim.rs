//! The closed-loop harness every flight test uses: the controller at 222 Hz
//! on [`quadcart_test_support::plant`] (`quadcart_core`'s RK4 with the full
//! cart coupling, each command held over five steps of 0.9 ms), with the
//! true state as the observation.

use core::f64::consts::PI;

use nalgebra::{Vector3, Vector4};
use quadcart_control::{Command, ControlError, Controller, ControllerConfig, Observation};
use quadcart_core::cart::{CartKinematics, CartProfile};
use quadcart_core::dynamics::{Dynamics, State};
use quadcart_core::flatness::{FlatOutput, flat_to_state_with_cart};
use quadcart_core::vehicle::{Body, Rotor};
use quadcart_core::{GRAVITY, Vehicle};
pub use quadcart_test_support::plant::DT;
use quadcart_test_support::plant::{Plant, ticks};

/// One controller tick.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    /// Time at the tick, s.
    pub t: f64,
    /// The true state at the tick (before the command acts).
    pub state: State,
    /// The true combined centre of mass in the world, m.
    pub com: Vector3<f64>,
    /// What the controller returned.
    pub command: Command,
}

/// Flies `truth` from `initial` for `duration` seconds with the cart on
/// `cart`; `step` is one controller call at time `t`.
pub fn fly(
    truth: &Vehicle,
    initial: State,
    cart: CartProfile,
    duration: f64,
    mut step: impl FnMut(&Observation, &CartKinematics, f64) -> Result<Command, ControlError>,
) -> Vec<Sample> {
    let mut plant = Plant::new(truth, initial, cart);
    let n = ticks(duration);
    let mut samples = Vec::with_capacity(n);
    for _ in 0..n {
        let state = plant.state;
        let t = state.time;
        let command = step(&Observation::from(&state), &cart.at(t), t).unwrap();
        assert!(
            command.u_in.iter().all(|u| (0.0..=1.0).contains(u)),
            "u_in {:?} at t = {t}",
            command.u_in
        );
        samples.push(Sample {
            t,
            state,
            com: plant.dynamics().centre_of_mass_world(&state),
            command,
        });
        plant.hold(&command.u_in);
    }
    samples
}

/// A figure-eight at 1 m height plus a vertical wave, with yaw swinging:
/// `x = 1.5 sin ωt`, `y = 0.75 sin 2ωt`, `z = 1 + 0.3 sin ωt`,
/// `ψ = 0.5 sin ωt`, `ω = 0.9 rad/s` (7 s a lap, 1.97 m/s at the crossing,
/// up to 2.6 m/s², 7.9 m/s⁴), derivatives analytic up to snap.
pub fn figure_eight(t: f64) -> FlatOutput {
    const W: f64 = 0.9;
    // The k-th derivative of a sin(ν t).
    let d = |a: f64, nu: f64, k: i32| a * nu.powi(k) * (nu * t + f64::from(k) * PI / 2.0).sin();
    let v = |k: i32| Vector3::new(d(1.5, W, k), d(0.75, 2.0 * W, k), d(0.3, W, k));
    FlatOutput {
        position: v(0) + Vector3::z(),
        velocity: v(1),
        acceleration: v(2),
        jerk: v(3),
        snap: v(4),
        yaw: d(0.5, W, 0),
        yaw_rate: d(0.5, W, 1),
        yaw_acceleration: d(0.5, W, 2),
    }
}

/// The cart running round its ring at 90°/s.
pub fn cart_running() -> CartProfile {
    CartProfile::ConstantRate {
        initial_angle: 0.0,
        rate: PI / 2.0,
    }
}

/// The cart sweeping ±90° at a peak rate of 90°/s.
pub fn cart_sweeping() -> CartProfile {
    CartProfile::Sweep {
        from: -PI / 2.0,
        to: PI / 2.0,
        rate: PI / 2.0,
    }
}

/// The state on `reference` at time 0 with the cart at `cart`, motors at the
/// feed-forward's steady state.
pub fn start_on(truth: &Vehicle, reference: &FlatOutput, cart: &CartProfile) -> State {
    flat_to_state_with_cart(truth, &cart.at(0.0), GRAVITY, reference)
        .unwrap()
        .to_state(truth, 0.0, cart.angle(0.0))
}

/// `state` with its velocity changed so that the combined centre of mass is
/// at rest while the cart moves as `cart` at the state's time.
pub fn com_at_rest(truth: &Vehicle, mut state: State, cart: &CartProfile) -> State {
    let dynamics = Dynamics::new(*truth);
    let com_velocity = dynamics.centre_of_mass_velocity(&state, &cart.at(state.time));
    state.velocity -= com_velocity;
    state
}

/// Tracking errors of a flight.
#[derive(Debug, Clone, Copy)]
pub struct TrackingErrors {
    /// RMS of the true centre of mass minus the reference, m.
    pub rmse: f64,
    /// Its maximum, m.
    pub max: f64,
    /// Largest attitude error the controller reported, rad.
    pub max_attitude: f64,
}

/// Flies `reference` for `duration` with `controller` on `truth`, started on
/// the reference, and returns the errors against the true centre of mass.
pub fn track(
    truth: &Vehicle,
    controller: &mut Controller,
    reference: fn(f64) -> FlatOutput,
    cart: CartProfile,
    duration: f64,
) -> TrackingErrors {
    track_with(truth, reference, cart, duration, |obs, r, kin| {
        controller.track(obs, r, kin, DT)
    })
}

/// As [`track`], with `step` the controller's step on the observation, the
/// reference and the cart (another controller, another scalar).
pub fn track_with(
    truth: &Vehicle,
    reference: fn(f64) -> FlatOutput,
    cart: CartProfile,
    duration: f64,
    mut step: impl FnMut(&Observation, &FlatOutput, &CartKinematics) -> Result<Command, ControlError>,
) -> TrackingErrors {
    let initial = start_on(truth, &reference(0.0), &cart);
    let samples = fly(truth, initial, cart, duration, |obs, kin, t| {
        step(obs, &reference(t), kin)
    });
    let errors: Vec<f64> = samples
        .iter()
        .map(|s| (s.com - reference(s.t).position).norm())
        .collect();
    TrackingErrors {
        rmse: (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt(),
        max: errors.iter().copied().fold(0.0, f64::max),
        max_attitude: samples
            .iter()
            .map(|s| s.command.attitude_error)
            .fold(0.0, f64::max),
    }
}

/// A controller of `model` with the default configuration changed by `edit`.
pub fn controller(model: &Vehicle, edit: impl FnOnce(&mut ControllerConfig)) -> Controller {
    let mut config = ControllerConfig::default();
    edit(&mut config);
    Controller::new(model, config).unwrap()
}

/// Factors applied to a vehicle to build a wrong model of it.
#[derive(Debug, Clone, Copy)]
pub struct Perturbation {
    /// Body and cart mass.
    pub mass: f64,
    /// Body and cart inertia.
    pub inertia: f64,
    /// Every rotor's `max_thrust`.
    pub max_thrust: f64,
    /// Every rotor's `max_torque`.
    pub max_torque: f64,
    /// Every rotor's time constant.
    pub time_constant: f64,
    /// The combined centre of mass at cart angle 0, horizontal (the body's
    /// centre of mass moves so that it scales by this factor; a vehicle with
    /// its centre of mass at the origin gets `(factor − 1)` × 2 cm instead).
    pub centre_of_mass: f64,
}

impl Perturbation {
    /// Every factor `1 + 0.2 s_i` for the signs `s` (mass, inertia,
    /// max_thrust, max_torque, time constant, centre of mass).
    pub fn signs(s: [f64; 6]) -> Self {
        let f = |x: f64| 1.0 + 0.2 * x;
        Self {
            mass: f(s[0]),
            inertia: f(s[1]),
            max_thrust: f(s[2]),
            max_torque: f(s[3]),
            time_constant: f(s[4]),
            centre_of_mass: f(s[5]),
        }
    }

    /// `vehicle` with the factors applied.
    pub fn apply(&self, vehicle: &Vehicle) -> Vehicle {
        let body = vehicle.body();
        let cart = vehicle.cart().map(|c| quadcart_core::cart::Cart {
            mass: c.mass * self.mass,
            inertia: c.inertia * self.inertia,
            ..*c
        });
        let com = vehicle.mass_properties(0.0).centre_of_mass;
        let horizontal = Vector3::new(com.x, com.y, 0.0);
        let shift = if horizontal.norm() > 1e-6 {
            horizontal * (self.centre_of_mass - 1.0)
        } else {
            Vector3::new(0.02, 0.02, 0.0) * (self.centre_of_mass - 1.0)
        };
        // Moving the body's centre of mass by d moves the combined one by d m_b / M.
        let body_mass = body.mass * self.mass;
        let total = body_mass + cart.map_or(0.0, |c| c.mass);
        let body = Body {
            mass: body_mass,
            inertia: body.inertia * self.inertia,
            centre_of_mass: body.centre_of_mass + shift * (total / body_mass),
        };
        let rotors = vehicle.rotors().map(|r| Rotor {
            max_thrust: r.max_thrust * self.max_thrust,
            max_torque: r.max_torque * self.max_torque,
            time_constant: r.time_constant * self.time_constant,
            ..r
        });
        Vehicle::new(body, rotors, cart).unwrap()
    }
}

/// `u_in` for the hover of `vehicle` at `cart_angle`.
pub fn hover_command(vehicle: &Vehicle, cart_angle: f64) -> Vector4<f64> {
    Dynamics::new(*vehicle).hover_command(cart_angle).unwrap()
}
