//! Corridor QP benchmarks (issue #19 targets: sampled `n_c = 10` on every segment,
//! a whole `plan` call with a fresh planner in at most 1.5 ms for 19 segments and
//! 10 ms for 99). The instrumented solve printed first gives the active-set
//! presolve's Clarabel solves, the rows of the last one and the iterations in all.
//!
//! Random unit steps, 1 s segments, degree 7, minimum snap, zero end
//! derivatives, width 0.1 m. Each size is measured as a whole plan
//! (`plan`: validation, building and solving), building alone
//! (`CorridorQp::build`) and solving a prebuilt problem alone (`CorridorPlanner::solve`:
//! updating the planner's kept Clarabel solver, iterations, assembling the
//! trajectory), and once more with a fresh solver (`solve_cold`: Clarabel's setup,
//! AMD ordering and symbolic factorisation on every solve, as for a first plan),
//! and with a fresh solver and every corridor row from the start
//! (`solve_cold_all_rows`: without the active-set presolve). The last case, a
//! 0.3 m corridor, has few active rows.
//!
//! Run with `cargo bench -p quadcart-planner --bench corridor -- --warm-up-time 1 --measurement-time 5`.

// Each bench uses one of the shared problem generators.
#[allow(dead_code)]
#[path = "../tests/problems.rs"]
mod problems;

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use quadcart_planner::corridor::{CorridorPlanner, CorridorQp, QpSettings};
use quadcart_planner::{CorridorMode, PlanRequest, plan};

/// `m` random unit steps, 1 s segments, a corridor of `width` on every segment.
fn request(m: usize, mode: CorridorMode, width: f64) -> PlanRequest {
    let mut request = problems::unit_steps(m, 2024);
    request.corridor = Some(vec![width; m]);
    request.corridor_mode = mode;
    request.corridor_samples = 10;
    request
}

fn corridor(c: &mut Criterion) {
    let cases = [
        ("sampled", CorridorMode::Sampled, 19),
        ("sampled", CorridorMode::Sampled, 99),
        ("guaranteed", CorridorMode::Guaranteed, 19),
        ("sampled-wide", CorridorMode::Sampled, 99),
    ];
    for (name, mode, m) in cases {
        let width = if name == "sampled-wide" { 0.3 } else { 0.1 };
        let req = request(m, mode, width);
        let durations = vec![1.0; m];
        let Ok(qp) = CorridorQp::build(&req, &durations) else {
            eprintln!("corridor/{name}/{m}: the problem does not build");
            continue;
        };
        // One instrumented solve: Clarabel's setup vs iterations.
        if let Ok((trajectory, stats)) = qp.solve_with(&QpSettings::default()) {
            let (p, a) = qp.nonzeros();
            eprintln!(
                "corridor/{name}/{m}: {} unknowns, {} rows ({} inequalities), nnz(P) = {p}, nnz(A) = {a}; \
                 {} Clarabel solves, the last with {} inequalities and KKT nnz {:?}; {} iterations in all, \
                 Clarabel setup {:.3} ms, iterations {:.3} ms; cost {:.6e}, dense-grid violation {:.2e} m",
                qp.variables(),
                qp.equalities() + qp.inequalities(),
                qp.inequalities(),
                stats.solves,
                stats.rows,
                stats.kkt_nonzeros,
                stats.iterations,
                stats.setup_seconds * 1e3,
                stats.iterate_seconds * 1e3,
                trajectory.cost(),
                trajectory.max_corridor_violation(1000),
            );
        }
        let mut group = c.benchmark_group(format!("corridor/{name}"));
        group.bench_with_input(BenchmarkId::new("plan", m), &req, |b, req| {
            b.iter(|| plan(black_box(req)));
        });
        group.bench_with_input(BenchmarkId::new("build", m), &req, |b, req| {
            b.iter(|| CorridorQp::build(black_box(req), black_box(&durations)));
        });
        let mut planner = CorridorPlanner::new();
        let settings = QpSettings::default();
        group.bench_with_input(BenchmarkId::new("solve", m), &qp, |b, qp| {
            b.iter(|| planner.solve(black_box(qp), &settings, None));
        });
        // A fresh solver every time: Clarabel's setup (KKT assembly, AMD ordering,
        // symbolic factorisation) on every solve.
        group.bench_with_input(BenchmarkId::new("solve_cold", m), &qp, |b, qp| {
            b.iter(|| black_box(qp).solve_with(&settings));
        });
        let all_rows = QpSettings {
            active_set: false,
            ..settings
        };
        group.bench_with_input(BenchmarkId::new("solve_cold_all_rows", m), &qp, |b, qp| {
            b.iter(|| black_box(qp).solve_with(&all_rows));
        });
        group.finish();
    }
}

criterion_group!(benches, corridor);
criterion_main!(benches);
