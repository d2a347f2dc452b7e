//! Fuzzing the planner's public entry points ([`plan`], [`plan_with`]) with
//! arbitrary requests: waypoints with NaN, infinities, `1e300`, `1e-300`, `-0`
//! and duplicates; durations, limits, corridors, yaw and end conditions of
//! every kind (issue #15). A plan is either a finite trajectory with the
//! given durations or an error of one readable line; never a panic.
//!
//! `PROPTEST_CASES` sets the number of cases (default [`CASES`], about 3 s in
//! the test profile on two cores) and `PROPTEST_RNG_SEED` the seed (default
//! [`SEED`](quadcart_test_support::fuzz::SEED), so CI runs the same cases every time). A failure prints the
//! minimal failing request.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use nalgebra::Vector3;
use proptest::prelude::*;
use quadcart_planner::{
    CorridorMode, EndConditions, MAX_SEGMENT_DURATION, MIN_SEGMENT_DURATION, Method, PlanRequest,
    plan_with,
};
use quadcart_test_support::fuzz::config;

/// Cases per run without `PROPTEST_CASES`.
const CASES: u32 = 5000;

/// Numbers that break arithmetic.
const SPECIAL: [f64; 12] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e300,
    -1e300,
    1e-300,
    -1e-300,
    0.0,
    -0.0,
    1e150,
    f64::MAX,
    f64::MIN_POSITIVE,
];

/// Mostly ordinary numbers in `±scale`, sometimes a special one.
fn number(scale: f64) -> BoxedStrategy<f64> {
    prop_oneof![
        6 => -scale..scale,
        1 => prop::sample::select(SPECIAL.to_vec()),
    ]
    .boxed()
}

/// A positive quantity: log-uniform over 12 decades around 1, or special.
fn positive() -> BoxedStrategy<f64> {
    prop_oneof![
        12 => (-6.0..6.0f64).prop_map(|x| 10f64.powf(x)),
        1 => prop::sample::select(SPECIAL.to_vec()),
        1 => Just(-1.0),
    ]
    .boxed()
}

/// A segment duration: mostly plausible, sometimes at or just beyond a bound.
fn duration() -> BoxedStrategy<f64> {
    prop_oneof![
        8 => (-2.0..2.0f64).prop_map(|x| 10f64.powf(x)),
        1 => prop::sample::select(vec![
            MIN_SEGMENT_DURATION,
            MAX_SEGMENT_DURATION,
            MIN_SEGMENT_DURATION * 0.999,
            MAX_SEGMENT_DURATION * 1.001,
            1e-300,
            1e300,
        ]),
        1 => positive(),
    ]
    .boxed()
}

/// A point: mostly ordinary, sometimes with special coordinates.
fn point() -> impl Strategy<Value = [f64; 3]> {
    prop_oneof![
        12 => prop::array::uniform3(-100.0..100.0f64),
        1 => prop::array::uniform3(number(100.0)),
    ]
}

/// Waypoints: 0-11 points, some repeating the one before.
fn waypoints() -> impl Strategy<Value = Vec<Vector3<f64>>> {
    let count = prop_oneof![1 => 0usize..2, 8 => 2usize..12];
    count
        .prop_flat_map(|n| prop::collection::vec((point(), prop::bool::weighted(0.1)), n))
        .prop_map(|points| {
            let mut out: Vec<Vector3<f64>> = Vec::with_capacity(points.len());
            for (p, repeat) in points {
                match out.last() {
                    Some(&last) if repeat => out.push(last),
                    _ => out.push(Vector3::from(p)),
                }
            }
            out
        })
}

/// `n` items from `item`, or (rarely) a wrong count.
fn per<T: std::fmt::Debug>(
    n: usize,
    item: impl Strategy<Value = T> + Clone,
) -> impl Strategy<Value = Vec<T>> {
    prop_oneof![
        9 => prop::collection::vec(item.clone(), n),
        1 => prop::collection::vec(item, 0..13),
    ]
}

/// End conditions for derivative `k`: at rest, free, or random rows.
fn ends(k: usize) -> impl Strategy<Value = EndConditions> {
    let rows = k.saturating_sub(1);
    prop_oneof![
        3 => Just(EndConditions::rest(k)),
        1 => Just(EndConditions::free(k)),
        2 => per(rows, prop::array::uniform3(prop::option::of(number(10.0))).boxed())
            .prop_map(|rows| EndConditions { rows }),
    ]
}

fn request() -> impl Strategy<Value = (PlanRequest, Method)> {
    let derivative = prop_oneof![12 => 1usize..=6, 1 => prop::sample::select(vec![0, 7])];
    (waypoints(), derivative, prop::bool::weighted(0.9))
        .prop_flat_map(|(waypoints, k, usual_degree)| {
            let m = waypoints.len().saturating_sub(1);
            let degree = if usual_degree {
                (2 * k.max(1) - 1..=2 * k.max(1) + 1).boxed()
            } else {
                (0usize..=16).boxed()
            };
            let corridor_width = prop_oneof![
                3 => Just(f64::INFINITY),
                3 => (-2.0..1.0f64).prop_map(|x| 10f64.powf(x)),
                1 => positive(),
            ]
            .boxed();
            (
                (Just(waypoints), Just(k), degree, ends(k), ends(k)),
                prop::option::weighted(0.7, per(m, duration())),
                prop::option::weighted(0.2, per(m, corridor_width)),
                (
                    prop_oneof![9 => 1usize..=20, 1 => 0usize..=1200],
                    prop::bool::ANY,
                ),
                prop::option::weighted(0.4, per(m + 1, number(10.0))),
                (
                    prop::option::weighted(0.9, positive()),
                    prop::option::weighted(0.9, positive()),
                    prop::option::weighted(0.1, positive()),
                ),
                prop::bool::weighted(0.1),
            )
        })
        .prop_map(
            |(
                (waypoints, k, degree, start, end),
                durations,
                corridor,
                (corridor_samples, guaranteed),
                yaw,
                (max_speed, max_acceleration, time_penalty),
                qp,
            )| {
                // Refining durations re-solves the corridor QP up to
                // 100 × (2m + 3) times: even within MAX_REFINED_CORRIDOR_WORK
                // that is seconds a case, so the fuzzer keeps it small there
                // (the bound itself is tested in tests/limits.rs).
                let corridor_samples = if time_penalty.is_some() && durations.is_none() {
                    corridor_samples.min(20)
                } else {
                    corridor_samples
                };
                let request = PlanRequest {
                    waypoints,
                    durations,
                    derivative: k,
                    degree,
                    start,
                    end,
                    corridor,
                    corridor_samples,
                    corridor_mode: if guaranteed {
                        CorridorMode::Guaranteed
                    } else {
                        CorridorMode::Sampled
                    },
                    yaw,
                    max_speed,
                    max_acceleration,
                    time_penalty,
                };
                (request, if qp { Method::Qp } else { Method::Auto })
            },
        )
}

/// Every number of the request.
fn numbers(r: &PlanRequest) -> Vec<f64> {
    let mut all: Vec<f64> = r.waypoints.iter().flat_map(|w| w.iter().copied()).collect();
    for list in [&r.durations, &r.corridor, &r.yaw].into_iter().flatten() {
        all.extend(list);
    }
    for ends in [&r.start, &r.end] {
        all.extend(ends.rows.iter().flatten().flatten());
    }
    all.extend(
        [r.max_speed, r.max_acceleration, r.time_penalty]
            .into_iter()
            .flatten(),
    );
    all
}

/// Checks an error's text: one non-empty line, "NaN" or "inf" only when the
/// request has one to echo, and no number printed with hundreds of digits.
fn check_message(message: &str, request: &PlanRequest) -> Result<(), TestCaseError> {
    prop_assert!(!message.trim().is_empty());
    prop_assert!(!message.contains('\n'), "more than one line: {message}");
    let values = numbers(request);
    // Advice, not an echoed value.
    let text = message
        .replace("(inf for no corridor)", "")
        .replace("(use None / NaN for free)", "");
    for word in text.split(|c: char| !(c.is_alphanumeric() || c == '.')) {
        if word == "NaN" {
            prop_assert!(
                values.iter().any(|v| v.is_nan()),
                "NaN not given: {message}"
            );
        }
        if word == "inf" {
            prop_assert!(
                values.iter().any(|v| v.is_infinite()),
                "inf not given: {message}"
            );
        }
        let digits = word.chars().filter(char::is_ascii_digit).count();
        prop_assert!(digits <= 20, "a number with {digits} digits: {message}");
    }
    Ok(())
}

/// Checks a plan: finite coefficients and samples, the given durations.
fn check_plan(
    trajectory: &quadcart_planner::Trajectory,
    request: &PlanRequest,
) -> Result<(), TestCaseError> {
    prop_assert!(trajectory.coefficients().iter().all(|c| c.is_finite()));
    let bounds = MIN_SEGMENT_DURATION..=MAX_SEGMENT_DURATION;
    prop_assert!(trajectory.durations().iter().all(|t| bounds.contains(t)));
    if let Some(given) = &request.durations {
        prop_assert_eq!(trajectory.durations(), &given[..]);
    }
    let total: f64 = trajectory.durations().iter().sum();
    prop_assert!(
        (trajectory.duration() - total).abs() <= 1e-12 * total,
        "duration {} vs sum {}",
        trajectory.duration(),
        total
    );
    prop_assert!(trajectory.cost().is_finite() && trajectory.cost() >= 0.0);
    for i in 0..=20 {
        let t = trajectory.duration() * f64::from(i) / 20.0;
        let [p, v, a, j, s] = trajectory.derivatives::<5>(t).unwrap();
        for x in [p, v, a, j, s] {
            prop_assert!(x.iter().all(|x| x.is_finite()), "non-finite at t = {t}");
        }
        for order in 0..3 {
            prop_assert!(trajectory.yaw(t, order).unwrap().is_finite());
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(CASES))]

    #[test]
    fn any_request_plans_a_finite_trajectory_or_fails_in_one_line((request, method) in request()) {
        match plan_with(&request, method) {
            Ok(trajectory) => check_plan(&trajectory, &request)?,
            Err(e) => check_message(&e.to_string(), &request)?,
        }
    }
}
