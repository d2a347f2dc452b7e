//! The MCAP flight log: every message type through a file and back, the
//! topic table and its schemas (each message read back validated against
//! its channel's schema by the `jsonschema` crate, and each key it has
//! required), byte-identical files from identical calls, and reading what a
//! killed run leaves: truncated at each flush, in the middle of the next
//! chunk, or abandoned with its buffers unwritten.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use std::collections::BTreeMap;
use std::error::Error;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use jsonschema::Validator;
use nalgebra::{Vector3 as NaVector3, Vector4};
use quadcart_core::Quaternion as CoreQuaternion;
use quadcart_core::dynamics::State;
use quadcart_core::sensors::ImuSample;
use quadcart_log::foxglove::{
    Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform, FrameTransforms,
    LinePrimitive, LineType, Point3, Pose, PoseInFrame, PosesInFrame, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, Timestamp, Unused, Vector3,
};
use quadcart_log::topics::{CommandMsg, EstimatorMsg, EulerAngles, ImuMsg, MetricsMsg, StateMsg};
use quadcart_log::{
    self as log, BASE_LINK_FRAME, CART_FRAME, FlightLog, LogError, LogMessage, MessageSchema,
    Topic, WORLD_FRAME,
};
use serde_json::Value;

type TestResult = Result<(), Box<dyn Error>>;

/// A directory of its own for one test, removed afterwards.
struct Scratch(PathBuf);

impl Scratch {
    fn new(test: &str) -> Result<Self, Box<dyn Error>> {
        let dir = std::env::temp_dir().join(format!("quadcart-log-{}-{test}", std::process::id()));
        if dir.exists() {
            fs::remove_dir_all(&dir)?;
        }
        fs::create_dir_all(&dir)?;
        Ok(Self(dir))
    }

    fn file(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// An attitude that is not symmetric in any of its components, so a swap of
/// `w` with `x` (or any other) shows.
fn attitude() -> CoreQuaternion {
    CoreQuaternion::from_euler_zyx(0.1, -0.2, 0.7)
}

fn ts(time_s: f64) -> Timestamp {
    Timestamp::from_seconds(time_s)
}

fn tf(t: f64) -> FrameTransforms {
    FrameTransforms {
        transforms: vec![
            FrameTransform::new(
                ts(t),
                WORLD_FRAME,
                BASE_LINK_FRAME,
                NaVector3::new(1.0 + t, -2.0, 3.25),
                attitude(),
            ),
            FrameTransform::new(
                ts(t),
                BASE_LINK_FRAME,
                CART_FRAME,
                NaVector3::new(0.35 * t.cos(), 0.35 * t.sin(), -0.1),
                Quaternion::IDENTITY,
            ),
        ],
    }
}

fn pose(t: f64) -> PoseInFrame {
    PoseInFrame {
        timestamp: ts(t),
        frame_id: WORLD_FRAME.to_owned(),
        pose: Pose::new(NaVector3::new(t, 2.0 * t, 1.5), attitude()),
    }
}

fn path(t: f64) -> PosesInFrame {
    PosesInFrame {
        timestamp: ts(t),
        frame_id: WORLD_FRAME.to_owned(),
        poses: (0..5)
            .map(|k| Pose::at(NaVector3::new(f64::from(k), 0.5 * f64::from(k), 1.0)))
            .collect(),
    }
}

fn plan_scene(t: f64) -> SceneUpdate {
    let mut entity = SceneEntity::new(ts(t), WORLD_FRAME, "plan", false);
    entity.lines.push(LinePrimitive {
        kind: LineType::LineStrip,
        pose: Pose::IDENTITY,
        thickness: 0.02,
        scale_invariant: false,
        points: (0..4)
            .map(|k| Point3::new(f64::from(k), 1.0, 1.0 / 3.0))
            .collect(),
        color: Color::rgba(0.1, 0.6, 1.0, 1.0),
        colors: Vec::new(),
        indices: Vec::new(),
    });
    entity.spheres.push(SpherePrimitive {
        pose: Pose::at(NaVector3::new(3.0, 1.0, 1.0)),
        size: Vector3::new(0.1, 0.1, 0.1),
        color: Color::rgba(1.0, 0.5, 0.0, 0.8),
    });
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![entity],
    }
}

fn vehicle_scene(t: f64) -> SceneUpdate {
    let mut body = SceneEntity::new(ts(t), BASE_LINK_FRAME, "vehicle", true);
    body.cubes.push(CubePrimitive {
        pose: Pose::IDENTITY,
        size: Vector3::new(0.3, 0.3, 0.05),
        color: Color::rgba(0.3, 0.3, 0.3, 1.0),
    });
    body.cylinders.push(CylinderPrimitive {
        pose: Pose::at(NaVector3::new(0.25, 0.25, 0.05)),
        size: Vector3::new(0.25, 0.25, 0.01),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: Color::rgba(0.0, 0.0, 0.0, 0.5),
    });
    body.lines.push(LinePrimitive {
        kind: LineType::LineLoop,
        thickness: 2.0,
        scale_invariant: true,
        points: (0..8)
            .map(|k| {
                let a = f64::from(k) * std::f64::consts::FRAC_PI_4;
                Point3::new(0.35 * a.cos(), 0.35 * a.sin(), -0.1)
            })
            .collect(),
        ..LinePrimitive::default()
    });
    body.lifetime = Duration { sec: 2, nsec: 5 };
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![body],
    }
}

fn state(t: f64) -> StateMsg {
    let core = State {
        time: t,
        position: NaVector3::new(0.5 * t, -1.0, 2.0 + t * t),
        velocity: NaVector3::new(0.5, 0.0, 2.0 * t),
        attitude: attitude(),
        omega: NaVector3::new(0.01, -0.02, 0.3),
        motor: Vector4::new(0.51, 0.52, 0.53, 0.54),
        cart_angle: 0.25 * t,
    };
    StateMsg::from_state(&core, &NaVector3::new(0.5 * t, -1.0, 1.9 + t * t))
}

fn imu(t: f64) -> ImuMsg {
    ImuMsg::from_sample(&ImuSample {
        time: t,
        gyro: NaVector3::new(1e-3, -2e-3, 0.3 + t),
        accel: NaVector3::new(0.05, -0.01, 9.81 - t / 7.0),
    })
}

fn command(t: f64) -> CommandMsg {
    CommandMsg {
        timestamp: ts(t),
        u_in: [0.5, 0.6, 0.7, 1.0],
        collective_thrust: 16.2 + t,
        torque: Vector3::new(0.01, -0.02, 0.003),
        saturated: t > 0.5,
    }
}

fn estimator(t: f64, nis: Option<f64>) -> EstimatorMsg {
    let names = [
        "max_thrust_over_mass",
        "cog_offset_x",
        "motor_time_constant",
    ];
    EstimatorMsg {
        timestamp: ts(t),
        parameters: names
            .iter()
            .zip([23.1 + t, -0.004, 0.03])
            .map(|(name, value)| ((*name).to_owned(), value))
            .collect(),
        std: names
            .iter()
            .zip([0.5, 1e-3, 2e-3 / (1.0 + t)])
            .map(|(name, value)| ((*name).to_owned(), value))
            .collect(),
        nis,
    }
}

fn metrics(t: f64) -> MetricsMsg {
    MetricsMsg {
        timestamp: ts(t),
        tracking_error: 0.01 * t,
        attitude_error: 0.002,
        corridor_violation: 0.0,
    }
}

/// One message of every type, each with the topic it goes on and its time.
#[derive(Debug, Clone, PartialEq)]
enum Sent {
    Tf(FrameTransforms),
    Pose(Topic, PoseInFrame),
    Path(PosesInFrame),
    Scene(Topic, SceneUpdate),
    State(StateMsg),
    Imu(ImuMsg),
    Command(CommandMsg),
    Estimator(EstimatorMsg),
    Metrics(MetricsMsg),
}

impl Sent {
    fn topic(&self) -> Topic {
        match self {
            Self::Tf(_) => Topic::Tf,
            Self::Pose(topic, _) | Self::Scene(topic, _) => *topic,
            Self::Path(_) => Topic::PlanPath,
            Self::State(_) => Topic::State,
            Self::Imu(_) => Topic::Imu,
            Self::Command(_) => Topic::Command,
            Self::Estimator(_) => Topic::Estimator,
            Self::Metrics(_) => Topic::Metrics,
        }
    }

    fn write(&self, flight_log: &mut FlightLog, t: f64) -> Result<(), LogError> {
        let topic = self.topic();
        match self {
            Self::Tf(m) => flight_log.write(topic, t, m),
            Self::Pose(_, m) => flight_log.write(topic, t, m),
            Self::Path(m) => flight_log.write(topic, t, m),
            Self::Scene(_, m) => flight_log.write(topic, t, m),
            Self::State(m) => flight_log.write(topic, t, m),
            Self::Imu(m) => flight_log.write(topic, t, m),
            Self::Command(m) => flight_log.write(topic, t, m),
            Self::Estimator(m) => flight_log.write(topic, t, m),
            Self::Metrics(m) => flight_log.write(topic, t, m),
        }
    }

    /// The message as JSON, as the writer writes it.
    fn json(&self) -> serde_json::Result<Value> {
        match self {
            Self::Tf(m) => serde_json::to_value(m),
            Self::Pose(_, m) => serde_json::to_value(m),
            Self::Path(m) => serde_json::to_value(m),
            Self::Scene(_, m) => serde_json::to_value(m),
            Self::State(m) => serde_json::to_value(m),
            Self::Imu(m) => serde_json::to_value(m),
            Self::Command(m) => serde_json::to_value(m),
            Self::Estimator(m) => serde_json::to_value(m),
            Self::Metrics(m) => serde_json::to_value(m),
        }
    }

    /// The message's JSON as [`MessageSchema::write_json`] writes it, and
    /// as `serde_json` does.
    fn json_both_ways(&self) -> serde_json::Result<(Vec<u8>, Vec<u8>)> {
        fn both<M: MessageSchema>(m: &M) -> serde_json::Result<(Vec<u8>, Vec<u8>)> {
            let mut written = Vec::new();
            m.write_json(&mut written)?;
            Ok((written, serde_json::to_vec(m)?))
        }
        match self {
            Self::Tf(m) => both(m),
            Self::Pose(_, m) => both(m),
            Self::Path(m) => both(m),
            Self::Scene(_, m) => both(m),
            Self::State(m) => both(m),
            Self::Imu(m) => both(m),
            Self::Command(m) => both(m),
            Self::Estimator(m) => both(m),
            Self::Metrics(m) => both(m),
        }
    }

    /// The message read back as the type `self` was sent as.
    fn decode_like(&self, message: &LogMessage) -> Result<Self, LogError> {
        Ok(match self {
            Self::Tf(_) => Self::Tf(message.parse()?),
            Self::Pose(topic, _) => Self::Pose(*topic, message.parse()?),
            Self::Path(_) => Self::Path(message.parse()?),
            Self::Scene(topic, _) => Self::Scene(*topic, message.parse()?),
            Self::State(_) => Self::State(message.parse()?),
            Self::Imu(_) => Self::Imu(message.parse()?),
            Self::Command(_) => Self::Command(message.parse()?),
            Self::Estimator(_) => Self::Estimator(message.parse()?),
            Self::Metrics(_) => Self::Metrics(message.parse()?),
        })
    }
}

/// Every topic at time `t` (the estimator's NIS absent at the start).
fn every_message(t: f64) -> Vec<Sent> {
    vec![
        Sent::Tf(tf(t)),
        Sent::Pose(Topic::PoseTrue, pose(t)),
        Sent::Pose(Topic::PoseReference, pose(t + 0.01)),
        Sent::Path(path(t)),
        Sent::Scene(Topic::PlanScene, plan_scene(t)),
        Sent::Scene(Topic::VehicleScene, vehicle_scene(t)),
        Sent::State(state(t)),
        Sent::Imu(imu(t)),
        Sent::Command(command(t)),
        Sent::Estimator(estimator(t, (t > 0.0).then_some(3.7 + t))),
        Sent::Metrics(metrics(t)),
    ]
}

/// The times of the round trip: steps of 0.1 s, whose sums are not exact in
/// binary, across a whole second.
fn round_trip_times() -> Vec<f64> {
    let mut times = Vec::new();
    let mut t = 0.0;
    for _ in 0..13 {
        times.push(t);
        t += 0.1;
    }
    times
}

/// Writes every message at every time of [`round_trip_times`], with the
/// scenario first and the summary last; returns what was sent, in order.
fn write_round_trip(file: &Path) -> Result<Vec<(f64, Sent)>, Box<dyn Error>> {
    let mut flight_log = FlightLog::create(file)?;
    flight_log.metadata(log::METADATA_SCENARIO, [("toml", "duration = 1.2\n")])?;
    let mut sent = Vec::new();
    for t in round_trip_times() {
        for message in every_message(t) {
            message.write(&mut flight_log, t)?;
            sent.push((t, message));
        }
    }
    flight_log.metadata(
        log::METADATA_SUMMARY,
        [("json", r#"{"tracking_rmse_m":0.01}"#)],
    )?;
    let stats = flight_log.finish()?;
    assert_eq!(stats.messages, sent.len() as u64);
    assert_eq!(stats.bytes, fs::metadata(file)?.len());
    Ok(sent)
}

#[test]
fn every_message_type_round_trips_through_a_file() -> TestResult {
    let scratch = Scratch::new("round-trip")?;
    let file = scratch.file("flight.mcap");
    let sent = write_round_trip(&file)?;

    let (messages, damage) = log::read_messages(&file)?;
    assert_eq!(damage, None);
    assert_eq!(messages.len(), sent.len());
    let mut sequences: BTreeMap<&str, u32> = BTreeMap::new();
    for ((t, original), message) in sent.iter().zip(&messages) {
        let topic = original.topic();
        assert_eq!(message.topic, topic.name());
        let expected_ns = (t * 1e9).round() as u64;
        assert_eq!(message.log_time_ns, expected_ns, "{topic} at {t}");
        assert_eq!(message.publish_time_ns, expected_ns);
        let sequence = sequences.entry(topic.name()).or_insert(0);
        assert_eq!(message.sequence, *sequence, "{topic}");
        *sequence += 1;
        assert_eq!(&original.decode_like(message)?, original, "{topic} at {t}");
    }
    assert_eq!(sequences.len(), Topic::ALL.len(), "every topic was written");
    Ok(())
}

#[test]
fn every_message_type_writes_the_json_serde_json_writes() -> TestResult {
    let mut messages: Vec<Sent> = [0.0, 0.1, 1.0 / 3.0, 17.25, 1e6 + 0.7]
        .into_iter()
        .flat_map(every_message)
        .collect();
    // Numbers JSON has no literal for, and strings that need escaping.
    let odd = "a \"frame\" \\ \u{1}\t\n é 🛸";
    let mut odd_tf = tf(0.5);
    odd_tf.transforms[0].parent_frame_id = odd.to_owned();
    odd_tf.transforms[1].translation = Vector3::new(f64::NAN, f64::INFINITY, -0.0);
    messages.push(Sent::Tf(odd_tf));
    let mut odd_estimator = estimator(0.5, Some(f64::NEG_INFINITY));
    odd_estimator
        .parameters
        .insert(odd.to_owned(), f64::MIN_POSITIVE);
    messages.push(Sent::Estimator(odd_estimator));
    messages.push(Sent::Estimator(estimator(0.5, None)));
    let mut odd_scene = vehicle_scene(0.5);
    odd_scene.entities[0].id = odd.to_owned();
    odd_scene.entities[0].lines[0].colors = vec![Color::rgba(f64::NAN, 0.0, 1.0, 5e-324)];
    odd_scene.entities[0].lines[0].indices = vec![0, 7, u32::MAX];
    messages.push(Sent::Scene(Topic::VehicleScene, odd_scene));
    for message in &messages {
        let (written, serde) = message.json_both_ways()?;
        assert_eq!(
            String::from_utf8(written)?,
            String::from_utf8(serde)?,
            "{message:?}"
        );
    }
    Ok(())
}

#[test]
fn message_bodies_carry_the_log_time() -> TestResult {
    let scratch = Scratch::new("body-time")?;
    let file = scratch.file("flight.mcap");
    write_round_trip(&file)?;
    let (messages, _) = log::read_messages(&file)?;
    for message in messages {
        let json = message.json()?;
        let stamp = match message.topic.as_str() {
            "/tf" => &json["transforms"][0]["timestamp"],
            "/plan/scene" | "/vehicle/scene" => &json["entities"][0]["timestamp"],
            _ => &json["timestamp"],
        };
        let stamp: Timestamp = serde_json::from_value(stamp.clone())?;
        let offset = if message.topic == "/pose/reference" {
            10_000_000
        } else {
            0
        };
        assert_eq!(
            stamp.as_nanos(),
            message.log_time_ns + offset,
            "{}",
            message.topic
        );
    }
    Ok(())
}

#[test]
fn inspect_lists_topics_schemas_times_and_metadata() -> TestResult {
    let scratch = Scratch::new("inspect")?;
    let file = scratch.file("flight.mcap");
    let sent = write_round_trip(&file)?;
    let info = log::inspect(&file)?;

    assert_eq!(info.damage, None);
    assert_eq!(
        info.library,
        concat!("quadcart-log/", env!("CARGO_PKG_VERSION"))
    );
    assert_eq!(info.message_count, sent.len() as u64);
    assert_eq!(info.start_ns, Some(0));
    assert_eq!(info.end_ns, Some(1_200_000_000));
    assert!((info.duration_s() - 1.2).abs() < 1e-12);

    let expected = [
        ("/command", "quadcart.Command"),
        ("/estimator", "quadcart.Estimator"),
        ("/imu", "quadcart.Imu"),
        ("/metrics", "quadcart.Metrics"),
        ("/plan/path", "foxglove.PosesInFrame"),
        ("/plan/scene", "foxglove.SceneUpdate"),
        ("/pose/reference", "foxglove.PoseInFrame"),
        ("/pose/true", "foxglove.PoseInFrame"),
        ("/state", "quadcart.State"),
        ("/tf", "foxglove.FrameTransforms"),
        ("/vehicle/scene", "foxglove.SceneUpdate"),
    ];
    let listed: Vec<(&str, &str)> = info
        .topics
        .iter()
        .map(|t| (t.topic.as_str(), t.schema_name.as_str()))
        .collect();
    assert_eq!(listed, expected);
    for topic in &info.topics {
        assert_eq!(topic.message_encoding, "json");
        assert_eq!(topic.schema_encoding, "jsonschema");
        assert_eq!(topic.message_count, round_trip_times().len() as u64);
        let table = Topic::from_name(&topic.topic).ok_or("a topic outside the table")?;
        assert_eq!(topic.schema, table.schema(), "{}", topic.topic);
    }

    let names: Vec<&str> = info.metadata.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["scenario", "summary"]);
    let scenario = info.metadata(log::METADATA_SCENARIO).ok_or("no scenario")?;
    assert_eq!(
        scenario.entries.get("toml").map(String::as_str),
        Some("duration = 1.2\n")
    );
    let summary = info.metadata(log::METADATA_SUMMARY).ok_or("no summary")?;
    let summary: Value = serde_json::from_str(summary.entries.get("json").ok_or("no json")?)?;
    assert_eq!(summary["tracking_rmse_m"], 0.01);

    let shown = info.to_string();
    assert!(shown.contains("/vehicle/scene"), "{shown}");
    assert!(shown.contains("intact:   yes"), "{shown}");
    Ok(())
}

#[test]
fn inspect_without_the_summary_counts_the_same_by_scanning() -> TestResult {
    let scratch = Scratch::new("inspect-scan")?;
    let file = scratch.file("flight.mcap");
    write_round_trip(&file)?;
    let bytes = fs::read(&file)?;
    let summary_start = usize::try_from(mcap::read::footer(&bytes)?.summary_start)?;
    assert!(summary_start > 0 && summary_start < bytes.len());

    let cut = scratch.file("cut.mcap");
    fs::write(&cut, &bytes[..summary_start])?;
    let from_summary = log::inspect(&file)?;
    let scanned = log::inspect(&cut)?;
    let damage = scanned
        .damage
        .clone()
        .ok_or("a file without summary is not intact")?;
    assert!(damage.contains("no intact summary section"), "{damage}");
    assert!(damage.contains("cut.mcap"), "{damage}");
    let scanned = log::LogInfo {
        path: file.clone(),
        damage: None,
        ..scanned
    };
    assert_eq!(scanned, from_summary);
    Ok(())
}

/// The schema of `topic` as JSON.
fn schema_of(topic: Topic) -> Result<Value, Box<dyn Error>> {
    Ok(serde_json::from_str(&topic.schema())?)
}

#[test]
fn the_topic_table_names_every_schema() -> TestResult {
    let mut names: Vec<&str> = Topic::ALL.iter().map(|t| t.name()).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), Topic::ALL.len(), "topic names are unique");
    for topic in Topic::ALL {
        assert_eq!(Topic::from_name(topic.name()), Some(topic));
        assert_eq!(topic.to_string(), topic.name());
        let schema = schema_of(topic)?;
        assert_eq!(schema["title"], topic.schema_name(), "{topic}");
        assert_eq!(schema["type"], "object");
        // Foxglove's schema reader follows no reference: all of it inline.
        assert_eq!(schema.get("$defs"), None, "{topic}");
        assert!(!topic.schema().contains("\"$ref\""), "{topic}");
        let package = topic.schema_name().split('.').next();
        assert!(matches!(package, Some("foxglove" | "quadcart")), "{topic}");
    }
    assert_eq!(Topic::from_name("/nope"), None);
    assert_eq!(Topic::Tf.schema_name(), FrameTransforms::SCHEMA_NAME);
    assert_eq!(Topic::PoseTrue.schema_name(), "foxglove.PoseInFrame");
    assert_eq!(Topic::PoseReference.schema_name(), "foxglove.PoseInFrame");
    assert_eq!(Topic::PlanPath.schema_name(), "foxglove.PosesInFrame");
    assert_eq!(Topic::PlanScene.schema_name(), "foxglove.SceneUpdate");
    assert_eq!(Topic::VehicleScene.schema_name(), "foxglove.SceneUpdate");
    assert_eq!(Topic::State.schema_name(), "quadcart.State");
    assert_eq!(log::MESSAGE_ENCODING, "json");
    assert_eq!(log::SCHEMA_ENCODING, "jsonschema");
    Ok(())
}

/// The validator of `topic`'s schema (a JSON Schema 2020-12 validator, not
/// one of the log's own).
fn validator_of(topic: Topic) -> Result<Validator, Box<dyn Error>> {
    Ok(jsonschema::validator_for(&schema_of(topic)?)?)
}

/// Every error `validator` finds in `instance`, as `(keyword, where)`.
fn errors(validator: &Validator, instance: &Value) -> Vec<(String, String)> {
    validator
        .iter_errors(instance)
        .map(|error| {
            (
                error.kind().keyword().to_owned(),
                error.instance_path().to_string(),
            )
        })
        .collect()
}

/// The JSON pointer of every key of every object in `value`, with the
/// pointer of the object it is in and the key itself.
fn every_key(value: &Value, at: &str, keys: &mut Vec<(String, String)>) {
    match value {
        Value::Object(object) => {
            for (key, field) in object {
                keys.push((at.to_owned(), key.clone()));
                every_key(field, &format!("{at}/{key}"), keys);
            }
        }
        Value::Array(items) => {
            for (k, item) in items.iter().enumerate() {
                every_key(item, &format!("{at}/{k}"), keys);
            }
        }
        _ => {}
    }
}

#[test]
fn every_message_read_back_validates_against_its_schema() -> TestResult {
    let scratch = Scratch::new("validate")?;
    let file = scratch.file("flight.mcap");
    write_round_trip(&file)?;
    let (messages, _) = log::read_messages(&file)?;
    let validators: BTreeMap<Topic, Validator> = Topic::ALL
        .into_iter()
        .map(|topic| Ok((topic, validator_of(topic)?)))
        .collect::<Result<_, Box<dyn Error>>>()?;
    let mut checked = BTreeMap::new();
    for message in &messages {
        let topic = Topic::from_name(&message.topic).ok_or("a topic outside the table")?;
        let json = message.json()?;
        assert_eq!(
            errors(&validators[&topic], &json),
            [],
            "{topic} at {} ns",
            message.log_time_ns
        );
        *checked.entry(topic).or_insert(0) += 1;
    }
    assert_eq!(checked.len(), Topic::ALL.len());
    // The fields the brief asks for, by name.
    let state = messages
        .iter()
        .find(|m| m.topic == "/state")
        .ok_or("no state")?
        .json()?;
    for key in [
        "position",
        "velocity",
        "attitude",
        "omega",
        "motor",
        "cart_angle",
    ] {
        assert!(state.get(key).is_some(), "/state has no {key}");
    }
    assert_eq!(
        state["attitude"].as_object().map(|q| q.len()),
        Some(4),
        "a quaternion is {{x, y, z, w}}"
    );
    Ok(())
}

/// Every key the writer writes is one a reader can rely on: without it, the
/// message fails its schema's `required`, at the object it was taken from.
/// The estimator's `parameters` and `std` are maps: their keys are the
/// parameters' names, free.
#[test]
fn a_message_without_any_one_of_its_keys_fails_validation() -> TestResult {
    let maps = ["/parameters", "/std"];
    for message in every_message(0.5) {
        let topic = message.topic();
        let validator = validator_of(topic)?;
        let json = message.json()?;
        let mut keys = Vec::new();
        every_key(&json, "", &mut keys);
        assert!(keys.len() > 3, "{topic}");
        for (at, key) in keys {
            if maps.contains(&at.as_str()) {
                continue;
            }
            let mut without = json.clone();
            without
                .pointer_mut(&at)
                .and_then(Value::as_object_mut)
                .and_then(|object| object.remove(&key))
                .ok_or("no such key")?;
            assert_eq!(
                errors(&validator, &without),
                [("required".to_owned(), at.clone())],
                "{topic}: without {at}/{key}"
            );
        }
    }
    Ok(())
}

#[test]
fn the_schema_check_catches_missing_keys_wrong_types_and_strays() -> TestResult {
    let validator = validator_of(Topic::State)?;
    let good = serde_json::to_value(state(0.3))?;
    assert_eq!(errors(&validator, &good), []);
    let error = |change: &dyn Fn(&mut Value)| {
        let mut bad = good.clone();
        change(&mut bad);
        errors(&validator, &bad)
    };
    let one = |keyword: &str, at: &str| vec![(keyword.to_owned(), at.to_owned())];

    let missing = error(&|v| {
        v.as_object_mut().map(|o| o.remove("timestamp"));
    });
    assert_eq!(missing, one("required", ""));
    let wrong = error(&|v| v["timestamp"]["nsec"] = Value::from("zero"));
    assert_eq!(wrong, one("type", "/timestamp/nsec"));
    let late = error(&|v| v["timestamp"]["nsec"] = Value::from(1_000_000_000));
    assert_eq!(late, one("maximum", "/timestamp/nsec"));
    let short = error(&|v| v["motor"] = serde_json::json!([0.5, 0.5, 0.5]));
    assert_eq!(short, one("minItems", "/motor"));
    let stray = error(&|v| v["extra"] = Value::from(1));
    assert_eq!(stray, one("additionalProperties", ""));
    let nested_stray = error(&|v| v["attitude"]["extra"] = Value::from(1));
    assert_eq!(nested_stray, one("additionalProperties", "/attitude"));

    // An absent NIS is written as null, which the schema allows.
    let before_update = serde_json::to_value(estimator(0.0, None))?;
    assert_eq!(before_update["nis"], Value::Null);
    assert_eq!(errors(&validator_of(Topic::Estimator)?, &before_update), []);

    let scene = validator_of(Topic::VehicleScene)?;
    let good_scene = serde_json::to_value(vehicle_scene(0.0))?;
    assert_eq!(errors(&scene, &good_scene), []);
    let mut bad_kind = good_scene.clone();
    bad_kind["entities"][0]["lines"][0]["type"] = Value::from(7);
    assert_eq!(
        errors(&scene, &bad_kind),
        one("oneOf", "/entities/0/lines/0/type")
    );
    // quadcart draws no text, so a scene with one is not what it writes.
    let mut text = good_scene;
    text["entities"][0]["texts"] = serde_json::json!([{}]);
    assert_eq!(errors(&scene, &text), one("not", "/entities/0/texts/0"));
    Ok(())
}

#[test]
fn the_same_calls_write_the_same_bytes() -> TestResult {
    let scratch = Scratch::new("determinism")?;
    let first = scratch.file("first.mcap");
    let second = scratch.file("second.mcap");
    write_round_trip(&first)?;
    write_round_trip(&second)?;
    let (a, b) = (fs::read(&first)?, fs::read(&second)?);
    assert!(a.len() > 1000);
    assert!(a == b, "two identical runs wrote different files");

    // And the comparison can fail: one value differs, the file differs.
    let third = scratch.file("third.mcap");
    let mut flight_log = FlightLog::create(&third)?;
    flight_log.metadata(log::METADATA_SCENARIO, [("toml", "duration = 1.2\n")])?;
    for t in round_trip_times() {
        for message in every_message(t) {
            let message = match message {
                Sent::Metrics(mut m) if t == 0.0 => {
                    m.attitude_error = 0.0021;
                    Sent::Metrics(m)
                }
                other => other,
            };
            message.write(&mut flight_log, t)?;
        }
    }
    flight_log.metadata(
        log::METADATA_SUMMARY,
        [("json", r#"{"tracking_rmse_m":0.01}"#)],
    )?;
    flight_log.finish()?;
    assert!(fs::read(&third)? != a);
    Ok(())
}

/// Writes `/imu` and `/state` at 100 Hz and a barely compressible
/// `/plan/path` at 10 Hz for `seconds` s, with an explicit flush at the end
/// of every whole second; returns the file's size (read from the file
/// system) and the number of messages written, after the header and after
/// each flush. Each chunk compresses to several zstd blocks, so a reader
/// that decoded a cut chunk as far as it goes would return some of its
/// messages.
fn write_with_flushes(file: &Path, seconds: u32) -> Result<Vec<(u64, usize)>, Box<dyn Error>> {
    let mut flight_log = FlightLog::create(file)?;
    let mut flushes = vec![(fs::metadata(file)?.len(), 0)];
    let mut count = 0;
    let mut seed = 11;
    for step in 0..seconds * 100 {
        let t = f64::from(step) / 100.0;
        flight_log.write(Topic::Imu, t, &imu(t))?;
        flight_log.write(Topic::State, t, &state(t))?;
        count += 2;
        if step % 10 == 0 {
            flight_log.write(Topic::PlanPath, t, &noisy_path(t, &mut seed))?;
            count += 1;
        }
        if step % 100 == 99 {
            flight_log.flush()?;
            flushes.push((fs::metadata(file)?.len(), count));
        }
    }
    flight_log.finish()?;
    Ok(flushes)
}

#[test]
fn flush_puts_every_message_so_far_on_disk() -> TestResult {
    let scratch = Scratch::new("flush")?;
    let file = scratch.file("flight.mcap");
    let mut flight_log = FlightLog::create(&file)?;
    // Even before any message the file is an MCAP prefix.
    let (messages, damage) = log::read_messages(&file)?;
    assert!(messages.is_empty());
    assert!(damage.is_some());
    for step in 0..50 {
        let t = f64::from(step) / 100.0;
        flight_log.write(Topic::Imu, t, &imu(t))?;
    }
    flight_log.flush()?;
    // Read through another handle while the writer is still open.
    let (messages, damage) = log::read_messages(&file)?;
    assert_eq!(messages.len(), 50);
    let damage = damage.ok_or("an unfinished log has no end")?;
    assert!(damage.contains("read 50 messages"), "{damage}");
    assert_eq!(log::inspect(&file)?.message_count, 50);
    flight_log.finish()?;
    Ok(())
}

#[test]
fn a_cut_log_keeps_exactly_the_messages_of_its_complete_chunks() -> TestResult {
    let scratch = Scratch::new("truncation")?;
    let file = scratch.file("flight.mcap");
    let flushes = write_with_flushes(&file, 4)?;
    let bytes = fs::read(&file)?;
    let (all, damage) = log::read_messages(&file)?;
    let total = flushes.last().map_or(0, |&(_, count)| count);
    assert_eq!((all.len(), damage), (840, None));
    assert_eq!(total, 840);

    // One chunk per flush, each starting where the file ended at the flush
    // before it: nothing of a later chunk is written before its flush.
    let summary = mcap::Summary::read(&bytes)?.ok_or("no summary")?;
    let chunks: Vec<(u64, u64)> = summary
        .chunk_indexes
        .iter()
        .map(|c| (c.chunk_start_offset, c.chunk_start_offset + c.chunk_length))
        .collect();
    assert_eq!(chunks.len(), 4);
    for (k, &(start, _)) in chunks.iter().enumerate() {
        assert_eq!(
            start, flushes[k].0,
            "chunk {k} starts at the flush before it"
        );
    }

    let cut = scratch.file("cut.mcap");
    let check = |at: u64, expected: usize| -> TestResult {
        let at = usize::try_from(at)?;
        fs::write(&cut, &bytes[..at])?;
        let (messages, damage) = log::read_messages(&cut)?;
        assert_eq!(messages.len(), expected, "cut at byte {at}");
        assert_eq!(messages[..], all[..expected], "cut at byte {at}");
        let damage = damage.ok_or(format!("no warning for a cut at byte {at}"))?;
        assert!(
            damage.contains(&format!("read {expected} messages")),
            "{damage}"
        );
        let info = log::inspect(&cut)?;
        assert_eq!(
            info.message_count, expected as u64,
            "inspect, cut at byte {at}"
        );
        assert!(info.damage.is_some());
        Ok(())
    };
    for (k, &(start, end)) in chunks.iter().enumerate() {
        let (_, before) = flushes[k];
        let (flushed, after) = flushes[k + 1];
        // At the flush before the chunk, and anywhere inside it: only the
        // chunks before.
        check(start, before)?;
        for at in [start + 1, start + 9, start + 40, (start + end) / 2, end - 1] {
            check(at, before)?;
        }
        // The whole chunk, with or without its message indexes after it.
        check(end, after)?;
        check((end + flushed) / 2, after)?;
    }
    // Inside the summary section, or short of the end magic: every message,
    // and a warning.
    let summary_start = mcap::read::footer(&bytes)?.summary_start;
    check(summary_start + 5, total)?;
    check(bytes.len() as u64 - 1, total)?;
    Ok(())
}

/// Poses spread over `[-50, 50)` m: a message that barely compresses.
fn noisy_path(t: f64, seed: &mut u64) -> PosesInFrame {
    let mut next = || {
        *seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((*seed >> 11) as f64 / (1_u64 << 53) as f64 - 0.5) * 100.0
    };
    PosesInFrame {
        timestamp: ts(t),
        frame_id: WORLD_FRAME.to_owned(),
        poses: (0..200)
            .map(|_| Pose::at(NaVector3::new(next(), next(), next())))
            .collect(),
    }
}

#[test]
fn a_killed_writer_leaves_every_message_up_to_its_last_flush() -> TestResult {
    let scratch = Scratch::new("killed")?;
    let file = scratch.file("flight.mcap");
    let mut flight_log = FlightLog::create(&file)?;
    flight_log.metadata(log::METADATA_SCENARIO, [("toml", "seed = 7\n")])?;
    // Two seconds at 100 Hz with no explicit flush: the writer closes a chunk
    // as each whole second starts.
    let mut written = 0;
    for step in 0..200 {
        let t = f64::from(step) / 100.0;
        flight_log.write(Topic::State, t, &state(t))?;
        flight_log.write(Topic::VehicleScene, t, &vehicle_scene(t))?;
        written += 2;
    }
    // The first message of the third second closes the second chunk; the
    // rest stay in the open chunk, big enough that part of it goes through
    // the compressor and the file buffer to the file, as when a process is
    // killed in the middle of a chunk.
    let mut seed = 7;
    flight_log.write(Topic::State, 2.0, &state(2.0))?;
    let size_at_last_flush = fs::metadata(&file)?.len();
    for step in 0..20 {
        let t = 2.0 + f64::from(step) / 100.0;
        flight_log.write(Topic::PlanPath, t, &noisy_path(t, &mut seed))?;
    }
    // Killed: nothing is finished, no buffer is written. The writer thread
    // compresses what it was handed while the caller goes on: wait for part
    // of the open chunk to reach the file.
    std::mem::forget(flight_log);
    let deadline = Instant::now() + std::time::Duration::from_secs(30);
    while fs::metadata(&file)?.len() <= size_at_last_flush + 8192 {
        assert!(
            Instant::now() < deadline,
            "part of the open chunk reached the file"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }

    let (messages, damage) = log::read_messages(&file)?;
    assert_eq!(messages.len(), written);
    assert!(messages.iter().all(|m| m.log_time_ns < 2_000_000_000));
    let damage = damage.ok_or("a killed run's log has no end")?;
    assert!(damage.contains("flight.mcap"), "{damage}");
    let info = log::inspect(&file)?;
    assert_eq!(info.message_count, written as u64);
    assert!(
        info.metadata(log::METADATA_SCENARIO).is_some(),
        "the scenario survives"
    );
    Ok(())
}

#[test]
fn a_message_on_the_wrong_topic_or_at_a_bad_time_is_refused() -> TestResult {
    let scratch = Scratch::new("refused")?;
    let file = scratch.file("flight.mcap");
    let mut flight_log = FlightLog::create(&file)?;
    let error = flight_log
        .write(Topic::Imu, 0.0, &state(0.0))
        .err()
        .ok_or("a state accepted on /imu")?;
    assert!(matches!(
        error,
        LogError::WrongMessage {
            topic: "/imu",
            expected: "quadcart.Imu",
            got: "quadcart.State",
            ..
        }
    ));
    assert!(error.to_string().contains("flight.mcap"), "{error}");
    for bad in [-1e-3, f64::NAN, f64::INFINITY, 5e9] {
        let error = flight_log.write(Topic::Imu, bad, &imu(0.0)).err();
        assert!(
            matches!(error, Some(LogError::BadTime { .. })),
            "{bad}: {error:?}"
        );
    }
    assert!(flight_log.path().ends_with("flight.mcap"));
    let stats = flight_log.finish()?;
    assert_eq!(stats.messages, 0);
    assert_eq!(log::inspect(&file)?.topics, []);
    Ok(())
}

#[test]
fn files_that_are_not_logs_are_errors_naming_them() -> TestResult {
    let scratch = Scratch::new("not-logs")?;
    let missing = scratch.file("missing.mcap");
    let error = log::read_messages(&missing)
        .err()
        .ok_or("a missing file read")?;
    assert!(matches!(error, LogError::Io { action: "open", .. }));
    assert!(error.to_string().contains("missing.mcap"), "{error}");
    assert!(matches!(log::inspect(&missing), Err(LogError::Io { .. })));

    let text = scratch.file("notes.mcap");
    fs::write(&text, "these are not the bytes you are looking for")?;
    let error = log::read_messages(&text).err().ok_or("a text file read")?;
    assert!(matches!(error, LogError::NotMcap { .. }));
    assert!(error.to_string().contains("notes.mcap"), "{error}");
    assert!(matches!(log::inspect(&text), Err(LogError::NotMcap { .. })));

    let error = FlightLog::create(scratch.file("no/such/dir/x.mcap")).err();
    assert!(matches!(
        error,
        Some(LogError::Io {
            action: "create",
            ..
        })
    ));

    let message = LogMessage {
        topic: "/imu".into(),
        log_time_ns: 5,
        publish_time_ns: 5,
        sequence: 0,
        data: b"{\"gyro\": 1}".to_vec(),
    };
    let error = message
        .parse::<ImuMsg>()
        .err()
        .ok_or("a bad message decoded")?;
    assert!(
        error.to_string().contains("/imu message at 5 ns"),
        "{error}"
    );
    Ok(())
}

#[test]
fn times_round_to_the_nanosecond_and_split_into_sec_and_nsec() {
    assert_eq!(log::log_time_ns(0.0), Some(0));
    assert_eq!(log::log_time_ns(0.1 + 0.2), Some(300_000_000));
    assert_eq!(log::log_time_ns(1.0 / 3.0), Some(333_333_333));
    assert_eq!(log::log_time_ns(2.0 / 3.0), Some(666_666_667));
    assert_eq!(log::log_time_ns(-1e-12), None);
    assert_eq!(log::log_time_ns(f64::NAN), None);
    assert_eq!(log::log_time_ns(f64::from(u32::MAX) + 1.0), None);
    assert_eq!(
        Timestamp::from_seconds(1.5),
        Timestamp {
            sec: 1,
            nsec: 500_000_000
        }
    );
    assert_eq!(
        Timestamp::from_nanos(4_000_000_007),
        Timestamp { sec: 4, nsec: 7 }
    );
    assert_eq!(
        Timestamp::from_nanos(4_000_000_007).as_nanos(),
        4_000_000_007
    );
    assert!((Timestamp::from_seconds(2.25).as_seconds() - 2.25).abs() < 1e-12);
    assert_eq!(Timestamp::from_seconds(-3.0), Timestamp::default());
}

#[test]
fn foxglove_conventions_quaternions_and_enumerations() -> TestResult {
    let q = attitude();
    let fox = Quaternion::from(q);
    assert_eq!((fox.x, fox.y, fox.z, fox.w), (q.x, q.y, q.z, q.w));
    assert_eq!(CoreQuaternion::from(fox), q);
    let json = serde_json::to_value(fox)?;
    assert_eq!(json["w"], q.w);
    assert_eq!(json["x"], q.x);
    assert_eq!(Quaternion::default(), Quaternion::IDENTITY);
    assert_eq!(Pose::default().orientation.w, 1.0);

    let line = LinePrimitive {
        kind: LineType::LineList,
        ..LinePrimitive::default()
    };
    assert_eq!(serde_json::to_value(&line)?["type"], 2);
    assert!(serde_json::from_value::<LineType>(Value::from(3)).is_err());

    let entity = serde_json::to_value(SceneEntity::new(ts(1.0), BASE_LINK_FRAME, "v", true))?;
    assert_eq!(entity["frame_locked"], true);
    assert_eq!(entity["lifetime"], serde_json::json!({"sec": 0, "nsec": 0}));
    for key in [
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "lines",
        "triangles",
        "texts",
        "models",
        "metadata",
    ] {
        assert_eq!(entity[key], serde_json::json!([]), "{key}");
    }
    // What quadcart never writes, it does not read either.
    let mut with_text = entity;
    with_text["texts"] = serde_json::json!([{ "text": "hello" }]);
    let error = serde_json::from_value::<SceneEntity>(with_text)
        .err()
        .ok_or("a text read")?;
    assert_eq!(error.classify(), serde_json::error::Category::Data);
    assert_eq!(
        serde_json::from_value::<Vec<Unused>>(serde_json::json!([]))?,
        []
    );
    Ok(())
}

#[test]
fn state_and_imu_messages_copy_the_simulation_types() {
    let message = state(0.5);
    assert_eq!(
        message.timestamp,
        Timestamp {
            sec: 0,
            nsec: 500_000_000
        }
    );
    assert_eq!(message.position, Vector3::new(0.25, -1.0, 2.25));
    assert_eq!(message.velocity, Vector3::new(0.5, 0.0, 1.0));
    assert_eq!(message.omega, Vector3::new(0.01, -0.02, 0.3));
    assert_eq!(message.motor, [0.51, 0.52, 0.53, 0.54]);
    assert_eq!(message.cart_angle, 0.125);
    assert_eq!(message.attitude, Quaternion::from(attitude()));
    let EulerAngles { roll, pitch, yaw } = message.euler;
    assert!((roll - 0.1).abs() < 1e-12 && (pitch + 0.2).abs() < 1e-12 && (yaw - 0.7).abs() < 1e-12);

    let sample = imu(0.25);
    assert_eq!(sample.timestamp, ts(0.25));
    assert_eq!(sample.gyro, Vector3::new(1e-3, -2e-3, 0.3 + 0.25));
}
