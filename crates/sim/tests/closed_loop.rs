//! The closed loop tracks, recovers and saturates as issue 5 requires.

use nalgebra::Vector3;
use quadcart_core::Quaternion;
use quadcart_sim::scenario::{ControlMode, TrajectorySpec, YawMode, YawSpec};
use quadcart_sim::{Flight, Scenario, Simulation};

use crate::common::{peak_speed, tracking_scenario};

fn assert_commands_valid(flight: &Flight) {
    for s in &flight.samples {
        for u in s.command.u_in.iter() {
            assert!((0.0..=1.0).contains(u), "u_in {u} at t = {}", s.state.time);
        }
        assert!(
            s.state.is_finite(),
            "non-finite state at t = {}",
            s.state.time
        );
    }
}

#[test]
fn tracks_a_corridor_trajectory_with_the_cart_sweeping() {
    let scenario = tracking_scenario();
    let sim = Simulation::new(&scenario).unwrap();
    let peak = peak_speed(sim.trajectory());
    assert!((peak - 2.0).abs() < 1e-3, "peak speed {peak}");
    assert!(sim.trajectory().waypoints().len() >= 6);
    let (flight, summary) = sim.run().unwrap();
    println!("{summary:#?}");
    assert_commands_valid(&flight);
    assert!(summary.tracking_rmse_m <= 0.02, "{summary:?}");
    assert!(summary.tracking_max_m <= 0.06, "{summary:?}");
    assert!(summary.attitude_error_max_deg <= 3.0, "{summary:?}");
    assert!(summary.corridor_violation_max_m <= 0.05, "{summary:?}");
    // The cart went round the ring more than once.
    let last = flight.samples.last().unwrap();
    assert!(last.cart.angle > 2.0 * std::f64::consts::PI);
}

#[test]
fn cart_aware_allocation_beats_the_unaware_one_threefold() {
    let aware = tracking_scenario();
    let mut unaware = aware.clone();
    unaware.controller.cart_aware = false;
    let (_, a) = Simulation::new(&aware).unwrap().run().unwrap();
    let (flight, u) = Simulation::new(&unaware).unwrap().run().unwrap();
    println!(
        "aware RMSE {:.4} m, unaware {:.4} m, ratio {:.1}",
        a.tracking_rmse_m,
        u.tracking_rmse_m,
        u.tracking_rmse_m / a.tracking_rmse_m
    );
    assert_commands_valid(&flight);
    assert!(u.tracking_rmse_m >= 3.0 * a.tracking_rmse_m, "{a:?}\n{u:?}");
}

/// The longest run of consecutive saturated controller steps, s.
fn longest_saturation(flight: &Flight, period: f64) -> f64 {
    let mut longest = 0_usize;
    let mut current = 0_usize;
    for s in &flight.samples {
        current = if s.command.saturated { current + 1 } else { 0 };
        longest = longest.max(current);
    }
    longest as f64 * period
}

/// In tracking mode (the closed loop's only mode) a vehicle turned over
/// falls while it rights itself, then flies back: upright within 1 s, level,
/// still and home within 7 s. The 3 s / 0.5 s criterion for the
/// attitude loop alone is tested in quadcart-control (`recovery.rs`, attitude
/// mode); here it is the whole loop with IMU noise and the estimator.
#[test]
fn recovers_from_170_degrees_of_tilt() {
    let axes = [
        Vector3::x(),
        Vector3::y(),
        Vector3::new(1.0, 1.0, 0.0).normalize(),
        Vector3::new(-0.3, 1.0, 0.0).normalize(),
    ];
    for (k, axis) in axes.iter().enumerate() {
        let mut scenario = Scenario::hover(8.0);
        scenario.controller.mode = ControlMode::Nominal;
        scenario.seed = k as u64;
        let sim = Simulation::new(&scenario).unwrap();
        let mut initial = sim.initial_state().unwrap();
        let tilt = Quaternion::from_rotation_vector(&(axis * 170f64.to_radians()));
        // With a yaw error too on the later cases.
        let yaw = Quaternion::from_rotation_vector(&(Vector3::z() * 0.5 * k as f64));
        initial.attitude = yaw.multiply(&tilt);
        let (flight, _) = sim
            .run_from(initial, &mut quadcart_sim::NoObserver)
            .unwrap();
        assert_commands_valid(&flight);
        let period = 1.0 / scenario.rates.control;
        let longest = longest_saturation(&flight, period);
        assert!(longest <= 0.8, "axis {axis:?}: saturated for {longest} s");
        let tilt_deg = |s: &quadcart_sim::Sample| {
            let z_body = s.state.attitude.rotate(&Vector3::z());
            z_body.z.clamp(-1.0, 1.0).acos().to_degrees()
        };
        let upright = flight.samples.iter().find(|s| tilt_deg(s) <= 25.0).unwrap();
        assert!(
            upright.state.time <= 1.0,
            "axis {axis:?}: upright at {}",
            upright.state.time
        );
        for s in flight.samples.iter().filter(|s| s.state.time >= 7.0) {
            assert!(
                tilt_deg(s) < 5.0,
                "axis {axis:?}: tilt {}° at {}",
                tilt_deg(s),
                s.state.time
            );
            assert!(
                s.state.velocity.norm() < 0.3,
                "axis {axis:?}: {:?}",
                s.state.velocity
            );
            assert!(
                s.tracking_error < 0.1,
                "axis {axis:?}: {} m",
                s.tracking_error
            );
        }
        println!(
            "axis {axis:?}: upright at {:.2} s, longest saturation {longest:.3} s",
            upright.state.time
        );
    }
}

#[test]
fn too_aggressive_trajectories_saturate_gracefully() {
    let mut scenario = Scenario::hover(1.0);
    scenario.controller.mode = ControlMode::Nominal;
    scenario.duration = None;
    scenario.settle = 8.0;
    // About 10 m/s and 40 m/s² asked of a vehicle with 2.2 g of thrust.
    scenario.trajectory = TrajectorySpec {
        waypoints: vec![
            [0.0, 0.0, 1.0],
            [3.0, 0.0, 1.0],
            [3.0, 3.0, 2.0],
            [0.0, 0.0, 1.0],
        ],
        durations: Some(vec![0.6, 0.6, 0.6]),
        yaw: YawSpec::Mode(YawMode::Zero),
        ..crate::common::tracking_spec()
    };
    scenario.trajectory.corridors.clear();
    let sim = Simulation::new(&scenario).unwrap();
    let (flight, summary) = sim.run().unwrap();
    println!("{summary:#?}");
    assert_commands_valid(&flight);
    assert!(summary.saturation_s > 0.05, "{summary:?}");
    assert!(summary.tracking_max_m.is_finite() && summary.tracking_rmse_m.is_finite());
    assert!(
        summary.tracking_max_m > 0.1,
        "an unflyable trajectory cannot be tracked closely"
    );
    // It never turns over, and ends up hovering at the last waypoint.
    assert!(summary.attitude_error_max_deg < 90.0, "{summary:?}");
    let end = flight.samples.last().unwrap();
    assert!(
        end.tracking_error < 0.05,
        "final error {}",
        end.tracking_error
    );
    assert!(end.state.velocity.norm() < 0.05);
}

#[test]
fn hover_is_an_equilibrium_of_the_closed_loop() {
    let mut scenario = Scenario::hover(3.0);
    scenario.controller.mode = ControlMode::Nominal;
    scenario.imu.gyro_noise_density = 0.0;
    scenario.imu.accel_noise_density = 0.0;
    scenario.imu.gyro_bias_random_walk = 0.0;
    scenario.imu.accel_bias_random_walk = 0.0;
    for angle in [0.0, 1.0, std::f64::consts::PI] {
        scenario.cart = quadcart_core::cart::CartProfile::Fixed { angle };
        let (flight, summary) = Simulation::new(&scenario).unwrap().run().unwrap();
        // The reference rises by 1 mm over 3 s; a noiseless hover follows it to
        // the micrometre.
        assert!(summary.tracking_max_m < 1e-5, "{angle}: {summary:?}");
        assert!(!flight.samples.iter().any(|s| s.command.saturated));
    }
}
