//! Small builders for the JSON Schemas of the log's messages.
//!
//! Every object schema lists all its properties as `required`: the writer
//! always emits every field (empty arrays, `null` for an absent optional), so
//! a reader can rely on each key being there; and it allows no other
//! (`additionalProperties: false`): the writer emits none.

use serde_json::{Map, Value, json};

/// An object with these properties, all of them required, and no others.
pub(crate) fn object(
    title: Option<&str>,
    description: &str,
    properties: Vec<(&str, Value)>,
) -> Value {
    let required: Vec<Value> = properties.iter().map(|(name, _)| json!(name)).collect();
    let mut schema = Map::new();
    if let Some(title) = title {
        schema.insert("title".into(), json!(title));
    }
    schema.insert("description".into(), json!(description));
    schema.insert("type".into(), json!("object"));
    let properties: Map<String, Value> = properties
        .into_iter()
        .map(|(name, value)| (name.to_owned(), value))
        .collect();
    schema.insert("properties".into(), Value::Object(properties));
    schema.insert("required".into(), Value::Array(required));
    schema.insert("additionalProperties".into(), json!(false));
    Value::Object(schema)
}

/// A top-level message schema: an [`object`] with its title.
pub(crate) fn message(title: &str, description: &str, properties: Vec<(&str, Value)>) -> String {
    object(Some(title), description, properties).to_string()
}

/// A JSON number.
pub(crate) fn number(description: &str) -> Value {
    json!({ "type": "number", "description": description })
}

/// A JSON number or `null`.
pub(crate) fn nullable_number(description: &str) -> Value {
    json!({ "type": ["number", "null"], "description": description })
}

/// A JSON integer in `[minimum, maximum]`.
pub(crate) fn integer(description: &str, minimum: i64, maximum: i64) -> Value {
    json!({ "type": "integer", "minimum": minimum, "maximum": maximum, "description": description })
}

/// A JSON string.
pub(crate) fn string(description: &str) -> Value {
    json!({ "type": "string", "description": description })
}

/// A JSON boolean.
pub(crate) fn boolean(description: &str) -> Value {
    json!({ "type": "boolean", "description": description })
}

/// An array of `items`.
pub(crate) fn array(items: Value, description: &str) -> Value {
    json!({ "type": "array", "items": items, "description": description })
}

/// An array of exactly `len` numbers.
pub(crate) fn numbers(len: usize, description: &str) -> Value {
    json!({
        "type": "array",
        "items": { "type": "number" },
        "minItems": len,
        "maxItems": len,
        "description": description,
    })
}

/// An object whose keys are free and whose values are numbers.
pub(crate) fn number_map(description: &str) -> Value {
    json!({
        "type": "object",
        "additionalProperties": { "type": "number" },
        "description": description,
    })
}

/// An integer enumeration: `(name, value, description)` per variant.
pub(crate) fn int_enum(title: &str, description: &str, variants: &[(&str, i64, &str)]) -> Value {
    let one_of: Vec<Value> = variants
        .iter()
        .map(|(name, value, what)| json!({ "title": name, "const": value, "description": what }))
        .collect();
    json!({ "title": title, "description": description, "oneOf": one_of })
}

/// A Foxglove `time`: `{sec, nsec}` since the start of the simulation.
pub(crate) fn time(description: &str) -> Value {
    object(
        Some("time"),
        description,
        vec![
            ("sec", integer("whole seconds", 0, i64::from(u32::MAX))),
            ("nsec", integer("nanoseconds past `sec`", 0, 999_999_999)),
        ],
    )
}

/// A Foxglove `duration`: signed seconds and non-negative nanoseconds.
pub(crate) fn duration(description: &str) -> Value {
    object(
        Some("duration"),
        description,
        vec![
            (
                "sec",
                integer("whole seconds", i64::from(i32::MIN), i64::from(i32::MAX)),
            ),
            ("nsec", integer("nanoseconds past `sec`", 0, 999_999_999)),
        ],
    )
}

/// A `foxglove.Vector3`.
pub(crate) fn vector3(description: &str) -> Value {
    object(
        Some("foxglove.Vector3"),
        description,
        vec![
            ("x", number("x component")),
            ("y", number("y component")),
            ("z", number("z component")),
        ],
    )
}

/// A `foxglove.Point3`.
pub(crate) fn point3(description: &str) -> Value {
    object(
        Some("foxglove.Point3"),
        description,
        vec![
            ("x", number("x coordinate position")),
            ("y", number("y coordinate position")),
            ("z", number("z coordinate position")),
        ],
    )
}

/// A `foxglove.Quaternion`, `{x, y, z, w}`.
pub(crate) fn quaternion(description: &str) -> Value {
    object(
        Some("foxglove.Quaternion"),
        description,
        vec![
            ("x", number("x value")),
            ("y", number("y value")),
            ("z", number("z value")),
            ("w", number("w value (the scalar part)")),
        ],
    )
}

/// A `foxglove.Pose`.
pub(crate) fn pose(description: &str) -> Value {
    object(
        Some("foxglove.Pose"),
        description,
        vec![
            ("position", vector3("Point denoting position in 3D space")),
            (
                "orientation",
                quaternion("Quaternion denoting orientation in 3D space"),
            ),
        ],
    )
}

/// A `foxglove.Color`.
pub(crate) fn color(description: &str) -> Value {
    object(
        Some("foxglove.Color"),
        description,
        vec![
            ("r", number("Red value between 0 and 1")),
            ("g", number("Green value between 0 and 1")),
            ("b", number("Blue value between 0 and 1")),
            ("a", number("Alpha value between 0 and 1")),
        ],
    )
}
