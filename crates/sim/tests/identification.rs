//! Identification in the closed loop of the default mission: the Prometheus
//! with its cart running round the ring at 90°/s, the estimator started from
//! guesses about 30 % off, the controller adapting to it.

use quadcart_sim::{Scenario, Simulation, Summary};

fn fly(scenario: &Scenario) -> Summary {
    Simulation::new(scenario).unwrap().run().unwrap().1
}

/// `(name, error / σ, relative error)` of every estimated parameter (the
/// offsets' error relative to the arm's reach is not meaningful: absolute, m).
fn errors(summary: &Summary) -> Vec<(String, f64, f64)> {
    summary
        .parameters
        .iter()
        .map(|(name, p)| {
            let z = (p.estimate - p.truth) / p.std;
            let e = if name.starts_with("cog_offset") {
                p.estimate - p.truth
            } else {
                p.estimate / p.truth - 1.0
            };
            (name.clone(), z, e)
        })
        .collect()
}

fn without_excitation() -> Scenario {
    let mut s = Scenario::default_mission().unwrap();
    s.estimator.excitation = 0.0;
    s
}

#[test]
fn the_default_mission_identifies_every_parameter_within_2_percent_and_3_sigma() {
    let scenario = Scenario::default_mission().unwrap();
    assert!(scenario.estimator.filter.cart_aware && scenario.estimator.excitation > 0.0);
    let summary = fly(&scenario);
    let errors = errors(&summary);
    assert_eq!(errors.len(), 8);
    for (name, z, e) in &errors {
        println!("  {name:22} error {:+.3} % ({z:+.1}σ)", 100.0 * e);
        assert!(z.abs() <= 3.0, "{name}: {z}σ");
        let bound = if name.starts_with("cog_offset") {
            0.002
        } else {
            0.02
        };
        assert!(e.abs() <= bound, "{name}: {e}");
    }
}

#[test]
fn without_excitation_every_parameter_is_within_3_sigma() {
    let summary = fly(&without_excitation());
    for (name, z, e) in errors(&summary) {
        println!("  {name:22} error {:+.3} % ({z:+.1}σ)", 100.0 * e);
        assert!(z.abs() <= 3.0, "{name}: {z}σ");
    }
}

#[test]
fn over_20_seeds_with_and_without_excitation_the_truth_is_within_3_sigma_in_95_percent() {
    for (label, base) in [
        ("excited", Scenario::default_mission().unwrap()),
        ("no excitation", without_excitation()),
    ] {
        let (mut pairs, mut within) = (0, 0);
        let mut worst = 0.0_f64;
        for seed in 0..20 {
            let scenario = Scenario {
                seed,
                ..base.clone()
            };
            for (name, z, _) in errors(&fly(&scenario)) {
                pairs += 1;
                if z.abs() <= 3.0 {
                    within += 1;
                } else {
                    println!("  {label}, seed {seed}: {name} {z:+.1}σ");
                }
                worst = worst.max(z.abs());
            }
        }
        println!("{label}: {within} of {pairs} within 3σ, worst {worst:.1}σ");
        assert!(
            within as f64 >= 0.95 * pairs as f64,
            "{label}: {within} of {pairs}"
        );
    }
}
