//! Reading and identifying the real reference flight (`px4_real_quad.ulg`,
//! 33 s, 2.4 MB): the ULog parse of the topics quadcart reads, the whole
//! load onto the IMU clock, and `identify` (load, assessment, EKF over the
//! 25 s airborne window, checks), what `quadcart identify flight.ulg` does.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use quadcart_px4::load::TOPICS;
use quadcart_px4::{IdentifyOptions, LoadOptions, Px4Log, Ulog, identify};

fn bench(c: &mut Criterion) {
    let path = quadcart_test_support::reference("px4_real_quad.ulg");
    c.bench_function("px4/parse_real_quad_topics", |b| {
        b.iter(|| black_box(Ulog::read(&path, Some(&TOPICS)).unwrap()));
    });
    c.bench_function("px4/load_real_quad", |b| {
        b.iter(|| black_box(Px4Log::read(&path, &LoadOptions::default()).unwrap()));
    });
    c.bench_function("px4/identify_real_quad", |b| {
        b.iter(|| black_box(identify(&path, &IdentifyOptions::default()).unwrap()));
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
