//! A Monte-Carlo campaign of the default mission (summaries only): 16 runs
//! with the perturbations of `docs/sweeps.md`'s example, on 1 and on 2
//! worker threads. Flights per minute are `16 × 60 s` over the time per
//! iteration; the parallel efficiency is the 2-worker rate over twice the
//! 1-worker rate.
#![allow(missing_docs, clippy::expect_used)]

use std::sync::atomic::AtomicBool;

use criterion::{Criterion, criterion_group, criterion_main};
use quadcart_sim::Scenario;
use quadcart_sim::sweep::Campaign;

const RUNS: usize = 16;

fn campaign() -> Campaign {
    let text = format!(
        "{}\n{}",
        quadcart_sim::scenario::DEFAULT_SCENARIO,
        r#"
[sweep]
runs = 16
seed = 7
[sweep.perturb]
"controller.model_error.mass" = { uniform = [0.9, 1.1] }
"controller.model_error.centre_of_mass" = { normal = [[0, 0, 0], [0.002, 0.002, 0.0]] }
"imu.gyro_noise_density" = { uniform = [1e-4, 5e-4] }
"estimator.initial_scale.motor_time_constant" = { log_uniform = [0.5, 2.0] }
"#
    );
    let scenario = Scenario::from_toml_str(&text, "<bench>").expect("the campaign parses");
    Campaign::new(&scenario, None).expect("the campaign is valid")
}

fn sweep(c: &mut Criterion) {
    let campaign = campaign();
    let indices: Vec<usize> = (0..RUNS).collect();
    let stop = AtomicBool::new(false);
    let mut group = c.benchmark_group("sweep_default_mission_16_runs");
    group.sample_size(10);
    for workers in [1, 2] {
        group.bench_function(format!("{workers}_workers"), |b| {
            b.iter(|| campaign.run(&indices, workers, &stop, |_| {}));
        });
    }
    group.finish();
}

criterion_group!(benches, sweep);
criterion_main!(benches);
