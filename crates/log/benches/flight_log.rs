//! Logging a flight: the default mission's topics at their default rates
//! (`/state`, `/tf`, `/pose/*`, `/metrics` at 50 Hz, `/imu` and `/command`
//! at 222 Hz, `/estimator` at 22.2 Hz) for its 19.09 s, about 13 700
//! messages, with full-precision values that move as a flight's do.
//!
//! `queue` times the caller's share, from creating the log to handing over
//! the last message (the automatic flush at each whole second included): what
//! a simulation pays on its own thread. `whole` adds finishing the file,
//! waiting for the writer thread: the total work. `send` hands messages over
//! by value (encoded on the writer thread), `write` by reference (encoded by
//! the caller).
#![allow(missing_docs, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3 as V;
use quadcart_core::Quaternion;
use quadcart_log::foxglove::{FrameTransform, FrameTransforms, Pose, PoseInFrame, Timestamp};
use quadcart_log::topics::{CommandMsg, EstimatorMsg, EulerAngles, ImuMsg, MetricsMsg, StateMsg};
use quadcart_log::{BASE_LINK_FRAME, CART_FRAME, FlightLog, LogError, Topic, WORLD_FRAME};

/// The default mission's simulated duration, s, and controller rate, Hz.
const DURATION_S: f64 = 19.09;
const CONTROL_HZ: f64 = 222.0;

/// The default estimator's parameter names.
const PARAMETERS: [&str; 8] = [
    "cog_offset_x",
    "cog_offset_y",
    "max_thrust_over_ixx",
    "max_thrust_over_iyy",
    "max_thrust_over_izz",
    "max_thrust_over_mass",
    "max_torque_over_izz",
    "motor_time_constant",
];

/// A point on a looping flight path at `t` (s).
fn path(t: f64) -> V<f64> {
    V::new(
        2.0 * (0.7 * t).sin(),
        1.5 * (0.4 * t).cos() - 1.5,
        1.0 + 0.1 * t.sin(),
    )
}

fn attitude(t: f64) -> Quaternion {
    Quaternion::from_rotation_vector(&V::new(0.1 * (3.0 * t).sin(), 0.08 * t.cos(), 0.3 * t))
}

/// Which of the mission's messages to hand over, and how.
#[derive(Clone, Copy)]
enum Handover {
    /// [`FlightLog::send`].
    Send,
    /// [`FlightLog::write`].
    Write,
}

/// Hands `message` to `log` as `how` says.
macro_rules! log {
    ($log:expr, $how:expr, $topic:expr, $t:expr, $message:expr) => {
        match $how {
            Handover::Send => $log.send($topic, $t, $message),
            Handover::Write => $log.write($topic, $t, &$message),
        }
    };
}

/// Every control step of the flight, its messages as the recorder makes them.
fn fly(log: &mut FlightLog, how: Handover) -> Result<(), LogError> {
    let steps = (DURATION_S * CONTROL_HZ).round() as u32;
    for k in 0..steps {
        let t = f64::from(k) / CONTROL_HZ;
        let stamp = Timestamp::from_seconds(t);
        let (p, q) = (path(t), attitude(t));
        let v = (path(t + 1e-3) - p) * 1e3;
        if k % 4 == 0 {
            let e = q.to_euler_zyx();
            let state = StateMsg {
                timestamp: stamp,
                position: p.into(),
                velocity: v.into(),
                attitude: q.into(),
                euler: EulerAngles {
                    roll: e.x,
                    pitch: e.y,
                    yaw: e.z,
                },
                omega: V::new(0.3 * t.cos(), 0.2 * t.sin(), 0.3).into(),
                motor: [0.61 + 0.01 * t.sin(), 0.6, 0.59, 0.6 - 0.01 * t.cos()],
                cart_angle: 0.5 * t,
                centre_of_mass: (p + V::new(0.0, 0.0, -0.01)).into(),
            };
            log!(log, how, Topic::State, t, state)?;
            let cart = Quaternion::from_rotation_vector(&(V::z() * 0.5 * t));
            let transforms = vec![
                FrameTransform::new(stamp, WORLD_FRAME, BASE_LINK_FRAME, p, q),
                FrameTransform::new(
                    stamp,
                    BASE_LINK_FRAME,
                    CART_FRAME,
                    V::new(0.2, 0.0, 0.0),
                    cart,
                ),
            ];
            log!(log, how, Topic::Tf, t, FrameTransforms { transforms })?;
            let pose = |position: V<f64>, attitude: Quaternion| PoseInFrame {
                timestamp: stamp,
                frame_id: WORLD_FRAME.to_owned(),
                pose: Pose::new(position, attitude),
            };
            log!(log, how, Topic::PoseTrue, t, pose(p, q))?;
            log!(log, how, Topic::PoseReference, t, pose(path(t - 0.01), q))?;
            let metrics = MetricsMsg {
                timestamp: stamp,
                tracking_error: 0.01 * (1.0 + t.sin()),
                attitude_error: 0.002 * (1.0 + t.cos()),
                corridor_violation: 0.0,
            };
            log!(log, how, Topic::Metrics, t, metrics)?;
        }
        let imu = ImuMsg {
            timestamp: stamp,
            gyro: V::new(0.3 * t.cos(), 0.2 * t.sin(), 0.3).into(),
            accel: V::new(0.1 * t.sin(), -0.2 * t.cos(), 9.81 + 0.05 * t.sin()).into(),
        };
        log!(log, how, Topic::Imu, t, imu)?;
        let command = CommandMsg {
            timestamp: stamp,
            u_in: [0.61 + 0.01 * t.sin(), 0.6, 0.59, 0.6 - 0.01 * t.cos()],
            collective_thrust: 15.0 + 0.1 * t.sin(),
            torque: V::new(0.004 * t.cos(), 0.1 * t.sin(), 0.03).into(),
            saturated: false,
        };
        log!(log, how, Topic::Command, t, command)?;
        if k % 10 == 0 {
            let values = |scale: f64| -> BTreeMap<String, f64> {
                PARAMETERS
                    .iter()
                    .enumerate()
                    .map(|(i, n)| ((*n).to_owned(), scale * (1.0 + 0.1 * (t + i as f64).sin())))
                    .collect()
            };
            let estimator = EstimatorMsg {
                timestamp: stamp,
                parameters: values(7.09),
                std: values(0.7),
                nis: Some(0.1 + 0.05 * t.sin()),
            };
            log!(log, how, Topic::Estimator, t, estimator)?;
        }
    }
    Ok(())
}

/// Times `iters` flights into `file`: the caller's share, or with `finish`
/// the whole.
fn timed(file: &Path, iters: u64, how: Handover, whole: bool) -> Duration {
    let mut total = Duration::ZERO;
    for _ in 0..iters {
        let started = Instant::now();
        let mut log = FlightLog::create(file).expect("the bench file can be created");
        fly(&mut log, how).expect("the flight logs");
        if whole {
            log.finish().expect("the log finishes");
            total += started.elapsed();
        } else {
            total += started.elapsed();
            log.finish().expect("the log finishes");
        }
    }
    total
}

fn flight_log(c: &mut Criterion) {
    let file: PathBuf =
        std::env::temp_dir().join(format!("quadcart-log-bench-{}.mcap", std::process::id()));
    let mut group = c.benchmark_group("flight_log");
    group.sample_size(20);
    for (name, how, whole) in [
        ("default_mission_send_queue", Handover::Send, false),
        ("default_mission_send_whole", Handover::Send, true),
        ("default_mission_write_queue", Handover::Write, false),
        ("default_mission_write_whole", Handover::Write, true),
    ] {
        group.bench_function(name, |b| {
            b.iter_custom(|iters| timed(&file, iters, how, whole))
        });
    }
    group.finish();
    std::fs::remove_file(&file).ok();
}

criterion_group!(benches, flight_log);
criterion_main!(benches);
