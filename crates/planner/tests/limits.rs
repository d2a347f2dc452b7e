//! The documented bounds of one plan (`docs/limits.md`) and stopping a plan
//! from outside ([`Stop`]).

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Vector3;
use quadcart_core::Vehicle;
use quadcart_core::cart::CartProfile;
use quadcart_planner::corridor::CorridorPlanner;
use quadcart_planner::feasibility::{FeasibilityLimits, MAX_SAMPLES, check_samples_per_segment};
use quadcart_planner::{
    CorridorMode, MAX_COORDINATE, MAX_CORRIDOR_POINTS, MAX_CORRIDOR_SAMPLES,
    MAX_REFINED_CORRIDOR_WORK, MAX_SEGMENTS, MIN_CORRIDOR_WIDTH, Method, PlanError, PlanRequest,
    Stop, plan, plan_until,
};

/// A zig-zag of `m` unit segments in 1 s each, with a 0.3 m corridor on each.
fn zigzag(m: usize, corridor_samples: usize) -> PlanRequest {
    let waypoints = (0..=m)
        .map(|i| Vector3::new(i as f64, (i % 2) as f64, 0.0))
        .collect();
    let mut request = PlanRequest::new(waypoints, vec![1.0; m]);
    request.corridor = Some(vec![0.3; m]);
    request.corridor_samples = corridor_samples;
    request
}

fn field_of(result: Result<impl std::fmt::Debug, PlanError>) -> String {
    match result {
        Err(PlanError::InvalidInput { field, .. }) => field,
        other => panic!("expected an invalid input, got {other:?}"),
    }
}

#[test]
fn the_number_of_segments_is_bounded() {
    let line = |n: usize| (0..n).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
    let at_bound = PlanRequest::new(line(MAX_SEGMENTS + 1), vec![1.0; MAX_SEGMENTS]);
    assert!(at_bound.validate().is_ok());
    let beyond = PlanRequest::new(line(MAX_SEGMENTS + 2), vec![1.0; MAX_SEGMENTS + 1]);
    assert_eq!(field_of(plan(&beyond)), "waypoints");
}

#[test]
fn corridor_points_are_bounded_in_both_modes() {
    // At the bound: 50 segments × 1000 samples.
    assert!(zigzag(50, 1000).validate().is_ok());
    let sampled = zigzag(51, 1000);
    let error = plan(&sampled).unwrap_err().to_string();
    assert!(
        error.starts_with("`corridor_samples`: 51 corridor segments × 1000"),
        "{error}"
    );
    assert!(error.contains(&MAX_CORRIDOR_POINTS.to_string()), "{error}");
    // Guaranteed: degree + 1 = 8 control points per segment.
    let mut guaranteed = zigzag(MAX_CORRIDOR_POINTS / 8 + 1, 10);
    guaranteed.corridor_mode = CorridorMode::Guaranteed;
    assert_eq!(field_of(plan(&guaranteed)), "corridor");
    // Segments without a corridor do not count.
    let mut partly = zigzag(60, 1000);
    partly.corridor = Some(
        (0..60)
            .map(|i| if i < 50 { 0.3 } else { f64::INFINITY })
            .collect(),
    );
    assert!(partly.validate().is_ok());
}

#[test]
fn feasibility_samples_are_bounded_over_the_whole_trajectory() {
    assert!(check_samples_per_segment(100_000, MAX_SAMPLES / 100_000).is_ok());
    let error = check_samples_per_segment(100_000, MAX_SAMPLES / 100_000 + 1).unwrap_err();
    assert!(
        error
            .to_string()
            .starts_with("`samples_per_segment`: 101 segments × 100000")
    );
    let mut long = zigzag(MAX_SAMPLES / 100_000 + 1, 10);
    long.corridor = None;
    let trajectory = plan(&long).unwrap();
    let limits = FeasibilityLimits {
        samples_per_segment: 100_000,
        ..FeasibilityLimits::default()
    };
    let result = trajectory.check_feasibility(
        &Vehicle::prometheus(),
        &CartProfile::Fixed { angle: 0.0 },
        &limits,
    );
    assert_eq!(field_of(result), "samples_per_segment");
}

#[test]
fn a_requested_stop_ends_the_plan_between_solver_iterations() {
    let request = zigzag(8, 50);
    let asked = Arc::new(AtomicUsize::new(0));
    // Stop at the third question: the solver has started iterating.
    let counter = Arc::clone(&asked);
    let stop = Stop::new(move || counter.fetch_add(1, Ordering::SeqCst) >= 2);
    assert!(matches!(
        plan_until(&request, Method::Auto, &stop),
        Err(PlanError::Interrupted)
    ));
    assert_eq!(
        asked.load(Ordering::SeqCst),
        3,
        "asked again after stopping"
    );
    // A stop never requested changes nothing, and is asked at every iteration.
    let never_asked = Arc::new(AtomicUsize::new(0));
    let counter = Arc::clone(&never_asked);
    let never = Stop::new(move || {
        counter.fetch_add(1, Ordering::SeqCst);
        false
    });
    let stopped = plan_until(&request, Method::Auto, &never).unwrap();
    let free = plan(&request).unwrap();
    assert_eq!(stopped.cost().to_bits(), free.cost().to_bits());
    assert!(never_asked.load(Ordering::SeqCst) > 3);
    // A planner whose solve was stopped keeps its solver; the next plan of the
    // same structure with it is unaffected.
    let mut planner = CorridorPlanner::new();
    let durations = request.durations.clone().unwrap();
    let asked = Arc::new(AtomicUsize::new(0));
    let counter = Arc::clone(&asked);
    let stop = Stop::new(move || counter.fetch_add(1, Ordering::SeqCst) >= 2);
    assert!(matches!(
        planner.plan(&request, &durations, Some(&stop)),
        Err(PlanError::Interrupted)
    ));
    assert_eq!(planner.plan(&request, &durations, None).unwrap(), free);
}

#[test]
fn a_stop_is_asked_before_the_direct_solve_too() {
    let mut request = zigzag(4, 10);
    request.corridor = None;
    let stop = Stop::new(|| true);
    assert!(matches!(
        plan_until(&request, Method::Auto, &stop),
        Err(PlanError::Interrupted)
    ));
}

#[test]
fn corridor_widths_and_end_derivatives_are_bounded() {
    let field_and_reason = |request: &PlanRequest| match request.validate() {
        Err(PlanError::InvalidInput { field, reason }) => (field, reason),
        other => panic!("expected an invalid input, got {other:?}"),
    };
    for width in [1e-300, 1e300, 0.0, f64::NEG_INFINITY] {
        let mut request = zigzag(3, 10);
        request.corridor = Some(vec![0.3, width, 0.3]);
        let (field, reason) = field_and_reason(&request);
        assert_eq!(field, "corridor[1]");
        assert!(
            reason.starts_with("must be between 1e-6 m and 1e9 m"),
            "{reason}"
        );
    }
    let mut request = zigzag(3, 10);
    request.corridor = Some(vec![MIN_CORRIDOR_WIDTH, MAX_COORDINATE, f64::INFINITY]);
    assert!(request.validate().is_ok());

    let mut request = zigzag(3, 10);
    request.start.rows[0][1] = Some(1e300);
    let (field, reason) = field_and_reason(&request);
    assert_eq!(field, "start");
    assert!(reason.ends_with("got 1e300"), "{reason}");
}

#[test]
fn corridor_samples_are_checked_also_where_no_corridor_uses_them() {
    let mut request = zigzag(3, 0);
    request.corridor = None;
    assert_eq!(field_of(plan(&request)), "corridor_samples");
    request.corridor_samples = MAX_CORRIDOR_SAMPLES + 1;
    assert_eq!(field_of(plan(&request)), "corridor_samples");
}

#[test]
fn refining_durations_through_corridors_is_bounded_in_work() {
    let allocated = |m: usize, samples: usize| {
        let mut request = zigzag(m, samples);
        request.durations = None;
        request.max_speed = Some(2.0);
        request.max_acceleration = Some(2.0);
        request.time_penalty = Some(1.0);
        request
    };
    // (2m + 3) × points: 23 × 200 is within the bound, 83 × 400 is not.
    assert!(allocated(10, 20).validate().is_ok());
    let error = allocated(40, 10).validate().unwrap_err().to_string();
    assert!(
        error.starts_with(
            "`time_penalty`: refining the durations solves the corridor QP (2m + 3) = 83 times"
        ),
        "{error}"
    );
    assert!(
        error.contains(&MAX_REFINED_CORRIDOR_WORK.to_string()),
        "{error}"
    );
    // Without the penalty, or with durations given, nothing is refined.
    let mut given = allocated(40, 10);
    given.time_penalty = None;
    assert!(given.validate().is_ok());
}
