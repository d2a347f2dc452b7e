//! The onboard reference (`quadcart_core::reference::Reference`) of a planned
//! trajectory evaluates as `Trajectory::derivatives::<5>` and
//! `yaw_derivatives::<3>` do, bit for bit (the issue asks for 1e-12): on the
//! default mission's plan and on random plans, at random times, at every knot,
//! at the ends, just outside them (the planner's rounding slack) and far
//! outside them (where the planner refuses and the reference holds the end).
//! A trajectory that does not fit is a `PlanError::Onboard` naming why.

use nalgebra::Vector3;
use proptest::prelude::*;
use quadcart_core::CoreError;
use quadcart_core::error::Field;
use quadcart_core::flatness::FlatOutput;
use quadcart_core::reference::Reference;
use quadcart_planner::{EndConditions, PlanError, PlanRequest, Trajectory, plan};

/// The default mission's scenario file, whose trajectory section is planned
/// here as `quadcart-sim` plans it (`TrajectorySpec::request`).
const DEFAULT_SCENARIO: &str = include_str!("../../sim/scenarios/default.toml");

/// The default mission's request: its waypoints, yaw following the path, its
/// speed and acceleration limits, its corridors; minimum snap of degree 7 at
/// rest at both ends.
fn default_mission() -> PlanRequest {
    let scenario: toml::Table = DEFAULT_SCENARIO.parse().unwrap();
    let spec = scenario["trajectory"].as_table().unwrap();
    assert_eq!(spec["yaw"].as_str(), Some("follow"));
    let number = |v: &toml::Value| v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap();
    let waypoints: Vec<Vector3<f64>> = spec["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| Vector3::from_iterator(w.as_array().unwrap().iter().map(number)))
        .collect();
    let mut corridor = vec![f64::INFINITY; waypoints.len() - 1];
    for c in spec["corridors"].as_array().unwrap() {
        corridor[c["segment"].as_integer().unwrap() as usize] = number(&c["width"]);
    }
    PlanRequest {
        yaw: Some(quadcart_planner::yaw::follow(&waypoints)),
        waypoints,
        corridor: Some(corridor),
        max_speed: Some(number(&spec["max_speed"])),
        max_acceleration: Some(number(&spec["max_acceleration"])),
        ..PlanRequest::default()
    }
}

/// The planner's flat outputs at `t`, `t` clamped to `[0, duration]`.
fn planned(trajectory: &Trajectory, t: f64) -> FlatOutput {
    let t = t.clamp(0.0, trajectory.duration());
    FlatOutput::from_derivatives(
        trajectory.derivatives::<5>(t).unwrap(),
        trajectory.yaw_derivatives::<3>(t).unwrap(),
    )
}

/// The largest absolute difference of any component.
fn difference(a: &FlatOutput, b: &FlatOutput) -> f64 {
    let vectors = [
        a.position - b.position,
        a.velocity - b.velocity,
        a.acceleration - b.acceleration,
        a.jerk - b.jerk,
        a.snap - b.snap,
    ];
    let yaw = [
        a.yaw - b.yaw,
        a.yaw_rate - b.yaw_rate,
        a.yaw_acceleration - b.yaw_acceleration,
    ];
    vectors
        .iter()
        .map(Vector3::amax)
        .chain(yaw.iter().map(|d| d.abs()))
        .fold(0.0, f64::max)
}

/// The times every comparison covers besides random ones: each knot, a hair
/// either side of it, both ends, just outside them within the planner's slack
/// of `1e-9 · max(duration, 1)` and far outside them.
fn special_times(trajectory: &Trajectory) -> Vec<f64> {
    let total = trajectory.duration();
    let hair = 1e-12 * total.max(1.0);
    let mut times = vec![
        0.0,
        -0.0,
        total,
        -0.5e-9 * total.max(1.0),
        total + 0.5e-9 * total.max(1.0),
        -1.0,
        -1e300,
        total + 1.0,
        1e300,
    ];
    for &knot in trajectory.start_times() {
        times.extend([knot, knot - hair, knot + hair]);
    }
    times
}

/// The worst difference between the onboard reference and the planner over
/// `times`; fails on any difference at all, naming the time.
fn compare<const S: usize>(
    trajectory: &Trajectory,
    onboard: &Reference<S>,
    times: &[f64],
) -> Result<f64, TestCaseError> {
    let mut worst: f64 = 0.0;
    for &t in times {
        let got = onboard.evaluate(t).unwrap();
        let want = planned(trajectory, t);
        let d = difference(&got, &want);
        worst = worst.max(d);
        prop_assert!(got == want, "t = {t}: differs by {d:e}");
        // Within the slack the planner answers too; beyond it the reference holds the end.
        if let Ok(p) = trajectory.derivatives::<5>(t) {
            prop_assert_eq!(p[0], got.position);
        }
    }
    Ok(worst)
}

#[test]
fn the_default_missions_plan_evaluates_onboard_as_planned() {
    let trajectory = plan(&default_mission()).unwrap();
    assert!(trajectory.yaw_track().is_some());
    let onboard = trajectory.to_onboard::<16>().unwrap();
    assert_eq!(onboard.segment_count(), trajectory.segment_count());
    assert_eq!(onboard.start_times(), &trajectory.start_times()[..9]);
    assert_eq!(onboard.duration(), trajectory.duration());
    let total = trajectory.duration();
    let mut times = special_times(&trajectory);
    times.extend((0..=20_000).map(|k| total * f64::from(k) / 20_000.0));
    let worst = compare(&trajectory, &onboard, &times).unwrap();
    assert_eq!(worst, 0.0);
    // The knot at t₁ belongs to the second segment, as in `Trajectory::locate`.
    let knot = trajectory.start_times()[1];
    assert_eq!(onboard.locate(knot).unwrap(), (1, 0.0));
    assert_eq!(
        onboard.locate(knot).unwrap(),
        trajectory.locate(knot).unwrap()
    );
    // The end is in the last segment, at `t − t₈` (within rounding of its duration).
    assert_eq!(
        onboard.locate(total).unwrap(),
        trajectory.locate(total).unwrap()
    );
    assert_eq!(onboard.locate(total).unwrap().0, 8);
}

/// A random plan: 2 to 12 waypoints in a 20 m box, durations in [0.2, 5] s,
/// minimised derivative 2 to 4 at degrees 2k − 1 to 15, yaw through random angles.
fn random_plan() -> impl Strategy<Value = Trajectory> {
    (2usize..=4, 2usize..=12)
        .prop_flat_map(|(k, knots)| {
            (
                Just(k),
                (2 * k - 1)..=15usize,
                prop::collection::vec(prop::array::uniform3(-10.0..10.0f64), knots),
                prop::collection::vec(0.2..5.0f64, knots - 1),
                prop::collection::vec(-3.0..3.0f64, knots),
            )
        })
        .prop_filter_map("plans", |(k, n, points, durations, yaw)| {
            let waypoints = points.iter().map(|p| Vector3::from(*p)).collect();
            let mut request = PlanRequest::new(waypoints, durations);
            request.derivative = k;
            request.degree = n;
            request.start = EndConditions::rest(k);
            request.end = EndConditions::rest(k);
            request.yaw = Some(yaw);
            plan(&request).ok()
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn random_plans_evaluate_onboard_as_planned(
        trajectory in random_plan(),
        fractions in prop::collection::vec(-0.2..1.2f64, 64),
    ) {
        let onboard = trajectory.to_onboard::<12>().unwrap();
        prop_assert_eq!(onboard.degree(), trajectory.degree());
        let total = trajectory.duration();
        let mut times = special_times(&trajectory);
        times.extend(fractions.iter().map(|f| f * total));
        let worst = compare(&trajectory, &onboard, &times)?;
        prop_assert_eq!(worst, 0.0);
    }
}

#[test]
fn a_plan_without_yaw_evaluates_to_zero_yaw_onboard() {
    let waypoints = vec![
        Vector3::zeros(),
        Vector3::new(1.0, 2.0, 0.5),
        Vector3::new(3.0, 1.0, 1.0),
    ];
    let trajectory = plan(&PlanRequest::new(waypoints, vec![1.0, 2.0])).unwrap();
    let onboard = trajectory.to_onboard::<2>().unwrap();
    assert_eq!(onboard.yaw_degree(), None);
    let times = special_times(&trajectory);
    assert_eq!(compare(&trajectory, &onboard, &times).unwrap(), 0.0);
    let flat = onboard.evaluate(0.3).unwrap();
    assert_eq!(
        (flat.yaw, flat.yaw_rate, flat.yaw_acceleration),
        (0.0, 0.0, 0.0)
    );
}

#[test]
fn a_plan_that_does_not_fit_is_an_onboard_error() {
    let trajectory = plan(&default_mission()).unwrap();
    let error = trajectory.to_onboard::<8>().unwrap_err();
    assert_eq!(
        error,
        PlanError::Onboard {
            error: CoreError::TooManySegments {
                segments: 9,
                capacity: 8
            }
        }
    );
    assert_eq!(
        error.to_string(),
        "the trajectory does not fit the onboard reference: `reference.segments`: 9 segments do \
         not fit a reference of 8"
    );
    // Degree 7 needs 8 coefficients per axis.
    let error = Reference::<16, f64, 7>::try_from(&trajectory).unwrap_err();
    assert_eq!(
        error,
        PlanError::Onboard {
            error: CoreError::DegreeTooHigh {
                field: Field::new("reference.degree"),
                degree: 7,
                max: 6
            }
        }
    );
    assert!(Reference::<9, f64, 8>::try_from(&trajectory).is_ok());
    // The yaw track is cubic: three coefficients are one too few.
    let mut request = PlanRequest::new(trajectory.waypoints().to_vec(), vec![1.0; 9]);
    request.degree = 2;
    request.derivative = 1;
    request.start = EndConditions::rest(1);
    request.end = EndConditions::rest(1);
    request.yaw = Some(vec![0.0; 10]);
    let low = plan(&request).unwrap();
    assert_eq!(low.yaw_track().unwrap().degree, 3);
    assert_eq!(
        Reference::<9, f64, 3>::try_from(&low).unwrap_err(),
        PlanError::Onboard {
            error: CoreError::DegreeTooHigh {
                field: Field::new("reference.yaw_degree"),
                degree: 3,
                max: 2
            }
        }
    );
}
