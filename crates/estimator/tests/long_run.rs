//! A long run: 10⁶ steps (75 minutes at 222 Hz) on noisy simulated data keep
//! the covariance symmetric positive definite.

use quadcart_core::Vehicle;
use quadcart_estimator::{EstimatorError, ParameterEkf, Parameters};

use crate::consistency::random_guesses;
use crate::sim::{FlightSpec, Simulator, config, error, tolerance};

#[test]
fn a_million_steps_keep_the_covariance_symmetric_positive_definite() {
    let vehicle = Vehicle::prometheus();
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    // One physics substep per tick keeps the 10⁶ steps fast (the motor lag
    // and the attitude loop are slow against 4.5 ms).
    let mut sim = Simulator::new(&vehicle, &FlightSpec::new(77), 1);
    let mut ekf =
        ParameterEkf::with_initial(&vehicle, config(), &random_guesses(&truth, 77)).unwrap();
    let first = sim.next_sample();
    ekf.set_rates_and_motors(&first.gyro, &first.u_in).unwrap();
    let dt = 1.0 / crate::sim::RATE;
    for k in 1..1_000_000_u64 {
        let s = sim.next_sample();
        let r = ekf.update(&s.gyro, s.accel_z, &s.u_in, dt, None);
        assert!(r.is_ok(), "step {k}: {r:?}");
        if k % 50_000 == 0 {
            let p = ekf.covariance();
            assert_eq!(p, &p.transpose(), "symmetric at step {k}");
            assert_eq!(
                ekf.check_covariance(),
                Ok::<(), EstimatorError>(()),
                "step {k}"
            );
        }
    }
    let p = ekf.covariance();
    assert_eq!(p, &p.transpose());
    assert!(
        p.cholesky().is_some(),
        "positive definite (nalgebra's Cholesky)"
    );
    let eig = p.symmetric_eigen().eigenvalues;
    println!(
        "eigenvalues of P after 10⁶ steps: {:.2e} .. {:.2e}",
        eig.min(),
        eig.max()
    );
    assert!(eig.min() > 0.0);
    let counts = ekf.counts();
    println!("{counts:?}");
    assert_eq!(counts.divergences, 0);
    assert!(counts.downweighted < 1000, "{counts:?}");
    for (name, e) in ekf.estimate().iter() {
        let target = truth.get(name).unwrap();
        let (tol, _) = tolerance(name);
        println!("  {name}: {} ± {:.2e} (truth {target})", e.value, e.std);
        assert!(error(name, e.value, target) <= tol, "{name}");
    }
}
