//! One filter step, `update` = `predict` + `correct`, on the Prometheus, fed
//! with samples from the model itself (with IMU-like noise) under a rate
//! damper and doublets, so that the filter runs as in flight (nothing
//! downweighted). The filter is past its warm start (tracking) unless the
//! bench's name says `warm_up`, which measures a step while the warm start's
//! nine candidate fits collect data.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use nalgebra::{Vector3, Vector4};
use quadcart_core::Vehicle;
use quadcart_core::dynamics::Dynamics;
use quadcart_estimator::model::Model;
use quadcart_estimator::{CartKinematics, EkfConfig, ParameterEkf, Parameters, StateVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

const DT: f64 = 1.0 / 222.0;

/// Generates samples from the filter's model started at the truth (state
/// only: no covariance).
struct Source {
    model: Model,
    x: StateVector,
    trim: Vector4<f64>,
    rng: ChaCha8Rng,
    k: u64,
    moving: bool,
}

impl Source {
    fn new(vehicle: &Vehicle, config: EkfConfig, moving: bool) -> Self {
        Self {
            model: *ParameterEkf::new(vehicle, config).unwrap().model(),
            x: *ParameterEkf::new(vehicle, config).unwrap().state(),
            trim: Dynamics::new(*vehicle).hover_command(0.0).unwrap(),
            rng: ChaCha8Rng::seed_from_u64(1),
            k: 0,
            moving,
        }
    }

    fn next(&mut self) -> (Vector3<f64>, f64, Vector4<f64>, Option<CartKinematics>) {
        self.k += 1;
        let w = Vector3::new(self.x[0], self.x[1], self.x[2]);
        let phase = (self.k / 60) % 3;
        let sign = if (self.k / 30).is_multiple_of(2) {
            0.03
        } else {
            -0.03
        };
        let mut cmd = -0.02 * w;
        cmd[phase as usize] += sign;
        // Roll: left (0, 3) vs right (1, 2); pitch: front (0, 1) vs rear; yaw: d = [1, -1, 1, -1].
        let u = self.trim
            + Vector4::new(
                cmd.x - cmd.y + cmd.z,
                -cmd.x - cmd.y - cmd.z,
                -cmd.x + cmd.y + cmd.z,
                cmd.x + cmd.y - cmd.z,
            );
        // Moving: a sweep of ±0.5 rad at 1 rad/s (rate and acceleration too).
        let t = self.k as f64 * DT;
        let cart = if self.moving {
            CartKinematics {
                angle: 0.5 * (2.0 * t).sin(),
                rate: (2.0 * t).cos(),
                acceleration: -2.0 * (2.0 * t).sin(),
            }
        } else {
            CartKinematics::default()
        };
        let corr = self.model.correction(&cart);
        self.x = self.model.transition(&self.x, &u, DT, &corr).0;
        let z = self.model.measurement(&self.x, &corr).predicted;
        let mut n = || -> f64 { StandardNormal.sample(&mut self.rng) };
        let gyro = Vector3::new(z.x + 2.2e-3 * n(), z.y + 2.2e-3 * n(), z.z + 2.2e-3 * n());
        (gyro, z.w + 0.03 * n(), u, Some(cart))
    }
}

fn bench(c: &mut Criterion) {
    let vehicle = Vehicle::prometheus();
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let guess = Parameters {
        max_thrust_over_ixx: truth.max_thrust_over_ixx * 0.7,
        max_torque_over_izz: truth.max_torque_over_izz * 1.5,
        motor_time_constant: truth.motor_time_constant * 0.6,
        ..truth
    };
    let mut group = c.benchmark_group("ekf");
    for (name, config, moving, warm) in [
        ("update", EkfConfig::default(), false, false),
        ("update_warm_up", EkfConfig::default(), false, true),
        (
            "update_cart_aware_moving",
            EkfConfig {
                cart_aware: true,
                ..EkfConfig::default()
            },
            true,
            false,
        ),
        (
            "update_squared_motor_model",
            EkfConfig {
                motor_model: quadcart_estimator::MotorModel::Squared,
                ..EkfConfig::default()
            },
            false,
            false,
        ),
    ] {
        let mut source = Source::new(&vehicle, config, moving);
        let config = if warm {
            // A warm start that never ends: every step feeds the nine fits.
            let mut c = config;
            c.warm_start.duration = 1e9;
            c
        } else {
            config
        };
        let mut ekf = ParameterEkf::with_initial(&vehicle, config, &guess).unwrap();
        // Past the warm start (or well into it).
        for _ in 0..2000 {
            let (gyro, accel, u, cart) = source.next();
            ekf.update(&gyro, accel, &u, DT, cart).unwrap();
        }
        group.bench_function(name, |b| {
            b.iter_batched(
                || source.next(),
                |(gyro, accel, u, cart)| {
                    black_box(
                        ekf.update(
                            black_box(&gyro),
                            black_box(accel),
                            black_box(&u),
                            black_box(DT),
                            cart,
                        )
                        .unwrap(),
                    )
                },
                BatchSize::SmallInput,
            );
        });
        let counts = ekf.counts();
        println!(
            "{name}: {} updates ({} warming up), {} downweighted, {} bounded, {} diverged; |ω| of the source {:.3} rad/s",
            counts.updates,
            counts.warm_up,
            counts.downweighted,
            counts.bounded,
            counts.divergences,
            Vector3::new(source.x[0], source.x[1], source.x[2]).norm()
        );
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
