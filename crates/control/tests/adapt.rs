//! `adapt` rebuilds the model so that, with the cart at angle 0, it has the
//! estimated parameters exactly, keeps the description's geometry and cart
//! share, and rejects estimates no vehicle has.

use nalgebra::{Matrix3, Vector3};
use quadcart_control::{ControlError, Controller, ControllerConfig};
use quadcart_core::cart::{Cart, InertiaTable};
use quadcart_core::{CoreError, Parameters, Vehicle};

use crate::sim::Perturbation;

fn assert_parameters(model: &Vehicle, expected: &Parameters, tol: f64) {
    let got = Parameters::from_vehicle(model, 0.0).to_array();
    for ((g, e), name) in got
        .iter()
        .zip(expected.to_array())
        .zip(quadcart_core::parameters::PARAMETER_NAMES)
    {
        assert!(
            (g - e).abs() <= tol * e.abs().max(1e-3),
            "{name}: {g} vs {e}"
        );
    }
}

/// The *Prometheus* with a CAD inertia table `I(γ)` (its parallel-axis values
/// at 8 angles plus a small product of inertia).
fn with_table() -> Vehicle {
    let v = Vehicle::prometheus();
    let mut rows = [(0.0, Matrix3::zeros()); 8];
    for (k, row) in rows.iter_mut().enumerate() {
        let angle = k as f64 * core::f64::consts::PI / 4.0;
        let mut inertia = v.mass_properties(angle).inertia;
        inertia[(0, 1)] += 1e-4;
        inertia[(1, 0)] += 1e-4;
        *row = (angle, inertia);
    }
    let cart = Cart {
        inertia_table: Some(InertiaTable::new(&rows).unwrap()),
        ..*v.cart().unwrap()
    };
    Vehicle::new(*v.body(), *v.rotors(), Some(cart)).unwrap()
}

#[test]
fn the_adapted_model_has_the_estimated_parameters_at_cart_angle_zero() {
    let truth = Vehicle::prometheus();
    for description in [Vehicle::prometheus(), with_table()] {
        let mut c = Controller::new(&description, ControllerConfig::default()).unwrap();
        let base = Parameters::from_vehicle(&truth, 0.0);
        let estimate = Parameters {
            max_thrust_over_mass: base.max_thrust_over_mass * 1.1,
            max_thrust_over_ixx: base.max_thrust_over_ixx * 0.8,
            max_thrust_over_iyy: base.max_thrust_over_iyy * 1.15,
            max_torque_over_izz: base.max_torque_over_izz * 0.9,
            cog_offset_x: base.cog_offset_x + 0.01,
            cog_offset_y: -0.005,
            motor_time_constant: 0.05,
            max_thrust_over_izz: base.max_thrust_over_izz,
        };
        c.adapt(&estimate).unwrap();
        assert_parameters(c.model(), &estimate, 1e-12);
        let model = c.model();
        // Thrust scale and geometry kept; the cart keeps its share of the mass,
        // so the centre of mass moves with the cart as described.
        for (r, d) in model.rotors().iter().zip(description.rotors()) {
            assert_eq!(
                (r.max_thrust, r.position, r.axis),
                (d.max_thrust, d.position, d.axis)
            );
            assert_eq!(r.time_constant, 0.05);
        }
        let share = |v: &Vehicle| v.cart().unwrap().mass / v.total_mass();
        assert!((share(model) - share(&description)).abs() < 1e-15);
        let shift = |v: &Vehicle| {
            v.mass_properties(1.3).centre_of_mass - v.mass_properties(0.0).centre_of_mass
        };
        assert!((shift(model) - shift(&description)).norm() < 1e-15);
        // Each call starts from the description: adapting twice is adapting once.
        let once = *c.model();
        c.adapt(&estimate).unwrap();
        assert_eq!(*c.model(), once);
        // `set_model` makes a new description.
        c.set_model(&truth).unwrap();
        assert_eq!(*c.model(), truth);
    }
}

#[test]
fn adapting_a_wrong_model_to_the_truth_gives_the_truth_scaled() {
    let truth = Vehicle::prometheus();
    let model = Perturbation::signs([1.0, -1.0, -1.0, 1.0, 1.0, -1.0]).apply(&truth);
    let mut c = Controller::new(&model, ControllerConfig::default()).unwrap();
    c.adapt(&Parameters::from_vehicle(&truth, 0.0)).unwrap();
    assert_parameters(c.model(), &Parameters::from_vehicle(&truth, 0.0), 1e-12);
    // The scale is the model's mean rotor thrust: 0.8 of the truth's.
    assert!((c.model().total_mass() / truth.total_mass() - 0.8).abs() < 1e-12);
    for angle in [0.5, 2.0, -1.0] {
        let (m, t) = (
            c.model().mass_properties(angle),
            truth.mass_properties(angle),
        );
        assert!((m.centre_of_mass - t.centre_of_mass).norm() < 1e-12);
        // Inertia scaled by 0.8 up to the cart's own inertia (not identified).
        assert!((m.inertia - t.inertia * 0.8).norm() < 5e-5, "{angle}");
    }
}

#[test]
fn impossible_estimates_are_errors_and_leave_the_model_alone() {
    let truth = Vehicle::prometheus();
    let mut c = Controller::new(&truth, ControllerConfig::default()).unwrap();
    let base = Parameters::from_vehicle(&truth, 0.0);
    let before = c.clone();
    let cases = [
        (
            Parameters {
                max_thrust_over_mass: f64::NAN,
                ..base
            },
            "`estimate.max_thrust_over_mass`: must be finite".to_string(),
        ),
        (
            Parameters {
                max_thrust_over_ixx: 0.0,
                ..base
            },
            "`estimate.max_thrust_over_ixx`: must be positive, got 0".to_string(),
        ),
        (
            Parameters {
                cog_offset_y: f64::INFINITY,
                ..base
            },
            "`estimate.cog_offset_y`: must be finite".to_string(),
        ),
        (
            // I_yy = 9 N / 900 = 0.01 kg·m², less than the cart alone adds
            // (0.021 kg·m² at 0.35 m): the body would need a negative moment.
            Parameters {
                max_thrust_over_iyy: 900.0,
                ..base
            },
            "`estimate`: the parameters give no physical vehicle: `body.inertia`: inertia matrix must be positive definite with principal moments obeying the triangle inequality".to_string(),
        ),
    ];
    for (estimate, message) in cases {
        let err = c.adapt(&estimate).unwrap_err();
        assert_eq!(err.to_string(), message);
        assert_eq!(c, before);
    }
    // I_zz far above I_xx + I_yy: no rigid body has that.
    let flat = Parameters {
        max_thrust_over_izz: base.max_thrust_over_izz / 10.0,
        ..base
    };
    assert!(matches!(
        c.adapt(&flat),
        Err(ControlError::NonPhysicalEstimate {
            reason: CoreError::InertiaNotPositiveDefinite { .. }
        })
    ));
    assert_eq!(c, before);
    // A centre of mass outside the rotors still makes a vehicle (the hover
    // is then infeasible, which is the caller's business), and a positive
    // offset moves the model's centre of mass there.
    let far = Parameters {
        cog_offset_x: 0.1,
        ..base
    };
    c.adapt(&far).unwrap();
    let com = c.model().mass_properties(0.0).centre_of_mass;
    assert!((com - Vector3::new(0.1, base.cog_offset_y, com.z)).norm() < 1e-12);
}
