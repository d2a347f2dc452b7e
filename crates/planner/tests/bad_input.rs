//! Bad input is an error naming the field, never ignored (issue #15).

use nalgebra::Vector3;
use quadcart_planner::{
    MAX_SEGMENT_DURATION, MIN_SEGMENT_DURATION, PlanError, PlanRequest, hermite, plan, timing,
};

fn two_segments() -> PlanRequest {
    PlanRequest::new(
        vec![Vector3::zeros(), Vector3::x(), Vector3::new(1.0, 1.0, 0.0)],
        vec![1.0, 2.0],
    )
}

fn message(request: &PlanRequest) -> String {
    plan(request).unwrap_err().to_string()
}

#[test]
fn a_given_limit_must_be_valid_even_when_durations_make_it_unused() {
    for value in [f64::NAN, f64::INFINITY, -1.0, 0.0] {
        let mut request = two_segments();
        request.max_speed = Some(value);
        let shown = quadcart_core::error::Sig(value);
        assert_eq!(
            message(&request),
            format!("`max_speed`: must be finite and positive, got {shown}")
        );
        let mut request = two_segments();
        request.max_acceleration = Some(value);
        assert_eq!(
            message(&request),
            format!("`max_acceleration`: must be finite and positive, got {shown}")
        );
        let mut request = two_segments();
        request.time_penalty = Some(value);
        assert_eq!(
            message(&request),
            format!("`time_penalty`: must be finite and positive, got {shown}")
        );
    }
    let mut valid = two_segments();
    valid.max_speed = Some(2.0);
    valid.max_acceleration = Some(1.0);
    assert!(plan(&valid).is_ok());
}

#[test]
fn durations_outside_the_documented_bounds_are_rejected_up_front() {
    let mut request = PlanRequest::new(vec![Vector3::zeros(), Vector3::x()], vec![1e300]);
    assert_eq!(
        message(&request),
        "`durations[0]`: must be between 1e-6 s and 3600 s per segment (docs/limits.md), got 1e300 s"
    );
    request.durations = Some(vec![1e-300]);
    assert_eq!(
        message(&request),
        "`durations[0]`: must be between 1e-6 s and 3600 s per segment (docs/limits.md), got 1e-300 s"
    );
    // The bounds themselves plan, with finite coefficients.
    for t in [MIN_SEGMENT_DURATION, MAX_SEGMENT_DURATION] {
        request.durations = Some(vec![t]);
        let trajectory = plan(&request).unwrap();
        assert!((trajectory.evaluate(t, 0).unwrap() - Vector3::x()).norm() < 1e-9);
        for axis in 0..3 {
            assert!(
                trajectory
                    .segment_coefficients(0, axis)
                    .iter()
                    .all(|c| c.is_finite())
            );
        }
    }
    // The direct solver checks the same bounds.
    assert!(matches!(
        hermite::solve(&request, &[1e300]),
        Err(PlanError::InvalidInput { field, .. }) if field == "durations[0]"
    ));
}

#[test]
fn allocated_durations_outside_the_bounds_name_the_limits() {
    let request = PlanRequest {
        waypoints: vec![Vector3::zeros(), Vector3::x() * 10.0],
        durations: None,
        max_speed: Some(1e-300),
        max_acceleration: Some(1.0),
        ..PlanRequest::default()
    };
    let err = timing::allocate(&request).unwrap_err();
    assert_eq!(
        err.to_string(),
        "`durations[0]`: allocated from `max_speed` = 1e-300 m/s and `max_acceleration` = 1 m/s², \
         segment 0 (10 m) would last more than 3600 s, outside the bounds of a segment \
         (docs/limits.md)"
    );
    assert_eq!(plan(&request).unwrap_err(), err);
}
