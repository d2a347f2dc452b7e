//! `predict`, `correct` and `update` never allocate: the counting allocator
//! of `quadcart_test_support`, this test binary's global allocator, sees no
//! allocation during thousands of steps, in every mode and on the error
//! paths.

#![allow(clippy::unwrap_used, missing_docs)]

use nalgebra::{Vector3, Vector4};
use quadcart_core::Vehicle;
use quadcart_estimator::{CartKinematics, EkfConfig, MotorModel, ParameterEkf};
use quadcart_test_support::heap::{Counting, counted, installed};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn predict_correct_and_update_do_not_allocate() {
    // Else "no allocation" could come from a counter that never counts.
    assert!(installed(), "the counting allocator is not installed");
    let vehicle = Vehicle::prometheus();
    let dt = 1.0 / 222.0;
    for config in [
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
    ] {
        let mut ekf = ParameterEkf::new(&vehicle, config).unwrap();
        let (ok, n) = counted(|| {
            let mut ok = true;
            for k in 0..5000_u32 {
                let s = (f64::from(k) * 0.05).sin();
                let u = Vector4::new(0.75 + 0.05 * s, 0.75 - 0.05 * s, 0.58, 0.58 + 0.02 * s);
                let gyro = Vector3::new(0.2 * s, -0.1 * s, 0.05 * s);
                let angle = Some(CartKinematics {
                    angle: 0.001 * f64::from(k),
                    rate: 0.2,
                    acceleration: 0.01,
                });
                let r = ekf.update(&gyro, 9.8 + 0.1 * s, &u, dt, angle);
                if r.is_err() {
                    std::eprintln!("{k} update {r:?}");
                }
                ok &= r.is_ok();
                ok &= ekf.predict(&u, dt, angle).is_ok();
                let r = ekf.correct(&gyro, 9.8, angle);
                if r.is_err() {
                    std::eprintln!(
                        "{k} correct {r:?} {:?} {:?} {:?}",
                        ekf.covariance().diagonal().as_slice(),
                        ekf.state().as_slice(),
                        ekf.phase()
                    );
                    panic!();
                }
                ok &= r.is_ok();
                // The error paths and the outputs.
                ok &= ekf.update(&gyro, f64::NAN, &u, dt, angle).is_err();
                ok &= ekf.predict(&u, 0.0, angle).is_err();
                ok &= ekf.estimate().max_thrust_over_mass.value > 0.0;
                ok &= ekf.nis().is_some();
                let r = ekf.check_covariance();
                if r.is_err() {
                    std::eprintln!("{k} check {r:?}");
                }
                ok &= r.is_ok();
            }
            ok
        });
        assert!(ok);
        assert_eq!(n, 0, "{n} allocations in 5000 steps with {config:?}");
    }
}
