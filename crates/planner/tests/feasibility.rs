//! Feasibility of trajectories for a vehicle: thrust and rate limits, the worst
//! violation and its time, and the cart's effect on the rotors.

use core::f64::consts::PI;

use nalgebra::Vector3;
use quadcart_core::cart::CartProfile;
use quadcart_core::dynamics::Dynamics;
use quadcart_core::flatness::{FlatOutput, flat_to_state};
use quadcart_core::{CoreError, GRAVITY, Vehicle};
use quadcart_planner::feasibility::{FeasibilityLimits, FeasibilityReport, Limit};
use quadcart_planner::{PlanError, PlanRequest, Trajectory, YawTrack, plan};

/// Coefficients of the rest-to-rest septic `35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷`.
const SEPTIC: [f64; 8] = [0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0];

/// Where the septic's acceleration peaks (`τ = (5 − √5)/10`) and its value there
/// (`≈ 7.513`, per unit distance and unit time squared).
fn septic_peak() -> (f64, f64) {
    let tau: f64 = (5.0 - 5f64.sqrt()) / 10.0;
    let acc =
        420.0 * tau.powi(2) - 1680.0 * tau.powi(3) + 2100.0 * tau.powi(4) - 840.0 * tau.powi(5);
    (tau, acc)
}

/// One degree-7 segment from `from` to `to` in `duration` s, starting and ending at
/// rest (zero velocity, acceleration and jerk).
fn septic(from: Vector3<f64>, to: Vector3<f64>, duration: f64) -> Trajectory {
    let mut c = vec![0.0; 24];
    for axis in 0..3 {
        c[axis * 8] = from[axis];
        for j in 4..8 {
            c[axis * 8 + j] = (to[axis] - from[axis]) * SEPTIC[j] / duration.powi(j as i32);
        }
    }
    Trajectory::new(vec![from, to], vec![duration], 7, 4, c, 0.0, None).unwrap()
}

/// A quintic smooth step of yaw from `from` to `to` over `duration` s, at rest
/// (zero rate and acceleration) at both ends.
fn yaw_step(from: f64, to: f64, duration: f64) -> YawTrack {
    let d = to - from;
    YawTrack {
        degree: 5,
        coefficients: vec![
            from,
            0.0,
            0.0,
            10.0 * d / duration.powi(3),
            -15.0 * d / duration.powi(4),
            6.0 * d / duration.powi(5),
        ],
        cost: 0.0,
    }
}

fn check(trajectory: &Trajectory, cart: CartProfile) -> FeasibilityReport {
    trajectory
        .check_feasibility(&Vehicle::prometheus(), &cart, &FeasibilityLimits::default())
        .unwrap()
}

/// The worst relative violation on a dense grid, computed independently with the
/// flatness map: (relative, time, limit).
fn dense_worst(
    trajectory: &Trajectory,
    vehicle: &Vehicle,
    angle: f64,
    max_rate: f64,
    n: usize,
) -> (f64, f64, Limit) {
    let mut worst = (f64::NEG_INFINITY, 0.0, Limit::BodyRate);
    for k in 0..=n {
        let t = trajectory.duration() * k as f64 / n as f64;
        let d = |order| trajectory.evaluate(t, order).unwrap();
        let flat = FlatOutput {
            position: d(0),
            velocity: d(1),
            acceleration: d(2),
            jerk: d(3),
            snap: d(4),
            yaw: trajectory.yaw(t, 0).unwrap(),
            yaw_rate: trajectory.yaw(t, 1).unwrap(),
            yaw_acceleration: trajectory.yaw(t, 2).unwrap(),
        };
        let s = flat_to_state(vehicle, angle, GRAVITY, &flat).unwrap();
        for (i, rotor) in vehicle.rotors().iter().enumerate() {
            let thrust = s.rotor_thrusts[i];
            let below = -thrust / rotor.max_thrust;
            let above = (thrust - rotor.max_thrust) / rotor.max_thrust;
            if below > worst.0 {
                worst = (below, t, Limit::NegativeThrust { rotor: i });
            }
            if above > worst.0 {
                worst = (above, t, Limit::ThrustAboveMax { rotor: i });
            }
        }
        let rate = (s.omega.norm() - max_rate) / max_rate;
        if rate > worst.0 {
            worst = (rate, t, Limit::BodyRate);
        }
    }
    worst
}

#[test]
fn a_gentle_move_is_feasible_with_thrusts_near_hover() {
    let vehicle = Vehicle::prometheus();
    let duration = 4.0;
    let trajectory = septic(
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(1.0, 0.5, 1.2),
        duration,
    )
    .with_yaw(yaw_step(0.0, 0.5, duration))
    .unwrap();
    for angle in [0.0, PI / 2.0, PI] {
        let report = check(&trajectory, CartProfile::Fixed { angle });
        assert!(report.feasible, "{report:?}");
        assert_eq!(report.worst, None);
        assert_eq!(report.worst_violation, 0.0);
        assert_eq!(report.violating_samples, 0);
        assert_eq!(report.samples, 100);
        let hover = Dynamics::new(vehicle).hover_thrusts(angle).unwrap();
        for (i, range) in report.rotor_thrusts.iter().enumerate() {
            // Within 10 %: most of it is the yaw turn, whose torque comes from the
            // rotors' weak drag torque (0.016 N·m per N of thrust).
            for (thrust, t) in [range.min, range.max] {
                assert!(
                    (thrust - hover[i]).abs() < 0.1 * hover[i],
                    "γ = {angle}, rotor {i}: {thrust} N at {t} s, hover {} N",
                    hover[i]
                );
            }
            // At rest at both ends: the extremes bracket hover.
            assert!(range.min.0 <= hover[i] + 1e-9 && range.max.0 >= hover[i] - 1e-9);
        }
        let (rate, t) = report.max_body_rate;
        assert!(rate > 0.05 && rate < 0.5, "peak rate {rate} rad/s at {t} s");
        assert!(report.min_rotor_thrust.0 > 0.0);
        assert!(report.max_rotor_thrust.0 < 9.0);
    }
}

#[test]
fn a_too_fast_climb_overloads_the_front_rotors_at_peak_acceleration() {
    // 1 m up in 0.9 s peaks at 9.3 m/s²; with the cart forward (γ = 0) the front
    // rotors hover at 5 N and reach their 9 N at 7.9 m/s². Straight up there are no
    // rates, so each rotor's thrust is its hover share times (a + g)/g, largest
    // exactly where the acceleration peaks.
    let vehicle = Vehicle::prometheus();
    let duration = 0.9;
    let trajectory = septic(Vector3::zeros(), Vector3::new(0.0, 0.0, 1.0), duration);
    let (tau, peak) = septic_peak();
    let peak = peak / (duration * duration);
    for (angle, loaded) in [(0.0, [0, 1]), (PI, [2, 3])] {
        let report = check(&trajectory, CartProfile::Fixed { angle });
        assert!(!report.feasible);
        let worst = report.worst.unwrap();
        let Limit::ThrustAboveMax { rotor } = worst.limit else {
            panic!("γ = {angle}: {worst}");
        };
        assert!(loaded.contains(&rotor), "γ = {angle}: {worst}");
        assert!(
            (worst.time - tau * duration).abs() < 1e-6,
            "γ = {angle}: {worst}"
        );
        let hover = Dynamics::new(vehicle).hover_thrusts(angle).unwrap();
        let thrust = hover[rotor] * (peak + GRAVITY) / GRAVITY;
        assert!(
            (worst.value - thrust).abs() < 1e-9,
            "{} vs {thrust}",
            worst.value
        );
        assert!((worst.excess - (thrust - 9.0)).abs() < 1e-9);
        assert!((worst.relative - (thrust - 9.0) / 9.0).abs() < 1e-9);
        assert_eq!(report.worst_violation, worst.excess);
        assert!(report.violating_samples > 0);
        assert!((report.max_rotor_thrust.0 - thrust).abs() < 1e-9);
        assert!(worst.to_string().contains("above its maximum"), "{worst}");
        // The unloaded rotors stay within their range.
        for i in (0..4).filter(|i| !loaded.contains(i)) {
            assert!(report.rotor_thrusts[i].max.0 < 9.0);
        }
    }
}

#[test]
fn an_aggressive_dash_reports_the_worst_violation_where_a_dense_scan_finds_it() {
    let vehicle = Vehicle::prometheus();
    let duration = 1.0;
    let trajectory = septic(
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(2.5, 1.0, 1.3),
        duration,
    )
    .with_yaw(yaw_step(0.0, 1.5, duration))
    .unwrap();
    let limits = FeasibilityLimits::default();
    let angle = 0.5;
    let report = trajectory
        .check_feasibility(&vehicle, &CartProfile::Fixed { angle }, &limits)
        .unwrap();
    assert!(!report.feasible);
    let worst = report.worst.unwrap();
    let (relative, time, limit) =
        dense_worst(&trajectory, &vehicle, angle, limits.max_body_rate, 20_000);
    assert_eq!(worst.limit, limit, "{worst}");
    assert!((worst.time - time).abs() < 1e-4, "{worst} vs dense {time}");
    // Refined: at least as bad as the dense grid, and only by rounding more.
    assert!(
        worst.relative >= relative - 1e-12 && worst.relative < relative + 1e-5,
        "{worst:?} vs dense {relative}"
    );
}

#[test]
fn a_low_body_rate_limit_is_reported_with_the_peak_rate() {
    let vehicle = Vehicle::prometheus();
    let trajectory = septic(Vector3::zeros(), Vector3::new(2.0, 0.0, 0.0), 2.0);
    let relaxed = check(&trajectory, CartProfile::Fixed { angle: 0.0 });
    assert!(relaxed.feasible, "{relaxed:?}");
    let (peak, when) = relaxed.max_body_rate;
    let limits = FeasibilityLimits {
        max_body_rate: 0.5 * peak,
        ..FeasibilityLimits::default()
    };
    let report = trajectory
        .check_feasibility(&vehicle, &CartProfile::Fixed { angle: 0.0 }, &limits)
        .unwrap();
    assert!(!report.feasible);
    let worst = report.worst.unwrap();
    assert_eq!(worst.limit, Limit::BodyRate);
    // The relaxed report's peak is a sample or the mean rate between two: a lower
    // bound that the refined peak tops by the curvature between samples.
    assert!(
        worst.value >= peak - 1e-12 && worst.value < peak * (1.0 + 1e-3),
        "{worst:?} vs peak {peak} at {when}"
    );
    assert!((worst.time - when).abs() < 2.0 / 99.0);
    assert!((worst.excess - (worst.value - 0.5 * peak)).abs() < 1e-12);
    assert!((report.worst_violation - worst.excess).abs() < 1e-15);
    // The dense scan agrees on the time.
    let (_, time, limit) = dense_worst(&trajectory, &vehicle, 0.0, limits.max_body_rate, 20_000);
    assert_eq!(limit, Limit::BodyRate);
    assert!((worst.time - time).abs() < 1e-4);
}

#[test]
fn decelerating_faster_than_gravity_needs_a_flip_that_the_samples_catch() {
    // 1 m up in 0.6 s decelerates at 20.9 m/s² > g: the thrust would have to point
    // down, which the map answers with an inverted attitude. Straight up the rates
    // are zero at every sample; the flip happens between two of them.
    let trajectory = septic(Vector3::zeros(), Vector3::new(0.0, 0.0, 1.0), 0.6);
    let report = check(&trajectory, CartProfile::Fixed { angle: 0.0 });
    assert!(!report.feasible);
    let worst = report.worst.unwrap();
    assert_eq!(worst.limit, Limit::AttitudeJump, "{worst}");
    // About half a turn between two samples 6 ms apart.
    assert!(worst.value > 300.0, "{worst}");
    // The flip is where a + g changes sign, in the decelerating half.
    let a = trajectory.evaluate(worst.time, 2).unwrap().z;
    assert!((a + GRAVITY).abs() < 5.0, "a = {a} at {}", worst.time);
    assert!(worst.time > 0.3);
    assert!(report.max_body_rate.0 >= worst.value);
}

#[test]
fn the_cart_moves_the_load_between_front_and_rear_rotors() {
    // Holding still, each rotor carries exactly B(γ)⁻¹ [M g, 0, 0, 0].
    let vehicle = Vehicle::prometheus();
    let p = Vector3::new(0.0, 0.0, 1.0);
    let hold = septic(p, p, 2.0);
    for angle in [0.0, 1.0, PI / 2.0, PI] {
        let report = check(&hold, CartProfile::Fixed { angle });
        let b = vehicle.effectiveness(angle);
        let expected = b
            .lu()
            .solve(&nalgebra::Vector4::new(
                vehicle.total_mass() * GRAVITY,
                0.0,
                0.0,
                0.0,
            ))
            .unwrap();
        for (i, range) in report.rotor_thrusts.iter().enumerate() {
            assert!(
                (range.min.0 - expected[i]).abs() < 1e-12,
                "γ = {angle}, rotor {i}"
            );
            assert!(
                (range.max.0 - expected[i]).abs() < 1e-12,
                "γ = {angle}, rotor {i}"
            );
        }
        let front = expected[0] + expected[1];
        let rear = expected[2] + expected[3];
        // The cart at (0.35 cos γ, 0, 0.35 sin γ): the front carries more for cos γ > 0.
        let shift = 0.2 * 0.35 * angle.cos() / vehicle.total_mass();
        let predicted = vehicle.total_mass() * GRAVITY * shift / 0.177;
        assert!(((front - rear) - predicted).abs() < 1e-9, "γ = {angle}");
    }
    // A gentle forward move: the cart's asymmetry dominates the manoeuvre's.
    let trajectory = septic(p, p + Vector3::new(1.0, 0.0, 0.0), 4.0);
    let forward = check(&trajectory, CartProfile::Fixed { angle: 0.0 });
    let backward = check(&trajectory, CartProfile::Fixed { angle: PI });
    assert!(forward.feasible && backward.feasible);
    assert!(forward.rotor_thrusts[0].max.0 > forward.rotor_thrusts[2].max.0 + 1.0);
    assert!(backward.rotor_thrusts[2].max.0 > backward.rotor_thrusts[0].max.0 + 1.0);
    assert!(matches!(forward.max_rotor_thrust, (_, _, 0 | 1)));
    assert!(matches!(backward.max_rotor_thrust, (_, _, 2 | 3)));
}

#[test]
fn a_sweeping_cart_spreads_the_load_over_the_sweep() {
    // Holding still with the cart sweeping from front (0) to rear (π, reached at
    // t = π s): the front rotors' thrust ranges over about the hover thrusts at
    // both ends (the cart's reaction adds a little while it accelerates).
    let vehicle = Vehicle::prometheus();
    let dynamics = Dynamics::new(vehicle);
    let p = Vector3::new(0.0, 0.0, 1.0);
    let hold = septic(p, p, PI);
    let sweep = CartProfile::Sweep {
        from: 0.0,
        to: PI,
        rate: PI / 2.0,
    };
    let report = check(&hold, sweep);
    assert!(report.feasible);
    let (front_at_0, front_at_pi) = (
        dynamics.hover_thrusts(0.0).unwrap()[0],
        dynamics.hover_thrusts(PI).unwrap()[0],
    );
    let range = report.rotor_thrusts[0];
    assert!(
        (range.max.0 - front_at_0).abs() < 0.05 * front_at_0,
        "{range:?}"
    );
    assert!(
        (range.min.0 - front_at_pi).abs() < 0.05 * front_at_pi,
        "{range:?}"
    );
    assert!(range.max.1 < 0.1 && range.min.1 > PI - 0.1, "{range:?}");
}

#[test]
fn bad_limits_bad_carts_and_singular_trajectories_are_errors() {
    let vehicle = Vehicle::prometheus();
    let trajectory = septic(Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0), 2.0);
    let cart = CartProfile::Fixed { angle: 0.0 };
    for limits in [
        FeasibilityLimits {
            max_body_rate: 0.0,
            ..FeasibilityLimits::default()
        },
        FeasibilityLimits {
            max_body_rate: f64::NAN,
            ..FeasibilityLimits::default()
        },
        FeasibilityLimits {
            samples_per_segment: 1,
            ..FeasibilityLimits::default()
        },
    ] {
        let err = trajectory
            .check_feasibility(&vehicle, &cart, &limits)
            .unwrap_err();
        assert!(matches!(err, PlanError::InvalidInput { .. }), "{err}");
    }
    let bad_cart = CartProfile::Sweep {
        from: 1.0,
        to: 1.0,
        rate: 1.0,
    };
    let err = trajectory
        .check_feasibility(&vehicle, &bad_cart, &FeasibilityLimits::default())
        .unwrap_err();
    assert!(matches!(err, PlanError::InvalidInput { .. }), "{err}");

    // A ballistic arc, p(t) = v t − g t²/2 e₃: free fall throughout.
    let mut c = vec![0.0; 24];
    c[1] = 1.0;
    c[16 + 1] = 3.0;
    c[16 + 2] = -0.5 * GRAVITY;
    let end = Vector3::new(0.5, 0.0, 1.5 - 0.125 * GRAVITY);
    let arc = Trajectory::new(vec![Vector3::zeros(), end], vec![0.5], 7, 4, c, 0.0, None).unwrap();
    let err = arc
        .check_feasibility(&vehicle, &cart, &FeasibilityLimits::default())
        .unwrap_err();
    let PlanError::Flatness { t, error } = err else {
        panic!("{err}");
    };
    assert_eq!(t, 0.0);
    assert!(matches!(error, CoreError::FlatnessSingular { .. }));
    assert!(err_text(&arc).contains("free fall"));
}

fn err_text(trajectory: &Trajectory) -> String {
    trajectory
        .check_feasibility(
            &Vehicle::prometheus(),
            &CartProfile::default(),
            &FeasibilityLimits::default(),
        )
        .unwrap_err()
        .to_string()
}

/// Planned trajectories (through `plan`, the banded solver, with planned yaw).
#[test]
fn planned_trajectories_are_feasible_when_slow_and_infeasible_when_fast() {
    let waypoints = vec![
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(2.0, 1.0, 1.5),
        Vector3::new(4.0, 0.0, 1.0),
        Vector3::new(5.0, 2.0, 2.0),
    ];
    let mut request = PlanRequest::new(waypoints.clone(), vec![3.0, 3.0, 3.0]);
    request.yaw = Some(vec![0.0, 0.5, -0.5, 1.0]);
    let slow = plan(&request).unwrap();
    assert!(slow.yaw_track().is_some());
    let sweep = CartProfile::Sweep {
        from: 0.0,
        to: PI,
        rate: PI / 2.0,
    };
    let report = check(&slow, sweep);
    assert!(report.feasible, "{:?}", report.worst);
    assert_eq!(report.samples, 300);
    assert!(
        report.min_rotor_thrust.0 > 1.0 && report.max_rotor_thrust.0 < 8.0,
        "{report:?}"
    );

    // A third to a quarter of the time: 6 to 9 times the acceleration. At 1.2 s a
    // rear rotor would have to pull, at 1.0 s a front one to push 22 N.
    for (d, expected) in [
        (1.2, Limit::NegativeThrust { rotor: 2 }),
        (1.0, Limit::ThrustAboveMax { rotor: 1 }),
    ] {
        let fast = plan(&PlanRequest::new(waypoints.clone(), vec![d; 3])).unwrap();
        let report = check(&fast, CartProfile::Fixed { angle: 0.0 });
        assert!(!report.feasible);
        let worst = report.worst.unwrap();
        assert_eq!(worst.limit, expected, "{worst}");
        let (relative, time, limit) = dense_worst(&fast, &Vehicle::prometheus(), 0.0, 6.0, 36_000);
        assert_eq!(worst.limit, limit, "{worst}");
        assert!((worst.time - time).abs() < 1e-4, "{worst} vs dense {time}");
        assert!(worst.relative >= relative - 1e-12 && worst.relative < relative + 1e-5);
    }
}
