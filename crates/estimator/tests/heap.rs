//! `predict`, `correct` and `update` never allocate, in `f64` and in `f32`:
//! the counting allocator of `quadcart_test_support`, this test binary's
//! global allocator, sees no allocation during thousands of steps, in every
//! mode and on the error paths.

#![allow(clippy::unwrap_used, missing_docs)]

use nalgebra::{Vector3, Vector4};
use quadcart_core::{Real, Vehicle};
use quadcart_estimator::{CartKinematics, EkfConfig, MotorModel, ParameterEkf};
use quadcart_test_support::heap::{Counting, counted, installed};

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The configurations the steps run in.
fn configs() -> [EkfConfig; 4] {
    [
        EkfConfig::default(),
        EkfConfig {
            cart_aware: true,
            ..EkfConfig::default()
        },
        EkfConfig {
            motor_model: MotorModel::Squared,
            full_check_interval: 7,
            ..EkfConfig::default()
        },
        // Frozen parameters, τ among them (one warm-start candidate).
        EkfConfig {
            frozen: [false, true, false, true, false, true, true, false],
            ..EkfConfig::default()
        },
    ]
}

/// 5000 rounds of `update`, `predict`, `correct`, two failing calls and the
/// outputs in the scalar `S`, counting allocations; panics on a step that
/// fails where it must not.
fn steps_do_not_allocate<S: Real>() {
    // Else "no allocation" could come from a counter that never counts.
    assert!(installed(), "the counting allocator is not installed");
    let vehicle = Vehicle::prometheus().cast::<S>();
    let dt = S::lit(1.0 / 222.0);
    let lit = S::lit;
    for config in configs() {
        let mut ekf = ParameterEkf::new(&vehicle, config).unwrap();
        let (ok, n) = counted(|| {
            let mut ok = true;
            for k in 0..5000_u32 {
                let s = lit((f64::from(k) * 0.05).sin());
                let u = Vector4::new(
                    lit(0.75) + lit(0.05) * s,
                    lit(0.75) - lit(0.05) * s,
                    lit(0.58),
                    lit(0.58) + lit(0.02) * s,
                );
                let gyro = Vector3::new(lit(0.2) * s, lit(-0.1) * s, lit(0.05) * s);
                let angle = Some(CartKinematics {
                    angle: lit(0.001 * f64::from(k)),
                    rate: lit(0.2),
                    acceleration: lit(0.01),
                });
                let r = ekf.update(&gyro, lit(9.8) + lit(0.1) * s, &u, dt, angle);
                assert!(r.is_ok(), "{k} update {r:?}");
                ok &= ekf.predict(&u, dt, angle).is_ok();
                let r = ekf.correct(&gyro, lit(9.8), angle);
                assert!(
                    r.is_ok(),
                    "{k} correct {r:?} {:?} {:?} {:?}",
                    ekf.covariance().diagonal().as_slice(),
                    ekf.state().as_slice(),
                    ekf.phase()
                );
                // The error paths and the outputs.
                ok &= ekf.update(&gyro, lit(f64::NAN), &u, dt, angle).is_err();
                ok &= ekf.predict(&u, S::zero(), angle).is_err();
                ok &= ekf.estimate().max_thrust_over_mass.value > S::zero();
                ok &= ekf.nis().is_some();
                let r = ekf.check_covariance();
                assert!(r.is_ok(), "{k} check {r:?}");
            }
            ok
        });
        assert!(ok);
        assert_eq!(n, 0, "{n} allocations in 5000 steps with {config:?}");
    }
}

#[test]
fn predict_correct_and_update_do_not_allocate() {
    steps_do_not_allocate::<f64>();
}

#[test]
fn predict_correct_and_update_do_not_allocate_in_f32() {
    steps_do_not_allocate::<f32>();
}
