//! Vehicle validation, the preset, the TOML schema and the cart's mass properties.

use core::f64::consts::PI;

use nalgebra::{Matrix3, Vector3};
use quadcart_core::cart::{Cart, CartProfile, InertiaTable, inertia_shift};
use quadcart_core::vehicle::VehicleFileError;
use quadcart_core::{CoreError, Vehicle};

use crate::common::{prometheus, quad_parts};

fn cart() -> Cart {
    *prometheus().cart().unwrap()
}

fn assert_rejects(
    edit: impl FnOnce(
        &mut quadcart_core::vehicle::Body,
        &mut [quadcart_core::vehicle::Rotor; 4],
        &mut Option<Cart>,
    ),
    expected: &str,
) {
    let (mut body, mut rotors) = quad_parts();
    let mut cart = Some(cart());
    edit(&mut body, &mut rotors, &mut cart);
    let err = Vehicle::new(body, rotors, cart).unwrap_err();
    assert!(
        err.to_string().contains(expected),
        "`{err}` should mention `{expected}`"
    );
}

#[test]
fn the_unedited_parts_are_valid() {
    let (body, rotors) = quad_parts();
    assert!(Vehicle::new(body, rotors, Some(cart())).is_ok());
    assert!(Vehicle::new(body, rotors, None).is_ok());
}

#[test]
fn every_invalid_field_is_rejected_with_its_name() {
    assert_rejects(
        |b, _, _| b.mass = -1.0,
        "`body.mass`: must be positive, got -1",
    );
    assert_rejects(|b, _, _| b.mass = 0.0, "`body.mass`: must be positive");
    assert_rejects(|b, _, _| b.mass = f64::NAN, "`body.mass`: must be finite");
    assert_rejects(
        |b, _, _| b.inertia[(0, 1)] = 0.001,
        "`body.inertia`: inertia matrix must be symmetric",
    );
    assert_rejects(
        |b, _, _| b.inertia[(2, 2)] = -0.01,
        "`body.inertia`: inertia matrix must be positive definite",
    );
    assert_rejects(
        |b, _, _| b.inertia[(2, 2)] = 0.5,
        "`body.inertia`: inertia matrix must be positive definite",
    );
    assert_rejects(
        |b, _, _| b.inertia[(1, 1)] = f64::INFINITY,
        "`body.inertia`: must be finite",
    );
    assert_rejects(
        |b, _, _| b.centre_of_mass.x = f64::NAN,
        "`body.centre_of_mass`: must be finite",
    );
    assert_rejects(
        |_, r, _| r[1].position.y = f64::NAN,
        "`rotor[1].position`: must be finite",
    );
    assert_rejects(
        |_, r, _| r[2].axis = Vector3::zeros(),
        "`rotor[2].axis`: must not be zero",
    );
    assert_rejects(
        |_, r, _| r[2].axis = Vector3::new(0.0, 0.0, 2.0),
        "`rotor[2].axis`: must be a unit vector, got norm 2",
    );
    assert_rejects(
        |_, r, _| r[3].direction = 0.5,
        "`rotor[3].direction`: must be 1 or -1, got 0.5",
    );
    assert_rejects(
        |_, r, _| r[0].max_thrust = 0.0,
        "`rotor[0].max_thrust`: must be positive",
    );
    assert_rejects(
        |_, r, _| r[0].max_torque = -0.1,
        "`rotor[0].max_torque`: must be positive",
    );
    assert_rejects(
        |_, r, _| r[0].time_constant = 0.0,
        "`rotor[0].time_constant`: must be positive",
    );
    assert_rejects(
        |_, _, c| c.as_mut().unwrap().mass = 0.0,
        "`cart.mass`: must be positive",
    );
    assert_rejects(
        |_, _, c| c.as_mut().unwrap().radius = -0.3,
        "`cart.radius`: must be positive, got -0.3",
    );
    assert_rejects(
        |_, _, c| {
            c.as_mut().unwrap().ring_axes = [Vector3::x(), Vector3::new(1.0, 1.0, 0.0).normalize()]
        },
        "`cart.ring_axes`: must be two orthonormal vectors",
    );
    assert_rejects(
        |_, _, c| {
            c.as_mut().unwrap().inertia = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0))
        },
        "`cart.inertia`: inertia matrix must be positive definite",
    );
}

#[test]
fn rotors_that_cannot_make_three_torques_are_rejected() {
    // All hubs on the x axis: no roll torque.
    assert_rejects(
        |_, r, _| {
            for (i, rotor) in r.iter_mut().enumerate() {
                rotor.position = Vector3::new(0.1 * i as f64 - 0.15, 0.0, 0.0);
            }
        },
        "cannot produce collective thrust plus three independent torques",
    );
    // All spinning the same way: no yaw torque without roll and pitch.
    assert_rejects(
        |_, r, _| r.iter_mut().for_each(|rotor| rotor.direction = 1.0),
        "cannot produce collective thrust plus three independent torques",
    );
    // Thrust all sideways: no collective.
    assert_rejects(
        |_, r, _| r.iter_mut().for_each(|rotor| rotor.axis = Vector3::x()),
        "cannot produce collective thrust plus three independent torques",
    );
}

#[test]
fn the_preset_matches_its_toml_file_and_round_trips() {
    let file =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/prometheus.toml");
    let from_file = Vehicle::from_toml_file(&file).unwrap();
    assert_eq!(from_file, Vehicle::prometheus());
    let text = Vehicle::prometheus().to_toml_string().unwrap();
    assert_eq!(
        Vehicle::from_toml_str(&text, "<string>").unwrap(),
        Vehicle::prometheus()
    );
}

#[test]
fn toml_errors_name_the_origin_and_the_field() {
    let good = Vehicle::prometheus().to_toml_string().unwrap();
    let unknown = good.replacen("[body]", "[body]\nmas = 2.0", 1);
    let err = Vehicle::from_toml_str(&unknown, "v.toml").unwrap_err();
    assert!(matches!(err, VehicleFileError::Parse { .. }));
    let msg = err.to_string();
    assert!(
        msg.starts_with("v.toml: ") && msg.contains("mas") && msg.contains("line"),
        "{msg}"
    );

    let negative = good.replacen("radius = 0.35", "radius = -0.3", 1);
    let err = Vehicle::from_toml_str(&negative, "v.toml").unwrap_err();
    assert_eq!(
        err.to_string(),
        "v.toml: `cart.radius`: must be positive, got -0.3"
    );

    let wrong_type = good.replacen("mass = 1.45", "mass = \"heavy\"", 1);
    assert!(matches!(
        Vehicle::from_toml_str(&wrong_type, "v.toml"),
        Err(VehicleFileError::Parse { .. })
    ));

    let missing = Vehicle::from_toml_file("/nonexistent/vehicle.toml").unwrap_err();
    assert!(matches!(missing, VehicleFileError::Io { .. }));
}

#[test]
fn a_vehicle_needs_exactly_four_rotors() {
    let good = Vehicle::prometheus().to_toml_string().unwrap();
    let first = good.find("[[rotor]]").unwrap();
    let second = good[first + 1..].find("[[rotor]]").unwrap() + first + 1;
    let three = format!("{}{}", &good[..first], &good[second..]);
    let err = Vehicle::from_toml_str(&three, "v.toml").unwrap_err();
    assert_eq!(err.to_string(), "v.toml: `rotor`: expected 4 rotors, got 3");
}

#[test]
fn combined_centre_of_mass_is_the_mass_weighted_mean() {
    // (2.32): p = (m_quad p_quad + m_cart p_cart) / m.
    let v = prometheus();
    let c = cart();
    for angle in [0.0, 1.0, PI / 2.0, 3.0, 5.5] {
        let p_cart = Vector3::new(0.35 * angle.cos(), 0.0, 0.35 * angle.sin());
        let expected = p_cart * 0.2 / 1.65;
        let mp = v.mass_properties(angle);
        assert!((mp.centre_of_mass - expected).norm() < 1e-15);
        assert!((c.position(angle) - p_cart).norm() < 1e-15);
        assert!((mp.mass - 1.65).abs() < 1e-15);
    }
}

#[test]
fn combined_inertia_equals_a_direct_sum_about_the_combined_centre_of_mass() {
    let v = prometheus();
    let c = cart();
    for angle in [0.0, 0.8, 2.0, 4.4] {
        let mp = v.mass_properties(angle);
        let p = c.position(angle);
        // Point masses: Σ m (|d|² 1 - d dᵀ), body at the origin, cart at p.
        let direct = v.body().inertia
            + inertia_shift(1.45, &(-mp.centre_of_mass))
            + c.own_inertia(angle)
            + inertia_shift(0.2, &(p - mp.centre_of_mass));
        assert!((mp.inertia - direct).norm() < 1e-15);
        assert!((mp.inertia - mp.inertia.transpose()).norm() < 1e-18);
        // The ring is in the x-z plane, so the cart only couples x and z.
        assert!(mp.inertia[(0, 1)].abs() < 1e-18 && mp.inertia[(1, 2)].abs() < 1e-18);
        if (angle % (PI / 2.0)).abs() > 0.1 {
            assert!(mp.inertia[(0, 2)].abs() > 1e-4);
        }
    }
    // The cart's own inertia turns with it about the ring normal.
    let mut turning = c;
    turning.inertia = Matrix3::from_diagonal(&Vector3::new(1e-3, 2e-3, 3e-3));
    let i90 = turning.own_inertia(PI / 2.0);
    assert!((i90 - Matrix3::from_diagonal(&Vector3::new(3e-3, 2e-3, 1e-3))).norm() < 1e-15);
}

#[test]
fn arm_vectors_run_from_the_combined_centre_of_mass_to_the_hubs() {
    let v = prometheus();
    let arms = v.arm_vectors(0.0);
    let c = v.mass_properties(0.0).centre_of_mass;
    for (arm, rotor) in arms.iter().zip(v.rotors()) {
        assert!((arm + c - rotor.position).norm() < 1e-15);
    }
}

#[test]
fn tabulated_inertia_interpolates_linearly_and_wraps_around() {
    let i0 = Matrix3::from_diagonal(&Vector3::new(0.02, 0.03, 0.04));
    let i1 = Matrix3::from_diagonal(&Vector3::new(0.03, 0.03, 0.05));
    let table = InertiaTable::new(&[(0.0, i0), (PI, i1)]).unwrap();
    assert!((table.at(PI / 2.0) - (i0 + i1) * 0.5).norm() < 1e-15);
    assert!((table.at(1.5 * PI) - (i0 + i1) * 0.5).norm() < 1e-15);
    assert!((table.at(2.0 * PI + 0.25 * PI) - (i0 * 0.75 + i1 * 0.25)).norm() < 1e-15);
    assert!((table.at(-0.25 * PI) - (i0 * 0.75 + i1 * 0.25)).norm() < 1e-15);
    let mut c = cart();
    c.inertia_table = Some(table);
    let v = Vehicle::new(*prometheus().body(), *prometheus().rotors(), Some(c)).unwrap();
    assert!((v.mass_properties(PI).inertia - i1).norm() < 1e-15);
    assert_eq!(
        InertiaTable::new(&[(0.0, i0)]),
        Err(CoreError::InvalidInertiaTable)
    );
    assert_eq!(
        InertiaTable::new(&[(1.0, i0), (0.5, i1)]),
        Err(CoreError::InvalidInertiaTable)
    );
    assert_eq!(
        InertiaTable::new(&[(0.0, i0), (7.0, i1)]),
        Err(CoreError::InvalidInertiaTable)
    );
}

#[test]
fn cart_profiles_have_consistent_derivatives() {
    let profiles = [
        CartProfile::Fixed { angle: 0.4 },
        CartProfile::ConstantRate {
            initial_angle: 0.1,
            rate: -PI / 2.0,
        },
        CartProfile::Sweep {
            from: -0.5,
            to: 2.0,
            rate: 1.5,
        },
    ];
    let h = 1e-5;
    for p in profiles {
        p.validate().unwrap();
        for t in [0.0, 0.3, 1.7, 4.2] {
            let k = p.at(t);
            let rate = (p.angle(t + h) - p.angle(t - h)) / (2.0 * h);
            let acc = (p.rate(t + h) - p.rate(t - h)) / (2.0 * h);
            assert!((k.rate - rate).abs() < 1e-8, "{p:?} at {t}");
            assert!((k.acceleration - acc).abs() < 1e-7, "{p:?} at {t}");
        }
    }
    let sweep = profiles[2];
    assert!((sweep.angle(0.0) + 0.5).abs() < 1e-15);
    let (lo, hi) = (0..10_000)
        .map(|i| sweep.angle(i as f64 * 1e-3))
        .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
    assert!((lo + 0.5).abs() < 1e-6 && (hi - 2.0).abs() < 1e-6);
    let peak = (0..10_000)
        .map(|i| sweep.rate(i as f64 * 1e-3).abs())
        .fold(0.0, f64::max);
    assert!((peak - 1.5).abs() < 1e-6);
    assert!(
        CartProfile::Sweep {
            from: 0.0,
            to: 1.0,
            rate: 0.0
        }
        .validate()
        .is_err()
    );
    assert!(CartProfile::Fixed { angle: f64::NAN }.validate().is_err());
}

#[test]
fn finite_inputs_whose_derived_quantities_overflow_are_rejected_with_their_name() {
    // The combined inertia grows with the radius squared: 1e300 overflows it.
    assert_rejects(
        |_, _, c| c.as_mut().unwrap().radius = 1e300,
        "`cart.radius`: out of range: the combined mass, centre of mass or inertia overflows",
    );
    assert_rejects(
        |_, _, c| c.as_mut().unwrap().radius = 1e160,
        "`cart.radius`: out of range",
    );
    assert_rejects(
        |_, _, c| c.as_mut().unwrap().ring_centre = Vector3::new(0.0, 0.0, 1e200),
        "`cart.ring_centre`: out of range",
    );
    // A body of 1e300 kg whose centre of mass is 1e10 m out: its first moment overflows.
    assert_rejects(
        |b, _, _| {
            b.mass = 1e300;
            b.centre_of_mass = Vector3::new(1e10, 0.0, 0.0);
        },
        "`body.mass`: out of range: the combined mass, centre of mass or inertia overflows",
    );
    assert_rejects(
        |_, _, c| {
            let c = c.as_mut().unwrap();
            c.mass = 1e300;
            c.radius = 1e10;
        },
        "`cart.mass`: out of range",
    );
    // A hub 1e250 m out with 1e100 N of thrust: a torque of 1e350 N m.
    assert_rejects(
        |_, r, _| {
            r[2].position = Vector3::new(1e250, 0.0, 0.0);
            r[2].max_thrust = 1e100;
        },
        "`rotor[2].position`: out of range: the rotor torque matrix overflows",
    );
    assert_rejects(
        |_, r, _| {
            // Within the unit tolerance, but f64::MAX · (1 + 1e-7) is infinite.
            r[1].axis = Vector3::new(0.0, 0.0, 1.0 + 1e-7);
            r[1].max_thrust = f64::MAX;
        },
        "`rotor[1].max_thrust`: out of range: the rotor force matrix overflows",
    );
    assert_rejects(
        |_, r, _| {
            r[3].max_torque = 1e300;
            r[3].max_thrust = 1e-10;
        },
        "`rotor[3].max_torque`: out of range: the effectiveness matrix overflows",
    );
    // Without a cart the rotor checks still apply.
    let (body, mut rotors) = quad_parts();
    rotors[0].position.y = -1e250;
    rotors[0].max_thrust = 1e100;
    let err = Vehicle::new(body, rotors, None).unwrap_err();
    assert!(
        err.to_string()
            .contains("`rotor[0].position`: out of range"),
        "{err}"
    );
}

#[test]
fn large_but_representable_vehicles_are_accepted_with_finite_mass_properties() {
    // A 1 km ring: the parallel-axis term is 1e7 times the smallest principal
    // moment, which keeps nine digits.
    let (body, rotors) = quad_parts();
    let mut big = cart();
    big.radius = 1e3;
    let vehicle = Vehicle::new(body, rotors, Some(big)).unwrap();
    for angle in [0.0, 0.3, 1.0, 2.0, PI, 4.0, 5.5] {
        let mp = vehicle.mass_properties(angle);
        assert!(mp.inertia.iter().all(|x| x.is_finite()));
        assert!(vehicle.effectiveness(angle).iter().all(|x| x.is_finite()));
    }
}

#[test]
fn a_ring_so_large_that_the_inertia_loses_its_smallest_moment_is_rejected() {
    // Found by fuzzing: a 3.5e8 m ring passed, and at 45° the combined inertia
    // had a zero eigenvalue (the body's 0.02 kg m² lost against 2e16 kg m²).
    let (body, rotors) = quad_parts();
    for radius in [3.5e8, 1e100] {
        let mut big = cart();
        big.radius = radius;
        assert_eq!(
            Vehicle::new(body, rotors, Some(big))
                .unwrap_err()
                .to_string(),
            "`cart.radius`: out of range: the smallest principal moment of the combined inertia \
             is lost in rounding"
        );
    }
}

#[test]
fn a_bad_inertia_table_row_is_named_by_its_index_in_the_table() {
    let good = Matrix3::from_diagonal(&Vector3::new(0.02, 0.03, 0.04));
    let bad = Matrix3::from_diagonal(&Vector3::new(0.02, 0.03, -0.04));
    let err = InertiaTable::new(&[(0.0, good), (PI, bad)]).unwrap_err();
    assert_eq!(
        err,
        CoreError::InertiaNotPositiveDefinite {
            field: quadcart_core::error::Field::indexed("cart.inertia_table.inertia", 1)
        }
    );
    assert!(
        err.to_string()
            .starts_with("`cart.inertia_table[1].inertia`: "),
        "{err}"
    );
}

#[test]
fn toml_errors_are_one_line_with_the_position() {
    let good = Vehicle::prometheus().to_toml_string().unwrap();
    let wrong_type = good.replacen("mass = 1.45", "mass = \"heavy\"", 1);
    let line = 1 + good[..good.find("mass = 1.45").unwrap()]
        .matches('\n')
        .count();
    let msg = Vehicle::from_toml_str(&wrong_type, "v.toml")
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with(&format!("v.toml: line {line}, column 8: ")),
        "{msg}"
    );
    assert!(!msg.contains('\n'), "{msg}");
}

#[test]
fn huge_numbers_in_messages_have_six_significant_digits() {
    let good = Vehicle::prometheus().to_toml_string().unwrap();
    let huge = good.replacen("radius = 0.35", "radius = -1e300", 1);
    assert_eq!(
        Vehicle::from_toml_str(&huge, "v.toml")
            .unwrap_err()
            .to_string(),
        "v.toml: `cart.radius`: must be positive, got -1e300"
    );
}
