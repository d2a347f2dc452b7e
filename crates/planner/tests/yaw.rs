//! Yaw planning (thesis 4.2, `k_ψ = 2`): the independent reference case,
//! unwrapping, and yaw attached to a planned trajectory.

use nalgebra::Vector3;
use quadcart_planner::{PlanError, PlanRequest, plan, yaw};

use crate::unconstrained::{floats, reference_case, reference_coefficients};

#[test]
fn reference_yaw_min_acceleration() {
    let case = reference_case("yaw_min_acc_wp5");
    let angles: Vec<f64> = case["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w[0].as_f64().unwrap())
        .collect();
    let durations = floats(&case["segment_durations"]);
    let track = yaw::plan(&angles, &durations).unwrap();
    assert_eq!(track.degree, 3);
    let cost = case["cost"].as_f64().unwrap();
    assert!(
        (track.cost - cost).abs() <= 1e-9 * cost,
        "{} vs {cost}",
        track.cost
    );
    for i in 0..durations.len() {
        let expected = reference_coefficients(&case, i, 0);
        for (j, e) in expected.iter().enumerate() {
            let got = track.coefficients[i * 4 + j];
            assert!(
                (got - e).abs() <= 1e-10 * (1.0 + e.abs()),
                "segment {i} c_{j}: {got} vs {e}"
            );
        }
    }
    // Through a trajectory, at the sample times, to the README's tolerances.
    let waypoints: Vec<Vector3<f64>> = (0..angles.len())
        .map(|i| Vector3::new(i as f64, 0.0, 0.0))
        .collect();
    let mut request = PlanRequest::new(waypoints, durations);
    request.yaw = Some(angles);
    let trajectory = plan(&request).unwrap();
    let times = floats(&case["t_samples"]);
    for (r, (name, tolerance)) in [("pos", 1e-9), ("vel", 1e-8), ("acc", 1e-7)]
        .into_iter()
        .enumerate()
    {
        let expected: Vec<f64> = case[name]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v[0].as_f64().unwrap())
            .collect();
        for (t, e) in times.iter().zip(&expected) {
            let got = trajectory.yaw(*t, r).unwrap();
            assert!((got - e).abs() <= tolerance, "{name} at {t}: {got} vs {e}");
        }
    }
}

#[test]
fn unwrap_takes_the_short_way_round() {
    let u = yaw::unwrap(&[3.0, -3.0]);
    assert_eq!(u[0], 3.0);
    assert!((u[1] - u[0] - (2.0 * std::f64::consts::PI - 6.0)).abs() < 1e-15);
    // Several turns accumulate instead of jumping back.
    let angles: Vec<f64> = (0..20)
        .map(|i| (i as f64 * 1.0).sin().atan2((i as f64 * 1.0).cos()))
        .collect();
    let u = yaw::unwrap(&angles);
    for (i, w) in u.windows(2).enumerate() {
        assert!(
            (w[1] - w[0] - 1.0).abs() < 1e-12,
            "step {i}: {}",
            w[1] - w[0]
        );
    }
    assert!(yaw::unwrap(&[]).is_empty());
}

#[test]
fn planned_yaw_follows_the_unwrapped_angles_at_rest_at_the_ends() {
    let angles = [3.0, -3.0, 2.5, -2.9];
    let durations = [1.0, 0.5, 2.0];
    let track = yaw::plan(&angles, &durations).unwrap();
    let unwrapped = yaw::unwrap(&angles);
    let waypoints: Vec<Vector3<f64>> = (0..4).map(|i| Vector3::new(0.0, i as f64, 0.0)).collect();
    let trajectory = plan(&PlanRequest::new(waypoints, durations.to_vec()))
        .unwrap()
        .with_yaw(track)
        .unwrap();
    for (i, u) in unwrapped.iter().enumerate() {
        let t = trajectory.start_times()[i];
        assert!(
            (trajectory.yaw(t, 0).unwrap() - u).abs() < 1e-12,
            "knot {i}"
        );
    }
    assert!(trajectory.yaw(0.0, 1).unwrap().abs() < 1e-12);
    assert!(trajectory.yaw(trajectory.duration(), 1).unwrap().abs() < 1e-12);
    // C² (the optimum of ∫ψ̈²) at the interior knots.
    for i in 1..3 {
        let t = trajectory.start_times()[i];
        let left = trajectory.yaw(t - 1e-9, 2).unwrap();
        let right = trajectory.yaw(t, 2).unwrap();
        assert!((left - right).abs() < 1e-6, "knot {i}: {left} vs {right}");
    }
}

#[test]
fn bad_yaw_input_is_an_error() {
    assert!(matches!(
        yaw::plan(&[0.0, f64::NAN], &[1.0]),
        Err(PlanError::InvalidInput { .. })
    ));
    assert!(matches!(
        yaw::plan(&[0.0, 1.0, 2.0], &[1.0]),
        Err(PlanError::InvalidInput { .. })
    ));
    assert!(matches!(
        yaw::plan(&[0.0, 1.0], &[0.0]),
        Err(PlanError::InvalidInput { .. })
    ));
}

#[test]
fn all_derivatives_at_once_agree_with_one_at_a_time() {
    // Degree 9 (above the default) so that the Taylor shift runs over ten
    // coefficients; orders above the degree of the yaw track (3) are zero.
    let waypoints = vec![
        Vector3::zeros(),
        Vector3::new(1.0, 0.5, 0.2),
        Vector3::new(2.0, -0.5, 0.8),
        Vector3::new(2.5, 1.0, 0.4),
    ];
    let request = PlanRequest {
        degree: 9,
        yaw: Some(vec![0.0, 1.0, 2.5, -1.0]),
        ..PlanRequest::new(waypoints, vec![1.0, 0.7, 1.8])
    };
    let trajectory = plan(&request).unwrap();
    for k in 0..=70 {
        let t = trajectory.duration() * f64::from(k) / 70.0;
        let all = trajectory.derivatives::<12>(t).unwrap();
        for (order, value) in all.iter().enumerate() {
            if order > 9 {
                assert_eq!(*value, Vector3::zeros(), "order {order}");
                continue;
            }
            let one = trajectory.evaluate(t, order).unwrap();
            assert!(
                (value - one).norm() <= 1e-10 * (1.0 + one.norm()),
                "t = {t}, order {order}: {value:?} vs {one:?}"
            );
        }
        let yaw = trajectory.yaw_derivatives::<5>(t).unwrap();
        for (order, value) in yaw.iter().enumerate() {
            let one = if order > 3 {
                0.0
            } else {
                trajectory.yaw(t, order).unwrap()
            };
            assert!(
                (value - one).abs() <= 1e-10 * (1.0 + one.abs()),
                "t = {t}, yaw order {order}: {value} vs {one}"
            );
        }
    }
    assert!(matches!(
        trajectory.derivatives::<5>(-1.0),
        Err(PlanError::TimeOutOfRange { .. })
    ));
    // Above the planner's highest degree (a trajectory assembled by hand) the
    // derivatives come one order at a time, with the same values.
    let degree = 18;
    let coefficients: Vec<f64> = (0..3 * (degree + 1))
        .map(|k| (0.37 * k as f64).sin())
        .collect();
    let long = quadcart_planner::Trajectory::new(
        vec![Vector3::zeros(), Vector3::x()],
        vec![1.3],
        degree,
        4,
        coefficients,
        0.0,
        None,
    )
    .unwrap();
    let all = long.derivatives::<21>(0.9).unwrap();
    for (order, value) in all.iter().enumerate() {
        let one = if order > degree {
            Vector3::zeros()
        } else {
            long.evaluate(0.9, order).unwrap()
        };
        assert!(
            (value - one).norm() <= 1e-12 * (1.0 + one.norm()),
            "degree {degree}, order {order}: {value:?} vs {one:?}"
        );
    }
}
