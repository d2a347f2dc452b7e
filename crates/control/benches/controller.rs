//! One `Controller::track` step (model evaluation at the moving cart, the
//! flatness feed-forward, the attitude law, the allocation and the lag lead)
//! at a generic tilted, rotating state with the cart moving, and the
//! allocation alone, saturating.
#![allow(missing_docs, clippy::unwrap_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Vector3, Vector4};
use quadcart_control::{Allocator, Controller, ControllerConfig, Observation};
use quadcart_core::cart::CartKinematics;
use quadcart_core::flatness::FlatOutput;
use quadcart_core::{Quaternion, Vehicle};

fn bench(c: &mut Criterion) {
    let vehicle = Vehicle::prometheus();
    let mut controller = Controller::new(&vehicle, ControllerConfig::default()).unwrap();
    let obs = Observation {
        position: Vector3::new(0.3, -0.2, 1.1),
        velocity: Vector3::new(1.2, 0.4, -0.1),
        attitude: Quaternion::from_euler_zyx(0.15, -0.1, 0.7),
        omega: Vector3::new(0.3, -0.2, 0.1),
    };
    let reference = FlatOutput {
        position: Vector3::new(0.32, -0.19, 1.08),
        velocity: Vector3::new(1.25, 0.35, -0.05),
        acceleration: Vector3::new(-1.0, 2.0, 0.3),
        jerk: Vector3::new(0.5, -1.0, 0.1),
        snap: Vector3::new(-2.0, 1.0, 0.0),
        yaw: 0.68,
        yaw_rate: 0.2,
        yaw_acceleration: -0.1,
    };
    let cart = CartKinematics {
        angle: 0.9,
        rate: 1.57,
        acceleration: 0.5,
    };
    let dt = 1.0 / 222.0;
    c.bench_function("track step (cart moving)", |b| {
        b.iter(|| {
            controller
                .track(black_box(&obs), black_box(&reference), black_box(&cart), dt)
                .unwrap()
        });
    });
    let allocator = Allocator::new(&vehicle, 0.9).unwrap();
    let wrench = Vector4::new(30.0, 2.5, -1.5, 0.8);
    c.bench_function("allocate (saturating)", |b| {
        b.iter(|| allocator.allocate(black_box(&wrench)).unwrap());
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
