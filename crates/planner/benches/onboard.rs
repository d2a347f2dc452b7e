//! One evaluation of the onboard reference (`Reference::evaluate`, position
//! through snap and yaw through its second derivative) against the planner's
//! `Trajectory::derivatives::<5>` with `yaw_derivatives::<3>`: 19 random unit
//! steps of 1 s with yaw, degree 7 (the default) and 15 (the highest), in a
//! reference of 32 segments, at times cycling through the trajectory.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

// Each bench uses one of the shared problem generators.
#[allow(dead_code)]
#[path = "../tests/problems.rs"]
mod problems;

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use quadcart_planner::plan;

/// Evaluation times: 1000 points spread over the trajectory (not on knots).
fn times(duration: f64) -> Vec<f64> {
    (0..1000)
        .map(|k| duration * (f64::from(k) + 0.37) / 1000.0)
        .collect()
}

fn onboard(c: &mut Criterion) {
    let mut group = c.benchmark_group("onboard_reference");
    for degree in [7usize, 15] {
        let mut request = problems::random_walk(19, 2024);
        request.degree = degree;
        request.yaw = Some((0..20).map(|i| 0.3 * f64::from(i)).collect());
        let trajectory = plan(&request).unwrap();
        let reference = trajectory.to_onboard::<32>().unwrap();
        let times = times(trajectory.duration());
        group.bench_with_input(BenchmarkId::new("evaluate", degree), &times, |b, times| {
            let mut k = 0;
            b.iter(|| {
                k = (k + 1) % times.len();
                reference.evaluate(black_box(times[k])).unwrap()
            });
        });
        group.bench_with_input(BenchmarkId::new("planner", degree), &times, |b, times| {
            let mut k = 0;
            b.iter(|| {
                k = (k + 1) % times.len();
                let t = black_box(times[k]);
                (
                    trajectory.derivatives::<5>(t).unwrap(),
                    trajectory.yaw_derivatives::<3>(t).unwrap(),
                )
            });
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_secs(1));
    targets = onboard
}
criterion_main!(benches);
