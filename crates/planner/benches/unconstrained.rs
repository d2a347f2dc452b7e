//! The banded unconstrained solve (`hermite::solve`): random unit steps, 1 s
//! segments, degree 7, minimum snap, at rest at both ends, for 4 to 100 000
//! segments. Targets (issue 19): ≤ 0.6 µs for 4 segments, ≤ 2 µs for 19,
//! ≤ 10 µs for 99, and linear growth to 100 000 (issue 3's ≤ 2 / 8 / 40 µs and
//! 1 µs per segment are met); `docs/benchmarks.md` has the figures.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

// Each bench uses one of the shared problem generators.
#[allow(dead_code)]
#[path = "../tests/problems.rs"]
mod problems;

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use quadcart_planner::hermite;

fn unconstrained(c: &mut Criterion) {
    let mut group = c.benchmark_group("unconstrained");
    for m in [4usize, 19, 99, 999, 10_000, 100_000] {
        let request = problems::random_walk(m, 2024);
        let durations = request.durations.clone().unwrap();
        group.throughput(Throughput::Elements(m as u64));
        if m >= 10_000 {
            group.sample_size(20);
        } else {
            group.sample_size(100);
        }
        group.bench_with_input(BenchmarkId::new("segments", m), &request, |b, request| {
            b.iter(|| hermite::solve(black_box(request), black_box(&durations)).unwrap());
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_secs(1));
    targets = unconstrained
}
criterion_main!(benches);
