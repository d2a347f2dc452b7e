//! The Foxglove messages the log writes, as serde structs, with their JSON
//! Schemas under Foxglove's well-known names.
//!
//! Foxglove recognises a channel's schema by its **name**
//! (`foxglove.FrameTransforms`, …); the JSON Schema data describes the fields
//! for its panels. The structs mirror Foxglove's field names and nesting
//! exactly, but only for what quadcart draws: transforms, poses, and scenes
//! of cubes, spheres, cylinders and lines. The arrays of what it never
//! writes (a [`SceneEntity`]'s arrows, triangles, texts, models and
//! metadata, a [`SceneUpdate`]'s deletions) hold [`Unused`], a type with no
//! values: they are always `[]`, and every message still carries every key
//! of Foxglove's schema.
//!
//! Conventions that differ from quadcart's: quaternions are `{x, y, z, w}`
//! objects (convert with `From<quadcart_core::Quaternion>`), times are
//! [`Timestamp`] `{sec, nsec}`, colours are RGBA in `[0, 1]`.

use std::sync::LazyLock;

use nalgebra as na;
use serde::{Deserialize, Serialize};

use super::schema::{
    array, boolean, color, duration, int_enum, integer, message, number, object, point3, pose,
    quaternion, string, time, vector3,
};
use super::topics::MessageSchema;

/// A point in time, `{sec, nsec}` (Foxglove's `time`); in a log, the
/// simulated time since the start.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct Timestamp {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds past `sec`, `< 10⁹`.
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Duration {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds past `sec`, `< 10⁹`.
    pub nsec: u32,
}

impl Duration {
    /// Zero: in a [`SceneEntity`], "until replaced or deleted".
    pub const ZERO: Self = Self { sec: 0, nsec: 0 };
}

/// A vector `{x, y, z}` (`foxglove.Vector3`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FrameTransforms {
    /// The transforms.
    pub transforms: Vec<FrameTransform>,
}

/// One pose in a frame (`foxglove.PoseInFrame`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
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

/// How a [`LinePrimitive`]'s points join (`foxglove.LineType`, an integer in
/// JSON).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(into = "u8", try_from = "u8")]
pub enum LineType {
    /// 0-1, 1-2, …, (n-1)-n (0).
    #[default]
    LineStrip,
    /// A closed polygon: a strip and n-0 (1).
    LineLoop,
    /// Separate segments 0-1, 2-3, … (2).
    LineList,
}

impl From<LineType> for u8 {
    fn from(kind: LineType) -> Self {
        match kind {
            LineType::LineStrip => 0,
            LineType::LineLoop => 1,
            LineType::LineList => 2,
        }
    }
}

impl TryFrom<u8> for LineType {
    type Error = String;

    fn try_from(value: u8) -> Result<Self, Self::Error> {
        match value {
            0 => Ok(Self::LineStrip),
            1 => Ok(Self::LineLoop),
            2 => Ok(Self::LineList),
            other => Err(format!("{other} is not a LineType (0, 1 or 2)")),
        }
    }
}

/// A box (`foxglove.CubePrimitive`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Edge lengths along the pose's axes, m.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// A sphere or ellipsoid (`foxglove.SpherePrimitive`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SceneEntity {
    /// Time of the entity.
    pub timestamp: Timestamp,
    /// Frame the primitives are in.
    pub frame_id: String,
    /// Identifier: a later entity with the same id on the topic replaces it.
    pub id: String,
    /// How long it stays after `timestamp` ([`Duration::ZERO`]: until
    /// replaced).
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
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SceneUpdate {
    /// Foxglove's removals, applied before `entities`; quadcart writes none
    /// (an entity replaces the one of the same id).
    pub deletions: Vec<Unused>,
    /// Entities to add or replace.
    pub entities: Vec<SceneEntity>,
}

impl MessageSchema for FrameTransforms {
    const SCHEMA_NAME: &'static str = "foxglove.FrameTransforms";

    fn schema() -> &'static str {
        static SCHEMA: LazyLock<String> = LazyLock::new(|| {
            message(
                "foxglove.FrameTransforms",
                "An array of FrameTransform messages",
                vec![(
                    "transforms",
                    array(frame_transform_schema(), "Array of transforms"),
                )],
            )
        });
        &SCHEMA
    }
}

impl MessageSchema for PoseInFrame {
    const SCHEMA_NAME: &'static str = "foxglove.PoseInFrame";

    fn schema() -> &'static str {
        static SCHEMA: LazyLock<String> = LazyLock::new(|| {
            message(
                "foxglove.PoseInFrame",
                "A timestamped pose for an object or reference frame in 3D space",
                vec![
                    ("timestamp", time("Timestamp of pose")),
                    (
                        "frame_id",
                        string("Frame of reference for pose position and orientation"),
                    ),
                    ("pose", pose("Pose in 3D space")),
                ],
            )
        });
        &SCHEMA
    }
}

impl MessageSchema for PosesInFrame {
    const SCHEMA_NAME: &'static str = "foxglove.PosesInFrame";

    fn schema() -> &'static str {
        static SCHEMA: LazyLock<String> = LazyLock::new(|| {
            message(
                "foxglove.PosesInFrame",
                "An array of timestamped poses for an object or reference frame in 3D space",
                vec![
                    ("timestamp", time("Timestamp of pose")),
                    (
                        "frame_id",
                        string("Frame of reference for pose position and orientation"),
                    ),
                    ("poses", array(pose("A pose"), "Poses in 3D space")),
                ],
            )
        });
        &SCHEMA
    }
}

impl MessageSchema for SceneUpdate {
    const SCHEMA_NAME: &'static str = "foxglove.SceneUpdate";

    fn schema() -> &'static str {
        static SCHEMA: LazyLock<String> = LazyLock::new(|| {
            message(
                "foxglove.SceneUpdate",
                "An update to the entities displayed in a 3D scene",
                vec![
                    (
                        "deletions",
                        array(
                            unused_schema(),
                            "Scene entities to delete; quadcart writes none",
                        ),
                    ),
                    (
                        "entities",
                        array(entity_schema(), "Scene entities to add or replace"),
                    ),
                ],
            )
        });
        &SCHEMA
    }
}

fn frame_transform_schema() -> serde_json::Value {
    object(
        Some("foxglove.FrameTransform"),
        "A transform between two reference frames in 3D space",
        vec![
            ("timestamp", time("Timestamp of transform")),
            ("parent_frame_id", string("Name of the parent frame")),
            ("child_frame_id", string("Name of the child frame")),
            (
                "translation",
                vector3("Translation component of the transform"),
            ),
            (
                "rotation",
                quaternion("Rotation component of the transform"),
            ),
        ],
    )
}

fn entity_schema() -> serde_json::Value {
    object(
        Some("foxglove.SceneEntity"),
        "A visual element in a 3D scene, made of primitives sharing one frame of reference",
        vec![
            ("timestamp", time("Timestamp of the entity")),
            ("frame_id", string("Frame of reference")),
            (
                "id",
                string(
                    "Identifier; an entity replaces any prior entity on the same topic with the same id",
                ),
            ),
            (
                "lifetime",
                duration(
                    "How long after `timestamp` the entity is removed; zero keeps it until replaced or deleted",
                ),
            ),
            (
                "frame_locked",
                boolean(
                    "Whether the entity follows `frame_id` as it moves (true) or keeps its place in the fixed frame (false)",
                ),
            ),
            (
                "metadata",
                array(
                    unused_schema(),
                    "Additional user-provided metadata; quadcart writes none",
                ),
            ),
            (
                "arrows",
                array(unused_schema(), "Arrow primitives; quadcart draws none"),
            ),
            ("cubes", array(cube_schema(), "Cube primitives")),
            ("spheres", array(sphere_schema(), "Sphere primitives")),
            ("cylinders", array(cylinder_schema(), "Cylinder primitives")),
            ("lines", array(line_schema(), "Line primitives")),
            (
                "triangles",
                array(
                    unused_schema(),
                    "Triangle list primitives; quadcart draws none",
                ),
            ),
            (
                "texts",
                array(unused_schema(), "Text primitives; quadcart draws none"),
            ),
            (
                "models",
                array(unused_schema(), "Model primitives; quadcart draws none"),
            ),
        ],
    )
}

fn cube_schema() -> serde_json::Value {
    object(
        Some("foxglove.CubePrimitive"),
        "A primitive representing a cube or rectangular prism",
        vec![
            (
                "pose",
                pose("Position of the center of the cube and orientation of the cube"),
            ),
            ("size", vector3("Size of the cube along each axis")),
            ("color", color("Color of the cube")),
        ],
    )
}

fn sphere_schema() -> serde_json::Value {
    object(
        Some("foxglove.SpherePrimitive"),
        "A primitive representing a sphere or ellipsoid",
        vec![
            (
                "pose",
                pose("Position of the center of the sphere and orientation of the sphere"),
            ),
            (
                "size",
                vector3("Size (diameter) of the sphere along each axis"),
            ),
            ("color", color("Color of the sphere")),
        ],
    )
}

fn cylinder_schema() -> serde_json::Value {
    object(
        Some("foxglove.CylinderPrimitive"),
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        vec![
            (
                "pose",
                pose(
                    "Position of the center of the cylinder and its orientation; the flat faces are perpendicular to the z-axis",
                ),
            ),
            ("size", vector3("Size of the cylinder's bounding box")),
            (
                "bottom_scale",
                number(
                    "0-1, ratio of the diameter of the bottom face (min z) to the bottom of the bounding box",
                ),
            ),
            (
                "top_scale",
                number(
                    "0-1, ratio of the diameter of the top face (max z) to the top of the bounding box",
                ),
            ),
            ("color", color("Color of the cylinder")),
        ],
    )
}

fn line_schema() -> serde_json::Value {
    object(
        Some("foxglove.LinePrimitive"),
        "A primitive representing a series of points connected by lines",
        vec![
            (
                "type",
                int_enum(
                    "foxglove.LineType",
                    "Drawing primitive to use for lines",
                    &[
                        (
                            "LINE_STRIP",
                            0,
                            "Connected line segments: 0-1, 1-2, ..., (n-1)-n",
                        ),
                        (
                            "LINE_LOOP",
                            1,
                            "Closed polygon: 0-1, 1-2, ..., (n-1)-n, n-0",
                        ),
                        (
                            "LINE_LIST",
                            2,
                            "Individual line segments: 0-1, 2-3, 4-5, ...",
                        ),
                    ],
                ),
            ),
            ("pose", pose("Origin of lines relative to reference frame")),
            ("thickness", number("Line thickness")),
            (
                "scale_invariant",
                boolean("Whether `thickness` is in screen pixels (true) or world units (false)"),
            ),
            ("points", array(point3("A point"), "Points along the line")),
            (
                "color",
                color("Solid color to use for the whole line; ignored if `colors` is non-empty"),
            ),
            (
                "colors",
                array(
                    color("A color"),
                    "Per-point colors; if non-empty, one per point",
                ),
            ),
            (
                "indices",
                array(
                    integer("An index into `points`", 0, i64::from(u32::MAX)),
                    "Indices into `points` to draw; if empty, all points in order",
                ),
            ),
        ],
    )
}

/// An [`Unused`]: `not: {}` matches nothing, so the array is empty. `type`
/// and `properties` are for Foxglove, whose schema reader takes an array's
/// items to be an object with fields (it reads neither `false` nor a schema
/// without `type`).
fn unused_schema() -> serde_json::Value {
    serde_json::json!({
        "description": "quadcart writes none: the array is always empty",
        "type": "object",
        "properties": {},
        "required": [],
        "not": {},
    })
}
