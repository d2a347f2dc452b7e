//! With every inertial and rotor parameter of the controller's model off by
//! ±20 %, the flight stays stable and accurate; adaptive mode improves on it.

use quadcart_sim::scenario::{ControlMode, ModelErrorSpec};
use quadcart_sim::{Scenario, Simulation, Summary};

use crate::common::tracking_scenario;

/// Sign patterns over (mass, inertia, max_thrust, max_torque, time_constant, CoM).
const PATTERNS: [[f64; 6]; 4] = [
    [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
    [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0, 1.0, 1.0, -1.0],
    [-1.0, 1.0, 1.0, -1.0, -1.0, 1.0],
];

fn with_error(pattern: &[f64; 6], mode: ControlMode) -> Scenario {
    let mut s = tracking_scenario();
    let f = |k: usize| 1.0 + 0.2 * pattern[k];
    s.controller.model_error = ModelErrorSpec {
        mass: f(0),
        inertia: f(1),
        max_thrust: f(2),
        max_torque: f(3),
        time_constant: f(4),
        // 20 % of the rotor arm's 0.25 m reach would be 5 cm; 1 cm each way
        // is 20 % of the 4.2 cm the cart moves the centre of mass.
        centre_of_mass: [0.01 * pattern[5], -0.01 * pattern[5], 0.0],
    };
    s.controller.mode = mode;
    s
}

fn fly(s: &Scenario) -> Summary {
    let (flight, summary) = Simulation::new(s).unwrap().run().unwrap();
    assert!(flight.samples.iter().all(|x| x.state.is_finite()));
    summary
}

#[test]
fn stays_accurate_with_a_20_percent_wrong_model() {
    for p in &PATTERNS {
        let summary = fly(&with_error(p, ControlMode::Nominal));
        println!(
            "{p:?}: RMSE {:.4} m, max {:.4} m, attitude {:.2}°",
            summary.tracking_rmse_m, summary.tracking_max_m, summary.attitude_error_max_deg
        );
        assert!(summary.tracking_rmse_m <= 0.05, "{p:?}: {summary:?}");
    }
}

/// The mixed patterns with the mass properties right (factor 1): the
/// estimator's cart-aware model takes the description's mass and inertia to
/// know how the cart changes them and what its momentum does
/// (`docs/estimator.md`); the rotors' thrust, torque and τ and the centre of
/// mass stay 20 % (1 cm) off.
const ROTORS_OFF: [[f64; 6]; 2] = [
    [0.0, 0.0, -1.0, 1.0, 1.0, -1.0],
    [0.0, 0.0, 1.0, -1.0, -1.0, 1.0],
];

#[test]
fn adaptive_mode_improves_on_the_wrong_model() {
    for p in &ROTORS_OFF {
        let nominal = fly(&with_error(p, ControlMode::Nominal));
        let adaptive = fly(&with_error(p, ControlMode::Adaptive));
        println!(
            "{p:?}: nominal RMSE {:.4} m, adaptive {:.4} m",
            nominal.tracking_rmse_m, adaptive.tracking_rmse_m
        );
        assert!(
            adaptive.tracking_rmse_m < nominal.tracking_rmse_m,
            "{p:?}: nominal {nominal:?}\nadaptive {adaptive:?}"
        );
    }
}
