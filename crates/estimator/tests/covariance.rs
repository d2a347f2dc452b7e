//! The covariance stays exactly symmetric and positive definite over random
//! sequences of steps: any bounded, physically possible inputs, in every
//! phase (warm-up and tracking), motor model and cart mode, with frozen
//! parameters, through `update`, `predict` and `correct` alike, in `f64` and
//! in `f32`.

use nalgebra::{Cholesky, Vector3, Vector4};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use quadcart_core::{Real, Vehicle};
use quadcart_estimator::{CartKinematics, Covariance, EkfConfig, MotorModel, ParameterEkf};

/// One call to the filter.
#[derive(Debug, Clone, Copy)]
enum Call {
    Update,
    Predict,
    Correct,
}

/// One step's inputs, within what the Prometheus can do: body rates within
/// ±4 rad/s, a body-z specific force between free fall and 2 g, commands in
/// `[0, 1]`, steps of 1-10 ms, the cart anywhere on the ring at up to
/// 3 rad/s and 10 rad/s².
#[derive(Debug, Clone, Copy)]
struct Step {
    call: Call,
    gyro: Vector3<f64>,
    accel_z: f64,
    u_in: Vector4<f64>,
    dt: f64,
    cart: CartKinematics,
}

fn step() -> impl Strategy<Value = Step> {
    (
        prop_oneof![4 => Just(Call::Update), 1 => Just(Call::Predict), 1 => Just(Call::Correct)],
        proptest::array::uniform3(-4.0..4.0f64),
        0.0..2.0 * quadcart_core::GRAVITY,
        proptest::array::uniform4(0.0..=1.0f64),
        1e-3..1e-2f64,
        (-3.2..3.2f64, -3.0..3.0f64, -10.0..10.0f64),
    )
        .prop_map(
            |(call, gyro, accel_z, u_in, dt, (angle, rate, acceleration))| Step {
                call,
                gyro: gyro.into(),
                accel_z,
                u_in: u_in.into(),
                dt,
                cart: CartKinematics {
                    angle,
                    rate,
                    acceleration,
                },
            },
        )
}

/// The default configuration with the warm start off, short (tracking after
/// 0.1 s of data) or as by default, either motor model, cart-aware or not,
/// any parameters frozen, and the full check every 1-16 updates.
fn config() -> impl Strategy<Value = EkfConfig> {
    (
        prop_oneof![Just(0.0), Just(0.1), Just(2.0)],
        prop_oneof![Just(MotorModel::Exact), Just(MotorModel::Squared)],
        any::<bool>(),
        proptest::array::uniform8(prop::bool::weighted(0.2)),
        1..=16u32,
    )
        .prop_map(
            |(warm_up, motor_model, cart_aware, frozen, full_check_interval)| {
                let mut config = EkfConfig {
                    motor_model,
                    cart_aware,
                    frozen,
                    full_check_interval,
                    ..EkfConfig::default()
                };
                config.warm_start.duration = warm_up;
                config
            },
        )
}

/// Exactly symmetric and factorisable by Cholesky.
fn symmetric_positive_definite<S: Real>(p: &Covariance<S>) -> bool {
    *p == p.transpose() && Cholesky::new(*p).is_some()
}

/// Runs `steps` on a filter in the scalar `S` with `config`, the
/// covariance checked after each.
fn run<S: Real>(config: EkfConfig, steps: &[Step]) -> Result<(), TestCaseError> {
    let lit = S::lit;
    let mut ekf = ParameterEkf::new(&Vehicle::prometheus().cast::<S>(), config).unwrap();
    prop_assert!(symmetric_positive_definite(ekf.covariance()));
    for (k, s) in steps.iter().enumerate() {
        let cart = Some(s.cart.cast::<S>());
        let (gyro, accel_z, u_in, dt) =
            (s.gyro.map(lit), lit(s.accel_z), s.u_in.map(lit), lit(s.dt));
        let done = match s.call {
            Call::Update => ekf.update(&gyro, accel_z, &u_in, dt, cart).map(|_| ()),
            Call::Predict => ekf.predict(&u_in, dt, cart),
            Call::Correct => ekf.correct(&gyro, accel_z, cart).map(|_| ()),
        };
        prop_assert!(done.is_ok(), "step {k} {s:?}: {done:?}");
        prop_assert!(
            symmetric_positive_definite(ekf.covariance()),
            "step {k} {s:?}: {:?}",
            ekf.covariance().diagonal()
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn the_covariance_stays_symmetric_positive_definite(
        config in config(),
        steps in vec(step(), 1..600),
    ) {
        run::<f64>(config, &steps)?;
    }

    #[test]
    fn the_covariance_stays_symmetric_positive_definite_in_f32(
        config in config(),
        steps in vec(step(), 1..600),
    ) {
        run::<f32>(config, &steps)?;
    }
}
