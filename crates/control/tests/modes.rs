//! The inner modes on their own: attitude steps settle like the designed
//! second-order loop, rate mode holds body rates, and the drift (gyroscopic
//! and cart reaction) is cancelled so that a rate held is a rate kept.

use nalgebra::Vector3;
use quadcart_control::{AttitudeSetpoint, RateSetpoint};
use quadcart_core::cart::CartProfile;
use quadcart_core::dynamics::{Dynamics, State};
use quadcart_core::{GRAVITY, Quaternion, Vehicle};

use crate::sim::{DT, cart_sweeping, com_at_rest, controller};

#[test]
fn a_small_attitude_step_settles_as_the_designed_second_order_loop() {
    // 10° of roll with ωₐ = 14 rad/s, ζ = 0.8: the error of a second-order
    // loop is below 2 % after about 4/(ζωₐ) = 0.36 s, overshoot exp(−πζ/√(1−ζ²)) = 1.5 %.
    let truth = Vehicle::prometheus();
    let dynamics = Dynamics::new(truth);
    let weight = truth.total_mass() * GRAVITY;
    for (name, q_d) in [
        (
            "roll",
            Quaternion::from_euler_zyx(10f64.to_radians(), 0.0, 0.0),
        ),
        (
            "pitch",
            Quaternion::from_euler_zyx(0.0, 10f64.to_radians(), 0.0),
        ),
        (
            "yaw",
            Quaternion::from_euler_zyx(0.0, 0.0, 10f64.to_radians()),
        ),
    ] {
        let mut c = controller(&truth, |_| {});
        let setpoint = AttitudeSetpoint {
            attitude: q_d,
            thrust: weight,
        };
        let state = State::hover(&dynamics, 0.0).unwrap();
        let samples = crate::sim::fly(
            &truth,
            state,
            CartProfile::Fixed { angle: 0.0 },
            2.0,
            |obs, kin, _| c.attitude(obs, &setpoint, kin, DT),
        );
        let error = |t: f64| {
            let s = samples.iter().find(|s| s.t >= t).unwrap();
            s.state.attitude.angle_to(&q_d)
        };
        let step = 10f64.to_radians();
        let overshoot = samples
            .iter()
            .map(|s| s.state.attitude.angle_to(&Quaternion::IDENTITY) - step)
            .fold(f64::NEG_INFINITY, f64::max);
        eprintln!(
            "{name} step of 10°: error {:.2}° at 0.2 s, {:.3}° at 0.5 s, overshoot {:.3}°",
            error(0.2).to_degrees(),
            error(0.5).to_degrees(),
            overshoot.to_degrees()
        );
        if name == "yaw" {
            // ω_ψ = 4 rad/s, critically damped: 2 % after about 5.8/ω_ψ = 1.5 s.
            assert!(
                error(1.6) < 0.02 * step && overshoot < 0.02 * step,
                "{name}"
            );
        } else {
            assert!(
                error(0.5) < 0.02 * step && overshoot < 0.05 * step,
                "{name}"
            );
            assert!(error(0.2) < 0.4 * step, "{name}");
        }
    }
}

#[test]
fn rate_mode_holds_a_roll_rate_and_stops_on_command() {
    let truth = Vehicle::prometheus();
    let dynamics = Dynamics::new(truth);
    let weight = truth.total_mass() * GRAVITY;
    let mut c = controller(&truth, |_| {});
    let spin = Vector3::new(1.0, -0.5, 0.3);
    let state = State::hover(&dynamics, 0.0).unwrap();
    let cart = CartProfile::Fixed { angle: 0.0 };
    let samples = crate::sim::fly(&truth, state, cart, 1.5, |obs, kin, t| {
        let omega = if t < 0.6 { spin } else { Vector3::zeros() };
        c.rate(
            obs,
            &RateSetpoint {
                omega,
                thrust: weight,
            },
            kin,
            DT,
        )
    });
    let at = |t: f64| samples.iter().find(|s| s.t >= t).unwrap().state.omega;
    let end = samples.last().unwrap().state.omega;
    eprintln!("rate mode: ω at 0.55 s {:?}, at 1.5 s {end:?}", at(0.55));
    // First order with k_Ω = 2ζωₐ = 22.4/s in roll and pitch, 2ζ_ψω_ψ = 8/s
    // in yaw: 0.3 (1 − e^{−8·0.55}) = 0.296 rad/s of yaw at 0.55 s.
    assert!((at(0.55).xy() - spin.xy()).norm() < 1e-3);
    assert!((at(0.55).z - 0.3 * (1.0 - (-8.0f64 * 0.55).exp())).abs() < 0.01);
    assert!(end.norm() < 1e-3);
}

#[test]
fn a_rate_held_is_a_rate_kept_while_the_cart_sweeps() {
    // Spinning about a tilted axis with I_yy ≈ 2 I_xx, the gyroscopic term and
    // the sweeping cart's reaction push the rates; the drift compensation
    // cancels both, so the rate error stays far below what k_Ω alone allows.
    let truth = Vehicle::prometheus();
    let weight = truth.total_mass() * GRAVITY;
    let spin = Vector3::new(2.0, 2.0, 0.5);
    let cart = cart_sweeping();
    let mut state = State::hover(&Dynamics::new(truth), cart.angle(0.0)).unwrap();
    state.omega = spin;
    let state = com_at_rest(&truth, state, &cart);
    let worst = [true, false].map(|cart_aware| {
        let mut c = controller(&truth, |c| c.cart_aware = cart_aware);
        let samples = crate::sim::fly(&truth, state, cart, 2.0, |obs, kin, _| {
            c.rate(obs, &RateSetpoint { omega: spin, thrust: weight }, kin, DT)
        });
        let worst = samples
            .iter()
            .map(|s| (s.state.omega - spin).norm())
            .fold(0.0, f64::max);
        eprintln!("rate held at {spin:?}, cart sweeping, cart-aware {cart_aware}: max rate error {worst:.2e} rad/s");
        worst
    });
    // Cart-unaware, the model's inertia and centre of mass are those of the
    // cart at 0 and its reaction is ignored: about 100 times the error.
    assert!(worst[0] < 0.02 && worst[1] > 30.0 * worst[0], "{worst:?}");
}
