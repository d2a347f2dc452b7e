//! The two reference logs (`../shared/reference`): a real flight (PX4 1.15,
//! Cube Orange, commands at 10 Hz) and a SITL flight. On both, identified
//! with no vehicle file: the hover balance within 10 % of the one computed
//! here from the raw topics, within 15 % of PX4's `hover_thrust_estimate`,
//! nothing identifiable implausible, and τ, the torque and inertia ratios
//! and the offsets flagged not identifiable with their guess and prior σ.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use quadcart_estimator::{InitialStd, PARAMETER_NAMES};
use quadcart_px4::{IdentifyOptions, Px4Identification, Ulog, identify};
use quadcart_test_support::reference;

/// `mean(−accel_z FRD) / mean(Σ u²)` over `[t0, t1]` (µs on PX4's clock),
/// from the raw `sensor_combined` and `actuator_motors` (`THR_MDL_FAC` 0 in
/// both logs, so the normalised thrust is the signal), each IMU sample
/// taking the last command at or before it.
fn hover_balance(ulog: &Ulog, t0: u64, t1: u64) -> f64 {
    assert_eq!(ulog.parameter("THR_MDL_FAC"), Some(0.0));
    let imu = ulog.topic("sensor_combined", 0).unwrap();
    let motors = ulog.topic("actuator_motors", 0).unwrap();
    let az = imu.field("accelerometer_m_s2[2]").unwrap();
    let (mut sum_a, mut sum_u2, mut n) = (0.0, 0.0, 0.0);
    for (k, &t) in imu.timestamp.iter().enumerate() {
        if t < t0 || t > t1 {
            continue;
        }
        let Some(j) = motors.timestamp.iter().rposition(|&c| c <= t) else {
            continue;
        };
        let u2: f64 = (0..4)
            .map(|m| motors.array("control", m).unwrap()[j].max(0.0).powi(2))
            .sum();
        sum_a += -az[k];
        sum_u2 += u2;
        n += 1.0;
    }
    assert!(n > 100.0);
    sum_a / sum_u2
}

/// `g / (4 x²)` of the median valid `hover_thrust` over `[t0, t1]`.
fn px4_figure(ulog: &Ulog, t0: u64, t1: u64) -> f64 {
    let topic = ulog.topic("hover_thrust_estimate", 0).unwrap();
    let h = topic.field("hover_thrust").unwrap();
    let valid = topic.field("valid").unwrap();
    let mut values: Vec<f64> = (0..topic.len())
        .filter(|&k| topic.timestamp[k] >= t0 && topic.timestamp[k] <= t1 && valid[k] != 0.0)
        .map(|k| h[k])
        .collect();
    values.sort_by(f64::total_cmp);
    let x = values[values.len() / 2];
    9.81 / (4.0 * x * x)
}

fn check(name: &str) -> Px4Identification {
    let path = reference(name);
    let result = identify(&path, &IdentifyOptions::default()).unwrap();
    println!("{result}");
    let start = result.log.start_timestamp_us;
    let us = |t: f64| start + (t * 1e6).round() as u64;
    let (t0, t1) = (us(result.window.0), us(result.window.1));
    let raw = Ulog::read(&path, None).unwrap();
    let balance = hover_balance(&raw, t0, t1);
    let px4 = px4_figure(&raw, t0, t1);
    let estimate = result.estimates.final_estimate.max_thrust_over_mass;
    println!(
        "{name}: max_thrust_over_mass {:.3} ± {:.3}, hover balance {balance:.3}, PX4 {px4:.3}",
        estimate.value, estimate.std
    );
    assert!((estimate.value / balance - 1.0).abs() <= 0.10);
    assert!((estimate.value / px4 - 1.0).abs() <= 0.15);

    let a = &result.assessment;
    assert!(!a.commands_resolve, "commands at {} Hz", a.command_rate_hz);
    assert!(a.command_rate_hz < 15.0);
    let prior = InitialStd::default();
    let guess = result.guess.to_array();
    for (i, ((name, e), c)) in result
        .estimates
        .final_estimate
        .iter()
        .zip(&result.checks)
        .enumerate()
    {
        assert_eq!(PARAMETER_NAMES[i], name);
        if name == "max_thrust_over_mass" {
            assert!(a.identifiable[i]);
            assert!(c.plausible, "{}", c.reason);
            continue;
        }
        assert!(!a.identifiable[i], "{name}");
        assert!(a.reasons[i].contains("10 Hz") || a.reasons[i].contains("Hz (every"));
        // The guess and the prior σ, exactly (to rounding through the
        // filter's coordinates).
        assert!(
            (e.value - guess[i]).abs() <= 1e-12 * guess[i].abs().max(1e-3),
            "{name}"
        );
        let relative = match name {
            "cog_offset_x" | "cog_offset_y" => None,
            "motor_time_constant" => Some(prior.motor_time_constant),
            "max_torque_over_izz" => Some(prior.max_torque_over_izz),
            _ => Some(prior.max_thrust_over_inertia),
        };
        match relative {
            Some(s) => assert!((e.std / (e.value * s) - 1.0).abs() < 1e-9, "{name}"),
            None => assert!((e.std / prior.cog_offset - 1.0).abs() < 1e-6, "{name}"),
        }
    }
    result
}

#[test]
fn the_real_flight_identifies_the_hover_balance_and_flags_the_rest() {
    let result = check("px4_real_quad.ulg");
    assert_eq!(result.log.ulog.px4_version().as_deref(), Some("1.15.0-dev"));
    assert!(result.log.geometry.is_measured());
    assert!(result.vehicle_from_log);
}

#[test]
fn the_sitl_flight_follows_the_same_rules() {
    check("px4_sitl.ulg");
}

#[test]
fn the_report_says_what_was_found_and_why() {
    let result = identify(&reference("px4_real_quad.ulg"), &IdentifyOptions::default()).unwrap();
    let text = result.to_string();
    for needle in [
        "PX4 1.15.0-dev",
        "vehicle: quad X, 4 rotors from CA_ROTOR*",
        "actuator_motors",
        "airborne window",
        "not identifiable: the motor commands are logged at 9.9 Hz",
        "hover_thrust_estimate 0.481",
        "per rotor",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
}
