//! The nonlinear model: equilibria, closed forms and conservation laws.

use core::f64::consts::PI;

use nalgebra::{Vector3, Vector4};
use quadcart_core::cart::CartProfile;
use quadcart_core::dynamics::{CartCoupling, Dynamics, Input, State};
use quadcart_core::{CoreError, GRAVITY, Quaternion, integrate};

use crate::common::{fly, off, prometheus};

const CART_ANGLES: [f64; 6] = [0.0, 0.7, PI / 2.0, 2.5, PI, 4.0];

#[test]
fn hover_command_keeps_the_vehicle_still_for_ten_seconds_at_every_cart_angle() {
    let dynamics = Dynamics::new(prometheus());
    for angle in CART_ANGLES {
        let mut state = State::hover(&dynamics, angle).unwrap();
        let input = Input::new(state.motor, CartProfile::Fixed { angle });
        fly(&dynamics, &mut state, &input, 1e-3, 10_000);
        assert!(
            state.position.norm() < 1e-9,
            "γ = {angle}: drifted {:e} m",
            state.position.norm()
        );
        assert!(
            state.omega.norm() < 1e-9,
            "γ = {angle}: spins {:e} rad/s",
            state.omega.norm()
        );
    }
}

#[test]
fn hover_commands_equal_the_closed_form_for_a_quad_x_with_shifted_centre_of_mass() {
    // For a quad X with hubs at (±a, ±a) and the centre of mass at (cx, cy), the
    // thrusts T_i = M g / 4 · (1 + (x_i cx + y_i cy) / a²) balance force and all torques.
    let vehicle = prometheus();
    let dynamics = Dynamics::new(vehicle);
    let a = 0.177;
    for angle in CART_ANGLES {
        let c = vehicle.mass_properties(angle).centre_of_mass;
        let u = dynamics.hover_command(angle).unwrap();
        let mg = vehicle.total_mass() * GRAVITY;
        for (i, rotor) in vehicle.rotors().iter().enumerate() {
            let p = rotor.position;
            let thrust = mg / 4.0 * (1.0 + (p.x * c.x + p.y * c.y) / (a * a));
            let expected = (thrust / rotor.max_thrust).sqrt();
            assert!(
                (u[i] - expected).abs() < 1e-12,
                "γ = {angle}, rotor {i}: {} vs {expected}",
                u[i]
            );
        }
        if angle.cos().abs() > 0.1 {
            assert!(
                (u[0] - u[2]).abs() > 1e-3,
                "the cart makes the commands asymmetric"
            );
        }
    }
}

#[test]
fn free_fall_follows_the_parabola_with_rotors_off() {
    let dynamics = Dynamics::new(prometheus());
    let mut state = State::at_rest(off(), 0.3);
    state.velocity = Vector3::new(1.0, -2.0, 3.0);
    let input = Input::new(off(), CartProfile::Fixed { angle: 0.3 });
    fly(&dynamics, &mut state, &input, 1e-2, 200);
    let t = 2.0;
    let expected = Vector3::new(t, -2.0 * t, 3.0 * t - 0.5 * GRAVITY * t * t);
    assert!((state.position - expected).norm() < 1e-10);
    assert!((state.velocity - Vector3::new(1.0, -2.0, 3.0 - GRAVITY * t)).norm() < 1e-10);
}

#[test]
fn motors_follow_the_first_order_lag() {
    let dynamics = Dynamics::new(prometheus());
    let mut state = State::at_rest(Vector4::repeat(0.2), 0.0);
    let command = Vector4::new(0.9, 0.5, 0.3, 0.1);
    fly(&dynamics, &mut state, &Input::held(command), 1e-3, 100);
    let tau = prometheus().rotors()[0].time_constant;
    // RK4 applied to u' = (c - u)/τ multiplies the error by the degree-4 Taylor
    // polynomial of exp(-h) per step, h = dt/τ; it converges to the exponential.
    let h = 1e-3 / tau;
    let factor: f64 = 1.0 - h + h * h / 2.0 - h.powi(3) / 6.0 + h.powi(4) / 24.0;
    for i in 0..4 {
        let discrete = command[i] + (0.2 - command[i]) * factor.powi(100);
        let exact = command[i] + (0.2 - command[i]) * (-0.1 / tau).exp();
        assert!((state.motor[i] - discrete).abs() < 1e-14);
        assert!((state.motor[i] - exact).abs() < 1e-8);
    }
}

fn tumbling_state() -> State {
    let mut state = State::at_rest(off(), 0.9);
    state.attitude = Quaternion::from_euler_zyx(0.3, -0.4, 1.1);
    state.omega = Vector3::new(2.0, -3.0, 4.0);
    state
}

#[test]
fn torque_free_tumbling_conserves_angular_momentum_and_kinetic_energy() {
    let mut dynamics = Dynamics::new(prometheus());
    dynamics.gravity = 0.0;
    let profile = CartProfile::Fixed { angle: 0.9 };
    let kin = profile.at(0.0);
    let mut state = tumbling_state();
    let h0 = dynamics.angular_momentum(&state, &kin);
    let e0 = dynamics.kinetic_energy(&state, &kin);
    fly(
        &dynamics,
        &mut state,
        &Input::new(off(), profile),
        1e-4,
        20_000,
    );
    let h1 = dynamics.angular_momentum(&state, &kin);
    let e1 = dynamics.kinetic_energy(&state, &kin);
    assert!(
        (h1 - h0).norm() / h0.norm() < 1e-10,
        "H drift {:e}",
        (h1 - h0).norm() / h0.norm()
    );
    assert!(
        (e1 - e0).abs() / e0 < 1e-10,
        "E drift {:e}",
        (e1 - e0).abs() / e0
    );
    assert!(
        (state.omega - Vector3::new(2.0, -3.0, 4.0)).norm() > 0.1,
        "the body precesses"
    );
}

#[test]
fn moving_cart_with_rotors_off_conserves_momentum_with_full_coupling() {
    let mut dynamics = Dynamics::new(prometheus());
    dynamics.gravity = 0.0;
    let profile = CartProfile::Sweep {
        from: -1.0,
        to: 2.5,
        rate: 3.0,
    };
    let mut state = tumbling_state();
    state.omega *= 0.1;
    state.time = 0.37;
    let k0 = profile.at(state.time);
    state.cart_angle = k0.angle;
    let h0 = dynamics.angular_momentum(&state, &k0);
    let c0 = dynamics.centre_of_mass_world(&state);
    let v0 = dynamics.centre_of_mass_velocity(&state, &k0);
    fly(
        &dynamics,
        &mut state,
        &Input::new(off(), profile),
        1e-4,
        30_000,
    );
    let k1 = profile.at(state.time);
    let h1 = dynamics.angular_momentum(&state, &k1);
    let c1 = dynamics.centre_of_mass_world(&state);
    let v1 = dynamics.centre_of_mass_velocity(&state, &k1);
    assert!((h1 - h0).norm() < 1e-10, "H drift {:e}", (h1 - h0).norm());
    assert!(
        (c1 - (c0 + v0 * 3.0)).norm() < 1e-10,
        "CoM drift {:e}",
        (c1 - c0 - v0 * 3.0).norm()
    );
    assert!((v1 - v0).norm() < 1e-10);
}

#[test]
fn quasi_static_coupling_lets_a_moving_cart_drag_the_centre_of_mass() {
    // The thesis' model only shifts the centre of mass: with the rotors off and no
    // gravity the body stays put while the cart moves, so the combined centre of
    // mass travels with the cart (by about m_cart/M · r), which Full coupling forbids.
    let mut full = Dynamics::new(prometheus());
    full.gravity = 0.0;
    let quasi = full.with_coupling(CartCoupling::QuasiStatic);
    let profile = CartProfile::Sweep {
        from: 0.0,
        to: PI,
        rate: 2.0,
    };
    let start = State::at_rest(off(), 0.0);
    let c0 = full.centre_of_mass_world(&start);
    let moved = |d: &Dynamics| {
        let mut s = start;
        // The sweep reaches `to` after π · half-range / peak rate seconds.
        let steps = (PI * (PI / 2.0) / 2.0 / 1e-3).round() as usize;
        fly(d, &mut s, &Input::new(off(), profile), 1e-3, steps);
        (d.centre_of_mass_world(&s) - c0).norm()
    };
    let cart = prometheus();
    let expected = 2.0 * cart.cart().unwrap().radius * 0.2 / cart.total_mass();
    let quasi_shift = moved(&quasi);
    assert!(
        (quasi_shift - expected).abs() < 1e-3 * expected,
        "{quasi_shift} vs {expected}"
    );
    assert!(moved(&full) < 1e-10);
}

#[test]
fn saturated_commands_are_clamped_and_reported() {
    let dynamics = Dynamics::new(prometheus());
    let mut state = State::at_rest(Vector4::repeat(0.5), 0.0);
    let report = integrate::step(
        &dynamics,
        &mut state,
        &Input::held(Vector4::new(1.5, 0.5, -0.2, 0.5)),
        1e-3,
    )
    .unwrap();
    assert_eq!(report.saturated, [true, false, true, false]);
    assert!(report.any_saturated());
    let mut clamped = State::at_rest(Vector4::repeat(0.5), 0.0);
    integrate::step(
        &dynamics,
        &mut clamped,
        &Input::held(Vector4::new(1.0, 0.5, 0.0, 0.5)),
        1e-3,
    )
    .unwrap();
    assert_eq!(state, clamped);
}

#[test]
fn bad_steps_are_errors_and_leave_the_state_untouched() {
    let dynamics = Dynamics::new(prometheus());
    let start = State::hover(&dynamics, 0.0).unwrap();
    let u = start.motor;
    let mut state = start;
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        let err = integrate::step(&dynamics, &mut state, &Input::held(u), dt).unwrap_err();
        assert!(matches!(err, CoreError::InvalidTimeStep { .. }));
    }
    let mut bad = u;
    bad[2] = f64::NAN;
    let err = integrate::step(&dynamics, &mut state, &Input::held(bad), 1e-3).unwrap_err();
    assert_eq!(err, CoreError::NonFiniteCommand { rotor: 2 });
    assert!(err.to_string().contains("u_in[2]"));
    let sweep = CartProfile::Sweep {
        from: 1.0,
        to: 1.0,
        rate: 1.0,
    };
    assert!(matches!(
        integrate::step(&dynamics, &mut state, &Input::new(u, sweep), 1e-3),
        Err(CoreError::InvalidCartProfile { .. })
    ));
    let mut blown = start;
    blown.omega = Vector3::new(f64::MAX, 0.0, 0.0);
    assert_eq!(
        integrate::step(&dynamics, &mut blown, &Input::held(u), 1e-3),
        Err(CoreError::StateNotFinite)
    );
    assert_eq!(blown.omega.x, f64::MAX);
    assert_eq!(state, start);
}

#[test]
fn rk4_converges_at_fourth_order() {
    let dynamics = Dynamics::new(prometheus());
    let profile = CartProfile::ConstantRate {
        initial_angle: 0.2,
        rate: PI / 2.0,
    };
    let run = |dt: f64| {
        let mut s = tumbling_state();
        s.motor = Vector4::repeat(0.6);
        s.cart_angle = 0.2;
        let steps = (0.5 / dt).round() as usize;
        fly(
            &dynamics,
            &mut s,
            &Input::new(Vector4::new(0.7, 0.6, 0.65, 0.55), profile),
            dt,
            steps,
        );
        s
    };
    let (a, b, fine) = (run(4e-3), run(2e-3), run(2.5e-4));
    let ea = (a.position - fine.position).norm();
    let eb = (b.position - fine.position).norm();
    let order = (ea / eb).log2();
    assert!(order > 3.7 && order < 4.3, "observed order {order}");
}

#[test]
fn stepping_on_with_the_end_frame_equals_stepping_afresh() {
    let dynamics = Dynamics::new(prometheus());
    let cart = CartProfile::Sweep {
        from: 0.3,
        to: 2.8,
        rate: 2.0,
    };
    let input = Input::new(Vector4::new(0.7, 0.62, 0.68, 0.66), cart);
    let mut fresh = State::hover(&dynamics, cart.angle(0.0)).unwrap();
    fresh.omega = Vector3::new(0.4, -0.3, 0.2);
    let mut chained = fresh;
    let mut frame = dynamics.frame(&cart.at(0.0));
    let dt = 1e-3;
    for _ in 0..500 {
        integrate::step(&dynamics, &mut fresh, &input, dt).unwrap();
        integrate::step_from(&dynamics, &mut chained, &input, dt, &mut frame).unwrap();
        assert_eq!(frame, dynamics.frame(&cart.at(chained.time)));
    }
    // The same instants give the same frames: identical states.
    assert_eq!(fresh, chained);
}

/// The frame's inverse inertia and coupling terms against independent
/// computations (nalgebra's inverse, the formulas of the module docs), for the
/// isotropic *Prometheus* cart, whose zero `İ_cart` the frame skips, and for
/// an anisotropic one.
#[test]
fn the_cart_frame_matches_its_formulas_for_isotropic_and_anisotropic_carts() {
    // `İ_cart` is zero exactly for a cart that turning leaves unchanged.
    let t_is_zero = |frame: &quadcart_core::dynamics::CartFrame| {
        frame.coupling.unwrap().own_dot == nalgebra::Matrix3::zeros()
    };
    use nalgebra::Matrix3;
    use quadcart_core::cart::CartKinematics;
    use quadcart_core::quaternion::skew;
    use quadcart_core::vehicle::Vehicle;

    let isotropic = prometheus();
    let mut cart = *isotropic.cart().unwrap();
    cart.inertia = Matrix3::new(2e-4, 1e-5, -2e-5, 1e-5, 1.2e-4, 3e-6, -2e-5, 3e-6, 1.7e-4);
    let anisotropic = Vehicle::new(*isotropic.body(), *isotropic.rotors(), Some(cart)).unwrap();
    for vehicle in [isotropic, anisotropic] {
        let dynamics = Dynamics::new(vehicle);
        let c = vehicle.cart().unwrap();
        for (i, angle) in CART_ANGLES.iter().enumerate() {
            let k = CartKinematics {
                angle: *angle,
                rate: 1.5 - 0.4 * i as f64,
                acceleration: 2.0 * i as f64 - 3.0,
            };
            let frame = dynamics.frame(&k);
            // The frame asks the cart's isotropy once for its pose and its
            // coupling: the same pose and mass properties, bit for bit, as
            // the cart and the vehicle give on their own.
            assert_eq!(frame.pose, Some(c.pose(k.angle)));
            assert_eq!(frame.mass_properties, vehicle.mass_properties(k.angle));
            assert_eq!(t_is_zero(&frame), c.has_isotropic_inertia());
            let inertia = vehicle.mass_properties(k.angle).inertia;
            let inverse = inertia.try_inverse().unwrap();
            let scale = inverse.abs().max();
            assert!((frame.inverse_inertia - inverse).abs().max() < 1e-12 * scale);
            let t = frame.coupling.unwrap();
            let n = c.normal();
            let own = c.own_inertia(k.angle);
            let own_dot = (skew(&n) * own - own * skew(&n)) * k.rate;
            let fixed = own_dot * (n * k.rate) + own * (n * k.acceleration);
            assert!((t.own_dot - own_dot).abs().max() < 1e-15);
            assert!((t.fixed_torque - fixed).norm() < 1e-15 + 1e-12 * fixed.norm());
            assert!((t.spin_momentum - own * (n * k.rate)).norm() < 1e-15);
        }
    }
}
