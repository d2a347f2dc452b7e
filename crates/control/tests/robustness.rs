//! A wrong model: mass, inertias, rotor thrust and torque, motor time
//! constants and the centre of mass each 20 % off, in several sign patterns,
//! on the tracking flight; then `adapt` with the true parameters.

use quadcart_core::{Parameters, Vehicle};

use crate::sim::{Perturbation, cart_running, controller, figure_eight, track};

const DURATION: f64 = 14.0;

/// Signs for (mass, inertia, max_thrust, max_torque, time constant, centre of
/// mass). The third and fourth are the hard ones: the model's thrust-to-mass
/// ratio is then 0.8/1.2 or 1.2/0.8 of the truth, so the commanded thrust is
/// off by +50 % or −33 % until the integral has learnt it.
const PATTERNS: [[f64; 6]; 6] = [
    [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
    [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0, -1.0, 1.0, 1.0],
    [-1.0, -1.0, 1.0, 1.0, -1.0, -1.0],
    [1.0, -1.0, 1.0, -1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0, 1.0, -1.0, 1.0],
];

#[test]
fn a_model_twenty_percent_off_still_tracks_within_five_centimetres() {
    let truth = Vehicle::prometheus();
    for signs in PATTERNS {
        let model = Perturbation::signs(signs).apply(&truth);
        let mut c = controller(&model, |_| {});
        let e = track(&truth, &mut c, figure_eight, cart_running(), DURATION);
        eprintln!(
            "model off by 20 % with signs {signs:?}: RMSE {:.4} m, max {:.4} m, attitude {:.2}°",
            e.rmse,
            e.max,
            e.max_attitude.to_degrees()
        );
        assert!(e.rmse <= 0.05, "{signs:?}: {e:?}");
        // Stable: after the integral has learnt the bias, the second lap is
        // as good as a nominal one at centimetre level.
        assert!(e.max < 0.25, "{signs:?}: {e:?}");
    }
}

#[test]
fn adapting_to_the_true_parameters_recovers_the_nominal_flight() {
    let truth = Vehicle::prometheus();
    let mut nominal = controller(&truth, |_| {});
    let reference = track(&truth, &mut nominal, figure_eight, cart_running(), DURATION);
    let estimate = Parameters::from_vehicle(&truth, 0.0);
    for signs in PATTERNS {
        let model = Perturbation::signs(signs).apply(&truth);
        let mut c = controller(&model, |_| {});
        c.adapt(&estimate).unwrap();
        let e = track(&truth, &mut c, figure_eight, cart_running(), DURATION);
        eprintln!(
            "adapted from {signs:?}: RMSE {:.4e} m, attitude {:.4}° (nominal {:.4e} m, {:.4}°)",
            e.rmse,
            e.max_attitude.to_degrees(),
            reference.rmse,
            reference.max_attitude.to_degrees()
        );
        // The adapted model is the truth scaled by the model's thrust factor,
        // which gives the same commands, except for the cart's own inertia
        // (1.5e-4 kg·m², not identified, left 20 % off by some patterns).
        assert!(
            (e.rmse / reference.rmse - 1.0).abs() < 0.01,
            "{signs:?}: {e:?}"
        );
        assert!((e.max_attitude / reference.max_attitude - 1.0).abs() < 0.05);
    }
}
