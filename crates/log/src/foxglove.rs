//! The Foxglove messages the log writes, as serde structs whose JSON
//! Schemas are derived from them ([`schemars`]), under Foxglove's
//! well-known names.
//!
//! Foxglove recognises a channel's schema by its **name**
//! (`foxglove.FrameTransforms`, …); the JSON Schema describes the fields for
//! its panels. The structs mirror Foxglove's field names and nesting
//! exactly, but only for what quadcart draws: transforms, poses, and scenes
//! of cubes, spheres, cylinders and lines. The arrays of what it never
//! writes (a [`SceneEntity`]'s arrows, triangles, texts, models and
//! metadata, a [`SceneUpdate`]'s deletions) hold [`Unused`], a type with no
//! values: they are always `[]`, and every message still carries every key
//! of Foxglove's schema.
//!
//! Conventions that differ from quadcart's: quaternions are `{x, y, z, w}`
//! objects (convert with `From<quadcart_core::Quaternion>`), times are
//! [`Timestamp`] `{sec, nsec}`, colours are RGBA in `[0, 1]`, enumerations
//! ([`LineType`]) are integers.

use std::borrow::Cow;

use nalgebra as na;
use schemars::{JsonSchema, Schema, SchemaGenerator, json_schema};
use serde::{Deserialize, Serialize};

use super::topics::schema_names;

/// A point in time, `{sec, nsec}` (Foxglove's `time`); in a log, the
/// simulated time since the start.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Default,
    Serialize,
    Deserialize,
    JsonSchema,
)]
#[serde(deny_unknown_fields)]
#[schemars(title = "time")]
pub struct Timestamp {
    /// Whole seconds.
    #[schemars(range(max = u32::MAX))]
    pub sec: u32,
    /// Nanoseconds past `sec`, `< 10⁹`.
    #[schemars(range(max = 999_999_999))]
    pub nsec: u32,
}

impl Timestamp {
    /// The instant `ns` nanoseconds after the start (saturating at
    /// `u32::MAX` seconds, 136 years).
    #[must_use]
    pub fn from_nanos(ns: u64) -> Self {
        let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
        // The remainder is below 10⁹, so it fits.
        let nsec = u32::try_from(ns % 1_000_000_000).unwrap_or(0);
        Self { sec, nsec }
    }

    /// The instant `time_s` seconds after the start, rounded to the
    /// nanosecond as the log time is ([`log_time_ns`](super::log_time_ns)).
    /// A time the log cannot hold (negative, not finite, too late) gives
    /// zero; [`FlightLog::write`](super::FlightLog::write) rejects such a
    /// time, so it never reaches a file.
    #[must_use]
    pub fn from_seconds(time_s: f64) -> Self {
        Self::from_nanos(super::log_time_ns(time_s).unwrap_or(0))
    }

    /// Nanoseconds since the start.
    #[must_use]
    pub fn as_nanos(&self) -> u64 {
        u64::from(self.sec) * 1_000_000_000 + u64::from(self.nsec)
    }

    /// Seconds since the start.
    #[must_use]
    pub fn as_seconds(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nsec) * 1e-9
    }
}

/// A signed length of time, `{sec, nsec}` (Foxglove's `duration`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "duration")]
pub struct Duration {
    /// Whole seconds.
    #[schemars(range(min = i32::MIN, max = i32::MAX))]
    pub sec: i32,
    /// Nanoseconds past `sec`, `< 10⁹`.
    #[schemars(range(max = 999_999_999))]
    pub nsec: u32,
}

impl Duration {
    /// Zero: in a [`SceneEntity`], "until replaced or deleted".
    pub const ZERO: Self = Self { sec: 0, nsec: 0 };
}

/// A vector `{x, y, z}` (`foxglove.Vector3`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "foxglove.Vector3")]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

impl Vector3 {
    /// `{x, y, z}`.
    #[must_use]
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }
}

impl From<na::Vector3<f64>> for Vector3 {
    fn from(v: na::Vector3<f64>) -> Self {
        Self::new(v.x, v.y, v.z)
    }
}

impl From<&na::Vector3<f64>> for Vector3 {
    fn from(v: &na::Vector3<f64>) -> Self {
        Self::new(v.x, v.y, v.z)
    }
}

/// A point `{x, y, z}` (`foxglove.Point3`), as used by lines.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "foxglove.Point3")]
pub struct Point3 {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
    /// z coordinate.
    pub z: f64,
}

impl Point3 {
    /// `{x, y, z}`.
    #[must_use]
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }
}

impl From<na::Vector3<f64>> for Point3 {
    fn from(v: na::Vector3<f64>) -> Self {
        Self::new(v.x, v.y, v.z)
    }
}

impl From<&na::Vector3<f64>> for Point3 {
    fn from(v: &na::Vector3<f64>) -> Self {
        Self::new(v.x, v.y, v.z)
    }
}

/// A quaternion `{x, y, z, w}` (`foxglove.Quaternion`), `w` the scalar part.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "foxglove.Quaternion")]
pub struct Quaternion {
    /// Coefficient of `i`.
    pub x: f64,
    /// Coefficient of `j`.
    pub y: f64,
    /// Coefficient of `k`.
    pub z: f64,
    /// Scalar part.
    pub w: f64,
}

impl Quaternion {
    /// The identity rotation.
    pub const IDENTITY: Self = Self {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };
}

impl Default for Quaternion {
    /// The identity rotation.
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl From<quadcart_core::Quaternion> for Quaternion {
    /// quadcart's scalar-first `[w, x, y, z]` to Foxglove's `{x, y, z, w}`:
    /// the same rotation (body to world when it is an attitude).
    fn from(q: quadcart_core::Quaternion) -> Self {
        Self {
            x: q.x,
            y: q.y,
            z: q.z,
            w: q.w,
        }
    }
}

impl From<Quaternion> for quadcart_core::Quaternion {
    fn from(q: Quaternion) -> Self {
        Self {
            w: q.w,
            x: q.x,
            y: q.y,
            z: q.z,
        }
    }
}

/// A position and orientation (`foxglove.Pose`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "foxglove.Pose")]
pub struct Pose {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// At the origin, not rotated.
    pub const IDENTITY: Self = Self {
        position: Vector3::new(0.0, 0.0, 0.0),
        orientation: Quaternion::IDENTITY,
    };

    /// A pose from a position and an orientation.
    #[must_use]
    pub fn new(position: impl Into<Vector3>, orientation: impl Into<Quaternion>) -> Self {
        Self {
            position: position.into(),
            orientation: orientation.into(),
        }
    }

    /// At `position`, not rotated.
    #[must_use]
    pub fn at(position: impl Into<Vector3>) -> Self {
        Self::new(position, Quaternion::IDENTITY)
    }
}

/// An RGBA colour, each channel in `[0, 1]` (`foxglove.Color`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "foxglove.Color")]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha (1 is opaque).
    pub a: f64,
}

impl Color {
    /// A colour from its channels.
    #[must_use]
    pub const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Self {
        Self { r, g, b, a }
    }
}

/// Where a child frame is in its parent (`foxglove.FrameTransform`): a
/// point `p` in the child frame is `rotation · p + translation` in the
/// parent.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "foxglove.FrameTransform")]
pub struct FrameTransform {
    /// Time of the transform.
    pub timestamp: Timestamp,
    /// Parent frame.
    pub parent_frame_id: String,
    /// Child frame.
    pub child_frame_id: String,
    /// The child's origin in the parent frame.
    pub translation: Vector3,
    /// The child's orientation in the parent frame.
    pub rotation: Quaternion,
}

impl FrameTransform {
    /// A transform from `parent` to `child`.
    #[must_use]
    pub fn new(
        timestamp: Timestamp,
        parent: &str,
        child: &str,
        translation: impl Into<Vector3>,
        rotation: impl Into<Quaternion>,
    ) -> Self {
        Self {
            timestamp,
            parent_frame_id: parent.to_owned(),
            child_frame_id: child.to_owned(),
            translation: translation.into(),
            rotation: rotation.into(),
        }
    }
}

/// Several transforms at once (`foxglove.FrameTransforms`), the message of
/// `/tf`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrameTransforms {
    /// The transforms.
    pub transforms: Vec<FrameTransform>,
}

/// One pose in a frame (`foxglove.PoseInFrame`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PoseInFrame {
    /// Time of the pose.
    pub timestamp: Timestamp,
    /// Frame the pose is in.
    pub frame_id: String,
    /// The pose.
    pub pose: Pose,
}

/// A sequence of poses in a frame (`foxglove.PosesInFrame`), drawn as a
/// path.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PosesInFrame {
    /// Time of the poses.
    pub timestamp: Timestamp,
    /// Frame the poses are in.
    pub frame_id: String,
    /// The poses, in order.
    pub poses: Vec<Pose>,
}

/// The element of a Foxglove array that quadcart never writes (a
/// [`SceneEntity`]'s arrows, triangles, texts, models and metadata, a
/// [`SceneUpdate`]'s deletions). It has no values, so a `Vec<Unused>` is
/// always empty: it is written as `[]`, and reading anything else fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Unused {}

impl JsonSchema for Unused {
    fn schema_name() -> Cow<'static, str> {
        "Unused".into()
    }

    // `not: {}` matches nothing, so the array is empty. `type` and
    // `properties` are for Foxglove, whose schema reader takes an array's
    // items to be an object with fields (it reads neither `false` nor a
    // schema without `type`).
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "quadcart writes none: the array is always empty",
            "type": "object",
            "properties": {},
            "not": {},
        })
    }
}

/// How a [`LinePrimitive`]'s points join (`foxglove.LineType`, an integer in
/// JSON).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(into = "u8", try_from = "u8")]
#[repr(u8)]
pub enum LineType {
    /// 0-1, 1-2, …, (n-1)-n (0).
    #[default]
    LineStrip = 0,
    /// A closed polygon: a strip and n-0 (1).
    LineLoop = 1,
    /// Separate segments 0-1, 2-3, … (2).
    LineList = 2,
}

impl LineType {
    /// Every line type, with Foxglove's name for it and what it draws.
    const VARIANTS: [(Self, &'static str, &'static str); 3] = [
        (
            Self::LineStrip,
            "LINE_STRIP",
            "Connected line segments: 0-1, 1-2, ..., (n-1)-n",
        ),
        (
            Self::LineLoop,
            "LINE_LOOP",
            "Closed polygon: 0-1, 1-2, ..., (n-1)-n, n-0",
        ),
        (
            Self::LineList,
            "LINE_LIST",
            "Individual line segments: 0-1, 2-3, 4-5, ...",
        ),
    ];
}

impl From<LineType> for u8 {
    fn from(kind: LineType) -> Self {
        kind as u8
    }
}

impl TryFrom<u8> for LineType {
    type Error = String;

    fn try_from(value: u8) -> Result<Self, Self::Error> {
        Self::VARIANTS
            .into_iter()
            .map(|(kind, _, _)| kind)
            .find(|kind| u8::from(*kind) == value)
            .ok_or_else(|| format!("{value} is not a LineType (0, 1 or 2)"))
    }
}

impl JsonSchema for LineType {
    fn schema_name() -> Cow<'static, str> {
        "foxglove.LineType".into()
    }

    // An integer enumeration as Foxglove reads one: `oneOf` constants, each
    // titled with its name.
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        let one_of: Vec<serde_json::Value> = Self::VARIANTS
            .into_iter()
            .map(|(kind, name, what)| {
                serde_json::json!({ "title": name, "const": u8::from(kind), "description": what })
            })
            .collect();
        json_schema!({ "title": "foxglove.LineType", "oneOf": one_of })
    }
}

/// A box (`foxglove.CubePrimitive`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "foxglove.CubePrimitive")]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Edge lengths along the pose's axes, m.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// A sphere or ellipsoid (`foxglove.SpherePrimitive`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "foxglove.SpherePrimitive")]
pub struct SpherePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Diameters along the pose's axes, m.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// A cylinder, elliptic cylinder or truncated cone, flat faces normal to the
/// pose's z (`foxglove.CylinderPrimitive`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "foxglove.CylinderPrimitive")]
pub struct CylinderPrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Bounding box, m.
    pub size: Vector3,
    /// Bottom face diameter over the box's, `[0, 1]`.
    pub bottom_scale: f64,
    /// Top face diameter over the box's, `[0, 1]`.
    pub top_scale: f64,
    /// Colour.
    pub color: Color,
}

/// Points joined by lines (`foxglove.LinePrimitive`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "foxglove.LinePrimitive")]
pub struct LinePrimitive {
    /// How the points join.
    #[serde(rename = "type")]
    pub kind: LineType,
    /// Origin of the points.
    pub pose: Pose,
    /// Line thickness: m, or pixels when `scale_invariant`.
    pub thickness: f64,
    /// Whether `thickness` is in screen pixels.
    pub scale_invariant: bool,
    /// The points.
    pub points: Vec<Point3>,
    /// Colour of the whole line (when `colors` is empty).
    pub color: Color,
    /// One colour per point, or empty.
    pub colors: Vec<Color>,
    /// Indices into `points` to draw, or empty for all in order.
    pub indices: Vec<u32>,
}

/// A visual element made of primitives sharing one frame
/// (`foxglove.SceneEntity`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "foxglove.SceneEntity")]
pub struct SceneEntity {
    /// Time of the entity.
    pub timestamp: Timestamp,
    /// Frame the primitives are in.
    pub frame_id: String,
    /// Identifier: a later entity with the same id on the topic replaces it.
    pub id: String,
    /// How long it stays after `timestamp` (zero: until replaced).
    pub lifetime: Duration,
    /// Whether it moves with `frame_id` (true, e.g. the vehicle on
    /// `base_link`) or stays where it was drawn in the fixed frame (false).
    pub frame_locked: bool,
    /// Foxglove's key-value pairs shown on hover; quadcart writes none.
    pub metadata: Vec<Unused>,
    /// Foxglove's arrows; quadcart draws none.
    pub arrows: Vec<Unused>,
    /// Boxes.
    pub cubes: Vec<CubePrimitive>,
    /// Spheres.
    pub spheres: Vec<SpherePrimitive>,
    /// Cylinders.
    pub cylinders: Vec<CylinderPrimitive>,
    /// Lines.
    pub lines: Vec<LinePrimitive>,
    /// Foxglove's triangle lists; quadcart draws none.
    pub triangles: Vec<Unused>,
    /// Foxglove's text labels; quadcart draws none.
    pub texts: Vec<Unused>,
    /// Foxglove's 3D models; quadcart draws none.
    pub models: Vec<Unused>,
}

impl SceneEntity {
    /// An entity with no primitives yet, lasting until replaced.
    #[must_use]
    pub fn new(timestamp: Timestamp, frame_id: &str, id: &str, frame_locked: bool) -> Self {
        Self {
            timestamp,
            frame_id: frame_id.to_owned(),
            id: id.to_owned(),
            frame_locked,
            ..Self::default()
        }
    }
}

/// Entities to add or replace (`foxglove.SceneUpdate`), the message of the
/// scene topics.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SceneUpdate {
    /// Foxglove's removals, applied before `entities`; quadcart writes none
    /// (an entity replaces the one of the same id).
    pub deletions: Vec<Unused>,
    /// Entities to add or replace.
    pub entities: Vec<SceneEntity>,
}

schema_names! {
    FrameTransforms => "foxglove.FrameTransforms",
    PoseInFrame => "foxglove.PoseInFrame",
    PosesInFrame => "foxglove.PosesInFrame",
    SceneUpdate => "foxglove.SceneUpdate",
}
