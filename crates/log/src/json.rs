//! The JSON of the log's messages, written straight into a buffer.
//!
//! Encoding is most of what the writer thread does besides compressing:
//! some 14 000 messages a flight, nearly all numbers. Through serde, each
//! key goes through string escaping and each value through the serializer's
//! state machine; here each message type writes its keys as constants
//! (escaped at compile time, every key being a plain identifier) and its
//! numbers with the formatters serde_json uses ([`zmij`] for `f64`,
//! [`itoa`] for integers), so the bytes are those of
//! `serde_json::to_writer`, byte for byte (the tests compare the two on
//! every message type). [`MessageSchema::write_json`] is the entry point.
//!
//! [`MessageSchema::write_json`]: super::MessageSchema::write_json

use std::collections::BTreeMap;

use super::foxglove::{
    Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform, FrameTransforms,
    LinePrimitive, LineType, Point3, Pose, PoseInFrame, PosesInFrame, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, Timestamp, Unused, Vector3,
};
use super::topics::{CommandMsg, EstimatorMsg, EulerAngles, ImuMsg, MetricsMsg, StateMsg};

/// A value that appends its JSON (compact, as serde_json writes it) to a
/// buffer.
pub(crate) trait WriteJson {
    /// Appends the JSON of `self` to `out`.
    fn write_json(&self, out: &mut Vec<u8>);
}

impl WriteJson for f64 {
    /// The shortest decimal that reads back as the same number; `null` for
    /// NaN and the infinities, as serde_json writes them.
    fn write_json(&self, out: &mut Vec<u8>) {
        if self.is_finite() {
            out.extend_from_slice(zmij::Buffer::new().format_finite(*self).as_bytes());
        } else {
            out.extend_from_slice(b"null");
        }
    }
}

impl WriteJson for u32 {
    fn write_json(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(itoa::Buffer::new().format(*self).as_bytes());
    }
}

impl WriteJson for i32 {
    fn write_json(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(itoa::Buffer::new().format(*self).as_bytes());
    }
}

impl WriteJson for bool {
    fn write_json(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(if *self { b"true" } else { b"false" });
    }
}

impl WriteJson for str {
    /// A JSON string, escaped as serde_json escapes: `"` and `\`, and the
    /// control characters below U+0020 (`\b \t \n \f \r` by name, the rest
    /// as `\u00xx`); everything else as is.
    fn write_json(&self, out: &mut Vec<u8>) {
        const HEX: &[u8; 16] = b"0123456789abcdef";
        out.push(b'"');
        let bytes = self.as_bytes();
        let mut start = 0;
        for (i, &byte) in bytes.iter().enumerate() {
            let escaped: &[u8] = match byte {
                b'"' => b"\\\"",
                b'\\' => b"\\\\",
                0x08 => b"\\b",
                b'\t' => b"\\t",
                b'\n' => b"\\n",
                0x0C => b"\\f",
                b'\r' => b"\\r",
                0x00..=0x1F => &[
                    b'\\',
                    b'u',
                    b'0',
                    b'0',
                    HEX[usize::from(byte >> 4)],
                    HEX[usize::from(byte & 0xF)],
                ],
                _ => continue,
            };
            out.extend_from_slice(&bytes[start..i]);
            out.extend_from_slice(escaped);
            start = i + 1;
        }
        out.extend_from_slice(&bytes[start..]);
        out.push(b'"');
    }
}

impl WriteJson for String {
    fn write_json(&self, out: &mut Vec<u8>) {
        self.as_str().write_json(out);
    }
}

impl<T: WriteJson> WriteJson for Option<T> {
    fn write_json(&self, out: &mut Vec<u8>) {
        match self {
            Some(value) => value.write_json(out),
            None => out.extend_from_slice(b"null"),
        }
    }
}

impl<T: WriteJson> WriteJson for [T] {
    fn write_json(&self, out: &mut Vec<u8>) {
        out.push(b'[');
        for (i, value) in self.iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            value.write_json(out);
        }
        out.push(b']');
    }
}

impl<T: WriteJson, const N: usize> WriteJson for [T; N] {
    fn write_json(&self, out: &mut Vec<u8>) {
        self.as_slice().write_json(out);
    }
}

impl<T: WriteJson> WriteJson for Vec<T> {
    fn write_json(&self, out: &mut Vec<u8>) {
        self.as_slice().write_json(out);
    }
}

impl<V: WriteJson> WriteJson for BTreeMap<String, V> {
    /// An object, keys in the map's (sorted) order.
    fn write_json(&self, out: &mut Vec<u8>) {
        out.push(b'{');
        for (i, (key, value)) in self.iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            key.write_json(out);
            out.push(b':');
            value.write_json(out);
        }
        out.push(b'}');
    }
}

impl WriteJson for Unused {
    fn write_json(&self, _: &mut Vec<u8>) {
        match *self {}
    }
}

impl WriteJson for LineType {
    /// The integer (as `#[serde(into = "u8")]`).
    fn write_json(&self, out: &mut Vec<u8>) {
        u32::from(u8::from(*self)).write_json(out);
    }
}

/// Implements [`WriteJson`] for a struct as an object of the given keys
/// and fields, in order (the order of the struct, as serde writes it):
/// `json_object!(Vector3 { "x": x, "y": y, "z": z })`. The keys are
/// identifiers, written as they are.
macro_rules! json_object {
    ($($type:ty { $first_key:literal: $first:ident $(, $key:literal: $field:ident)* $(,)? })*) => {
        $(
            impl WriteJson for $type {
                fn write_json(&self, out: &mut Vec<u8>) {
                    out.extend_from_slice(concat!("{\"", $first_key, "\":").as_bytes());
                    self.$first.write_json(out);
                    $(
                        out.extend_from_slice(concat!(",\"", $key, "\":").as_bytes());
                        self.$field.write_json(out);
                    )*
                    out.push(b'}');
                }
            }
        )*
    };
}

json_object! {
    Timestamp { "sec": sec, "nsec": nsec }
    Duration { "sec": sec, "nsec": nsec }
    Vector3 { "x": x, "y": y, "z": z }
    Point3 { "x": x, "y": y, "z": z }
    Quaternion { "x": x, "y": y, "z": z, "w": w }
    Pose { "position": position, "orientation": orientation }
    Color { "r": r, "g": g, "b": b, "a": a }
    FrameTransform {
        "timestamp": timestamp,
        "parent_frame_id": parent_frame_id,
        "child_frame_id": child_frame_id,
        "translation": translation,
        "rotation": rotation,
    }
    FrameTransforms { "transforms": transforms }
    PoseInFrame { "timestamp": timestamp, "frame_id": frame_id, "pose": pose }
    PosesInFrame { "timestamp": timestamp, "frame_id": frame_id, "poses": poses }
    CubePrimitive { "pose": pose, "size": size, "color": color }
    SpherePrimitive { "pose": pose, "size": size, "color": color }
    CylinderPrimitive {
        "pose": pose,
        "size": size,
        "bottom_scale": bottom_scale,
        "top_scale": top_scale,
        "color": color,
    }
    LinePrimitive {
        "type": kind,
        "pose": pose,
        "thickness": thickness,
        "scale_invariant": scale_invariant,
        "points": points,
        "color": color,
        "colors": colors,
        "indices": indices,
    }
    SceneEntity {
        "timestamp": timestamp,
        "frame_id": frame_id,
        "id": id,
        "lifetime": lifetime,
        "frame_locked": frame_locked,
        "metadata": metadata,
        "arrows": arrows,
        "cubes": cubes,
        "spheres": spheres,
        "cylinders": cylinders,
        "lines": lines,
        "triangles": triangles,
        "texts": texts,
        "models": models,
    }
    SceneUpdate { "deletions": deletions, "entities": entities }
    EulerAngles { "roll": roll, "pitch": pitch, "yaw": yaw }
    StateMsg {
        "timestamp": timestamp,
        "position": position,
        "velocity": velocity,
        "attitude": attitude,
        "euler": euler,
        "omega": omega,
        "motor": motor,
        "cart_angle": cart_angle,
        "centre_of_mass": centre_of_mass,
    }
    ImuMsg { "timestamp": timestamp, "gyro": gyro, "accel": accel }
    CommandMsg {
        "timestamp": timestamp,
        "u_in": u_in,
        "collective_thrust": collective_thrust,
        "torque": torque,
        "saturated": saturated,
    }
    EstimatorMsg { "timestamp": timestamp, "parameters": parameters, "std": std, "nis": nis }
    MetricsMsg {
        "timestamp": timestamp,
        "tracking_error": tracking_error,
        "attitude_error": attitude_error,
        "corridor_violation": corridor_violation,
    }
}

#[cfg(test)]
mod tests {
    use super::WriteJson;

    fn json<T: WriteJson + ?Sized>(value: &T) -> String {
        let mut out = Vec::new();
        value.write_json(&mut out);
        String::from_utf8(out).unwrap_or_default()
    }

    #[test]
    fn strings_are_escaped_as_serde_json_escapes_them() {
        // Every ASCII character, then some beyond.
        let ascii: String = (0..128u8).map(char::from).collect();
        for text in [
            ascii.as_str(),
            "",
            "base_link",
            "é ü → 漢 \u{2028} 🛸",
            "\u{7f}\"",
        ] {
            let serde = serde_json::to_string(text).unwrap_or_default();
            assert_eq!(json(text), serde, "{text:?}");
        }
    }

    #[test]
    fn numbers_are_written_as_serde_json_writes_them() {
        let specials = [
            0.0,
            -0.0,
            1.0,
            -2.5,
            0.1,
            1.0 / 3.0,
            1e-7,
            1e16,
            1e17,
            1.234_567_890_123_456_7e300,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        // And numbers spread over many magnitudes (a fixed xorshift stream).
        let mut seed = 0x9E37_79B9_7F4A_7C15_u64;
        let spread = (0..2000).map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            f64::from_bits(seed)
        });
        for value in specials.into_iter().chain(spread) {
            let serde = serde_json::to_string(&value).unwrap_or_default();
            assert_eq!(json(&value), serde, "{value:e}");
        }
        for value in [0, 1, 999_999_999, u32::MAX] {
            assert_eq!(json(&value), value.to_string());
        }
        for value in [i32::MIN, -1, 0, i32::MAX] {
            assert_eq!(json(&value), value.to_string());
        }
    }
}
