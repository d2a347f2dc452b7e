//! The whole closed loop (physics at 1 kHz, IMU, EKF, controller and
//! allocation at 222 Hz) without logging: 10 s of the default mission.
//! The real-time factor is 10 s over the time per iteration.
#![allow(missing_docs, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use quadcart_sim::{Scenario, Simulation};

fn closed_loop(c: &mut Criterion) {
    let scenario = Scenario {
        duration: Some(10.0),
        ..Scenario::default_mission().expect("the embedded scenario parses")
    };
    let sim = Simulation::new(&scenario).expect("the default scenario is valid");
    let mut group = c.benchmark_group("closed_loop");
    group.sample_size(20);
    group.bench_function("default_mission_10s", |b| {
        b.iter(|| sim.run().expect("the default mission flies"));
    });
    group.finish();
}

criterion_group!(benches, closed_loop);
criterion_main!(benches);
