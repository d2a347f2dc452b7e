//! Bad input: errors that name the argument, and a filter left untouched.

use nalgebra::{Vector3, Vector4};
use quadcart_core::vehicle::VehicleFileError;
use quadcart_core::{CoreError, Vehicle};
use quadcart_estimator::{
    CartKinematics, Divergence, EkfConfig, EstimatorError, Gating, MAX_STD, ParameterEkf,
    Parameters,
};

use quadcart_test_support::plant::DT;
/// The cart at `angle` (rad), moving at 0.2 rad/s.
fn kin(angle: f64) -> Option<CartKinematics> {
    Some(CartKinematics {
        angle,
        rate: 0.2,
        acceleration: 0.0,
    })
}

/// A filter that has already run a few steps.
fn warm(config: EkfConfig) -> ParameterEkf {
    let vehicle = Vehicle::prometheus();
    let mut ekf = ParameterEkf::new(&vehicle, config).unwrap();
    let u = Vector4::new(0.75, 0.75, 0.58, 0.58);
    for k in 0..20 {
        let g = Vector3::new(0.01 * f64::from(k), 0.0, -0.01);
        let angle = if config.cart_aware {
            kin(0.01 * f64::from(k))
        } else {
            None
        };
        ekf.update(&g, 9.8, &u, DT, angle).unwrap();
    }
    ekf
}

fn aware() -> EkfConfig {
    EkfConfig {
        cart_aware: true,
        ..EkfConfig::default()
    }
}

#[test]
fn nan_gyro_is_rejected_naming_the_argument_and_leaves_the_filter_untouched() {
    for config in [EkfConfig::default(), aware()] {
        let mut ekf = warm(config);
        let before = ekf.clone();
        let u = Vector4::repeat(0.7);
        let angle = kin(0.3);
        for gyro in [
            Vector3::new(f64::NAN, 0.0, 0.0),
            Vector3::new(0.0, f64::INFINITY, 0.0),
            Vector3::new(0.0, 0.0, f64::NEG_INFINITY),
        ] {
            let e = ekf.update(&gyro, 9.8, &u, DT, angle).unwrap_err();
            assert_eq!(e, EstimatorError::NonFinite { argument: "gyro" });
            assert_eq!(e.to_string(), "`gyro`: must be finite");
            assert_eq!(ekf.correct(&gyro, 9.8, angle).unwrap_err(), e);
            assert_eq!(ekf, before);
        }
        let e = ekf
            .update(&Vector3::zeros(), f64::NAN, &u, DT, angle)
            .unwrap_err();
        assert_eq!(e.to_string(), "`accel_z`: must be finite");
        assert_eq!(ekf, before);
    }
}

#[test]
fn zero_negative_or_non_finite_dt_is_rejected_and_leaves_the_filter_untouched() {
    let mut ekf = warm(EkfConfig::default());
    let before = ekf.clone();
    let u = Vector4::repeat(0.7);
    for dt in [0.0, -0.001, f64::NAN, f64::INFINITY, -0.0] {
        let e = ekf
            .update(&Vector3::zeros(), 9.8, &u, dt, None)
            .unwrap_err();
        assert!(matches!(e, EstimatorError::InvalidTimeStep { .. }), "{e}");
        assert_eq!(
            ekf.predict(&u, dt, None).unwrap_err().to_string(),
            e.to_string()
        );
        assert_eq!(ekf, before);
    }
    let e = ekf
        .update(&Vector3::zeros(), 9.8, &u, 0.0, None)
        .unwrap_err();
    assert_eq!(e.to_string(), "`dt`: must be finite and positive, got 0");
    let e = ekf
        .update(&Vector3::zeros(), 9.8, &u, -0.5, None)
        .unwrap_err();
    assert_eq!(e.to_string(), "`dt`: must be finite and positive, got -0.5");
}

#[test]
fn non_finite_commands_or_cart_angle_are_rejected_and_leave_the_filter_untouched() {
    for config in [EkfConfig::default(), aware()] {
        let mut ekf = warm(config);
        let before = ekf.clone();
        for i in 0..4 {
            let mut u = Vector4::repeat(0.7);
            u[i] = if i % 2 == 0 { f64::NAN } else { f64::INFINITY };
            let e = ekf
                .update(&Vector3::zeros(), 9.8, &u, DT, kin(0.0))
                .unwrap_err();
            assert_eq!(e.to_string(), "`u_in`: must be finite");
            assert_eq!(ekf.predict(&u, DT, kin(0.0)).unwrap_err(), e);
        }
        let u = Vector4::repeat(0.7);
        for bad in [f64::NAN, f64::INFINITY] {
            for (field, cart) in [
                (
                    "cart_angle",
                    CartKinematics {
                        angle: bad,
                        rate: 0.0,
                        acceleration: 0.0,
                    },
                ),
                (
                    "cart_rate",
                    CartKinematics {
                        angle: 0.0,
                        rate: bad,
                        acceleration: 0.0,
                    },
                ),
                (
                    "cart_acceleration",
                    CartKinematics {
                        angle: 0.0,
                        rate: 0.0,
                        acceleration: bad,
                    },
                ),
            ] {
                let e = ekf
                    .update(&Vector3::zeros(), 9.8, &u, DT, Some(cart))
                    .unwrap_err();
                assert_eq!(e.to_string(), format!("`{field}`: must be finite"));
                assert_eq!(ekf.predict(&u, DT, Some(cart)).unwrap_err(), e);
                assert_eq!(
                    ekf.correct(&Vector3::zeros(), 9.8, Some(cart)).unwrap_err(),
                    e
                );
            }
        }
        assert_eq!(ekf, before);
    }
}

#[test]
fn cart_aware_mode_needs_the_cart_angle() {
    let mut ekf = warm(aware());
    let before = ekf.clone();
    let e = ekf
        .update(&Vector3::zeros(), 9.8, &Vector4::repeat(0.7), DT, None)
        .unwrap_err();
    assert_eq!(e, EstimatorError::MissingCartAngle);
    assert!(e.to_string().starts_with("`cart_angle`: required"));
    assert_eq!(ekf, before);
}

#[test]
fn commands_outside_the_unit_interval_saturate_as_in_the_simulator() {
    let mut a = warm(EkfConfig::default());
    let mut b = a.clone();
    a.update(
        &Vector3::zeros(),
        9.8,
        &Vector4::new(1.5, -0.2, 0.7, 0.7),
        DT,
        None,
    )
    .unwrap();
    b.update(
        &Vector3::zeros(),
        9.8,
        &Vector4::new(1.0, 0.0, 0.7, 0.7),
        DT,
        None,
    )
    .unwrap();
    assert_eq!(a.state(), b.state());
}

#[test]
fn a_vehicle_with_three_rotors_cannot_exist() {
    // quadcart-core models exactly four rotors (`ROTOR_COUNT`): a `Vehicle`
    // with fewer cannot be built, so the filter never sees one. The vehicle
    // file is where such a geometry is rejected.
    let text = Vehicle::prometheus().to_toml_string().unwrap();
    let mut parts: Vec<&str> = text.split("[[rotor]]").collect();
    assert_eq!(parts.len(), 5);
    parts.remove(4);
    let three = parts.join("[[rotor]]");
    // The last rotor table may have carried the cart; keep it.
    let three = if three.contains("[cart]") {
        three
    } else {
        let cart = &text[text.find("[cart]").unwrap()..];
        format!("{three}\n{cart}")
    };
    let err = Vehicle::from_toml_str(&three, "three.toml").unwrap_err();
    match &err {
        VehicleFileError::Invalid { error, .. } => assert_eq!(
            *error,
            CoreError::RotorCount {
                expected: 4,
                got: 3
            }
        ),
        other => panic!("expected the rotor-count error, got {other}"),
    }
    assert!(
        err.to_string()
            .contains("`rotor`: expected 4 rotors, got 3"),
        "{err}"
    );
}

#[test]
fn invalid_settings_and_guesses_are_rejected_naming_the_field() {
    let vehicle = Vehicle::prometheus();
    let mut c = EkfConfig::default();
    c.process_noise.motor = -1.0;
    assert_eq!(
        ParameterEkf::new(&vehicle, c).unwrap_err().to_string(),
        "`process_noise.motor`: must not be negative, got -1"
    );
    let mut c = EkfConfig::default();
    c.measurement_noise.gyro_std = 0.0;
    assert_eq!(
        ParameterEkf::new(&vehicle, c).unwrap_err().to_string(),
        "`measurement_noise.gyro_std`: must be positive, got 0"
    );
    let mut c = EkfConfig::default();
    c.initial_std.cog_offset = f64::NAN;
    assert_eq!(
        ParameterEkf::new(&vehicle, c).unwrap_err().to_string(),
        "`initial_std.cog_offset`: must be finite"
    );
    let c = EkfConfig {
        gating: Gating {
            nis_threshold: f64::NAN,
        },
        ..EkfConfig::default()
    };
    assert!(ParameterEkf::new(&vehicle, c).is_err());
    let c = EkfConfig {
        imu_position: Vector3::new(0.0, f64::NAN, 0.0),
        ..EkfConfig::default()
    };
    assert_eq!(
        ParameterEkf::new(&vehicle, c).unwrap_err().to_string(),
        "`imu_position`: must be finite"
    );

    let mut c = EkfConfig::default();
    c.warm_start.span = 1.0;
    assert_eq!(
        ParameterEkf::new(&vehicle, c).unwrap_err().to_string(),
        "`warm_start.span`: must be greater than 1, got 1"
    );
    let mut c = EkfConfig::default();
    c.warm_start.duration = -1.0;
    assert_eq!(
        ParameterEkf::new(&vehicle, c).unwrap_err().to_string(),
        "`warm_start.duration`: must not be negative, got -1"
    );
    let mut c = EkfConfig::default();
    c.warm_start.inflation = f64::INFINITY;
    assert_eq!(
        ParameterEkf::new(&vehicle, c).unwrap_err().to_string(),
        "`warm_start.inflation`: must be finite"
    );
    let mut c = EkfConfig::default();
    c.bounds.max_time_constant = 1e-4;
    assert_eq!(
        ParameterEkf::new(&vehicle, c).unwrap_err().to_string(),
        "`bounds.max_time_constant`: must be greater than `bounds.min_time_constant` (0.001), got 0.0001"
    );
    let mut c = EkfConfig::default();
    c.bounds.factor = 0.5;
    assert_eq!(
        ParameterEkf::new(&vehicle, c).unwrap_err().to_string(),
        "`bounds.factor`: must be greater than 1, got 0.5"
    );

    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let bad = Parameters {
        max_thrust_over_ixx: -3.0,
        ..truth
    };
    assert_eq!(
        ParameterEkf::with_initial(&vehicle, EkfConfig::default(), &bad)
            .unwrap_err()
            .to_string(),
        "`max_thrust_over_ixx`: must be positive, got -3"
    );
    let bad = Parameters {
        cog_offset_y: 0.3,
        ..truth
    };
    let e = ParameterEkf::with_initial(&vehicle, EkfConfig::default(), &bad).unwrap_err();
    assert!(matches!(
        e,
        EstimatorError::OffsetOutOfRange {
            argument: "cog_offset_y",
            ..
        }
    ));
    assert!(
        e.to_string()
            .starts_with("`cog_offset_y`: must lie strictly within ±0.25"),
        "{e}"
    );
}

#[test]
fn noise_figures_and_standard_deviations_have_a_ceiling_at_which_the_filter_still_works() {
    let vehicle = Vehicle::prometheus();
    let mut c = EkfConfig::default();
    c.initial_std.motor_time_constant = 1e300;
    let e = ParameterEkf::new(&vehicle, c).unwrap_err();
    assert_eq!(e.field(), Some("initial_std.motor_time_constant"));
    assert_eq!(
        e.to_string(),
        "`initial_std.motor_time_constant`: must be at most 1000 (docs/limits.md), got 1e300"
    );
    let mut c = EkfConfig::default();
    c.process_noise.omega = 2.0 * MAX_STD;
    assert!(matches!(
        ParameterEkf::new(&vehicle, c),
        Err(EstimatorError::AboveMaximum {
            argument: "process_noise.omega",
            ..
        })
    ));
    // At the ceiling every figure at once: each update either keeps the
    // state and covariance finite or is undone as a divergence, never NaN.
    let mut c = EkfConfig::default();
    let q = &mut c.process_noise;
    for x in [
        &mut q.omega,
        &mut q.motor,
        &mut q.max_thrust_over_mass,
        &mut q.max_thrust_over_inertia,
        &mut q.max_torque_over_izz,
        &mut q.cog_offset,
        &mut q.motor_time_constant,
    ] {
        *x = MAX_STD;
    }
    let p = &mut c.initial_std;
    for x in [
        &mut p.omega,
        &mut p.motor,
        &mut p.max_thrust_over_mass,
        &mut p.max_thrust_over_inertia,
        &mut p.max_torque_over_izz,
        &mut p.cog_offset,
        &mut p.motor_time_constant,
    ] {
        *x = MAX_STD;
    }
    c.measurement_noise.gyro_std = MAX_STD;
    c.measurement_noise.accel_std = MAX_STD;
    let mut ekf = ParameterEkf::new(&vehicle, c).unwrap();
    let u = Vector4::new(0.75, 0.75, 0.58, 0.58);
    for k in 0..2000 {
        let g = Vector3::new(0.01 * f64::from(k % 7), -0.02, 0.01);
        match ekf.update(&g, 9.8, &u, DT, None) {
            Ok(_) | Err(EstimatorError::Diverged { .. }) => {}
            Err(other) => panic!("step {k}: {other}"),
        }
        let estimate = format!("{:?}", ekf.estimate());
        assert!(
            !estimate.contains("NaN") && !estimate.contains("inf"),
            "step {k}: {estimate}"
        );
        assert!(ekf.covariance().iter().all(|x| x.is_finite()), "step {k}");
    }
}

#[test]
fn a_step_that_overflows_is_undone_and_reported_as_divergence() {
    let mut config = EkfConfig {
        gating: Gating {
            nis_threshold: f64::INFINITY,
        },
        ..EkfConfig::default()
    };
    // Past the warm start, so that the parameters take the update too.
    config.warm_start.duration = 0.0;
    let mut ekf = warm(config);
    // Finite but absurd: the rates jump to 1e308 rad/s, and the next
    // prediction (the gyroscopic term, quadratic in them) overflows the
    // covariance, which the innovation covariance's factorisation catches.
    let absurd = Vector3::new(f64::MAX, -f64::MAX, f64::MAX);
    let first = ekf.update(&absurd, f64::MAX, &Vector4::repeat(0.7), DT, None);
    let e = match first {
        Err(e) => e,
        Ok(_) => ekf
            .update(&absurd, f64::MAX, &Vector4::repeat(0.7), DT, None)
            .unwrap_err(),
    };
    let before = {
        let mut b = warm(config);
        if first.is_ok() {
            b.update(&absurd, f64::MAX, &Vector4::repeat(0.7), DT, None)
                .unwrap();
        }
        b
    };
    assert_eq!(
        e,
        EstimatorError::Diverged {
            reason: Divergence::InnovationCovariance
        }
    );
    assert!(e.to_string().contains("diverged"), "{e}");
    assert_eq!(ekf.state(), before.state());
    assert_eq!(ekf.covariance(), before.covariance());
    assert_eq!(ekf.counts().divergences, 1);
    assert_eq!(ekf.counts().updates, before.counts().updates);
    // The filter holds the absurd rates of the first update; restarted from
    // sane ones it works again.
    ekf.set_rates_and_motors(&Vector3::zeros(), &Vector4::repeat(0.7))
        .unwrap();
    ekf.update(&Vector3::zeros(), 9.8, &Vector4::repeat(0.7), DT, None)
        .unwrap();
    assert!(ekf.check_covariance().is_ok());
}

#[test]
fn the_bounds_keep_absurd_data_from_driving_the_estimates_beyond_physics() {
    let vehicle = Vehicle::prometheus();
    let mut config = EkfConfig::default();
    config.warm_start.duration = 0.0;
    config.bounds.factor = 3.0;
    let mut ekf = ParameterEkf::new(&vehicle, config).unwrap();
    let guess = ekf.estimate();
    let u = ekf.motor();
    // An accelerometer that reads 100 g and a gyro that spins up: no vehicle.
    for k in 0..3000 {
        let g = Vector3::new(0.0, 0.0, 0.01 * f64::from(k));
        ekf.update(&g, 981.0, &u, DT, None).unwrap();
    }
    let e = ekf.estimate();
    for ((name, a), (_, b)) in e.iter().zip(guess.iter()) {
        if name.starts_with("cog_offset") {
            continue;
        }
        let ratio = a.value / b.value;
        assert!(
            (1.0 / 3.0 - 1e-9..=3.0 + 1e-9).contains(&ratio),
            "{name}: {ratio}"
        );
    }
    assert!((e.max_thrust_over_mass.value / guess.max_thrust_over_mass.value - 3.0).abs() < 1e-9);
    assert!(ekf.counts().bounded > 0);
    assert!(ekf.check_covariance().is_ok());
}
