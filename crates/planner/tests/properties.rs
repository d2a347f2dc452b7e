//! Property tests of the unconstrained planner:
//! - a well-posed request (a unique, well-conditioned optimum by construction)
//!   plans, hits its waypoints and keeps its fixed end derivatives;
//! - any finite, well-formed request plans or is refused as
//!   [`PlanError::Singular`] (not unique, or too ill-conditioned to compute, as
//!   `hermite`'s docs say), never another error or a panic.
//!
//! (That a request whose optimum is not unique is refused is tested in
//! `unconstrained.rs`, `free_ends_with_fewer_than_k_waypoints_are_singular`.)

use nalgebra::Vector3;
use proptest::prelude::*;
use quadcart_planner::{EndConditions, PlanError, PlanRequest, Trajectory, plan, polynomial};

/// End derivatives: each component fixed (a value) or free (`None`).
type Ends = Vec<[Option<f64>; 3]>;

/// A request of minimised derivative `k` and degree `n` through `points` with
/// `durations` and the end derivatives `ends` (`k − 1` rows at the start, then
/// `k − 1` at the end).
fn request_from(
    k: usize,
    n: usize,
    points: &[[f64; 3]],
    durations: Vec<f64>,
    ends: &Ends,
) -> PlanRequest {
    let waypoints: Vec<Vector3<f64>> = points.iter().map(|p| Vector3::from(*p)).collect();
    let mut request = PlanRequest::new(waypoints, durations);
    request.derivative = k;
    request.degree = n;
    request.start = EndConditions {
        rows: ends[..k - 1].to_vec(),
    };
    request.end = EndConditions {
        rows: ends[k - 1..].to_vec(),
    };
    request
}

/// The largest offset of a waypoint from the first, the planner's length scale.
fn spread(request: &PlanRequest) -> f64 {
    request
        .waypoints
        .iter()
        .map(|w| (w - request.waypoints[0]).amax())
        .fold(0.0, f64::max)
}

/// A random well-formed request: waypoints, durations in [1e-3, 1e3]
/// (log-uniform), k in 1..=5, n in 2k−1..=11, random fixed or free end derivatives.
fn any_request() -> impl Strategy<Value = PlanRequest> {
    (1usize..=5, 2usize..=8)
        .prop_flat_map(|(k, knots)| {
            (
                Just(k),
                (2 * k - 1)..=11usize,
                prop::collection::vec(prop::array::uniform3(-100.0..100.0f64), knots),
                prop::collection::vec(-3.0..3.0f64, knots - 1),
                prop::collection::vec(
                    prop::array::uniform3(prop::option::of(-10.0..10.0f64)),
                    2 * (k - 1),
                ),
            )
        })
        .prop_map(|(k, n, points, log_durations, ends)| {
            let durations = log_durations.iter().map(|x| 10f64.powf(*x)).collect();
            request_from(k, n, &points, durations, &ends)
        })
}

/// A random request whose optimum is unique and well-conditioned by construction:
/// - durations within a factor of `√10` of a common log-uniform scale in
///   [0.1, 1000] s (the sweeps keep their accuracy far beyond this ratio; shorter
///   durations would make the fixed derivatives below exceed `MAX_COORDINATE`);
/// - fixed end derivatives of order `r` within `±10 L / T₀ʳ` (`L` the spread of
///   the waypoints, `T₀` the mean duration), so the optimum stays near the
///   waypoints whatever their scale;
/// - at least `k` waypoints, or (with fewer) every start derivative fixed: a
///   polynomial of degree `k − 1` that vanishes at `k` points, or with all its
///   derivatives at one point, is zero, so nothing is left free.
fn well_posed_request() -> impl Strategy<Value = PlanRequest> {
    (1usize..=5, 2usize..=8)
        .prop_flat_map(|(k, knots)| {
            (
                Just(k),
                (2 * k - 1)..=11usize,
                prop::collection::vec(prop::array::uniform3(-100.0..100.0f64), knots),
                -1.0..3.0f64,
                prop::collection::vec(-0.25..0.25f64, knots - 1),
                prop::collection::vec(
                    prop::array::uniform3(prop::option::of(-10.0..10.0f64)),
                    2 * (k - 1),
                ),
            )
        })
        .prop_map(|(k, n, points, log_scale, log_ratios, mut ends)| {
            let durations: Vec<f64> = log_ratios
                .iter()
                .map(|x| 10f64.powf(log_scale + x))
                .collect();
            let length = points
                .iter()
                .map(|p| {
                    (0..3)
                        .map(|a| (p[a] - points[0][a]).abs())
                        .fold(0.0, f64::max)
                })
                .fold(0.0, f64::max);
            let time = durations.iter().sum::<f64>() / durations.len() as f64;
            for (row, order) in ends.iter_mut().zip((1..k).chain(1..k)) {
                for value in row.iter_mut().flatten() {
                    *value *= length / time.powi(order as i32);
                }
            }
            if points.len() < k {
                for (row, order) in ends[..k - 1].iter_mut().zip(1..k) {
                    for (a, value) in row.iter_mut().enumerate() {
                        value
                            .get_or_insert(0.1 * (a + 1) as f64 * length / time.powi(order as i32));
                    }
                }
            }
            request_from(k, n, &points, durations, &ends)
        })
}

/// The trajectory passes through every waypoint (the end of each segment is
/// evaluated from its own coefficients; the start is exact by construction) and
/// its cost is finite and non-negative.
fn check_waypoints(request: &PlanRequest, t: &Trajectory) -> Result<(), TestCaseError> {
    let spread = spread(request).max(1e-300);
    for (i, w) in request.waypoints.iter().enumerate() {
        let p = if i == 0 {
            t.evaluate(0.0, 0).unwrap()
        } else {
            let c = |axis| {
                polynomial::evaluate(t.segment_coefficients(i - 1, axis), t.durations()[i - 1], 0)
            };
            Vector3::new(c(0), c(1), c(2))
        };
        prop_assert!(
            (p - w).amax() <= 1e-6 * spread,
            "waypoint {}: {:?} vs {:?}",
            i,
            p,
            w
        );
    }
    prop_assert!(t.cost().is_finite() && t.cost() >= 0.0);
    Ok(())
}

/// The fixed end derivatives hold, to `1e-6` of `L / Tʳ` (the segment's own scale).
fn check_end_derivatives(request: &PlanRequest, t: &Trajectory) -> Result<(), TestCaseError> {
    let m = t.segment_count();
    let ends = [
        (&request.start, 0, 0.0),
        (&request.end, m - 1, t.durations()[m - 1]),
    ];
    for (conditions, segment, s) in ends {
        let scale = spread(request).max(1e-300);
        for order in 1..request.derivative {
            for axis in 0..3 {
                if let Some(value) = conditions.get(order, axis) {
                    let got = polynomial::evaluate(t.segment_coefficients(segment, axis), s, order);
                    let unit = scale / t.durations()[segment].powi(order as i32);
                    prop_assert!(
                        (got - value).abs() <= 1e-6 * (unit + value.abs()),
                        "derivative {} of axis {} at segment {}: {} vs {}",
                        order,
                        axis,
                        segment,
                        got,
                        value
                    );
                }
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn well_posed_requests_plan_through_their_waypoints_and_end_derivatives(request in well_posed_request()) {
        let trajectory = plan(&request);
        prop_assert!(trajectory.is_ok(), "{:?}", trajectory);
        let trajectory = trajectory.unwrap();
        check_waypoints(&request, &trajectory)?;
        check_end_derivatives(&request, &trajectory)?;
    }

    #[test]
    fn any_request_plans_through_its_waypoints_or_is_singular(request in any_request()) {
        match plan(&request) {
            Ok(trajectory) => check_waypoints(&request, &trajectory)?,
            Err(PlanError::Singular { .. }) => {}
            Err(other) => prop_assert!(false, "unexpected error {}", other),
        }
    }

}
