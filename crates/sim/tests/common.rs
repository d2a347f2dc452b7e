//! Shared scenarios of the closed-loop tests.

use quadcart_planner::{PlanRequest, Trajectory};
use quadcart_sim::Scenario;
use quadcart_sim::scenario::{ControlMode, CorridorSpec, TrajectorySpec, YawMode, YawSpec};

/// Six waypoints through a room, with corridors on two segments.
pub fn tracking_spec() -> TrajectorySpec {
    TrajectorySpec {
        waypoints: vec![
            [0.0, 0.0, 1.0],
            [2.0, 0.5, 1.4],
            [4.0, 2.0, 1.8],
            [4.5, 4.0, 1.5],
            [2.5, 5.0, 1.2],
            [0.5, 3.5, 1.0],
        ],
        durations: Some(vec![2.0; 5]),
        yaw: YawSpec::Mode(YawMode::Follow),
        corridors: vec![
            CorridorSpec {
                segment: 1,
                width: 0.15,
            },
            CorridorSpec {
                segment: 3,
                width: 0.15,
            },
        ],
        corridor_mode: quadcart_planner::CorridorMode::Sampled,
        corridor_samples: 10,
        max_speed: None,
        max_acceleration: None,
        derivative: 4,
        degree: 7,
    }
}

/// The largest speed of `traj` on a 1 ms grid, m/s.
pub fn peak_speed(traj: &Trajectory) -> f64 {
    let n = (traj.duration() * 1000.0) as usize;
    (0..=n)
        .map(|k| {
            traj.evaluate(traj.duration() * k as f64 / n as f64, 1)
                .unwrap()
                .norm()
        })
        .fold(0.0, f64::max)
}

/// The tracking scenario of issue 5: the Prometheus, the cart running round
/// the ring at 90°/s, six waypoints at exactly 2 m/s peak speed (durations
/// rescaled once, which scales the speed exactly), corridors on two
/// segments, the estimator running and the nominal controller.
pub fn tracking_scenario() -> Scenario {
    let mut spec = tracking_spec();
    let request: PlanRequest = spec.request().unwrap();
    let traj = quadcart_planner::plan(&request).unwrap();
    let scale = peak_speed(&traj) / 2.0;
    spec.durations = Some(traj.durations().iter().map(|d| d * scale).collect());
    let mut scenario = Scenario::hover(1.0);
    scenario.name = "tracking".to_owned();
    scenario.duration = None;
    scenario.settle = 1.0;
    scenario.trajectory = spec;
    scenario.cart = quadcart_core::cart::CartProfile::ConstantRate {
        initial_angle: 0.0,
        rate: std::f64::consts::FRAC_PI_2,
    };
    scenario.controller.mode = ControlMode::Nominal;
    scenario.seed = 5;
    scenario
}
