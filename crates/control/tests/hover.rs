//! The hover is an equilibrium of the closed loop: at the hover state the
//! controller commands exactly `Dynamics::hover_command`, in every mode and at
//! every cart angle, and it holds the hover while the cart runs.

use core::f64::consts::PI;

use nalgebra::{Vector3, Vector4};
use quadcart_control::{AttitudeSetpoint, Observation, RateSetpoint};
use quadcart_core::cart::{CartKinematics, CartProfile};
use quadcart_core::dynamics::{Dynamics, State};
use quadcart_core::flatness::FlatOutput;
use quadcart_core::{GRAVITY, Vehicle};

use crate::sim::{DT, com_at_rest, controller, fly, hover_command};

fn held(angle: f64) -> CartKinematics {
    CartKinematics {
        angle,
        ..CartKinematics::default()
    }
}

#[test]
fn the_hover_command_is_an_equilibrium_at_every_cart_angle() {
    let vehicle = Vehicle::prometheus();
    let dynamics = Dynamics::new(vehicle);
    let weight = vehicle.total_mass() * GRAVITY;
    for k in 0..12 {
        let angle = -PI + f64::from(k) * PI / 6.0 + 0.1;
        let mut state = State::hover(&dynamics, angle).unwrap();
        state.position = Vector3::new(1.0, -2.0, 3.0);
        let obs = Observation::from(&state);
        let expected = hover_command(&vehicle, angle);
        let hover = FlatOutput::hover(dynamics.centre_of_mass_world(&state), 0.0);
        for lag in [true, false] {
            let mut c = controller(&vehicle, |c| c.motor_lag_compensation = lag);
            // Twice: the second call has the lag lead's memory.
            for _ in 0..2 {
                let cmd = c.track(&obs, &hover, &held(angle), DT).unwrap();
                assert!(
                    (cmd.u_in - expected).norm() < 1e-9,
                    "{angle}: {:?}",
                    cmd.u_in
                );
                let w = Vector4::new(weight, 0.0, 0.0, 0.0);
                assert!((cmd.wrench_desired - w).norm() < 1e-9);
                assert!((cmd.wrench - w).norm() < 1e-9);
                assert!(!cmd.saturated);
                assert!(cmd.attitude_error < 1e-12 && cmd.position_error.norm() < 1e-12);

                let level = AttitudeSetpoint::level(0.0, weight);
                let cmd = c.attitude(&obs, &level, &held(angle), DT).unwrap();
                assert!((cmd.u_in - expected).norm() < 1e-9);
                let still = RateSetpoint {
                    omega: Vector3::zeros(),
                    thrust: weight,
                };
                let cmd = c.rate(&obs, &still, &held(angle), DT).unwrap();
                assert!((cmd.u_in - expected).norm() < 1e-9);
            }
        }
    }
}

#[test]
fn the_hover_holds_while_the_cart_runs_round_the_ring() {
    // Open loop the running cart pushes the vehicle off (core's hover
    // example); closed loop the centre of mass stays put.
    let vehicle = Vehicle::prometheus();
    let dynamics = Dynamics::new(vehicle);
    let cart = CartProfile::ConstantRate {
        initial_angle: 0.0,
        rate: PI / 2.0,
    };
    // Started with the centre of mass at rest (the cart already running).
    let state = com_at_rest(&vehicle, State::hover(&dynamics, 0.0).unwrap(), &cart);
    let hover = FlatOutput::hover(dynamics.centre_of_mass_world(&state), 0.0);
    let mut c = controller(&vehicle, |_| {});
    let samples = fly(&vehicle, state, cart, 8.0, |obs, kin, _| {
        c.track(obs, &hover, kin, DT)
    });
    let worst = samples
        .iter()
        .map(|s| (s.com - hover.position).norm())
        .fold(0.0, f64::max);
    eprintln!("hover with the cart running at 90°/s: max CoM error {worst:.2e} m");
    assert!(worst < 5e-4, "{worst}");
    assert!(samples.iter().all(|s| !s.command.saturated));
}
