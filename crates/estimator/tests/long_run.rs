//! A long run: 10⁶ steps (75 minutes at 222 Hz) on noisy simulated data keep
//! the covariance symmetric positive definite, in `f64` and in `f32`.

use nalgebra::SMatrix;
use quadcart_core::{Real, Vehicle};
use quadcart_estimator::{Covariance, EstimatorError, ParameterEkf, Parameters};

use crate::consistency::random_guesses;
use crate::sim::{FlightSpec, Simulator, config, error, tolerance};

/// Steps of the long runs.
const STEPS: u64 = 1_000_000;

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
    for k in 1..STEPS {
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
    assert_final(&ekf, &truth);
}

/// What one look at an `f32` covariance found.
#[derive(Debug, Clone, Copy)]
struct Spd {
    /// `max |Pᵢⱼ − Pⱼᵢ|`.
    asymmetry: f32,
    /// The smallest diagonal element.
    min_variance: f32,
    /// The smallest eigenvalue, computed in `f64` from the `f32` entries
    /// (exactly widened, so it is the `f32` matrix's own).
    min_eigenvalue: f64,
    /// The smallest eigenvalue of its correlation matrix.
    min_correlation_eigenvalue: f64,
    /// Whether the Cholesky factorisation in `f32` succeeds.
    cholesky: bool,
}

fn inspect(p: &Covariance<f32>) -> Spd {
    let wide: SMatrix<f64, 15, 15> = p.map(f64::from);
    let d = wide.diagonal().map(f64::sqrt);
    let correlation = SMatrix::<f64, 15, 15>::from_fn(|i, j| wide[(i, j)] / (d[i] * d[j]));
    Spd {
        asymmetry: (p - p.transpose()).amax(),
        min_variance: p.diagonal().min(),
        min_eigenvalue: wide.symmetric_eigen().eigenvalues.min(),
        min_correlation_eigenvalue: correlation.symmetric_eigen().eigenvalues.min(),
        cholesky: p.cholesky().is_some(),
    }
}

/// The same test in single precision, from the warm-up on, with the
/// covariance inspected every 10 000 steps: symmetric bit for bit, positive
/// variances, `f32` Cholesky, the smallest eigenvalue (of the `f32` matrix,
/// computed in `f64`) positive. Without the precision floor on the motor noise
/// (see the module docs of `ekf`) the first Cholesky check of the warm-up
/// fails.
#[test]
fn a_million_f32_steps_keep_the_covariance_symmetric_positive_definite() {
    let vehicle = Vehicle::prometheus();
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let mut sim = Simulator::new(&vehicle, &FlightSpec::new(78), 1);
    let guess = random_guesses(&truth, 78).map(f32::lit);
    let mut ekf = ParameterEkf::with_initial(&vehicle.cast::<f32>(), config(), &guess).unwrap();
    let first = sim.next_sample();
    ekf.set_rates_and_motors(&first.gyro.cast(), &first.u_in.cast())
        .unwrap();
    let dt = f32::lit(1.0 / crate::sim::RATE);
    let mut worst = inspect(ekf.covariance());
    for k in 1..STEPS {
        let s = sim.next_sample();
        let r = ekf.update(
            &s.gyro.cast(),
            f32::lit(s.accel_z),
            &s.u_in.cast(),
            dt,
            None,
        );
        assert!(r.is_ok(), "step {k}: {r:?}");
        if k % 10_000 == 0 || k == STEPS - 1 {
            let spd = inspect(ekf.covariance());
            assert_eq!(spd.asymmetry, 0.0, "symmetric at step {k}");
            assert!(spd.min_variance > 0.0, "step {k}: {spd:?}");
            assert!(spd.cholesky, "step {k}: {spd:?}");
            assert!(spd.min_eigenvalue > 0.0, "step {k}: {spd:?}");
            assert_eq!(ekf.check_covariance(), Ok(()), "step {k}");
            worst = Spd {
                asymmetry: worst.asymmetry.max(spd.asymmetry),
                min_variance: worst.min_variance.min(spd.min_variance),
                min_eigenvalue: worst.min_eigenvalue.min(spd.min_eigenvalue),
                min_correlation_eigenvalue: worst
                    .min_correlation_eigenvalue
                    .min(spd.min_correlation_eigenvalue),
                cholesky: worst.cholesky && spd.cholesky,
            };
        }
    }
    println!("f32, over 10⁶ steps (every 10 000): {worst:?}");
    assert_final(&ekf, &truth);
}

/// A long run's end: no divergence, few down-weighted samples, every
/// estimate within its tolerance of the truth.
fn assert_final<S: Real>(ekf: &ParameterEkf<S>, truth: &Parameters) {
    let counts = ekf.counts();
    println!("{counts:?}");
    assert_eq!(counts.divergences, 0);
    assert!(counts.downweighted < 1000, "{counts:?}");
    for (name, e) in ekf.estimate().iter() {
        let target = truth.get(name).unwrap();
        let (tol, _) = tolerance(name);
        println!(
            "  {name}: {:?} ± {:.2e} (truth {target})",
            e.value,
            e.std.to_f64()
        );
        assert!(error(name, e.value.to_f64(), target) <= tol, "{name}");
    }
}
