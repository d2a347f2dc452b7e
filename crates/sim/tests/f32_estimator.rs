//! The estimator in single precision over the default mission (issue 17,
//! item 3): the default scenario is flown once in `f64`; what its filter was
//! fed at every IMU tick (the gyro and body-z accelerometer sample, the
//! command held over the interval that just ended, the cart's motion) is
//! taken from the recorded flight and fed again to a `ParameterEkf<f64>` and
//! a `ParameterEkf<f32>`. The `f64` replay reproduces the runner's estimates
//! bit for bit at every sample (so the replay is faithful); the `f32` one
//! ends within half a standard deviation (the `f64` filter's own) of it for
//! every parameter.

use nalgebra::{Vector3, Vector4};
use quadcart_core::Real;
use quadcart_core::cart::CartKinematics;
use quadcart_estimator::{EkfConfig, ParameterEkf, Parameters};
use quadcart_sim::{Flight, Scenario, Simulation};

/// One IMU tick's input to the filter.
#[derive(Debug, Clone, Copy)]
struct Tick {
    gyro: Vector3<f64>,
    accel_z: f64,
    /// The command held over the interval that ended at this tick; the
    /// settled motor state for the first tick.
    u_in: Vector4<f64>,
    /// Since the previous tick, s (`None` for the first).
    dt: Option<f64>,
    cart: CartKinematics,
}

/// What the runner's filter was fed at each tick. With the IMU at the
/// controller's rate (the default) every recorded sample is an IMU tick:
/// sensing comes first, so its IMU sample is the one just taken, its command
/// the one the previous controller tick issued, and its cart motion the one
/// the IMU saw.
fn ticks(flight: &Flight) -> Vec<Tick> {
    let s = &flight.samples;
    (0..s.len())
        .map(|k| Tick {
            gyro: s[k].imu.gyro,
            accel_z: s[k].imu.accel.z,
            u_in: if k == 0 {
                s[0].state.motor
            } else {
                s[k - 1].command.u_in
            },
            dt: (k > 0).then(|| s[k].imu.time - s[k - 1].imu.time),
            cart: s[k].cart,
        })
        .collect()
}

/// Feeds `ticks` to a filter in the scalar `S`; `after` sees it after each.
fn replay<S: Real>(
    model: &quadcart_core::Vehicle,
    config: &EkfConfig,
    initial: &Parameters,
    ticks: &[Tick],
    mut after: impl FnMut(usize, &ParameterEkf<S>),
) -> ParameterEkf<S> {
    let lit = S::lit;
    let mut ekf =
        ParameterEkf::with_initial(&model.cast::<S>(), *config, &initial.map(lit)).unwrap();
    for (k, t) in ticks.iter().enumerate() {
        let (gyro, accel_z, u_in) = (t.gyro.map(lit), lit(t.accel_z), t.u_in.map(lit));
        let cart = Some(t.cart.cast::<S>());
        let r = match t.dt {
            None => ekf.start(&gyro, accel_z, &u_in, cart),
            Some(dt) => ekf.update(&gyro, accel_z, &u_in, lit(dt), cart),
        };
        assert!(r.is_ok(), "tick {k}: {r:?}");
        after(k, &ekf);
    }
    ekf
}

#[test]
fn over_the_default_mission_the_f32_estimator_ends_within_half_a_sigma_of_f64() {
    let scenario = Scenario::default_mission().unwrap();
    assert_eq!(
        scenario.rates.imu, scenario.rates.control,
        "the replay reads the filter's inputs from the samples of the controller ticks"
    );
    let sim = Simulation::new(&scenario).unwrap();
    let (config, initial) = sim.estimator_setup().unwrap();
    let (flight, summary) = sim.run().unwrap();
    let ticks = ticks(&flight);

    let wide = replay::<f64>(sim.model(), &config, &initial, &ticks, |k, ekf| {
        let recorded = &flight.samples[k];
        assert_eq!(
            ekf.estimate_arrays(),
            (recorded.estimate, recorded.estimate_std),
            "tick {k}: the f64 replay is not the runner's filter"
        );
        assert_eq!(ekf.nis(), recorded.nis, "tick {k}");
    });
    let narrow = replay::<f32>(sim.model(), &config, &initial, &ticks, |_, _| {});
    assert_eq!(narrow.counts().divergences, 0);
    assert_eq!(narrow.counts().warm_up, wide.counts().warm_up);

    let mut worst = 0.0_f64;
    for ((name, w), (_, n)) in wide.estimate().iter().zip(narrow.estimate().iter()) {
        assert_eq!(summary.parameters[name].estimate, w.value, "{name}");
        let z = (f64::from(n.value) - w.value) / w.std;
        println!(
            "  {name:22} f64 {:.7e} ± {:.2e}, f32 {:.7e} ± {:.2e}: {z:+.4}σ",
            w.value, w.std, n.value, n.std
        );
        assert!(
            z.abs() <= 0.5,
            "{name}: the f32 estimate is {z:+.3}σ from f64"
        );
        worst = worst.max(z.abs());
    }
    println!(
        "{} ticks; worst |f32 − f64| / σ_f64 = {worst:.4}",
        ticks.len()
    );
}
