//! No controller step allocates: the counting allocator of
//! `quadcart_test_support`, this test binary's global allocator, sees no
//! allocation during thousands of steps in every mode, with adaptation,
//! saturation and the error paths.

#![allow(clippy::unwrap_used, missing_docs)]

use nalgebra::{Vector3, Vector4};
use quadcart_control::{
    AttitudeSetpoint, Controller, ControllerConfig, Observation, RateSetpoint, allocate,
};
use quadcart_core::cart::CartKinematics;
use quadcart_core::dynamics::{Dynamics, State};
use quadcart_core::flatness::FlatOutput;
use quadcart_core::{Parameters, Quaternion, Vehicle};
use quadcart_test_support::heap::{Counting, counted, installed};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn controller_steps_do_not_allocate() {
    // Else "no allocation" could come from a counter that never counts.
    assert!(installed(), "the counting allocator is not installed");
    let vehicle = Vehicle::prometheus();
    let dynamics = Dynamics::new(vehicle);
    let dt = 1.0 / 222.0;
    let estimate = Parameters::from_vehicle(&vehicle, 0.0);
    for cart_aware in [true, false] {
        let config = ControllerConfig {
            cart_aware,
            ..ControllerConfig::default()
        };
        let mut c = Controller::new(&vehicle, config).unwrap();
        let state = State::hover(&dynamics, 0.2).unwrap();
        let (ok, n) = counted(|| {
            let mut ok = true;
            for k in 0..5000_u32 {
                let s = (f64::from(k) * 0.01).sin();
                let obs = Observation {
                    position: state.position + Vector3::new(s, -s, 0.5 * s),
                    velocity: Vector3::new(0.3 * s, 0.1, -0.2 * s),
                    attitude: Quaternion::from_euler_zyx(2.0 * s, -s, 3.0 * s),
                    omega: Vector3::new(s, 0.5, -2.0 * s),
                };
                let reference = FlatOutput {
                    acceleration: Vector3::new(s, 0.0, -0.5),
                    jerk: Vector3::new(0.0, s, 0.0),
                    yaw: s,
                    ..FlatOutput::hover(Vector3::new(0.0, 0.0, 1.0), 0.0)
                };
                let cart = CartKinematics {
                    angle: 0.01 * f64::from(k),
                    rate: 1.5,
                    acceleration: s,
                };
                ok &= c.track(&obs, &reference, &cart, dt).is_ok();
                let level = AttitudeSetpoint::level(s, 16.0 + 10.0 * s);
                ok &= c.attitude(&obs, &level, &cart, dt).is_ok();
                let rates = RateSetpoint {
                    omega: Vector3::new(s, 0.0, 1.0),
                    thrust: 16.0,
                };
                ok &= c.rate(&obs, &rates, &cart, dt).is_ok();
                // Saturating allocation, adaptation and the error paths.
                ok &= allocate(
                    &vehicle,
                    cart.angle,
                    &Vector4::new(40.0, 3.0 * s, -2.0, 5.0),
                )
                .is_ok();
                ok &= c.adapt(&estimate).is_ok();
                ok &= c.track(&obs, &reference, &cart, 0.0).is_err();
                let bad = Observation {
                    omega: Vector3::new(f64::NAN, 0.0, 0.0),
                    ..obs
                };
                ok &= c.rate(&bad, &rates, &cart, dt).is_err();
            }
            c.reset();
            ok
        });
        assert!(ok);
        assert_eq!(
            n, 0,
            "{n} allocations in 5000 steps, cart-aware {cart_aware}"
        );
    }
}
