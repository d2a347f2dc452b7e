//! Consistency over seeds: the truth within three standard deviations.

use quadcart_core::Vehicle;
use quadcart_estimator::{EkfConfig, Parameters};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::sim::{FlightSpec, config, error, fly, guesses, run, tolerance};

/// Random guesses: each positive parameter off by a log-uniform factor in
/// [0.5, 2], each offset shifted by up to ±2 cm.
pub fn random_guesses(truth: &Parameters, seed: u64) -> Parameters {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let ln2 = core::f64::consts::LN_2;
    let factors = core::array::from_fn(|_| rng.random_range(-ln2..ln2).exp());
    let shift = [rng.random_range(-0.02..0.02), rng.random_range(-0.02..0.02)];
    guesses(truth, factors, shift)
}

struct Tally {
    pairs: usize,
    within_3_sigma: usize,
    within_tolerance: usize,
    worst_relative_error: Vec<(String, f64)>,
    z_squared: f64,
}

fn tally(runs: usize, spec: impl Fn(u64) -> FlightSpec, config: &EkfConfig) -> Tally {
    let vehicle = Vehicle::prometheus();
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let mut t = Tally {
        pairs: 0,
        within_3_sigma: 0,
        within_tolerance: 0,
        worst_relative_error: Vec::new(),
        z_squared: 0.0,
    };
    for seed in 0..runs as u64 {
        let flight = fly(&vehicle, &spec(seed));
        let id = run(&flight, &vehicle, config, &random_guesses(&truth, seed));
        let last = id.len() - 1;
        for (j, name) in id.names.iter().enumerate() {
            let (value, std) = (id.parameters_at(last)[j], id.std_at(last)[j]);
            let target = truth.get(name).unwrap();
            t.pairs += 1;
            t.z_squared += ((value - target) / std).powi(2);
            if (value - target).abs() <= 3.0 * std {
                t.within_3_sigma += 1;
            } else {
                println!(
                    "  seed {seed}: {name} {value} vs {target}, {:.1}σ",
                    (value - target) / std
                );
            }
            let (tol, _) = tolerance(name);
            let r = error(name, value, target) / tol;
            if r <= 1.0 {
                t.within_tolerance += 1;
            }
            match t.worst_relative_error.iter_mut().find(|(n, _)| n == name) {
                Some((_, w)) => *w = w.max(r),
                None => t.worst_relative_error.push(((*name).to_owned(), r)),
            }
        }
    }
    println!(
        "{} of {} (parameter, run) pairs within 3σ ({:.1} %), rms of (error / σ) {:.2}, {} within tolerance; worst error / tolerance: {:?}",
        t.within_3_sigma,
        t.pairs,
        100.0 * t.within_3_sigma as f64 / t.pairs as f64,
        (t.z_squared / t.pairs as f64).sqrt(),
        t.within_tolerance,
        t.worst_relative_error
    );
    t
}

#[test]
fn over_20_seeds_the_truth_is_within_3_sigma_in_at_least_95_percent_of_pairs() {
    let t = tally(20, FlightSpec::new, &config());
    assert!(
        t.within_3_sigma as f64 >= 0.95 * t.pairs as f64,
        "{} of {} within 3σ",
        t.within_3_sigma,
        t.pairs
    );
    assert_eq!(t.within_tolerance, t.pairs, "every run within tolerance");
}

#[test]
fn cart_aware_over_10_seeds_with_the_cart_sweeping_is_consistent_and_accurate() {
    let spec = |seed| FlightSpec::sweeping(1000 + seed);
    let aware = EkfConfig {
        cart_aware: true,
        ..config()
    };
    let t = tally(10, spec, &aware);
    assert!(t.within_3_sigma as f64 >= 0.95 * t.pairs as f64);
    assert_eq!(t.within_tolerance, t.pairs, "every run within tolerance");
}
