//! The differential-flatness map: hover, finite differences, inverse of the
//! dynamics, open-loop flight and errors.

use core::f64::consts::PI;

use nalgebra::Vector3;
use quadcart_core::cart::{CartKinematics, CartProfile};
use quadcart_core::dynamics::{CartCoupling, Dynamics, Input};
use quadcart_core::flatness::{
    FlatOutput, FlatState, flat_attitude, flat_to_state, flat_to_state_with_cart,
};
use quadcart_core::math::wrap_angle;
use quadcart_core::vehicle::Rotor;
use quadcart_core::{CoreError, GRAVITY, Quaternion, Vehicle, integrate};

use crate::common::{prometheus, quad_parts};

const CART_ANGLES: [f64; 6] = [0.0, 0.7, PI / 2.0, 2.5, PI, 4.0];

/// A smooth analytic flat trajectory: a lissajous figure per axis plus a cubic yaw.
#[derive(Clone, Copy)]
struct Lissajous {
    centre: Vector3<f64>,
    amplitude: Vector3<f64>,
    frequency: Vector3<f64>,
    phase: Vector3<f64>,
    yaw: [f64; 4],
}

impl Lissajous {
    /// About 1.2 m/s² peak acceleration, half a radian of yaw a second.
    fn gentle() -> Self {
        Self {
            centre: Vector3::new(0.5, -0.2, 1.5),
            amplitude: Vector3::new(0.3, 0.25, 0.1),
            frequency: Vector3::new(2.0, 3.0, 2.5),
            phase: Vector3::new(0.3, -0.4, 1.0),
            yaw: [0.2, 0.5, -0.3, 0.1],
        }
    }

    /// Tilts to 47°, fast yaw: exercises every term of the map.
    fn aggressive() -> Self {
        Self {
            centre: Vector3::new(0.0, 0.0, 2.0),
            amplitude: Vector3::new(0.6, 0.5, 0.3),
            frequency: Vector3::new(3.5, 4.0, 3.0),
            phase: Vector3::new(0.0, 0.7, -0.5),
            yaw: [-2.9, 2.0, -1.5, 0.8],
        }
    }

    fn derivative(&self, t: f64, order: i32) -> Vector3<f64> {
        let mut v = Vector3::from_fn(|i, _| {
            let w = self.frequency[i];
            self.amplitude[i]
                * w.powi(order)
                * (w * t + self.phase[i] + f64::from(order) * PI / 2.0).sin()
        });
        if order == 0 {
            v += self.centre;
        }
        v
    }

    fn flat(&self, t: f64) -> FlatOutput {
        let [a0, a1, a2, a3] = self.yaw;
        FlatOutput {
            position: self.derivative(t, 0),
            velocity: self.derivative(t, 1),
            acceleration: self.derivative(t, 2),
            jerk: self.derivative(t, 3),
            snap: self.derivative(t, 4),
            yaw: a0 + t * (a1 + t * (a2 + t * a3)),
            yaw_rate: a1 + t * (2.0 * a2 + t * 3.0 * a3),
            yaw_acceleration: 2.0 * a2 + 6.0 * a3 * t,
        }
    }
}

fn relative_error(got: &Vector3<f64>, want: &Vector3<f64>) -> f64 {
    (got - want).norm() / want.norm()
}

/// The same vehicle with motor time constants of `tau` seconds.
fn with_time_constant(vehicle: &Vehicle, tau: f64) -> Vehicle {
    let rotors = vehicle.rotors().map(|r| Rotor {
        time_constant: tau,
        ..r
    });
    Vehicle::new(*vehicle.body(), rotors, vehicle.cart().copied()).unwrap()
}

#[test]
fn hover_is_level_still_and_needs_the_hover_thrusts_at_every_cart_angle() {
    let vehicle = prometheus();
    let dynamics = Dynamics::new(vehicle);
    let mg = vehicle.total_mass() * GRAVITY;
    for angle in CART_ANGLES {
        for yaw in [0.0, 1.0, -2.5] {
            let flat = FlatOutput::hover(Vector3::new(1.0, -2.0, 3.0), yaw);
            let s = flat_to_state(&vehicle, angle, GRAVITY, &flat).unwrap();
            let expected = Quaternion::from_euler_zyx(0.0, 0.0, yaw);
            assert!(
                s.attitude.angle_to(&expected) < 1e-14,
                "γ = {angle}, ψ = {yaw}"
            );
            assert_eq!(s.omega, Vector3::zeros());
            assert_eq!(s.omega_dot, Vector3::zeros());
            assert!((s.thrust - mg).abs() < 1e-12 * mg);
            assert!(s.torque.norm() < 1e-15);
            assert_eq!(s.residual_force, Vector3::zeros());
            let hover = dynamics.hover_thrusts(angle).unwrap();
            assert!(
                (s.rotor_thrusts - hover).norm() < 1e-12,
                "γ = {angle}: {:?} vs {hover:?}",
                s.rotor_thrusts
            );
            let c = vehicle.mass_properties(angle).centre_of_mass;
            let origin = flat.position - expected.rotate(&c);
            assert!((s.body_origin - origin).norm() < 1e-14);
            assert!(s.body_velocity.norm() < 1e-15);
            let u = dynamics.hover_command(angle).unwrap();
            assert!((s.motor_commands(&vehicle) - u).norm() < 1e-12);
        }
    }
}

#[test]
fn attitude_keeps_the_thrust_direction_and_the_zyx_yaw() {
    for traj in [Lissajous::gentle(), Lissajous::aggressive()] {
        for k in 0..40 {
            let t = 0.05 * f64::from(k);
            let flat = traj.flat(t);
            let a = flat_attitude(GRAVITY, &flat).unwrap();
            let f = flat.acceleration + Vector3::z() * GRAVITY;
            let z_b = a.attitude.rotate(&Vector3::z());
            assert!((z_b - f.normalize()).norm() < 1e-14, "t = {t}");
            assert!((a.specific_thrust - f.norm()).abs() < 1e-14 * f.norm());
            assert!((a.rotation - a.attitude.rotation_matrix()).norm() < 1e-14);
            let yaw = a.attitude.to_euler_zyx().z;
            assert!(
                wrap_angle(yaw - flat.yaw).abs() < 1e-12,
                "t = {t}: {yaw} vs {}",
                flat.yaw
            );
        }
    }
}

#[test]
fn body_rates_and_angular_acceleration_match_finite_differences() {
    // Truncation error ~h², rounding ~1e-16/h: both below 1e-7 relative.
    let h = 2e-5;
    let vehicle = prometheus();
    for traj in [Lissajous::gentle(), Lissajous::aggressive()] {
        let mut worst_tilt: f64 = 0.0;
        for k in 0..40 {
            let t = 0.5 + 0.037 * f64::from(k);
            let at = |t: f64| flat_to_state(&vehicle, 0.9, GRAVITY, &traj.flat(t)).unwrap();
            let (s, plus, minus) = (at(t), at(t + h), at(t - h));
            worst_tilt = worst_tilt.max(s.attitude.rotate(&Vector3::z()).z.acos());
            // ω from the attitude: the rotation vectors of q(t)* q(t ± h), second order.
            let forward = s
                .attitude
                .conjugate()
                .multiply(&plus.attitude)
                .to_rotation_vector();
            let backward = s
                .attitude
                .conjugate()
                .multiply(&minus.attitude)
                .to_rotation_vector();
            let omega_fd = (forward - backward) / (2.0 * h);
            let e = relative_error(&s.omega, &omega_fd);
            assert!(e < 1e-6, "t = {t}: ω {:?} vs {omega_fd:?} ({e:e})", s.omega);
            let omega_dot_fd = (plus.omega - minus.omega) / (2.0 * h);
            let e = relative_error(&s.omega_dot, &omega_dot_fd);
            assert!(
                e < 1e-6,
                "t = {t}: ω̇ {:?} vs {omega_dot_fd:?} ({e:e})",
                s.omega_dot
            );
        }
        assert!(worst_tilt > 0.25, "tilt {worst_tilt}");
    }
}

/// The world acceleration of the combined centre of mass that the dynamics give
/// at the flat state, and its angular acceleration.
fn dynamics_response(
    dynamics: &Dynamics,
    s: &FlatState,
    cart: &CartKinematics,
    time: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let vehicle = dynamics.vehicle;
    let state = s.to_state(&vehicle, time, cart.angle);
    let acc = dynamics.accelerations(&state, &dynamics.frame(cart));
    let (w, w_dot) = (state.omega, acc.omega_dot);
    let c = vehicle.mass_properties(cart.angle).centre_of_mass;
    let (c_dot, c_ddot) = vehicle
        .cart()
        .map_or((Vector3::zeros(), Vector3::zeros()), |k| {
            let (v, a) = k.relative_motion(&k.pose(cart.angle), cart);
            let share = k.mass / vehicle.total_mass();
            (v * share, a * share)
        });
    let relative = w_dot.cross(&c) + w.cross(&w.cross(&c)) + w.cross(&c_dot) * 2.0 + c_ddot;
    (acc.acceleration + state.attitude.rotate(&relative), w_dot)
}

#[test]
fn the_dynamics_at_the_flat_state_reproduce_the_flat_acceleration() {
    let vehicle = prometheus();
    let dynamics = Dynamics::new(vehicle).with_coupling(CartCoupling::QuasiStatic);
    let traj = Lissajous::gentle();
    for angle in CART_ANGLES {
        for k in 0..20 {
            let t = 0.1 * f64::from(k);
            let flat = traj.flat(t);
            let s = flat_to_state(&vehicle, angle, GRAVITY, &flat).unwrap();
            assert!(
                s.rotor_thrusts.iter().all(|t| *t > 0.0),
                "gentle: thrusts positive"
            );
            let held = CartKinematics {
                angle,
                ..CartKinematics::default()
            };
            let (a, w_dot) = dynamics_response(&dynamics, &s, &held, t);
            assert!(
                (a - flat.acceleration).norm() < 1e-9,
                "γ = {angle}, t = {t}: {a:?} vs {:?}",
                flat.acceleration
            );
            assert!((w_dot - s.omega_dot).norm() < 1e-9, "γ = {angle}, t = {t}");
            // Holding the cart, the full coupling has nothing more to add.
            let (a, w_dot) = dynamics_response(&Dynamics::new(vehicle), &s, &held, t);
            assert!((a - flat.acceleration).norm() < 1e-9);
            assert!((w_dot - s.omega_dot).norm() < 1e-9);
        }
    }
}

#[test]
fn with_a_moving_cart_the_map_inverts_the_full_coupling() {
    let vehicle = prometheus();
    let dynamics = Dynamics::new(vehicle);
    let traj = Lissajous::gentle();
    let profile = CartProfile::Sweep {
        from: 0.0,
        to: PI,
        rate: PI / 2.0,
    };
    for k in 0..40 {
        let t = 0.1 * f64::from(k);
        let cart = profile.at(t);
        let flat = traj.flat(t);
        let moving = flat_to_state_with_cart(&vehicle, &cart, GRAVITY, &flat).unwrap();
        let (a, w_dot) = dynamics_response(&dynamics, &moving, &cart, t);
        assert!((a - flat.acceleration).norm() < 1e-9, "t = {t}");
        assert!((w_dot - moving.omega_dot).norm() < 1e-9, "t = {t}");
        // The cart's reaction is real: ignoring it leaves a torque error.
        let held = flat_to_state(&vehicle, cart.angle, GRAVITY, &flat).unwrap();
        assert_eq!(held.attitude, moving.attitude);
        if cart.acceleration.abs() > 1.0 {
            assert!((held.torque - moving.torque).norm() > 1e-4, "t = {t}");
        }
        // The centre of mass moves in the body, so the body origin's velocity differs.
        let com_velocity =
            dynamics.centre_of_mass_velocity(&moving.to_state(&vehicle, t, cart.angle), &cart);
        assert!((com_velocity - flat.velocity).norm() < 1e-12, "t = {t}");
    }
}

/// Flies the feed-forward open loop for `duration` seconds with RK4 at `dt` and
/// returns the largest centre-of-mass and attitude errors.
///
/// Commands are held over each step and the motors lag them by `τ`, so the
/// command for the step from `t` is the flat map at `t + dt/2 + τ`: the midpoint
/// of the hold, advanced by the lag. Then the map is exact to the integrator's
/// error (5e-9 m and 3e-8 rad over 0.5 s); commanding the map at `t` instead lets
/// the thrusts arrive `dt/2 + τ` late and the errors grow to 3e-5 m and 1.3e-4 rad.
fn fly_open_loop(
    dynamics: &Dynamics,
    traj: &Lissajous,
    profile: CartProfile,
    tau: f64,
    dt: f64,
    duration: f64,
) -> (f64, f64) {
    let vehicle = dynamics.vehicle;
    let map = |t: f64| {
        let cart = profile.at(t);
        flat_to_state_with_cart(&vehicle, &cart, dynamics.gravity, &traj.flat(t)).unwrap()
    };
    let mut state = map(0.0).to_state(&vehicle, 0.0, profile.angle(0.0));
    let steps = (duration / dt).round() as usize;
    let (mut position_error, mut attitude_error): (f64, f64) = (0.0, 0.0);
    for _ in 0..steps {
        let command = map(state.time + 0.5 * dt + tau).motor_commands(&vehicle);
        let report =
            integrate::step(dynamics, &mut state, &Input::new(command, profile), dt).unwrap();
        assert!(!report.any_saturated());
        let want = map(state.time);
        let com = dynamics.centre_of_mass_world(&state);
        position_error = position_error.max((com - traj.flat(state.time).position).norm());
        attitude_error = attitude_error.max(state.attitude.angle_to(&want.attitude));
    }
    (position_error, attitude_error)
}

#[test]
fn flying_the_feed_forward_open_loop_reproduces_the_trajectory() {
    let tau = 1e-4;
    let vehicle = with_time_constant(&prometheus(), tau);
    let dynamics = Dynamics::new(vehicle).with_coupling(CartCoupling::QuasiStatic);
    for angle in [0.0, 2.0] {
        let (p, q) = fly_open_loop(
            &dynamics,
            &Lissajous::gentle(),
            CartProfile::Fixed { angle },
            tau,
            1e-4,
            0.5,
        );
        assert!(p < 1e-7, "γ = {angle}: centre of mass off by {p:e} m");
        assert!(q < 1e-7, "γ = {angle}: attitude off by {q:e} rad");
    }
}

#[test]
fn flying_the_feed_forward_with_a_sweeping_cart_reproduces_the_trajectory() {
    let tau = 1e-4;
    let vehicle = with_time_constant(&prometheus(), tau);
    let dynamics = Dynamics::new(vehicle);
    let profile = CartProfile::Sweep {
        from: 0.0,
        to: PI,
        rate: PI,
    };
    let (p, q) = fly_open_loop(&dynamics, &Lissajous::gentle(), profile, tau, 1e-4, 0.5);
    assert!(p < 1e-7, "centre of mass off by {p:e} m");
    assert!(q < 1e-7, "attitude off by {q:e} rad");
}

#[test]
fn tilted_rotors_leave_the_residual_force_the_docs_describe() {
    // Rotors canted 10° towards the centre: torques and thrust along body z are
    // still right, but the rotors' horizontal components do not cancel when
    // their thrusts differ, and that force pushes the centre of mass off.
    let (body, rotors) = quad_parts();
    let tilt = 10f64.to_radians();
    let rotors = rotors.map(|r| {
        let inward = -Vector3::new(r.position.x, r.position.y, 0.0).normalize();
        Rotor {
            axis: inward * tilt.sin() + Vector3::z() * tilt.cos(),
            ..r
        }
    });
    let vehicle = Vehicle::new(body, rotors, None).unwrap();
    let dynamics = Dynamics::new(vehicle);
    let hover = flat_to_state(&vehicle, 0.0, GRAVITY, &FlatOutput::default()).unwrap();
    assert!(hover.residual_force.norm() < 1e-12, "symmetric at hover");
    let traj = Lissajous::aggressive();
    let (mut largest, mut checked): (f64, usize) = (0.0, 0);
    for k in 0..20 {
        let t = 0.1 * f64::from(k);
        let flat = traj.flat(t);
        let s = flat_to_state(&vehicle, 0.0, GRAVITY, &flat).unwrap();
        let mut lateral = Vector3::zeros();
        for (rotor, thrust) in vehicle.rotors().iter().zip(s.rotor_thrusts.iter()) {
            lateral += rotor.axis * *thrust;
        }
        assert!((lateral.z - s.thrust).abs() < 1e-12 * s.thrust);
        lateral.z = 0.0;
        assert!((lateral - s.residual_force).norm() < 1e-12);
        largest = largest.max(lateral.norm());
        if s.rotor_thrusts.iter().all(|t| *t >= 0.0) {
            let held = CartKinematics::default();
            let (a, w_dot) = dynamics_response(&dynamics, &s, &held, t);
            let off = s.attitude.rotate(&s.residual_force) / vehicle.total_mass();
            assert!((a - flat.acceleration - off).norm() < 1e-9, "t = {t}");
            assert!((w_dot - s.omega_dot).norm() < 1e-9, "t = {t}");
            checked += 1;
        }
    }
    assert!(largest > 1e-3, "largest residual {largest}");
    assert!(checked >= 5, "{checked} samples with positive thrusts");
}

#[test]
fn free_fall_is_singular() {
    let vehicle = prometheus();
    let flat = FlatOutput {
        acceleration: Vector3::new(0.0, 0.0, -GRAVITY),
        jerk: Vector3::new(1.0, 0.0, 0.0),
        ..FlatOutput::default()
    };
    let err = flat_to_state(&vehicle, 0.0, GRAVITY, &flat).unwrap_err();
    assert!(matches!(err, CoreError::FlatnessSingular { .. }), "{err}");
    assert!(err.to_string().contains("free fall"), "{err}");
    // Without gravity, hovering is free fall too.
    let err = flat_attitude(0.0, &FlatOutput::default()).unwrap_err();
    assert!(matches!(err, CoreError::FlatnessSingular { .. }));
}

#[test]
fn an_overflowing_acceleration_is_overflow_not_free_fall() {
    let huge = FlatOutput {
        acceleration: Vector3::new(1e300, 0.0, 1e300),
        ..FlatOutput::default()
    };
    assert_eq!(
        flat_attitude(GRAVITY, &huge).unwrap_err().to_string(),
        "`flat.acceleration`: out of range: the specific thrust overflows"
    );
    let jerky = FlatOutput {
        jerk: Vector3::new(1e300, 1e300, 0.0),
        yaw_rate: 1.0,
        ..FlatOutput::default()
    };
    assert_eq!(
        flat_attitude(GRAVITY, &jerky).unwrap_err().to_string(),
        "`flat.jerk`: out of range: the angular acceleration overflows"
    );
}

#[test]
fn thrust_perpendicular_to_the_heading_is_singular() {
    // f = [0, 5, 0]: horizontal along y_C for ψ = 0, so any pitch about it has yaw 0.
    let flat = FlatOutput {
        acceleration: Vector3::new(0.0, 5.0, -GRAVITY),
        ..FlatOutput::default()
    };
    let err = flat_attitude(GRAVITY, &flat).unwrap_err();
    assert!(matches!(err, CoreError::FlatnessSingular { .. }), "{err}");
    assert!(err.to_string().contains("heading"), "{err}");
    // The same thrust along the heading (pitched 90°) is regular.
    let turned = FlatOutput {
        yaw: PI / 2.0,
        ..flat
    };
    let a = flat_attitude(GRAVITY, &turned).unwrap();
    assert!((a.attitude.rotate(&Vector3::z()) - Vector3::y()).norm() < 1e-14);
}

#[test]
fn a_downward_thrust_vector_gives_an_inverted_attitude_with_positive_thrust() {
    let vehicle = prometheus();
    let flat = FlatOutput {
        acceleration: Vector3::new(0.0, 0.0, -2.0 * GRAVITY),
        ..FlatOutput::default()
    };
    let s = flat_to_state(&vehicle, 0.0, GRAVITY, &flat).unwrap();
    assert!((s.attitude.rotate(&Vector3::z()) + Vector3::z()).norm() < 1e-14);
    // The continuation of a forward flip: x_B points back along the heading.
    assert!((s.attitude.rotate(&Vector3::x()) + Vector3::x()).norm() < 1e-14);
    assert!((s.thrust - vehicle.total_mass() * GRAVITY).abs() < 1e-12);
    assert!(s.rotor_thrusts.iter().all(|t| *t > 0.0));
}

#[test]
fn non_finite_input_is_rejected_with_the_field() {
    let vehicle = prometheus();
    let ok = FlatOutput::hover(Vector3::zeros(), 0.0);
    let cases = [
        (
            FlatOutput {
                position: Vector3::new(f64::NAN, 0.0, 0.0),
                ..ok
            },
            "flat.position",
        ),
        (
            FlatOutput {
                jerk: Vector3::new(0.0, f64::INFINITY, 0.0),
                ..ok
            },
            "flat.jerk",
        ),
        (
            FlatOutput {
                snap: Vector3::new(0.0, 0.0, f64::NAN),
                ..ok
            },
            "flat.snap",
        ),
        (
            FlatOutput {
                yaw: f64::NAN,
                ..ok
            },
            "flat.yaw",
        ),
        (
            FlatOutput {
                yaw_acceleration: f64::NEG_INFINITY,
                ..ok
            },
            "flat.yaw_acceleration",
        ),
    ];
    for (flat, field) in cases {
        let err = flat_to_state(&vehicle, 0.0, GRAVITY, &flat).unwrap_err();
        assert!(matches!(err, CoreError::NonFinite { .. }), "{err}");
        assert!(err.to_string().contains(field), "{err} should name {field}");
    }
    let err = flat_to_state(&vehicle, f64::NAN, GRAVITY, &ok).unwrap_err();
    assert!(err.to_string().contains("cart_angle"), "{err}");
    let err = flat_to_state(&vehicle, 0.0, f64::NAN, &ok).unwrap_err();
    assert!(err.to_string().contains("gravity"), "{err}");
}
