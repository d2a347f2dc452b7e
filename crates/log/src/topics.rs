//! Every topic of a flight log, and quadcart's own messages.
//!
//! [`Topic`] is the one table: each topic's name, the schema name on its
//! channel and the message type that carries it (through
//! [`MessageSchema`], which ties a type to its schema name and JSON
//! Schema). [`FlightLog::write`](super::FlightLog::write) takes a `Topic`
//! and refuses a message of another schema, so a `StateMsg` cannot land on
//! `/imu`.
//!
//! | topic | schema | what |
//! | --- | --- | --- |
//! | `/tf` | `foxglove.FrameTransforms` | `world → base_link` (the true pose), `base_link → cart` |
//! | `/pose/true` | `foxglove.PoseInFrame` | the true pose of `base_link` in `world` |
//! | `/pose/reference` | `foxglove.PoseInFrame` | the reference (centre of mass position, yaw) in `world` |
//! | `/plan/path` | `foxglove.PosesInFrame` | the planned trajectory, sampled, in `world` |
//! | `/plan/scene` | `foxglove.SceneUpdate` | waypoints, corridors, the planned path in `world` |
//! | `/vehicle/scene` | `foxglove.SceneUpdate` | the vehicle drawn in `base_link` (frame-locked) |
//! | `/state` | `quadcart.State` | [`StateMsg`] |
//! | `/imu` | `quadcart.Imu` | [`ImuMsg`] |
//! | `/command` | `quadcart.Command` | [`CommandMsg`] |
//! | `/estimator` | `quadcart.Estimator` | [`EstimatorMsg`] |
//! | `/metrics` | `quadcart.Metrics` | [`MetricsMsg`] |

use std::collections::BTreeMap;
use std::fmt;

use nalgebra::Vector3 as NaVector3;
use quadcart_core::dynamics::State;
use quadcart_core::sensors::ImuSample;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::foxglove::{
    FrameTransforms, PoseInFrame, PosesInFrame, Quaternion, SceneUpdate, Timestamp, Vector3,
};
use super::schema::json_schema;

/// The world frame (z up).
pub const WORLD_FRAME: &str = "world";

/// The body frame: x forward, y left, z up, origin at the frame's geometric
/// centre.
pub const BASE_LINK_FRAME: &str = "base_link";

/// The cart, child of [`BASE_LINK_FRAME`].
pub const CART_FRAME: &str = "cart";

/// A message type of a topic: the schema name on its channel, and the JSON
/// Schema derived from the type.
pub trait MessageSchema: Serialize + JsonSchema {
    /// The schema name (Foxglove's well-known name, or `quadcart.*`), also
    /// the title of the JSON Schema.
    const SCHEMA_NAME: &'static str;

    /// The JSON Schema, the data of the schema record.
    #[must_use]
    fn schema() -> String {
        json_schema::<Self>()
    }

    /// Appends the message's JSON, the data of its MCAP message, to `out`:
    /// the bytes of `serde_json::to_writer`. quadcart's own message types
    /// write it by hand, faster and never failing (see the `json` module).
    ///
    /// # Errors
    /// What `serde_json` returns for a message it cannot write.
    fn write_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        serde_json::to_writer(out, self)
    }
}

/// Implements [`MessageSchema`] for each message type with its schema name,
/// writing its JSON by hand:
/// `schema_names! { StateMsg => "quadcart.State" }`.
macro_rules! schema_names {
    ($($message:ty => $name:literal),* $(,)?) => {
        $(
            impl $crate::topics::MessageSchema for $message {
                const SCHEMA_NAME: &'static str = $name;

                fn write_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
                    $crate::json::WriteJson::write_json(self, out);
                    Ok(())
                }
            }
        )*
    };
}
pub(crate) use schema_names;

/// One topic of a flight log. [`Topic::ALL`] lists them all.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Topic {
    /// `/tf`, [`FrameTransforms`].
    Tf,
    /// `/pose/true`, [`PoseInFrame`].
    PoseTrue,
    /// `/pose/reference`, [`PoseInFrame`].
    PoseReference,
    /// `/plan/path`, [`PosesInFrame`].
    PlanPath,
    /// `/plan/scene`, [`SceneUpdate`].
    PlanScene,
    /// `/vehicle/scene`, [`SceneUpdate`].
    VehicleScene,
    /// `/state`, [`StateMsg`].
    State,
    /// `/imu`, [`ImuMsg`].
    Imu,
    /// `/command`, [`CommandMsg`].
    Command,
    /// `/estimator`, [`EstimatorMsg`].
    Estimator,
    /// `/metrics`, [`MetricsMsg`].
    Metrics,
}

/// A topic's row of the table.
struct Spec {
    name: &'static str,
    schema_name: &'static str,
    schema: fn() -> String,
}

impl Spec {
    const fn of<M: MessageSchema>(name: &'static str) -> Self {
        Self {
            name,
            schema_name: M::SCHEMA_NAME,
            schema: M::schema,
        }
    }
}

impl Topic {
    /// Every topic, in the order of the table.
    pub const ALL: [Self; 11] = [
        Self::Tf,
        Self::PoseTrue,
        Self::PoseReference,
        Self::PlanPath,
        Self::PlanScene,
        Self::VehicleScene,
        Self::State,
        Self::Imu,
        Self::Command,
        Self::Estimator,
        Self::Metrics,
    ];

    /// The table: the one place that lists every topic.
    const fn spec(self) -> Spec {
        match self {
            Self::Tf => Spec::of::<FrameTransforms>("/tf"),
            Self::PoseTrue => Spec::of::<PoseInFrame>("/pose/true"),
            Self::PoseReference => Spec::of::<PoseInFrame>("/pose/reference"),
            Self::PlanPath => Spec::of::<PosesInFrame>("/plan/path"),
            Self::PlanScene => Spec::of::<SceneUpdate>("/plan/scene"),
            Self::VehicleScene => Spec::of::<SceneUpdate>("/vehicle/scene"),
            Self::State => Spec::of::<StateMsg>("/state"),
            Self::Imu => Spec::of::<ImuMsg>("/imu"),
            Self::Command => Spec::of::<CommandMsg>("/command"),
            Self::Estimator => Spec::of::<EstimatorMsg>("/estimator"),
            Self::Metrics => Spec::of::<MetricsMsg>("/metrics"),
        }
    }

    /// The topic name, e.g. `/tf`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        self.spec().name
    }

    /// The schema name on the topic's channel, e.g. `foxglove.FrameTransforms`.
    #[must_use]
    pub const fn schema_name(self) -> &'static str {
        self.spec().schema_name
    }

    /// The JSON Schema of the topic's messages.
    #[must_use]
    pub fn schema(self) -> String {
        (self.spec().schema)()
    }

    /// The topic called `name`, if it is one of the table's.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|topic| topic.name() == name)
    }
}

impl fmt::Display for Topic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// ZYX Euler angles, rad.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "quadcart.EulerAngles")]
pub struct EulerAngles {
    /// Roll, about x.
    pub roll: f64,
    /// Pitch, about y.
    pub pitch: f64,
    /// Yaw, about z.
    pub yaw: f64,
}

/// The true state of the vehicle (`quadcart.State`, on `/state`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StateMsg {
    /// Simulated time.
    pub timestamp: Timestamp,
    /// Position of the body-frame origin, world, m.
    pub position: Vector3,
    /// Velocity of the body-frame origin, world, m/s.
    pub velocity: Vector3,
    /// Attitude, body to world.
    pub attitude: Quaternion,
    /// The attitude as ZYX Euler angles, rad (for plots).
    pub euler: EulerAngles,
    /// Body rates, body frame, rad/s.
    pub omega: Vector3,
    /// Motor states `u_i ∈ [0, 1]` (normalised rotor speeds).
    pub motor: [f64; 4],
    /// Cart angle on its ring, rad.
    pub cart_angle: f64,
    /// Combined centre of mass, world, m.
    pub centre_of_mass: Vector3,
}

impl StateMsg {
    /// The message of `state` (its time, in the timestamp) with the
    /// combined centre of mass `centre_of_mass` (world, m).
    #[must_use]
    pub fn from_state(state: &State, centre_of_mass: &NaVector3<f64>) -> Self {
        let rpy = state.attitude.to_euler_zyx();
        Self {
            timestamp: Timestamp::from_seconds(state.time),
            position: state.position.into(),
            velocity: state.velocity.into(),
            attitude: state.attitude.into(),
            euler: EulerAngles {
                roll: rpy.x,
                pitch: rpy.y,
                yaw: rpy.z,
            },
            omega: state.omega.into(),
            motor: state.motor.into(),
            cart_angle: state.cart_angle,
            centre_of_mass: centre_of_mass.into(),
        }
    }
}

/// One IMU sample (`quadcart.Imu`, on `/imu`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ImuMsg {
    /// Sample time.
    pub timestamp: Timestamp,
    /// Measured body rates, rad/s.
    pub gyro: Vector3,
    /// Measured specific force, body axes, m/s².
    pub accel: Vector3,
}

impl ImuMsg {
    /// The message of `sample` (its time, in the timestamp).
    #[must_use]
    pub fn from_sample(sample: &ImuSample) -> Self {
        Self {
            timestamp: Timestamp::from_seconds(sample.time),
            gyro: sample.gyro.into(),
            accel: sample.accel.into(),
        }
    }
}

/// The controller's output (`quadcart.Command`, on `/command`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CommandMsg {
    /// Time the command was computed.
    pub timestamp: Timestamp,
    /// Motor commands `u_in`, as sent (in `[0, 1]` unless saturated).
    pub u_in: [f64; 4],
    /// Desired collective thrust, N.
    pub collective_thrust: f64,
    /// Desired torque about the centre of mass, body frame, N·m.
    pub torque: Vector3,
    /// Whether any motor command was clipped to `[0, 1]`.
    pub saturated: bool,
}

/// The parameter estimator (`quadcart.Estimator`, on `/estimator`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EstimatorMsg {
    /// Time of the estimate.
    pub timestamp: Timestamp,
    /// Estimated parameters by name, physical units.
    pub parameters: BTreeMap<String, f64>,
    /// Their standard deviations, by the same names.
    pub std: BTreeMap<String, f64>,
    /// The last normalised innovation squared, `null` before the first update.
    pub nis: Option<f64>,
}

/// How well the vehicle tracks (`quadcart.Metrics`, on `/metrics`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MetricsMsg {
    /// Simulated time.
    pub timestamp: Timestamp,
    /// `|centre of mass − reference position|`, m.
    pub tracking_error: f64,
    /// Angle between the attitude and the reference attitude, rad.
    pub attitude_error: f64,
    /// Distance of the centre of mass outside the corridor, m (0 inside).
    pub corridor_violation: f64,
}

schema_names! {
    StateMsg => "quadcart.State",
    ImuMsg => "quadcart.Imu",
    CommandMsg => "quadcart.Command",
    EstimatorMsg => "quadcart.Estimator",
    MetricsMsg => "quadcart.Metrics",
}
