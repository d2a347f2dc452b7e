//! Bad input: errors that name the argument, and a filter left untouched.

use nalgebra::{Vector3, Vector4};
use quadcart_core::vehicle::VehicleFileError;
use quadcart_core::{CoreError, Vehicle};
use quadcart_estimator::{Divergence, EkfConfig, EstimatorError, Gating, ParameterEkf, Parameters};

const DT: f64 = 1.0 / 222.0;

/// A filter that has already run a few steps.
fn warm(config: EkfConfig) -> ParameterEkf {
    let vehicle = Vehicle::prometheus();
    let mut ekf = ParameterEkf::new(&vehicle, config).unwrap();
    let u = Vector4::new(0.75, 0.75, 0.58, 0.58);
    for k in 0..20 {
        let g = Vector3::new(0.01 * f64::from(k), 0.0, -0.01);
        let angle = config.cart_aware.then_some(0.01 * f64::from(k));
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
        let angle = Some(0.3);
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
                .update(&Vector3::zeros(), 9.8, &u, DT, Some(0.0))
                .unwrap_err();
            assert_eq!(e.to_string(), "`u_in`: must be finite");
            assert_eq!(ekf.predict(&u, DT, Some(0.0)).unwrap_err(), e);
        }
        let u = Vector4::repeat(0.7);
        for angle in [f64::NAN, f64::INFINITY] {
            let e = ekf
                .update(&Vector3::zeros(), 9.8, &u, DT, Some(angle))
                .unwrap_err();
            assert_eq!(e.to_string(), "`cart_angle`: must be finite");
            assert_eq!(ekf.predict(&u, DT, Some(angle)).unwrap_err(), e);
            assert_eq!(
                ekf.correct(&Vector3::zeros(), 9.8, Some(angle))
                    .unwrap_err(),
                e
            );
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
            ..Gating::default()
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
fn a_step_that_makes_the_state_non_finite_is_undone_and_reported_as_divergence() {
    let config = EkfConfig {
        gating: Gating {
            nis_threshold: f64::INFINITY,
            ..Gating::default()
        },
        ..EkfConfig::default()
    };
    let mut ekf = warm(config);
    let before = ekf.clone();
    // Finite but absurd: the update overflows.
    let e = ekf
        .update(
            &Vector3::new(1e308, -1e308, 1e308),
            1e308,
            &Vector4::repeat(0.7),
            DT,
            None,
        )
        .unwrap_err();
    assert_eq!(
        e,
        EstimatorError::Diverged {
            reason: Divergence::NonFinite
        }
    );
    assert!(e.to_string().contains("diverged"), "{e}");
    assert_eq!(ekf.state(), before.state());
    assert_eq!(ekf.covariance(), before.covariance());
    assert_eq!(ekf.counts().divergences, 1);
    assert_eq!(ekf.counts().updates, before.counts().updates);
    // The filter still works.
    ekf.update(&Vector3::zeros(), 9.8, &Vector4::repeat(0.7), DT, None)
        .unwrap();
    assert!(ekf.check_covariance().is_ok());
}
