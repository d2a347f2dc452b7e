//! Writing ULog files.
//!
//! Tests need logs whose every value is known beforehand, and flights that
//! quadcart simulates are worth opening in the tools PX4 users already have
//! (Flight Review, PlotJuggler, pyulog). [`UlogWriter`] builds a whole log in
//! memory from `yule_log`'s message types and writes them with its encoder:
//! header, flag bits, info, formats, initial parameters, then subscriptions
//! and data in timestamp order. Every topic gets the `uint64_t timestamp`
//! field ULog requires as its first field.
//!
//! Formats are written without alignment padding: ULog readers (pyulog,
//! PlotJuggler, `yule_log`) decode fields in order and do not need it.

use std::path::Path;

use yule_log::encode::Encode;
use yule_log::model::msg::{self, UlogMessage};
use yule_log::model::{CChar, Shared, def, inst};

use crate::error::Px4Error;

/// The length of a key as ULog stores it (`type name`) is one byte.
const MAX_KEY_LEN: usize = 255;

/// The content of a ULog message is at most this long (a `u16` length).
const MAX_MESSAGE_LEN: usize = u16::MAX as usize;

/// The type of a topic field, as ULog names them (`float`, `uint8_t`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// `float`
    F32,
    /// `double`
    F64,
    /// `uint8_t`
    U8,
    /// `uint16_t`
    U16,
    /// `uint32_t`
    U32,
    /// `uint64_t`
    U64,
    /// `int8_t`
    I8,
    /// `int16_t`
    I16,
    /// `int32_t`
    I32,
    /// `int64_t`
    I64,
    /// `bool`, one byte, 0 or 1
    Bool,
}

impl FieldKind {
    fn base_type(self) -> def::BaseType {
        match self {
            Self::F32 => def::BaseType::FLOAT,
            Self::F64 => def::BaseType::DOUBLE,
            Self::U8 => def::BaseType::UINT8,
            Self::U16 => def::BaseType::UINT16,
            Self::U32 => def::BaseType::UINT32,
            Self::U64 => def::BaseType::UINT64,
            Self::I8 => def::BaseType::INT8,
            Self::I16 => def::BaseType::INT16,
            Self::I32 => def::BaseType::INT32,
            Self::I64 => def::BaseType::INT64,
            Self::Bool => def::BaseType::BOOL,
        }
    }

    /// Bytes per element.
    fn size(self) -> usize {
        match self {
            Self::U8 | Self::I8 | Self::Bool => 1,
            Self::U16 | Self::I16 => 2,
            Self::F32 | Self::U32 | Self::I32 => 4,
            Self::F64 | Self::U64 | Self::I64 => 8,
        }
    }
}

/// A topic instance of one [`UlogWriter`], as [`UlogWriter::topic`]
/// returned it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicId(usize);

/// One topic instance being written.
struct TopicEntry {
    name: String,
    multi_id: u8,
    msg_id: u16,
    fields: Vec<(String, FieldKind, usize)>,
    /// How many values one sample has (array fields expanded).
    width: usize,
    format: Shared<def::Format>,
    /// The encoded subscription message.
    subscription: Vec<u8>,
}

/// One encoded data message in [`UlogWriter::data`].
struct Sample {
    timestamp_us: u64,
    topic: usize,
    start: usize,
    end: usize,
}

/// Builds a ULog file in memory: info, parameters, topics and their
/// samples, in any order; [`UlogWriter::to_bytes`] lays them out as ULog
/// requires.
pub struct UlogWriter {
    /// Header and flag bits.
    head: Vec<u8>,
    info: Vec<u8>,
    formats: Vec<u8>,
    parameters: Vec<u8>,
    topics: Vec<TopicEntry>,
    data: Vec<u8>,
    samples: Vec<Sample>,
    /// Why info and parameter entries were left out (those calls cannot
    /// return an error); [`UlogWriter::write`] reports them.
    rejected: Vec<String>,
}

impl UlogWriter {
    /// An empty log whose header says logging started at
    /// `start_timestamp_us` (µs since boot).
    #[must_use]
    pub fn new(start_timestamp_us: u64) -> Self {
        let mut writer = Self {
            head: Vec::new(),
            info: Vec::new(),
            formats: Vec::new(),
            parameters: Vec::new(),
            topics: Vec::new(),
            data: Vec::new(),
            samples: Vec::new(),
            rejected: Vec::new(),
        };
        let header = UlogMessage::Header(msg::FileHeader {
            version: 1,
            timestamp: start_timestamp_us,
        });
        // No compatible or incompatible flags, no appended data.
        let flags = UlogMessage::FlagBits(msg::FlagBits {
            compat_flags: [0; 8],
            incompat_flags: [0; 8],
            appended_data_offsets: [0; 3],
        });
        for message in [header, flags] {
            match encode(&message) {
                Ok(bytes) => writer.head.extend_from_slice(&bytes),
                Err(reason) => writer.rejected.push(reason),
            }
        }
        writer
    }

    /// Adds info `key` with a text value (`char[len]`).
    ///
    /// A key that is not an identifier, or a key and value too long for a
    /// ULog message, is left out of the log and reported by
    /// [`UlogWriter::write`].
    pub fn info(&mut self, key: &str, value: &str) -> &mut Self {
        let value = inst::FieldValue::ArrayChar(value.bytes().map(CChar).collect());
        self.add_info(key, def::BaseType::CHAR, Some(value_len(&value)), value)
    }

    /// Adds info `key` with a `uint32_t` value, e.g. `ver_sw_release`.
    ///
    /// A key that is not an identifier is left out of the log and reported
    /// by [`UlogWriter::write`].
    pub fn info_u32(&mut self, key: &str, value: u32) -> &mut Self {
        let value = inst::FieldValue::ScalarU32(value);
        self.add_info(key, def::BaseType::UINT32, None, value)
    }

    /// Adds parameter `name` with an `int32_t` value, as logging started.
    ///
    /// A name that is not an identifier is left out of the log and reported
    /// by [`UlogWriter::write`].
    pub fn parameter_i32(&mut self, name: &str, value: i32) -> &mut Self {
        self.add_parameter(
            name,
            def::BaseType::INT32,
            inst::ParameterValue::INT32(value),
        )
    }

    /// Adds parameter `name` with a `float` value, as logging started.
    ///
    /// A name that is not an identifier is left out of the log and reported
    /// by [`UlogWriter::write`].
    pub fn parameter_f32(&mut self, name: &str, value: f32) -> &mut Self {
        self.add_parameter(
            name,
            def::BaseType::FLOAT,
            inst::ParameterValue::FLOAT(value),
        )
    }

    /// Adds instance `multi_id` of topic `name` with `fields`: (name, kind,
    /// array length; 1 is a scalar). A `uint64_t timestamp` field is added
    /// first. Another instance of a topic already added reuses its format,
    /// so it must have identical fields.
    ///
    /// # Errors
    /// [`Px4Error::Write`] when a name is not an identifier, a field is
    /// named `timestamp`, `_padding...` or twice, an array length is 0, a
    /// sample would not fit in a ULog message, the instance exists already
    /// or its fields differ from the topic's other instances.
    pub fn topic(
        &mut self,
        name: &str,
        multi_id: u8,
        fields: &[(&str, FieldKind, usize)],
    ) -> Result<TopicId, Px4Error> {
        let write_error = |reason: String| Px4Error::Write {
            reason: format!("topic {name}: {reason}"),
        };
        check_identifier(name).map_err(write_error)?;
        let fields: Vec<(String, FieldKind, usize)> = fields
            .iter()
            .map(|&(field, kind, len)| (field.to_owned(), kind, len))
            .collect();
        for (index, (field, _, len)) in fields.iter().enumerate() {
            check_identifier(field).map_err(|reason| write_error(format!("field {reason}")))?;
            if field == "timestamp" || field.starts_with("_padding") {
                return Err(write_error(format!(
                    "field name `{field}` is reserved (the timestamp is added, padding is skipped by readers)"
                )));
            }
            if fields[..index]
                .iter()
                .any(|(earlier, _, _)| earlier == field)
            {
                return Err(write_error(format!("field `{field}` appears twice")));
            }
            if *len == 0 {
                return Err(write_error(format!("field `{field}` has array length 0")));
            }
        }
        let sample_len = 2
            + 8
            + fields
                .iter()
                .map(|(_, kind, len)| kind.size().saturating_mul(*len))
                .fold(0_usize, usize::saturating_add);
        if sample_len > MAX_MESSAGE_LEN {
            return Err(write_error(format!(
                "a sample takes {sample_len} bytes, a ULog message holds at most {MAX_MESSAGE_LEN}"
            )));
        }

        if self
            .topics
            .iter()
            .any(|topic| topic.name == name && topic.multi_id == multi_id)
        {
            return Err(write_error(format!("instance {multi_id} added twice")));
        }
        let format = match self.topics.iter().find(|topic| topic.name == name) {
            Some(topic) if topic.fields != fields => {
                return Err(write_error(format!(
                    "instance {multi_id} has other fields than instance {}",
                    topic.multi_id
                )));
            }
            Some(topic) => topic.format.clone(),
            None => {
                let format = Shared::new(format_of(name, &fields));
                let bytes = encode(&UlogMessage::FormatDefinition((*format).clone()))
                    .map_err(write_error)?;
                self.formats.extend_from_slice(&bytes);
                format
            }
        };

        let msg_id = u16::try_from(self.topics.len())
            .map_err(|_| write_error("a ULog holds at most 65536 topic instances".to_owned()))?;
        let subscription = encode(&UlogMessage::AddSubscription(msg::Subscription {
            multi_id,
            msg_id,
            message_name: name.to_owned(),
        }))
        .map_err(write_error)?;
        let width = fields.iter().map(|(_, _, len)| len).sum();
        self.topics.push(TopicEntry {
            name: name.to_owned(),
            multi_id,
            msg_id,
            fields,
            width,
            format,
            subscription,
        });
        Ok(TopicId(self.topics.len() - 1))
    }

    /// Adds one sample of `topic` at `timestamp_us`. `values` holds the
    /// fields in order, array fields expanded, each converted to its
    /// field's type.
    ///
    /// # Errors
    /// [`Px4Error::Write`] when `topic` is not one of this writer's, the
    /// number of values is not the topic's, or a value does not fit its
    /// field: integer fields take integral values in their range, `bool`
    /// takes 0 or 1, `float` any value within its range (NaN and infinities
    /// included).
    pub fn push(
        &mut self,
        topic: TopicId,
        timestamp_us: u64,
        values: &[f64],
    ) -> Result<(), Px4Error> {
        let Some(entry) = self.topics.get(topic.0) else {
            return Err(Px4Error::Write {
                reason: format!("{topic:?} is not a topic of this writer"),
            });
        };
        let write_error = |reason: String| Px4Error::Write {
            reason: format!(
                "topic {} (multi_id {}), sample at {timestamp_us} µs: {reason}",
                entry.name, entry.multi_id
            ),
        };
        if values.len() != entry.width {
            return Err(write_error(format!(
                "{} values given, the topic's fields hold {}",
                values.len(),
                entry.width
            )));
        }

        let mut fields = Vec::with_capacity(entry.format.fields.len());
        let mut definitions = entry.format.fields.iter();
        let Some(timestamp) = definitions.next() else {
            return Err(write_error("the format lacks its timestamp".to_owned()));
        };
        fields.push(inst::Field {
            name: timestamp.name.clone(),
            r#type: timestamp.r#type.clone(),
            value: inst::FieldValue::ScalarU64(timestamp_us),
        });
        let mut rest = values;
        for ((name, kind, len), definition) in entry.fields.iter().zip(definitions) {
            let Some((these, after)) = rest.split_at_checked(*len) else {
                return Err(write_error("fewer values than fields".to_owned()));
            };
            rest = after;
            let value = field_value(*kind, these, *len == 1).map_err(|index| {
                let element = if *len == 1 {
                    name.clone()
                } else {
                    format!("{name}[{index}]")
                };
                let value = these.get(index).copied().unwrap_or(f64::NAN);
                write_error(format!(
                    "field {element} = {value} is not a {} value",
                    kind.base_type()
                ))
            })?;
            fields.push(inst::Field {
                name: definition.name.clone(),
                r#type: definition.r#type.clone(),
                value,
            });
        }

        let message = UlogMessage::LoggedData(msg::LoggedData {
            timestamp: timestamp_us,
            msg_id: entry.msg_id,
            data: inst::Format {
                timestamp: Some(timestamp_us),
                name: entry.format.name.clone(),
                fields,
                multi_id_index: None,
                def_format: entry.format.clone(),
            },
        });
        // The size was checked when the topic was added.
        let start = self.data.len();
        if let Err(error) = message.encode(&mut self.data) {
            self.data.truncate(start);
            return Err(write_error(error.to_string()));
        }
        self.samples.push(Sample {
            timestamp_us,
            topic: topic.0,
            start,
            end: self.data.len(),
        });
        Ok(())
    }

    /// The whole log: header, flag bits, info, formats, parameters, then
    /// subscriptions and data messages merged in timestamp order (samples
    /// of equal timestamps in the order pushed; each subscription just
    /// before its topic's earliest sample, or first when it has none).
    ///
    /// Info and parameter entries that were rejected are not in it;
    /// [`UlogWriter::write`] reports them.
    #[must_use]
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut first_sample: Vec<Option<u64>> = vec![None; self.topics.len()];
        for sample in &self.samples {
            if let Some(first) = first_sample.get_mut(sample.topic) {
                let earliest = first.map_or(sample.timestamp_us, |t| t.min(sample.timestamp_us));
                *first = Some(earliest);
            }
        }
        // (timestamp, subscriptions before data, index).
        let mut order: Vec<(u64, u8, usize)> = first_sample
            .iter()
            .enumerate()
            .map(|(topic, first)| (first.unwrap_or(0), 0, topic))
            .chain(
                self.samples
                    .iter()
                    .enumerate()
                    .map(|(index, sample)| (sample.timestamp_us, 1, index)),
            )
            .collect();
        order.sort_unstable();

        let mut bytes = Vec::with_capacity(
            self.head.len()
                + self.info.len()
                + self.formats.len()
                + self.parameters.len()
                + self.data.len()
                + self
                    .topics
                    .iter()
                    .map(|t| t.subscription.len())
                    .sum::<usize>(),
        );
        bytes.extend_from_slice(&self.head);
        bytes.extend_from_slice(&self.info);
        bytes.extend_from_slice(&self.formats);
        bytes.extend_from_slice(&self.parameters);
        for (_, kind, index) in order {
            let message = if kind == 0 {
                self.topics.get(index).map(|t| t.subscription.as_slice())
            } else {
                self.samples
                    .get(index)
                    .and_then(|sample| self.data.get(sample.start..sample.end))
            };
            bytes.extend_from_slice(message.unwrap_or_default());
        }
        bytes
    }

    /// Writes the log to `path`.
    ///
    /// # Errors
    /// [`Px4Error::Write`] when an info or parameter entry was rejected
    /// (naming each), [`Px4Error::Io`] when the file cannot be written.
    pub fn write(&self, path: &Path) -> Result<(), Px4Error> {
        if !self.rejected.is_empty() {
            return Err(Px4Error::Write {
                reason: self.rejected.join("; "),
            });
        }
        std::fs::write(path, self.to_bytes()).map_err(|source| Px4Error::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    fn add_info(
        &mut self,
        key: &str,
        base_type: def::BaseType,
        array_size: Option<usize>,
        value: inst::FieldValue,
    ) -> &mut Self {
        let r#type = def::TypeExpr {
            base_type,
            array_size,
        };
        let message = check_key(key, &r#type).and_then(|()| {
            encode(&UlogMessage::Info(msg::Info {
                key: key.to_owned(),
                r#type,
                value,
            }))
        });
        match message {
            Ok(bytes) => self.info.extend_from_slice(&bytes),
            Err(reason) => self.rejected.push(format!("info {key}: {reason}")),
        }
        self
    }

    fn add_parameter(
        &mut self,
        name: &str,
        base_type: def::BaseType,
        value: inst::ParameterValue,
    ) -> &mut Self {
        let r#type = def::TypeExpr {
            base_type,
            array_size: None,
        };
        let message = check_key(name, &r#type).and_then(|()| {
            encode(&UlogMessage::Parameter(msg::Parameter {
                key: name.to_owned(),
                r#type,
                value,
            }))
        });
        match message {
            Ok(bytes) => self.parameters.extend_from_slice(&bytes),
            Err(reason) => self.rejected.push(format!("parameter {name}: {reason}")),
        }
        self
    }
}

/// Encodes one message with its size and type prefix.
fn encode(message: &UlogMessage) -> Result<Vec<u8>, String> {
    let mut bytes = Vec::new();
    message
        .encode(&mut bytes)
        .map_err(|error| error.to_string())?;
    // yule_log writes the content length as `len as u16`: make sure it did
    // not wrap.
    let content_len = bytes.len().saturating_sub(3);
    if !matches!(message, UlogMessage::Header(_)) && content_len > MAX_MESSAGE_LEN {
        return Err(format!(
            "the message takes {content_len} bytes, a ULog message holds at most {MAX_MESSAGE_LEN}"
        ));
    }
    Ok(bytes)
}

/// The format of a topic: `timestamp`, then `fields`.
fn format_of(name: &str, fields: &[(String, FieldKind, usize)]) -> def::Format {
    let timestamp = def::Field {
        name: Shared::from("timestamp"),
        r#type: def::TypeExpr {
            base_type: def::BaseType::UINT64,
            array_size: None,
        },
    };
    let fields = fields.iter().map(|(field, kind, len)| def::Field {
        name: Shared::from(field.as_str()),
        r#type: def::TypeExpr {
            base_type: kind.base_type(),
            array_size: (*len != 1).then_some(*len),
        },
    });
    def::Format {
        name: Shared::from(name),
        fields: std::iter::once(timestamp).chain(fields).collect(),
        padding: 0,
    }
}

/// `Ok` when `name` is a C identifier, as ULog readers tokenise names.
fn check_identifier(name: &str) -> Result<(), String> {
    let mut chars = name.chars();
    let starts_well = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
    if starts_well && chars.all(|c| c.is_ascii_alphanumeric() || c == '_') {
        Ok(())
    } else {
        Err(format!(
            "`{name}` is not an identifier (ASCII letters, digits and `_`, not starting with a digit)"
        ))
    }
}

/// `Ok` when `key` is an identifier and `type key` fits ULog's one-byte
/// length.
fn check_key(key: &str, r#type: &def::TypeExpr) -> Result<(), String> {
    check_identifier(key)?;
    let type_text = match r#type.array_size {
        Some(size) => format!("{}[{size}]", r#type.base_type),
        None => r#type.base_type.to_string(),
    };
    let key_len = type_text.len() + 1 + key.len();
    if key_len > MAX_KEY_LEN {
        return Err(format!(
            "`{type_text} {key}` takes {key_len} bytes, ULog allows {MAX_KEY_LEN}"
        ));
    }
    Ok(())
}

fn value_len(value: &inst::FieldValue) -> usize {
    match value {
        inst::FieldValue::ArrayChar(chars) => chars.len(),
        _ => 1,
    }
}

/// `values` as a field of `kind`; `Err(index)` names the first value that
/// does not fit.
fn field_value(
    kind: FieldKind,
    values: &[f64],
    is_scalar: bool,
) -> Result<inst::FieldValue, usize> {
    use inst::FieldValue as V;
    match kind {
        FieldKind::F32 => typed(values, is_scalar, to_f32, V::ScalarF32, V::ArrayF32),
        FieldKind::F64 => typed(values, is_scalar, Some, V::ScalarF64, V::ArrayF64),
        FieldKind::U8 => typed(values, is_scalar, to_int::<u8>, V::ScalarU8, V::ArrayU8),
        FieldKind::U16 => typed(values, is_scalar, to_int::<u16>, V::ScalarU16, V::ArrayU16),
        FieldKind::U32 => typed(values, is_scalar, to_int::<u32>, V::ScalarU32, V::ArrayU32),
        FieldKind::U64 => typed(values, is_scalar, to_int::<u64>, V::ScalarU64, V::ArrayU64),
        FieldKind::I8 => typed(values, is_scalar, to_int::<i8>, V::ScalarI8, V::ArrayI8),
        FieldKind::I16 => typed(values, is_scalar, to_int::<i16>, V::ScalarI16, V::ArrayI16),
        FieldKind::I32 => typed(values, is_scalar, to_int::<i32>, V::ScalarI32, V::ArrayI32),
        FieldKind::I64 => typed(values, is_scalar, to_int::<i64>, V::ScalarI64, V::ArrayI64),
        FieldKind::Bool => typed(values, is_scalar, to_bool, V::ScalarBool, V::ArrayBool),
    }
}

fn typed<T: Copy>(
    values: &[f64],
    is_scalar: bool,
    convert: impl Fn(f64) -> Option<T>,
    scalar: fn(T) -> inst::FieldValue,
    array: fn(Vec<T>) -> inst::FieldValue,
) -> Result<inst::FieldValue, usize> {
    let converted = values
        .iter()
        .enumerate()
        .map(|(index, &value)| convert(value).ok_or(index))
        .collect::<Result<Vec<T>, usize>>()?;
    Ok(match (is_scalar, converted.as_slice()) {
        (true, &[value]) => scalar(value),
        _ => array(converted),
    })
}

/// `value` rounded to `f32`; `None` when a finite value overflows it.
fn to_f32(value: f64) -> Option<f32> {
    let rounded = value as f32;
    (rounded.is_finite() || !value.is_finite()).then_some(rounded)
}

/// `value` as integer type `T`; `None` unless integral and in range.
fn to_int<T: TryFrom<i128>>(value: f64) -> Option<T> {
    if !value.is_finite() || value.fract() != 0.0 {
        return None;
    }
    // Saturates beyond ±1.7e38, far outside every target type.
    T::try_from(value as i128).ok()
}

fn to_bool(value: f64) -> Option<bool> {
    if value == 0.0 {
        Some(false)
    } else if value == 1.0 {
        Some(true)
    } else {
        None
    }
}
