//! Time allocation (trapezoid / triangle velocity profiles) and the refinement
//! of durations by `J + ρ ΣT` (Richter, Bry & Roy).

use nalgebra::Vector3;
use quadcart_planner::{EndConditions, PlanError, PlanRequest, hermite, plan, timing};

fn allocation_request(waypoints: Vec<Vector3<f64>>) -> PlanRequest {
    PlanRequest {
        waypoints,
        durations: None,
        max_speed: Some(2.0),
        max_acceleration: Some(1.0),
        ..PlanRequest::default()
    }
}

#[test]
fn allocation_follows_the_trapezoid_and_triangle_profiles() {
    // v = 2, a = 1: v²/a = 4 m is the shortest segment that reaches full speed.
    let request = allocation_request(vec![
        Vector3::zeros(),
        Vector3::new(10.0, 0.0, 0.0), // 10 m: trapezoid, 10/2 + 2/1 = 7 s
        Vector3::new(10.0, 1.0, 0.0), // 1 m: triangle, 2√(1/1) = 2 s
        Vector3::new(10.0, 1.0, 4.0), // 4 m: both, 4 s
        Vector3::new(13.0, 5.0, 4.0), // 5 m: trapezoid, 2.5 + 2 = 4.5 s
    ]);
    let durations = timing::allocate(&request).unwrap();
    let expected = [7.0, 2.0, 4.0, 4.5];
    for (d, e) in durations.iter().zip(expected) {
        assert!((d - e).abs() < 1e-12, "{d} vs {e}");
    }
    let t = plan(&request).unwrap();
    assert_eq!(t.durations(), &expected);
}

#[test]
fn allocation_rejects_missing_limits_and_zero_length_segments() {
    let mut request = allocation_request(vec![Vector3::zeros(), Vector3::x(), Vector3::x()]);
    assert!(matches!(
        timing::allocate(&request),
        Err(PlanError::InvalidInput { .. })
    ));
    assert!(matches!(
        plan(&request),
        Err(PlanError::InvalidInput { .. })
    ));
    request.waypoints.pop();
    request.max_speed = None;
    assert!(matches!(
        timing::allocate(&request),
        Err(PlanError::InvalidInput { .. })
    ));
    request.max_speed = Some(-1.0);
    assert!(matches!(
        timing::allocate(&request),
        Err(PlanError::InvalidInput { .. })
    ));
}

#[test]
fn refinement_finds_the_analytic_optimum_of_one_segment() {
    // One rest-to-rest unit step, k = 4: J(T) = 100800 / T⁷, so J + ρT is least at
    // T* = (7 · 100800 / ρ)^(1/8).
    let request = PlanRequest::new(vec![Vector3::zeros(), Vector3::x()], vec![1.0]);
    let penalty = 50.0;
    let solve = |t: &[f64]| hermite::solve(&request, t);
    let refined = timing::refine(&[1.0], penalty, &solve).unwrap();
    let optimum = (7.0 * 100_800.0 / penalty).powf(1.0 / 8.0);
    assert!(
        (refined[0] - optimum).abs() < 1e-4 * optimum,
        "{} vs {optimum}",
        refined[0]
    );
}

#[test]
fn refinement_never_increases_and_here_reduces_the_objective() {
    let mut request = allocation_request(vec![
        Vector3::zeros(),
        Vector3::new(2.0, 1.0, 0.0),
        Vector3::new(2.5, 3.0, 1.0),
        Vector3::new(6.0, 3.0, 1.5),
        Vector3::new(6.0, 0.0, 0.5),
    ]);
    let penalty = 10.0;
    let allocated = timing::allocate(&request).unwrap();
    let objective =
        |t: &[f64]| hermite::solve(&request, t).unwrap().cost() + penalty * t.iter().sum::<f64>();
    let solve = |t: &[f64]| hermite::solve(&request, t);
    let refined = timing::refine(&allocated, penalty, &solve).unwrap();
    let (before, after) = (objective(&allocated), objective(&refined));
    assert!(after < 0.9 * before, "{after} vs {before}");
    // Refining the refined durations again cannot make things worse.
    let again = timing::refine(&refined, penalty, &solve).unwrap();
    assert!(objective(&again) <= after);
    // At the optimum the gradient vanishes: ±1 % on any one duration does not help.
    for i in 0..refined.len() {
        for f in [0.99, 1.01] {
            let mut t = refined.clone();
            t[i] *= f;
            assert!(objective(&t) >= after * (1.0 - 1e-9), "segment {i} × {f}");
        }
    }
    // And through plan(): the same durations.
    request.time_penalty = Some(penalty);
    let planned = plan(&request).unwrap();
    for (a, b) in planned.durations().iter().zip(&refined) {
        assert!((a - b).abs() < 1e-12 * b);
    }
}

#[test]
fn refinement_keeps_durations_when_the_solver_fails_and_checks_its_input() {
    let mut request = PlanRequest::new(vec![Vector3::zeros(), Vector3::x()], vec![1.0]);
    request.derivative = 3;
    request.degree = 5;
    request.start = EndConditions::free(3);
    request.end = EndConditions::free(3);
    let solve = |t: &[f64]| hermite::solve(&request, t);
    assert!(matches!(
        timing::refine(&[1.0], 1.0, &solve),
        Err(PlanError::Singular { .. })
    ));
    let good = PlanRequest::new(vec![Vector3::zeros(), Vector3::x()], vec![1.0]);
    let solve = |t: &[f64]| hermite::solve(&good, t);
    assert!(matches!(
        timing::refine(&[1.0], 0.0, &solve),
        Err(PlanError::InvalidInput { .. })
    ));
    assert!(matches!(
        timing::refine(&[], 1.0, &solve),
        Err(PlanError::InvalidInput { .. })
    ));
    assert!(matches!(
        timing::refine(&[-1.0], 1.0, &solve),
        Err(PlanError::InvalidInput { .. })
    ));
}
