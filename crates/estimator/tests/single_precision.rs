//! The filter in `f32` against the same filter in `f64`, on the same noisy
//! simulated flights: every parameter's final `f32` estimate lies within half
//! a standard deviation (the `f64` filter's own) of the `f64` estimate, in
//! every mode, and the `f32` filter never diverges.

use nalgebra::{Vector3, Vector4};
use quadcart_core::cart::CartKinematics;
use quadcart_core::{Real, Vehicle};
use quadcart_estimator::{EkfConfig, MotorModel, ParameterEkf, Parameters};

use crate::consistency::random_guesses;
use crate::sim::{Flight, FlightSpec, config, fly};

/// The filter in the scalar `S` over `flight` (the convention of
/// `quadcart_estimator::identify`: the first sample starts the filter, every
/// later one is an update over the interval that ends at it).
fn replay<S: Real>(
    flight: &Flight,
    vehicle: &Vehicle,
    config: &EkfConfig,
    initial: &Parameters,
) -> ParameterEkf<S> {
    let lit = S::lit;
    let mut ekf =
        ParameterEkf::with_initial(&vehicle.cast::<S>(), *config, &initial.map(lit)).unwrap();
    for k in 0..flight.t.len() {
        let cart = config.cart_aware.then(|| CartKinematics {
            angle: lit(flight.cart_angle[k]),
            rate: lit(flight.cart_rate[k]),
            acceleration: lit(flight.cart_acceleration[k]),
        });
        let gyro = Vector3::from(flight.gyro[k]).map(lit);
        let accel_z = lit(flight.accel_z[k]);
        let u = Vector4::from(flight.u_in[k]).map(lit);
        let r = if k == 0 {
            ekf.start(&gyro, accel_z, &u, cart)
        } else {
            ekf.update(&gyro, accel_z, &u, lit(flight.t[k] - flight.t[k - 1]), cart)
        };
        assert!(r.is_ok(), "sample {k}: {r:?}");
    }
    ekf
}

/// The largest `|f32 − f64| / σ_f64` over the parameters of `flight`, after
/// checking that both filters ran the same phases without a divergence.
fn worst_disagreement(label: &str, flight: &Flight, config: &EkfConfig, seed: u64) -> f64 {
    let vehicle = Vehicle::prometheus();
    let guess = random_guesses(&Parameters::from_vehicle(&vehicle, 0.0), seed);
    let wide = replay::<f64>(flight, &vehicle, config, &guess);
    let narrow = replay::<f32>(flight, &vehicle, config, &guess);
    assert_eq!(narrow.counts().divergences, 0, "{label}");
    assert_eq!(narrow.counts().warm_up, wide.counts().warm_up, "{label}");
    let (narrow, wide) = (narrow.estimate(), wide.estimate());
    let mut worst = 0.0_f64;
    for ((name, w), (_, n)) in wide.iter().zip(narrow.iter()) {
        let z = (f64::from(n.value) - w.value) / w.std;
        println!(
            "  {label:24} {name:22} f64 {:.6e} ± {:.1e}, f32 {:.6e} ± {:.1e}: {z:+.3}σ",
            w.value, w.std, n.value, n.std
        );
        assert!(z.is_finite(), "{label} {name}");
        worst = worst.max(z.abs());
    }
    worst
}

#[test]
fn f32_ends_within_half_a_sigma_of_f64_in_every_mode() {
    let vehicle = Vehicle::prometheus();
    let cart_aware = EkfConfig {
        cart_aware: true,
        ..config()
    };
    let squared = EkfConfig {
        motor_model: MotorModel::Squared,
        ..config()
    };
    let frozen = EkfConfig {
        frozen: EkfConfig::frozen_from_names(&["motor_time_constant", "max_torque_over_izz"])
            .unwrap(),
        ..config()
    };
    let cases = [
        ("default", FlightSpec::new(11), config()),
        ("default, seed 12", FlightSpec::new(12), config()),
        ("cart-aware, sweeping", FlightSpec::sweeping(13), cart_aware),
        ("squared motor model", FlightSpec::new(14), squared),
        ("frozen τ and torque", FlightSpec::new(15), frozen),
    ];
    let mut worst = 0.0_f64;
    for (label, spec, config) in cases {
        let flight = fly(&vehicle, &spec);
        worst = worst.max(worst_disagreement(label, &flight, &config, spec.seed));
    }
    println!("worst |f32 − f64| / σ: {worst:.3}");
    assert!(worst <= 0.5, "{worst}σ");
}
