//! The public API: names, estimates and their standard deviations, the
//! `identify` helper, gating, the covariance floor, modes.

use nalgebra::{Matrix3, Vector3, Vector4};
use quadcart_core::Vehicle;
use quadcart_core::dynamics::{CartCoupling, Dynamics, State};
use quadcart_estimator::{
    CartKinematics, CommandTiming, EkfConfig, EstimatorError, GateDecision, Gating, IdentifyError,
    MotorModel, PARAMETER_NAMES, ParameterEkf, Parameters, Phase, Recording, WarmStart, identify,
    parameter_names,
};
use quadcart_test_support::plant::DT;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::sim::{FlightSpec, config, fly, tilted_vehicle};

/// The cart at `angle` (rad), moving at 0.3 rad/s and accelerating at 0.1 rad/s².
fn moving(angle: f64) -> Option<CartKinematics> {
    Some(CartKinematics {
        angle,
        rate: 0.3,
        acceleration: 0.1,
    })
}

/// The cart held at `angle` (rad).
fn held(angle: f64) -> CartKinematics {
    CartKinematics {
        angle,
        ..CartKinematics::default()
    }
}

/// A cart-aware filter of `vehicle` with the default settings.
fn cart_aware(vehicle: &Vehicle) -> ParameterEkf {
    ParameterEkf::new(
        vehicle,
        EkfConfig {
            cart_aware: true,
            ..EkfConfig::default()
        },
    )
    .unwrap()
}

/// The default configuration without the warm start: the filter updates its
/// parameters from the first sample.
fn no_warm_start() -> EkfConfig {
    EkfConfig {
        warm_start: WarmStart {
            duration: 0.0,
            ..WarmStart::default()
        },
        ..EkfConfig::default()
    }
}

#[test]
fn names_are_the_public_parameter_names_all_eight_for_every_vehicle() {
    assert_eq!(parameter_names(), &PARAMETER_NAMES);
    // The names are the fields of `Parameters`, in order ...
    let debug = format!("{:?}", Parameters::from_array([0.0; 8]));
    let fields: Vec<&str> = debug
        .split(['{', ','])
        .skip(1)
        .map(|field| field.split(':').next().unwrap().trim())
        .collect();
    assert_eq!(fields, PARAMETER_NAMES);
    // ... and stay what they are.
    assert_eq!(
        PARAMETER_NAMES.join(" "),
        "max_thrust_over_mass max_thrust_over_ixx max_thrust_over_iyy max_torque_over_izz \
         cog_offset_x cog_offset_y motor_time_constant max_thrust_over_izz"
    );
    for vehicle in [Vehicle::prometheus(), tilted_vehicle(0.1)] {
        let ekf = ParameterEkf::new(&vehicle, EkfConfig::default()).unwrap();
        assert_eq!(ekf.parameter_names(), &PARAMETER_NAMES);
        let names: Vec<_> = ekf.estimate().iter().map(|(n, _)| n).collect();
        assert_eq!(names, PARAMETER_NAMES);
        let truth = Parameters::from_vehicle(&vehicle, 0.0);
        let e = ekf.estimate().max_thrust_over_izz;
        assert!((e.value / truth.max_thrust_over_izz - 1.0).abs() < 1e-12);
    }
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
        let angle = moving(0.02 * f64::from(k));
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
        aware.update(&g, 9.7, &u, DT, moving(1.0)).unwrap();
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
        aware.update(&g, 9.7, &u, DT, Some(held(0.0))).unwrap();
    }
    let (a, b) = (plain.state(), aware.state());
    assert!((a - b).norm() < 1e-12 * a.norm(), "{}", (a - b).norm());
}

#[test]
fn the_cart_correction_moves_the_centre_of_mass_and_changes_the_inertia_as_the_model() {
    let vehicle = Vehicle::prometheus();
    let ekf = cart_aware(&vehicle);
    let m = ekf.model();
    for angle in [0.0, 0.7, 1.571, 3.0, -2.0] {
        let c = m.correction(&held(angle));
        assert!(!c.moving());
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

/// The cart's momentum terms of the correction are exactly what the full cart
/// coupling of `quadcart_core` adds to the quasi-static model with the motors
/// off: `I⁻¹ (K ω + k₀)` in the angular acceleration and
/// `−(m_c/M)(2 ω × ṙ + r̈)` in the specific force (less the lever-arm term of
/// that angular acceleration about the centre of mass).
#[test]
fn the_cart_momentum_terms_are_the_full_coupling_less_the_quasi_static_model() {
    let vehicle = Vehicle::prometheus();
    let ekf = cart_aware(&vehicle);
    let full = Dynamics::new(vehicle);
    let quasi = full.with_coupling(CartCoupling::QuasiStatic);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..50 {
        let kin = CartKinematics {
            angle: rng.random_range(-3.0..3.0),
            rate: rng.random_range(-3.0..3.0),
            acceleration: rng.random_range(-5.0..5.0),
        };
        let state = State {
            omega: Vector3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
            ),
            ..State::at_rest(Vector4::zeros(), kin.angle)
        };
        let (a, b) = (
            full.accelerations(&state, &full.frame(&kin)),
            quasi.accelerations(&state, &quasi.frame(&kin)),
        );
        let c = ekf.model().correction(&kin);
        assert!(c.moving() || kin.rate == 0.0);
        let mp = vehicle.mass_properties(kin.angle);
        let inv = mp.inertia.try_inverse().unwrap();
        let expected = a.omega_dot - b.omega_dot;
        let got = inv * (c.torque_rate * state.omega + c.torque);
        assert!(
            (got - expected).norm() <= 1e-9 * expected.norm().max(1.0),
            "{got} vs {expected}"
        );
        let com = mp.centre_of_mass;
        let force = a.specific_force - b.specific_force - com.cross(&expected);
        let got_z = c.accel_rate.dot(&state.omega) + c.accel;
        assert!(
            (got_z - force.z).abs() <= 1e-9 * force.z.abs().max(1.0),
            "{got_z} vs {}",
            force.z
        );
    }
}

#[test]
fn an_outlier_is_downweighted_and_a_persistent_change_is_followed_without_lockout() {
    let vehicle = Vehicle::prometheus();
    let mut sim = ParameterEkf::new(&vehicle, no_warm_start()).unwrap();
    let mut ekf = sim.clone();
    let u = sim.motor();
    let step = |ekf: &mut ParameterEkf, sim: &mut ParameterEkf, bias: f64| {
        sim.predict(&u, DT, None).unwrap();
        let z = sim
            .model()
            .measurement(sim.state(), &sim.model().correction(&held(0.0)))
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
    let sigma_before = ekf.covariance().diagonal();
    let threshold = Gating::default().nis_threshold;
    let r = step(&mut ekf, &mut sim, 0.5);
    assert_eq!(r.decision, GateDecision::Downweighted);
    assert!(r.nis > threshold);
    assert_eq!(ekf.counts().downweighted, 1);
    // A bounded step: every parameter moves by far less than one standard
    // deviation, and no variance grows beyond the prediction's process noise.
    for k in 7..15 {
        let moved = (ekf.state()[k] - before[k]).abs();
        assert!(
            moved < 0.2 * sigma_before[k].sqrt(),
            "state {k} moved {moved}"
        );
        assert!(ekf.covariance()[(k, k)] <= sigma_before[k] + 1e-8);
    }
    // The body rates followed the outlier (full gain); a few clean samples later
    // everything is accepted again.
    let recovered: Vec<_> = (0..20)
        .map(|_| step(&mut ekf, &mut sim, 0.0).decision)
        .collect();
    assert!(
        recovered[10..].iter().all(|d| *d == GateDecision::Accepted),
        "{recovered:?}"
    );
    // A persistent jump: downweighted first, then followed (no lockout).
    let decisions: Vec<_> = (0..400)
        .map(|_| step(&mut ekf, &mut sim, 0.5).decision)
        .collect();
    assert_eq!(decisions[0], GateDecision::Downweighted, "{decisions:?}");
    assert_eq!(
        *decisions.last().unwrap(),
        GateDecision::Accepted,
        "{decisions:?}"
    );
    assert!(ekf.counts().downweighted >= 2);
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
    for _ in 0..6000 {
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
            duration: 4.0,
            ..FlightSpec::new(3)
        },
    );
    let config = config();
    let id = identify(&flight.recording(false), &vehicle, &config, None).unwrap();
    assert!(id.counts.warm_up > 0 && id.counts.warm_up < id.counts.updates);
    let n = flight.t.len();
    assert_eq!(id.len(), n);
    assert_eq!(id.names, &PARAMETER_NAMES);
    assert_eq!(id.parameters.len(), n * 8);
    assert_eq!(id.std.len(), n * 8);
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
        assert_eq!(id.parameters_at(k), &values);
        assert_eq!(id.std_at(k), &stds);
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
    let empty = Recording::new(&[], &[], &[], &[]);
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
        "sample 7: `t`: sample times must increase strictly"
    );
    t[7] = f64::NAN;
    let rec = Recording {
        t: &t,
        ..flight.recording(false)
    };
    let e = identify(&rec, &vehicle, &config, None).unwrap_err();
    assert_eq!(e.to_string(), "sample 7: `t`: must be finite");

    // The last command is never read when commands are issued; it is checked all the same.
    let mut u_in = flight.u_in.clone();
    let last = u_in.len() - 1;
    u_in[last][2] = f64::NAN;
    let rec = Recording {
        u_in: &u_in,
        commands: CommandTiming::Issued,
        ..flight.recording(false)
    };
    let e = identify(&rec, &vehicle, &config, None).unwrap_err();
    assert_eq!(e.sample, Some(last));
    assert_eq!(e.error, EstimatorError::NonFinite { argument: "u_in" });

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

#[test]
fn issued_commands_are_the_held_ones_shifted_by_one_row() {
    let vehicle = Vehicle::prometheus();
    let flight = fly(
        &vehicle,
        &FlightSpec {
            duration: 4.0,
            ..FlightSpec::new(4)
        },
    );
    // The harness records held commands: row k + 1 is what was issued at t[k].
    let n = flight.t.len();
    let issued: Vec<[f64; 4]> = (0..n).map(|k| flight.u_in[(k + 1).min(n - 1)]).collect();
    let mut held = flight.u_in.clone();
    held[0] = issued[0];
    let config = config();
    let a = identify(
        &Recording {
            u_in: &held,
            ..flight.recording(false)
        },
        &vehicle,
        &config,
        None,
    )
    .unwrap();
    let b = identify(
        &Recording {
            u_in: &issued,
            commands: CommandTiming::Issued,
            ..flight.recording(false)
        },
        &vehicle,
        &config,
        None,
    )
    .unwrap();
    assert_eq!(a, b);
    for timing in [CommandTiming::Held, CommandTiming::Issued] {
        assert_eq!(CommandTiming::from_name(timing.name()), Some(timing));
    }
    assert_eq!(CommandTiming::default(), CommandTiming::Held);
    assert_eq!(CommandTiming::from_name("late"), None);
}

#[test]
fn identify_differentiates_the_cart_angle_when_rate_and_acceleration_are_absent() {
    let vehicle = Vehicle::prometheus();
    let profile = quadcart_core::cart::CartProfile::ConstantRate {
        initial_angle: 0.3,
        rate: 1.2,
    };
    let flight = fly(
        &vehicle,
        &FlightSpec {
            duration: 3.0,
            cart: profile,
            ..FlightSpec::new(6)
        },
    );
    let aware = EkfConfig {
        cart_aware: true,
        ..config()
    };
    let rate = vec![1.2; flight.t.len()];
    let zero = vec![0.0; flight.t.len()];
    let given = identify(
        &Recording {
            cart_rate: Some(&rate),
            cart_acceleration: Some(&zero),
            ..flight.recording(true)
        },
        &vehicle,
        &aware,
        None,
    )
    .unwrap();
    let derived = identify(&flight.recording(true), &vehicle, &aware, None).unwrap();
    let (a, b) = (given.final_estimate, derived.final_estimate);
    for ((name, x), (_, y)) in a.iter().zip(b.iter()) {
        assert!(
            (x.value - y.value).abs() <= 1e-9 * x.value.abs().max(1e-3),
            "{name}: {} vs {}",
            x.value,
            y.value
        );
    }
    let short = [1.0];
    let e = identify(
        &Recording {
            cart_rate: Some(&short),
            ..flight.recording(true)
        },
        &vehicle,
        &aware,
        None,
    )
    .unwrap_err();
    assert_eq!(
        e.error,
        EstimatorError::LengthMismatch {
            argument: "cart_rate",
            expected: flight.t.len(),
            got: 1
        }
    );
}

#[test]
fn the_warm_up_holds_the_parameters_then_hands_over_to_tracking() {
    let vehicle = Vehicle::prometheus();
    let flight = fly(
        &vehicle,
        &FlightSpec {
            duration: 6.0,
            ..FlightSpec::new(8)
        },
    );
    let config = config();
    let mut ekf = ParameterEkf::new(&vehicle, config).unwrap();
    let initial = ekf.estimate();
    let ws = config.warm_start;
    // Data count after `settle` time constants of the slowest candidate.
    let hand_over = ws.settle * ws.span * initial.motor_time_constant.value + ws.duration;
    for k in 0..flight.t.len() {
        let g = Vector3::from(flight.gyro[k]);
        if k == 0 {
            ekf.start(&g, flight.accel_z[k], &flight.u_in[0].into(), None)
        } else {
            ekf.update(&g, flight.accel_z[k], &flight.u_in[k].into(), DT, None)
        }
        .unwrap();
        let t = flight.t[k];
        if t < hand_over - 2.0 * DT {
            assert_eq!(ekf.phase(), Phase::WarmUp, "t = {t}");
            assert_eq!(ekf.parameters(), initial.values(), "t = {t}");
        } else if t > hand_over + 2.0 * DT {
            assert_eq!(ekf.phase(), Phase::Tracking, "t = {t}");
        }
    }
    assert_ne!(ekf.parameters(), initial.values());
    // The first sample starts the fit; every later one adds a step of DT.
    assert_eq!(ekf.counts().warm_up as f64, (hand_over / DT).ceil() + 1.0);
}
