//! The public API: names, estimates and their standard deviations, the
//! `identify` helper, gating, the covariance floor, modes.

use nalgebra::{Matrix3, Vector3, Vector4};
use quadcart_core::Vehicle;
use quadcart_estimator::{
    EkfConfig, EstimatorError, GateDecision, Gating, IdentifyError, MotorModel, PARAMETER_NAMES,
    ParameterEkf, Parameters, Recording, identify, parameter_names,
};

use crate::sim::{FlightSpec, config, fly, tilted_vehicle};

const DT: f64 = 1.0 / 222.0;

#[test]
fn names_are_the_public_parameter_names_seven_untilted_eight_tilted() {
    assert_eq!(parameter_names(), &PARAMETER_NAMES);
    assert_eq!(
        PARAMETER_NAMES,
        [
            "max_thrust_over_mass",
            "max_thrust_over_ixx",
            "max_thrust_over_iyy",
            "max_torque_over_izz",
            "cog_offset_x",
            "cog_offset_y",
            "motor_time_constant",
            "max_thrust_over_izz",
        ]
    );
    let untilted = ParameterEkf::new(&Vehicle::prometheus(), EkfConfig::default()).unwrap();
    assert_eq!(untilted.parameter_names(), &PARAMETER_NAMES[..7]);
    assert!(untilted.estimate().max_thrust_over_izz.is_none());
    assert_eq!(untilted.estimate().iter().count(), 7);
    let tilted = ParameterEkf::new(&tilted_vehicle(0.1), EkfConfig::default()).unwrap();
    assert_eq!(tilted.parameter_names(), &PARAMETER_NAMES);
    assert!(tilted.estimate().max_thrust_over_izz.is_some());
}

#[test]
fn the_initial_estimate_is_the_vehicle_with_the_initial_standard_deviations() {
    let vehicle = Vehicle::prometheus();
    let config = EkfConfig::default();
    let ekf = ParameterEkf::new(&vehicle, config).unwrap();
    let e = ekf.estimate();
    let mp = vehicle.mass_properties(0.0);
    assert!((e.max_thrust_over_mass.value - 9.0 / 1.65).abs() < 1e-12);
    assert!((e.max_thrust_over_ixx.value - 9.0 / mp.inertia[(0, 0)]).abs() < 1e-9);
    assert!((e.max_torque_over_izz.value - 0.14 / mp.inertia[(2, 2)]).abs() < 1e-12);
    assert!((e.cog_offset_x.value - mp.centre_of_mass.x).abs() < 1e-15);
    assert!((e.motor_time_constant.value - 0.04).abs() < 1e-15);
    // Delta method: relative std = the std of the logarithm.
    let s = config.initial_std;
    assert!(
        (e.max_thrust_over_ixx.std / e.max_thrust_over_ixx.value - s.max_thrust_over_inertia).abs()
            < 1e-12
    );
    assert!((e.cog_offset_x.std - s.cog_offset).abs() < 1e-12);
    assert_eq!(ekf.omega(), Vector3::zeros());
    assert!(ekf.nis().is_none() && ekf.innovation().is_none());
    assert_eq!(e.get("cog_offset_y"), Some(e.cog_offset_y));
    assert_eq!(
        ekf.parameters().get("max_thrust_over_mass"),
        Some(e.max_thrust_over_mass.value)
    );
}

#[test]
fn the_offset_std_is_the_logistic_slope_times_the_coordinate_std() {
    let vehicle = Vehicle::prometheus();
    let guess = Parameters {
        cog_offset_y: 0.2,
        ..Parameters::from_vehicle(&vehicle, 0.0)
    };
    let ekf = ParameterEkf::with_initial(&vehicle, EkfConfig::default(), &guess).unwrap();
    let l = ekf.model().arm_length();
    assert!((l - 0.177 * 2f64.sqrt()).abs() < 1e-12);
    let xi = ekf.state()[quadcart_estimator::parameters::index::OFFSET_Y];
    let sigma_xi = ekf.covariance()[(12, 12)].sqrt();
    let offset = |x: f64| l * (x / 2.0).tanh();
    let h = 1e-6;
    let slope = (offset(xi + h) - offset(xi - h)) / (2.0 * h);
    let e = ekf.estimate().cog_offset_y;
    assert!((e.value - 0.2).abs() < 1e-12);
    assert!((e.std - slope * sigma_xi).abs() < 1e-9 * e.std);
    // The initial std in metres is honoured at the guess.
    assert!((e.std - EkfConfig::default().initial_std.cog_offset).abs() < 1e-9);
}

#[test]
fn update_is_predict_then_correct() {
    let vehicle = Vehicle::prometheus();
    let mut a = ParameterEkf::new(
        &vehicle,
        EkfConfig {
            cart_aware: true,
            ..EkfConfig::default()
        },
    )
    .unwrap();
    let mut b = a.clone();
    let u = Vector4::new(0.8, 0.7, 0.6, 0.65);
    for k in 0..50 {
        let angle = Some(0.02 * f64::from(k));
        let g = Vector3::new(0.1, -0.05, 0.02) * f64::from(k % 7);
        let ra = a.update(&g, 9.7, &u, DT, angle).unwrap();
        b.predict(&u, DT, angle).unwrap();
        let rb = b.correct(&g, 9.7, angle).unwrap();
        assert_eq!(ra, rb);
        assert_eq!(a.state(), b.state());
        assert_eq!(a.covariance(), b.covariance());
    }
    assert_eq!(a.counts(), b.counts());
    assert_eq!(a.counts().predictions, 50);
    assert_eq!(a.last_update().unwrap().nis, a.nis().unwrap());
}

#[test]
fn without_a_cart_both_modes_are_the_same_and_the_angle_is_not_needed() {
    let p = Vehicle::prometheus();
    let no_cart = Vehicle::new(*p.body(), *p.rotors(), None).unwrap();
    let mut plain = ParameterEkf::new(&no_cart, EkfConfig::default()).unwrap();
    let mut aware = ParameterEkf::new(
        &no_cart,
        EkfConfig {
            cart_aware: true,
            ..EkfConfig::default()
        },
    )
    .unwrap();
    assert!(!aware.model().cart_aware());
    let u = Vector4::new(0.8, 0.7, 0.6, 0.65);
    for k in 0..30 {
        let g = Vector3::new(0.01, 0.02, -0.01) * f64::from(k);
        plain.update(&g, 9.7, &u, DT, None).unwrap();
        aware.update(&g, 9.7, &u, DT, Some(1.0)).unwrap();
    }
    assert_eq!(plain.state(), aware.state());
    assert_eq!(plain.covariance(), aware.covariance());
}

#[test]
fn a_cart_at_angle_zero_gives_the_same_filter_in_both_modes() {
    let vehicle = Vehicle::prometheus();
    let mut plain = ParameterEkf::new(&vehicle, EkfConfig::default()).unwrap();
    let mut aware = ParameterEkf::new(
        &vehicle,
        EkfConfig {
            cart_aware: true,
            ..EkfConfig::default()
        },
    )
    .unwrap();
    let u = Vector4::new(0.8, 0.7, 0.6, 0.65);
    for k in 0..30 {
        let g = Vector3::new(0.01, 0.02, -0.01) * f64::from(k);
        plain.update(&g, 9.7, &u, DT, None).unwrap();
        aware.update(&g, 9.7, &u, DT, Some(0.0)).unwrap();
    }
    let (a, b) = (plain.state(), aware.state());
    assert!((a - b).norm() < 1e-12 * a.norm(), "{}", (a - b).norm());
}

#[test]
fn the_cart_correction_moves_the_centre_of_mass_and_changes_the_inertia_as_the_model() {
    let vehicle = Vehicle::prometheus();
    let ekf = ParameterEkf::new(
        &vehicle,
        EkfConfig {
            cart_aware: true,
            ..EkfConfig::default()
        },
    )
    .unwrap();
    let m = ekf.model();
    for angle in [0.0, 0.7, 1.571, 3.0, -2.0] {
        let c = m.correction(angle);
        let mp = vehicle.mass_properties(angle);
        let c0 = vehicle.mass_properties(0.0).centre_of_mass;
        let shift = mp.centre_of_mass - c0;
        assert!((c.centre - (Vector3::new(0.0, 0.0, c0.z) + shift)).norm() < 1e-15);
        // C(γ) diag(I(0))⁻¹ = I(γ)⁻¹.
        let d0 = Matrix3::from_diagonal(&vehicle.mass_properties(0.0).inertia.diagonal());
        let inv = mp.inertia.try_inverse().unwrap();
        assert!((c.inertia * d0.try_inverse().unwrap() - inv).norm() < 1e-9 * inv.norm());
        assert!((c.inertia * c.inertia_inverse - Matrix3::identity()).norm() < 1e-12);
    }
    // The ring in the x-z plane roughly doubles I_xx from angle 0 to π/2.
    let ratio = vehicle.mass_properties(1.571).inertia[(0, 0)]
        / vehicle.mass_properties(0.0).inertia[(0, 0)];
    assert!(ratio > 1.8, "{ratio}");
}

#[test]
fn an_outlier_is_rejected_and_counted_and_a_persistent_change_reopens_the_gate() {
    let vehicle = Vehicle::prometheus();
    let mut sim = ParameterEkf::new(&vehicle, EkfConfig::default()).unwrap();
    let mut ekf = sim.clone();
    let u = sim.motor();
    let step = |ekf: &mut ParameterEkf, sim: &mut ParameterEkf, bias: f64| {
        sim.predict(&u, DT, None).unwrap();
        let z = sim
            .model()
            .measurement(sim.state(), &sim.model().correction(0.0))
            .predicted;
        ekf.update(&Vector3::new(z.x + bias, z.y, z.z), z.w, &u, DT, None)
            .unwrap()
    };
    for _ in 0..200 {
        assert_eq!(
            step(&mut ekf, &mut sim, 0.0).decision,
            GateDecision::Accepted
        );
    }
    let before = *ekf.state();
    let r = step(&mut ekf, &mut sim, 0.5);
    assert_eq!(r.decision, GateDecision::Rejected);
    assert!(r.nis > Gating::default().nis_threshold);
    assert_eq!(ekf.counts().rejected, 1);
    // Rejected: only the prediction moved the state (its parameters are untouched).
    assert_eq!(ekf.state().fixed_rows::<8>(7), before.fixed_rows::<8>(7));
    assert_eq!(
        step(&mut ekf, &mut sim, 0.0).decision,
        GateDecision::Accepted
    );
    assert_eq!(ekf.counts().consecutive_rejections, 0);
    // A persistent jump: rejected five times, then the gate reopens until the
    // filter has followed it.
    let decisions: Vec<_> = (0..40)
        .map(|_| step(&mut ekf, &mut sim, 0.5).decision)
        .collect();
    assert!(
        decisions[..5].iter().all(|d| *d == GateDecision::Rejected),
        "{decisions:?}"
    );
    assert_eq!(decisions[5], GateDecision::Reopened);
    assert_eq!(
        *decisions.last().unwrap(),
        GateDecision::Accepted,
        "{decisions:?}"
    );
    assert_eq!(ekf.counts().rejected, 6);
    assert!(ekf.counts().reopened >= 1);
}

#[test]
fn the_covariance_floor_bounds_every_variance() {
    let vehicle = Vehicle::prometheus();
    let config = EkfConfig {
        covariance_floor: 1e-6,
        ..EkfConfig::default()
    };
    let mut ekf = ParameterEkf::new(&vehicle, config).unwrap();
    let u = ekf.motor();
    for _ in 0..3000 {
        ekf.update(&Vector3::zeros(), 9.81, &u, DT, None).unwrap();
    }
    let d = ekf.covariance().diagonal();
    assert!(d.iter().all(|v| *v >= 1e-6), "{d:?}");
    assert!(d.iter().any(|v| *v == 1e-6), "the floor was reached: {d:?}");
    assert!(ekf.check_covariance().is_ok());
}

#[test]
fn motor_model_names_round_trip() {
    for m in [MotorModel::Exact, MotorModel::Squared] {
        assert_eq!(MotorModel::from_name(m.name()), Some(m));
    }
    assert_eq!(MotorModel::default(), MotorModel::Exact);
    assert_eq!(MotorModel::from_name("linear"), None);
}

#[test]
fn identify_returns_per_sample_arrays_and_matches_a_manual_loop() {
    let vehicle = Vehicle::prometheus();
    let flight = fly(
        &vehicle,
        &FlightSpec {
            duration: 2.0,
            ..FlightSpec::new(3)
        },
    );
    let config = config();
    let id = identify(&flight.recording(false), &vehicle, &config, None).unwrap();
    let n = flight.t.len();
    assert_eq!(id.len(), n);
    assert_eq!(id.names, &PARAMETER_NAMES[..7]);
    assert_eq!(id.parameters.len(), n * 7);
    assert_eq!(id.std.len(), n * 7);
    assert_eq!(id.omega.len(), n);
    let mut ekf = ParameterEkf::new(&vehicle, config).unwrap();
    ekf.set_rates_and_motors(&flight.gyro[0].into(), &flight.u_in[0].into())
        .unwrap();
    for k in 0..n {
        let g = Vector3::from(flight.gyro[k]);
        let r = if k == 0 {
            ekf.correct(&g, flight.accel_z[k], None)
        } else {
            ekf.update(
                &g,
                flight.accel_z[k],
                &flight.u_in[k].into(),
                flight.t[k] - flight.t[k - 1],
                None,
            )
        }
        .unwrap();
        assert_eq!(id.nis[k], r.nis);
        assert_eq!(id.omega[k], <[f64; 3]>::from(ekf.omega()));
        let (values, stds) = ekf.estimate_arrays();
        assert_eq!(id.parameters_at(k), &values[..7]);
        assert_eq!(id.std_at(k), &stds[..7]);
    }
    assert_eq!(id.final_estimate, ekf.estimate());
    assert_eq!(&id.counts, ekf.counts());
}

#[test]
fn identify_reports_bad_arrays_and_the_sample_of_a_bad_value() {
    let vehicle = Vehicle::prometheus();
    let flight = fly(
        &vehicle,
        &FlightSpec {
            duration: 0.2,
            ..FlightSpec::new(3)
        },
    );
    let config = EkfConfig::default();
    let mut rec = flight.recording(false);
    let short = &flight.accel_z[..3];
    rec.accel_z = short;
    let e = identify(&rec, &vehicle, &config, None).unwrap_err();
    assert_eq!(e.sample, None);
    assert_eq!(
        e.to_string(),
        format!(
            "`accel_z`: expected {} samples (the length of `t`), got 3",
            flight.t.len()
        )
    );
    let empty = Recording {
        t: &[],
        gyro: &[],
        accel_z: &[],
        u_in: &[],
        cart_angle: None,
    };
    assert_eq!(
        identify(&empty, &vehicle, &config, None).unwrap_err().error,
        EstimatorError::NoSamples
    );

    let mut gyro = flight.gyro.clone();
    gyro[5][1] = f64::NAN;
    let rec = Recording {
        gyro: &gyro,
        ..flight.recording(false)
    };
    let e: IdentifyError = identify(&rec, &vehicle, &config, None).unwrap_err();
    assert_eq!(e.sample, Some(5));
    assert_eq!(e.to_string(), "sample 5: `gyro`: must be finite");
    assert!(std::error::Error::source(&e).is_some());

    let mut t = flight.t.clone();
    t[7] = t[6];
    let rec = Recording {
        t: &t,
        ..flight.recording(false)
    };
    let e = identify(&rec, &vehicle, &config, None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "sample 7: `dt`: must be finite and positive, got 0"
    );

    let aware = EkfConfig {
        cart_aware: true,
        ..config
    };
    let e = identify(&flight.recording(false), &vehicle, &aware, None).unwrap_err();
    assert_eq!(
        (e.sample, e.error),
        (Some(0), EstimatorError::MissingCartAngle)
    );
    assert!(identify(&flight.recording(true), &vehicle, &aware, None).is_ok());
}
