//! Property test of the unconstrained planner: any finite, well-formed input
//! plans or returns an error, never panics, and a plan hits its waypoints.

use nalgebra::Vector3;
use proptest::prelude::*;
use quadcart_planner::{EndConditions, PlanRequest, plan};

/// A random well-formed request: waypoints, durations in [1e-3, 1e3]
/// (log-uniform), k in 1..=5, n in 2k−1..=11, random fixed or free end derivatives.
fn request() -> impl Strategy<Value = PlanRequest> {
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
            let waypoints: Vec<Vector3<f64>> = points.iter().map(|p| Vector3::from(*p)).collect();
            let durations: Vec<f64> = log_durations.iter().map(|x| 10f64.powf(*x)).collect();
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
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn plans_or_errors_and_plans_hit_the_waypoints(request in request()) {
        match plan(&request) {
            Err(_) => {}
            Ok(t) => {
                let spread = request
                    .waypoints
                    .iter()
                    .map(|w| (w - request.waypoints[0]).amax())
                    .fold(0.0, f64::max)
                    .max(1e-300);
                for (i, w) in request.waypoints.iter().enumerate() {
                    // The end of each segment (the start is exact by construction).
                    let p = if i == 0 {
                        t.evaluate(0.0, 0).unwrap()
                    } else {
                        let c = |axis| quadcart_planner::polynomial::evaluate(
                            t.segment_coefficients(i - 1, axis), t.durations()[i - 1], 0);
                        Vector3::new(c(0), c(1), c(2))
                    };
                    prop_assert!((p - w).amax() <= 1e-6 * spread, "waypoint {}: {:?} vs {:?}", i, p, w);
                }
                prop_assert!(t.cost().is_finite() && t.cost() >= 0.0);
            }
        }
    }
}
