//! The flight recorder: an [`Observer`] that writes a run to an MCAP log
//! ([`quadcart_log`]) that opens in Foxglove without configuration.
//!
//! At the start it stores the scenario (TOML, metadata record `scenario`),
//! the plan (`/plan/path`, `/plan/scene`: waypoints, the trajectory as a line,
//! the corridors as boxes) and the vehicle (`/vehicle/scene`: frame, rotors,
//! ring, attached to `base_link`, and the cart attached to `cart`). At every
//! controller step it writes each topic group whose rate is due
//! ([`LoggingSpec`]): the true state with `/tf`, the poses and the metrics;
//! the IMU; the command; the estimator. The summary goes in as the metadata
//! record `summary` (JSON, without the wall-clock `wall_s` and
//! `real_time_factor`, so that a run's file depends only on its scenario and
//! seed) when the run ends. The log flushes every simulated
//! second, so a killed run keeps everything up to its last second.
//!
//! Messages are handed over by value ([`FlightLog::send`]): the log's writer
//! thread encodes and compresses them while the simulation goes on.

use std::path::Path;

use nalgebra::{Vector3, Vector4};
use quadcart_core::Quaternion;
use quadcart_core::flatness::flat_attitude;
use quadcart_core::vehicle::Vehicle;
use quadcart_log::foxglove::{
    Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, LinePrimitive,
    LineType, Point3, Pose, PoseInFrame, PosesInFrame, SceneEntity, SceneUpdate, SpherePrimitive,
    Timestamp,
};
use quadcart_log::topics::{CommandMsg, EstimatorMsg, ImuMsg, MetricsMsg, StateMsg};
use quadcart_log::{
    BASE_LINK_FRAME, CART_FRAME, FlightLog, LogStats, METADATA_SCENARIO, METADATA_SUMMARY, Topic,
    WORLD_FRAME,
};
use quadcart_planner::Trajectory;

use crate::error::SimError;
use crate::flight::Sample;
use crate::observer::Observer;
use crate::scenario::{LoggingSpec, Scenario};
use crate::summary::Summary;

/// Trajectory samples per second drawn in `/plan/path` and `/plan/scene`.
const PLAN_SAMPLES_PER_SECOND: f64 = 20.0;

/// A topic group due at its own rate.
#[derive(Debug, Clone, Copy)]
struct Every {
    period: Option<f64>,
    next: f64,
}

impl Every {
    fn new(rate: f64) -> Self {
        Self {
            period: (rate > 0.0).then(|| 1.0 / rate),
            next: 0.0,
        }
    }

    /// Whether the group is due at `t` (s); advances to its next time.
    fn due(&mut self, t: f64) -> bool {
        let Some(period) = self.period else {
            return false;
        };
        if t + 1e-9 < self.next {
            return false;
        }
        // Integer steps keep the schedule free of accumulated rounding.
        let k = ((t + 1e-9) / period).floor() + 1.0;
        self.next = k * period;
        true
    }
}

/// Writes a run to an MCAP file.
pub struct Recorder {
    log: Option<FlightLog>,
    vehicle: Vehicle,
    parameter_names: Vec<&'static str>,
    state: Every,
    imu: Every,
    command: Every,
    estimator: Every,
    stats: Option<LogStats>,
}

impl Recorder {
    /// Creates the log at `path` for a run of `vehicle` with the rates of
    /// `logging`; `parameter_names` name the estimator's columns.
    ///
    /// # Errors
    /// [`SimError::Log`] when the file cannot be created.
    pub fn create(
        path: &Path,
        vehicle: &Vehicle,
        logging: &LoggingSpec,
        parameter_names: &[&'static str],
    ) -> Result<Self, SimError> {
        Ok(Self {
            log: Some(FlightLog::create(path).map_err(SimError::Log)?),
            vehicle: *vehicle,
            parameter_names: parameter_names.to_vec(),
            state: Every::new(logging.state),
            imu: Every::new(logging.imu),
            command: Every::new(logging.command),
            estimator: Every::new(logging.estimator),
            stats: None,
        })
    }

    /// Messages, chunks and bytes written, once the run has finished.
    #[must_use]
    pub fn stats(&self) -> Option<&LogStats> {
        self.stats.as_ref()
    }

    fn log(&mut self) -> Result<&mut FlightLog, SimError> {
        open(&mut self.log)
    }

    /// Finishes the file whatever `run` returned, so that everything written
    /// stays readable, then passes `run` on (its error first, then the
    /// file's).
    ///
    /// # Errors
    /// The run's error, else [`SimError::Log`] when the file cannot be
    /// finished.
    pub fn finish_after<T>(&mut self, run: Result<T, SimError>) -> Result<T, SimError> {
        let closed = self.close();
        let value = run?;
        closed?;
        Ok(value)
    }

    /// Finishes the file (indexes and statistics); also what Ctrl-C leads to.
    ///
    /// # Errors
    /// [`SimError::Log`] when the file cannot be written.
    pub fn close(&mut self) -> Result<(), SimError> {
        if let Some(log) = self.log.take() {
            self.stats = Some(log.finish().map_err(SimError::Log)?);
        }
        Ok(())
    }
}

/// The log while it is open.
fn open(log: &mut Option<FlightLog>) -> Result<&mut FlightLog, SimError> {
    log.as_mut()
        .ok_or_else(|| SimError::Observer("the flight log is already finished".to_owned()))
}

impl Observer for Recorder {
    fn start(
        &mut self,
        scenario: &Scenario,
        trajectory: &Trajectory,
        _duration: f64,
    ) -> Result<(), SimError> {
        let toml = scenario.to_toml_string()?;
        let vehicle = self.vehicle;
        let log = self.log()?;
        log.metadata(METADATA_SCENARIO, [("toml", toml)])
            .map_err(SimError::Log)?;
        let t0 = Timestamp::from_seconds(0.0);
        log.send(Topic::PlanPath, 0.0, plan_path(trajectory, t0)?)
            .map_err(SimError::Log)?;
        log.send(Topic::PlanScene, 0.0, plan_scene(trajectory, t0)?)
            .map_err(SimError::Log)?;
        log.send(Topic::VehicleScene, 0.0, vehicle_scene(&vehicle, t0))
            .map_err(SimError::Log)?;
        Ok(())
    }

    fn sample(&mut self, s: &Sample) -> Result<(), SimError> {
        let t = s.state.time;
        let stamp = Timestamp::from_seconds(t);
        let (state_due, imu_due, command_due, estimator_due) = (
            self.state.due(t),
            self.imu.due(t),
            self.command.due(t),
            self.estimator.due(t),
        );
        let names = &self.parameter_names;
        let log = open(&mut self.log)?;
        if state_due {
            let cart_pose = self.vehicle.cart().map(|c| {
                (
                    c.position(s.cart.angle),
                    Quaternion::from_rotation_vector(&(c.normal() * s.cart.angle)),
                )
            });
            log.send(
                Topic::State,
                t,
                StateMsg::from_state(&s.state, &s.centre_of_mass),
            )
            .map_err(SimError::Log)?;
            let mut transforms = vec![FrameTransform::new(
                stamp,
                WORLD_FRAME,
                BASE_LINK_FRAME,
                s.state.position,
                s.state.attitude,
            )];
            if let Some((position, rotation)) = cart_pose {
                transforms.push(FrameTransform::new(
                    stamp,
                    BASE_LINK_FRAME,
                    CART_FRAME,
                    position,
                    rotation,
                ));
            }
            log.send(Topic::Tf, t, FrameTransforms { transforms })
                .map_err(SimError::Log)?;
            let pose = |position: Vector3<f64>, attitude: Quaternion| PoseInFrame {
                timestamp: stamp,
                frame_id: WORLD_FRAME.to_owned(),
                pose: Pose::new(position, attitude),
            };
            log.send(Topic::PoseTrue, t, pose(s.state.position, s.state.attitude))
                .map_err(SimError::Log)?;
            let desired = flat_attitude(quadcart_core::GRAVITY, &s.reference)
                .map_or(Quaternion::IDENTITY, |a| a.attitude);
            log.send(Topic::PoseReference, t, pose(s.reference.position, desired))
                .map_err(SimError::Log)?;
            let metrics = MetricsMsg {
                timestamp: stamp,
                tracking_error: s.tracking_error,
                attitude_error: s.command.attitude_error,
                corridor_violation: s.corridor_violation,
            };
            log.send(Topic::Metrics, t, metrics)
                .map_err(SimError::Log)?;
        }
        if imu_due {
            let imu = ImuMsg {
                timestamp: stamp,
                ..ImuMsg::from_sample(&s.imu)
            };
            log.send(Topic::Imu, t, imu).map_err(SimError::Log)?;
        }
        if command_due {
            let w: Vector4<f64> = s.command.wrench;
            let command = CommandMsg {
                timestamp: stamp,
                u_in: s.command.u_in.into(),
                collective_thrust: w[0],
                torque: Vector3::new(w[1], w[2], w[3]).into(),
                saturated: s.command.saturated,
            };
            log.send(Topic::Command, t, command)
                .map_err(SimError::Log)?;
        }
        if estimator_due && !names.is_empty() {
            let estimator = EstimatorMsg {
                timestamp: stamp,
                parameters: names
                    .iter()
                    .zip(s.estimate)
                    .map(|(n, v)| ((*n).to_owned(), v))
                    .collect(),
                std: names
                    .iter()
                    .zip(s.estimate_std)
                    .map(|(n, v)| ((*n).to_owned(), v))
                    .collect(),
                nis: s.nis,
            };
            log.send(Topic::Estimator, t, estimator)
                .map_err(SimError::Log)?;
        }
        Ok(())
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), SimError> {
        // Wall-clock figures stay out of the file, so that the same scenario
        // and seed write the same bytes.
        let mut value = serde_json::to_value(summary)
            .map_err(|e| SimError::Observer(format!("writing the summary: {e}")))?;
        if let Some(map) = value.as_object_mut() {
            map.remove("wall_s");
            map.remove("real_time_factor");
        }
        let json = value.to_string();
        self.log()?
            .metadata(METADATA_SUMMARY, [("json", json)])
            .map_err(SimError::Log)?;
        self.close()
    }
}

/// Trajectory sample times: `PLAN_SAMPLES_PER_SECOND`, ends included.
fn plan_times(trajectory: &Trajectory) -> Vec<f64> {
    let end = trajectory.duration();
    let n = ((end * PLAN_SAMPLES_PER_SECOND).ceil() as usize).max(2);
    (0..=n).map(|k| end * k as f64 / n as f64).collect()
}

/// The heading attitude of yaw `psi` (rad).
fn heading(psi: f64) -> Quaternion {
    Quaternion::from_rotation_vector(&(Vector3::z() * psi))
}

fn plan_path(trajectory: &Trajectory, stamp: Timestamp) -> Result<PosesInFrame, SimError> {
    let times = plan_times(trajectory);
    let positions = trajectory.sample(&times, 0)?;
    let mut poses = Vec::with_capacity(times.len());
    for (t, p) in times.iter().zip(positions) {
        let yaw = if trajectory.yaw_track().is_some() {
            trajectory.yaw(*t, 0)?
        } else {
            0.0
        };
        poses.push(Pose::new(p, heading(yaw)));
    }
    Ok(PosesInFrame {
        timestamp: stamp,
        frame_id: WORLD_FRAME.to_owned(),
        poses,
    })
}

const WAYPOINT: Color = Color::rgba(1.0, 0.55, 0.0, 1.0);
const PATH: Color = Color::rgba(0.2, 0.6, 1.0, 1.0);
const CORRIDOR: Color = Color::rgba(0.3, 0.9, 0.4, 0.25);

fn plan_scene(trajectory: &Trajectory, stamp: Timestamp) -> Result<SceneUpdate, SimError> {
    let mut waypoints = SceneEntity::new(stamp, WORLD_FRAME, "waypoints", false);
    for w in trajectory.waypoints() {
        waypoints.spheres.push(SpherePrimitive {
            pose: Pose::at(*w),
            size: Vector3::repeat(0.12).into(),
            color: WAYPOINT,
        });
    }
    let mut path = SceneEntity::new(stamp, WORLD_FRAME, "trajectory", false);
    let points = trajectory.sample(&plan_times(trajectory), 0)?;
    path.lines.push(LinePrimitive {
        kind: LineType::LineStrip,
        pose: Pose::IDENTITY,
        thickness: 0.03,
        scale_invariant: false,
        points: points.into_iter().map(Point3::from).collect(),
        color: PATH,
        colors: Vec::new(),
        indices: Vec::new(),
    });
    let mut corridors = SceneEntity::new(stamp, WORLD_FRAME, "corridors", false);
    if let Some(widths) = trajectory.corridor() {
        let w = trajectory.waypoints();
        for (i, width) in widths.iter().enumerate() {
            let d = w[i + 1] - w[i];
            let Some(u) = d.try_normalize(0.0).filter(|_| width.is_finite()) else {
                continue;
            };
            // A box along the segment, 2δ wide: the ∞-norm tube of (4.26)
            // drawn in the segment's own axes.
            let rotation = Quaternion::from_rotation_matrix(&segment_axes(&u));
            corridors.cubes.push(CubePrimitive {
                pose: Pose::new((w[i] + w[i + 1]) * 0.5, rotation),
                size: Vector3::new(d.norm(), 2.0 * width, 2.0 * width).into(),
                color: CORRIDOR,
            });
        }
    }
    Ok(SceneUpdate {
        deletions: Vec::new(),
        entities: vec![waypoints, path, corridors],
    })
}

/// A rotation whose x axis is `u` (unit) and whose y axis is horizontal when it can be.
fn segment_axes(u: &Vector3<f64>) -> nalgebra::Matrix3<f64> {
    let up = if u.z.abs() < 0.99 {
        Vector3::z()
    } else {
        Vector3::x()
    };
    let y = up.cross(u).normalize();
    let z = u.cross(&y);
    nalgebra::Matrix3::from_columns(&[*u, y, z])
}

const FRAME: Color = Color::rgba(0.25, 0.25, 0.28, 1.0);
const ROTOR_CCW: Color = Color::rgba(0.1, 0.7, 0.3, 0.6);
const ROTOR_CW: Color = Color::rgba(0.8, 0.2, 0.2, 0.6);
const RING: Color = Color::rgba(0.6, 0.6, 0.65, 1.0);
const CART: Color = Color::rgba(1.0, 0.8, 0.1, 1.0);

fn vehicle_scene(vehicle: &Vehicle, stamp: Timestamp) -> SceneUpdate {
    let mut body = SceneEntity::new(stamp, BASE_LINK_FRAME, "vehicle", true);
    body.cubes.push(CubePrimitive {
        pose: Pose::IDENTITY,
        size: Vector3::new(0.12, 0.12, 0.05).into(),
        color: FRAME,
    });
    let mut arms = Vec::new();
    for rotor in vehicle.rotors() {
        arms.push(Point3::new(0.0, 0.0, 0.0));
        arms.push(rotor.position.into());
        let axis_rotation = Quaternion::from_rotation_matrix(&rotor_axes(&rotor.axis));
        body.cylinders.push(CylinderPrimitive {
            pose: Pose::new(rotor.position, axis_rotation),
            size: Vector3::new(0.2, 0.2, 0.01).into(),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: if rotor.direction > 0.0 {
                ROTOR_CCW
            } else {
                ROTOR_CW
            },
        });
    }
    body.lines
        .push(line(LineType::LineList, arms, 0.015, FRAME));
    let mut entities = vec![body];
    if let Some(cart) = vehicle.cart() {
        let ring: Vec<Point3> = (0..72)
            .map(|k| {
                let a = f64::from(k) * std::f64::consts::TAU / 72.0;
                cart.position(a).into()
            })
            .collect();
        entities[0]
            .lines
            .push(line(LineType::LineLoop, ring, 0.01, RING));
        let mut carriage = SceneEntity::new(stamp, CART_FRAME, "cart", true);
        carriage.cubes.push(CubePrimitive {
            pose: Pose::IDENTITY,
            size: Vector3::new(0.07, 0.07, 0.05).into(),
            color: CART,
        });
        entities.push(carriage);
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// A rotation taking z to the rotor axis `n` (unit).
fn rotor_axes(n: &Vector3<f64>) -> nalgebra::Matrix3<f64> {
    let m = segment_axes(n);
    // Columns (y, z, x) of the segment frame: a right-handed frame with z = n.
    nalgebra::Matrix3::from_columns(&[m.column(1).into(), m.column(2).into(), *n])
}

fn line(kind: LineType, points: Vec<Point3>, thickness: f64, color: Color) -> LinePrimitive {
    LinePrimitive {
        kind,
        pose: Pose::IDENTITY,
        thickness,
        scale_invariant: false,
        points,
        color,
        colors: Vec::new(),
        indices: Vec::new(),
    }
}
