//! Measurements for `docs/estimator.md`: the bias of each motor model against
//! the simulator, convergence times, what cart awareness buys, tilted rotors.

use quadcart_core::Vehicle;
use quadcart_estimator::{EkfConfig, LeverArm, MotorModel, Parameters};

use crate::consistency::random_guesses;
use crate::identification::report;
use crate::sim::{FlightSpec, config, convergence_times, fly, run, tilted_vehicle, tolerance};

/// Mean signed error (relative, or m for the offsets) of each parameter over
/// `seeds` flights, the filter started at the truth so that only the bias of
/// the model remains.
fn mean_errors(motor_model: MotorModel, seeds: u64) -> Vec<(&'static str, f64, f64)> {
    mean_errors_with(
        &EkfConfig {
            motor_model,
            ..config()
        },
        seeds,
    )
}

fn mean_errors_with(config: &EkfConfig, seeds: u64) -> Vec<(&'static str, f64, f64)> {
    let vehicle = Vehicle::prometheus();
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let mut sums: Vec<(&'static str, f64, f64)> = Vec::new();
    for seed in 0..seeds {
        let flight = fly(&vehicle, &FlightSpec::new(500 + seed));
        let id = run(&flight, &vehicle, config, &truth);
        let last = id.len() - 1;
        for (j, name) in id.names.iter().enumerate() {
            let target = truth.get(name).unwrap();
            let (v, s) = (id.parameters_at(last)[j], id.std_at(last)[j]);
            let (_, relative) = tolerance(name);
            let e = if relative {
                v / target - 1.0
            } else {
                v - target
            };
            let z = (v - target) / s;
            match sums.iter_mut().find(|(n, _, _)| n == name) {
                Some((_, a, b)) => {
                    *a += e / seeds as f64;
                    *b += z / seeds as f64;
                }
                None => sums.push((name, e / seeds as f64, z / seeds as f64)),
            }
        }
    }
    sums
}

#[test]
fn the_exact_motor_model_is_unbiased_and_the_squared_one_biases_the_yaw_parameters() {
    let exact = mean_errors(MotorModel::Exact, 3);
    let squared = mean_errors(MotorModel::Squared, 3);
    println!("mean error over 3 flights (relative %, offsets mm), mean error/σ:");
    for ((name, e, z), (_, es, zs)) in exact.iter().zip(&squared) {
        let scale = if name.starts_with("cog") { 1e3 } else { 1e2 };
        println!(
            "  {name:22} exact {:+8.3} ({z:+5.1}σ)   squared {:+8.3} ({zs:+6.1}σ)",
            e * scale,
            es * scale
        );
    }
    // The mean of three flights' error/σ: within 3.5 (a consistent filter's
    // mean of three has a standard deviation of 0.58). β_x keeps −0.16 % on
    // this harness (−3.1σ), the largest residual bias.
    for (name, e, z) in &exact {
        let (tol, _) = tolerance(name);
        assert!(
            e.abs() < 0.2 * tol && z.abs() < 3.5,
            "exact: {name} {e} ({z}σ)"
        );
    }
    // The squared model's lag on u_in² is not the lag of u²: the filter pays
    // for it with a biased yaw torque and yaw inertia, far outside their σ.
    let find = |n: &str| squared.iter().find(|(m, _, _)| *m == n).unwrap();
    assert!(
        find("max_torque_over_izz").1 > 0.02 && find("max_torque_over_izz").2 > 5.0,
        "the squared model overestimates the yaw torque: {:?}",
        find("max_torque_over_izz")
    );
    assert!(
        squared.iter().filter(|(_, _, z)| z.abs() > 10.0).count() >= 2,
        "and is inconsistent: {squared:?}"
    );
}

#[test]
fn every_parameter_converges_within_15_s_from_guesses_off_by_up_to_2() {
    let vehicle = Vehicle::prometheus();
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let mut times: Vec<Vec<f64>> = Vec::new();
    for seed in 0..8 {
        let flight = fly(&vehicle, &FlightSpec::new(700 + seed));
        let id = run(
            &flight,
            &vehicle,
            &config(),
            &random_guesses(&truth, 700 + seed),
        );
        let t = convergence_times(&id, &flight.t, &truth);
        for (j, tj) in t.iter().enumerate() {
            let tj = tj.unwrap_or_else(|| panic!("seed {seed}: {} never converged", id.names[j]));
            if times.len() <= j {
                times.push(Vec::new());
            }
            times[j].push(tj);
        }
    }
    println!("time until each parameter stays within its tolerance, 8 flights (median / max, s):");
    for (j, name) in quadcart_estimator::PARAMETER_NAMES[..7].iter().enumerate() {
        let mut v = times[j].clone();
        v.sort_by(f64::total_cmp);
        println!(
            "  {name:22} {:5.2} / {:5.2}",
            v[v.len() / 2],
            v[v.len() - 1]
        );
        assert!(v[v.len() - 1] < 15.0);
    }
}

#[test]
fn without_cart_awareness_a_moving_cart_spoils_the_estimates() {
    let vehicle = Vehicle::prometheus();
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let spec = FlightSpec::sweeping(12);
    let flight = fly(&vehicle, &spec);
    let id = run(&flight, &vehicle, &config(), &truth);
    let failures = report(
        "cart sweeping ±1.2 rad, NOT cart-aware (truth at angle 0)",
        &id,
        &flight.t,
        &truth,
    );
    let mean_nis = id.nis.iter().sum::<f64>() / id.len() as f64;
    let aware = EkfConfig {
        cart_aware: true,
        ..config()
    };
    let id_aware = run(&flight, &vehicle, &aware, &truth);
    let mean_nis_aware = id_aware.nis.iter().sum::<f64>() / id.len() as f64;
    println!("mean NIS: {mean_nis:.2} not aware, {mean_nis_aware:.2} aware");
    assert!(!failures.is_empty() || mean_nis > 2.0 * mean_nis_aware);
}

#[test]
fn tilted_rotors_make_max_thrust_over_izz_observable() {
    let vehicle = tilted_vehicle(0.02);
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let flight = fly(&vehicle, &FlightSpec::new(21));
    let guess = Parameters {
        max_thrust_over_izz: 1.6 * truth.max_thrust_over_izz,
        ..random_guesses(&truth, 21)
    };
    let id = run(&flight, &vehicle, &config(), &guess);
    assert_eq!(id.names.len(), 8);
    let failures = report("rotors tilted by 0.02 rad", &id, &flight.t, &truth);
    assert!(failures.is_empty(), "{failures:?}");
}

#[test]
fn neglecting_the_gyroscopic_term_or_the_centripetal_lever_arm_biases_the_estimates() {
    let default = mean_errors_with(&config(), 3);
    let no_gyro = mean_errors_with(
        &EkfConfig {
            gyroscopic: false,
            ..config()
        },
        3,
    );
    let no_lever = mean_errors_with(
        &EkfConfig {
            lever_arm: LeverArm::None,
            ..config()
        },
        3,
    );
    println!("mean error over 3 flights from the truth (relative %, offsets mm), mean error/σ:");
    for (((name, e, z), (_, eg, zg)), (_, el, zl)) in default.iter().zip(&no_gyro).zip(&no_lever) {
        let scale = if name.starts_with("cog") { 1e3 } else { 1e2 };
        println!(
            "  {name:22} default {:+7.3} ({z:+5.1}σ)  no gyroscopic {:+7.3} ({zg:+5.1}σ)  no lever arm {:+7.3} ({zl:+5.1}σ)",
            e * scale,
            eg * scale,
            el * scale
        );
    }
    let find = |v: &[(&str, f64, f64)], n: &str| v.iter().find(|(m, _, _)| *m == n).unwrap().2;
    assert!(find(&no_gyro, "max_torque_over_izz").abs() > 2.0);
    assert!(
        find(&no_lever, "max_thrust_over_mass").abs()
            > 2.0 * find(&default, "max_thrust_over_mass").abs()
    );
}
