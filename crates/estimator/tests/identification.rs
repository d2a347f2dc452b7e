//! Identification of the simulated Prometheus (quadcart-core at 222 Hz, RK4,
//! default MEMS IMU noise) under doublet excitation, guesses off by factors
//! between 0.5 and 2.

use quadcart_core::Vehicle;
use quadcart_estimator::{EkfConfig, Identification, Parameters};

use crate::sim::{FlightSpec, config, convergence_times, error, fly, guesses, run, tolerance};

/// Prints the final estimates against the truth and the convergence times;
/// returns the names of the parameters outside their tolerance.
pub fn report(label: &str, id: &Identification, t: &[f64], truth: &Parameters) -> Vec<String> {
    let last = id.len() - 1;
    let times = convergence_times(id, t, truth);
    let mut failures = Vec::new();
    println!("{label}:");
    for (j, name) in id.names.iter().enumerate() {
        let value = id.parameters_at(last)[j];
        let std = id.std_at(last)[j];
        let target = truth.get(name).unwrap();
        let err = error(name, value, target);
        let (tol, relative) = tolerance(name);
        let shown = if relative {
            format!("{:+.3} %", 100.0 * (value / target - 1.0))
        } else {
            format!("{:+.3} mm", 1e3 * (value - target))
        };
        println!(
            "  {name:22} truth {target:10.5} estimate {value:10.5} ± {std:.2e}  error {shown:>11}  ({:.1}σ)  within tolerance since {}",
            (value - target) / std,
            times[j].map_or("never".to_owned(), |s| format!("{s:.2} s"))
        );
        if err > tol {
            failures.push((*name).to_owned());
        }
    }
    let mean_nis = id.nis.iter().sum::<f64>() / id.len() as f64;
    println!(
        "  mean NIS {mean_nis:.2} (4 for a consistent filter), {:?}",
        id.counts
    );
    failures
}

fn off_guesses(truth: &Parameters) -> Parameters {
    guesses(truth, [0.6, 1.8, 0.5, 2.0, 1.6], [-0.03, 0.02])
}

#[test]
fn identifies_the_prometheus_with_the_cart_fixed_within_tolerance_after_15_s() {
    let vehicle = Vehicle::prometheus();
    let flight = fly(&vehicle, &FlightSpec::new(11));
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let id = run(&flight, &vehicle, &config(), &off_guesses(&truth));
    let failures = report("cart fixed at 0, not cart-aware", &id, &flight.t, &truth);
    assert!(failures.is_empty(), "outside tolerance: {failures:?}");
}

#[test]
fn identifies_the_prometheus_while_the_cart_sweeps_in_cart_aware_mode() {
    let vehicle = Vehicle::prometheus();
    let spec = FlightSpec::sweeping(12);
    let flight = fly(&vehicle, &spec);
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let config = EkfConfig {
        cart_aware: true,
        ..config()
    };
    let id = run(&flight, &vehicle, &config, &off_guesses(&truth));
    let failures = report("cart sweeping ±1.2 rad, cart-aware", &id, &flight.t, &truth);
    assert!(failures.is_empty(), "outside tolerance: {failures:?}");
}
