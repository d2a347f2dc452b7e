//! Random planning problems shared by the tests and the benches (which include
//! this file with `#[path]`): seeded, so every run sees the same waypoints.

use nalgebra::Vector3;
use quadcart_planner::PlanRequest;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A step with each coordinate uniform in `[-1, 1)`.
fn uniform_step(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    )
}

/// `m` steps with uniform coordinates from the origin, 1 s segments.
pub fn random_walk(m: usize, seed: u64) -> PlanRequest {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    walk(m, || uniform_step(&mut rng))
}

/// `m` steps of unit length in uniformly random directions from the origin,
/// 1 s segments.
pub fn unit_steps(m: usize, seed: u64) -> PlanRequest {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    walk(m, || {
        loop {
            let v = uniform_step(&mut rng);
            if v.norm() > 0.1 && v.norm() <= 1.0 {
                break v.normalize();
            }
        }
    })
}

fn walk(m: usize, mut step: impl FnMut() -> Vector3<f64>) -> PlanRequest {
    let mut p = Vector3::zeros();
    let mut waypoints = vec![p];
    for _ in 0..m {
        p += step();
        waypoints.push(p);
    }
    PlanRequest::new(waypoints, vec![1.0; m])
}
