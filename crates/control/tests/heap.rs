//! No controller step allocates, in `f64` or `f32`: the counting allocator
//! of `quadcart_test_support`, this test binary's global allocator, sees no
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
use quadcart_core::{Parameters, Quaternion, Real, Vehicle};
use quadcart_test_support::heap::{Counting, counted, installed};

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Thousands of steps of every kind in `S`, counted; panics on an
/// allocation or a step that fails where it should not.
fn steps_do_not_allocate<S: Real>() {
    // Else "no allocation" could come from a counter that never counts.
    assert!(installed(), "the counting allocator is not installed");
    let vehicle = Vehicle::prometheus().cast::<S>();
    let dynamics = Dynamics::new(vehicle);
    let dt = S::lit(1.0 / 222.0);
    let estimate = Parameters::from_vehicle(&vehicle, S::zero());
    let v = |x: f64, y: f64, z: f64| Vector3::new(S::lit(x), S::lit(y), S::lit(z));
    for cart_aware in [true, false] {
        let config = ControllerConfig {
            cart_aware,
            ..ControllerConfig::default()
        };
        let mut c = Controller::new(&vehicle, config).unwrap();
        let state = State::hover(&dynamics, S::lit(0.2)).unwrap();
        let (ok, n) = counted(|| {
            let mut ok = true;
            for k in 0..5000_u32 {
                let k = S::lit(f64::from(k));
                let s = (k * S::lit(0.01)).sin();
                let obs = Observation {
                    position: state.position + Vector3::new(s, -s, S::lit(0.5) * s),
                    velocity: Vector3::new(S::lit(0.3) * s, S::lit(0.1), S::lit(-0.2) * s),
                    attitude: Quaternion::from_euler_zyx(S::lit(2.0) * s, -s, S::lit(3.0) * s),
                    omega: Vector3::new(s, S::lit(0.5), S::lit(-2.0) * s),
                };
                let reference = FlatOutput {
                    acceleration: Vector3::new(s, S::zero(), S::lit(-0.5)),
                    jerk: Vector3::new(S::zero(), s, S::zero()),
                    yaw: s,
                    ..FlatOutput::hover(v(0.0, 0.0, 1.0), S::zero())
                };
                let cart = CartKinematics {
                    angle: S::lit(0.01) * k,
                    rate: S::lit(1.5),
                    acceleration: s,
                };
                ok &= c.track(&obs, &reference, &cart, dt).is_ok();
                let level = AttitudeSetpoint::level(s, S::lit(16.0) + S::lit(10.0) * s);
                ok &= c.attitude(&obs, &level, &cart, dt).is_ok();
                let rates = RateSetpoint {
                    omega: Vector3::new(s, S::zero(), S::one()),
                    thrust: S::lit(16.0),
                };
                ok &= c.rate(&obs, &rates, &cart, dt).is_ok();
                // Saturating allocation, adaptation and the error paths.
                let wrench = Vector4::new(S::lit(40.0), S::lit(3.0) * s, S::lit(-2.0), S::lit(5.0));
                ok &= allocate(&vehicle, cart.angle, &wrench).is_ok();
                ok &= c.adapt(&estimate).is_ok();
                ok &= c.track(&obs, &reference, &cart, S::zero()).is_err();
                let bad = Observation {
                    omega: Vector3::new(S::lit(f64::NAN), S::zero(), S::zero()),
                    ..obs
                };
                ok &= c.rate(&bad, &rates, &cart, dt).is_err();
            }
            c.reset();
            ok
        });
        assert!(ok, "a step failed, cart-aware {cart_aware}");
        assert_eq!(
            n, 0,
            "{n} allocations in 5000 steps, cart-aware {cart_aware}"
        );
    }
}

#[test]
fn controller_steps_do_not_allocate() {
    steps_do_not_allocate::<f64>();
}

#[test]
fn f32_controller_steps_do_not_allocate() {
    steps_do_not_allocate::<f32>();
}
