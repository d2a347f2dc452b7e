//! Reading ULog files into columns.
//!
//! PX4 logs are ULog files: a header, then definitions (message formats,
//! info, parameters as logging started), then a stream of subscriptions and
//! data messages. [`Ulog::read`] decodes them with the maintained `yule_log`
//! crate and keeps what identification needs: info, initial and changed
//! parameters, and every numeric field of the selected topics as one `f64`
//! column per field, named as pyulog names them (`control[0]`,
//! `previous.lat`, `esc[2].esc_rpm`).
//!
//! Damage is handled as pyulog handles it: a log that ends inside a message
//! (power cut while logging) keeps every message before it; a message that
//! cannot be decoded is skipped; a message of unknown type is skipped unless
//! its size is implausible, which means the framing is lost, and reading
//! stops there (pyulog then searches for a sync message; this reader does
//! not). The framing is checked before `yule_log` sees the bytes (see
//! `frames` below for why).

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::Path;

use yule_log::builder::ULogParserBuilder;
use yule_log::errors::ULogError;
use yule_log::model::msg::UlogMessage;
use yule_log::model::{CCharSlice, Shared, def, inst};

use crate::error::Px4Error;

/// The ULog file header: 7 magic bytes, a version byte and a `u64`
/// timestamp.
const HEADER_LEN: usize = 16;

/// How deep nested formats may refer to each other before the log is taken
/// for damaged (PX4's deepest is two levels).
const MAX_NESTING: usize = 16;

/// A parsed ULog: header, info, parameters as logging started, and the data
/// of selected topics.
#[derive(Debug, Clone, PartialEq)]
pub struct Ulog {
    /// The file header's timestamp, µs since boot.
    pub start_timestamp_us: u64,
    /// Info messages ('I'), and multi-info messages ('M'): the continued
    /// parts of one text are concatenated, separate texts of one key joined
    /// by a newline. Values a single number or text cannot hold (arrays
    /// other than `char[]`) are left out.
    pub info: BTreeMap<String, InfoValue>,
    /// Parameter values as logging started (`int32_t` and `float` both as
    /// `f64`): the parameter messages of the definitions section.
    pub parameters: BTreeMap<String, f64>,
    /// Parameter messages of the data section, in file order: (timestamp in
    /// µs, name, value). The timestamp is, as in pyulog, the latest of the
    /// decoded data messages before it, or the start timestamp; with a topic
    /// filter only the selected topics count.
    pub changed_parameters: Vec<(u64, String, f64)>,
    /// Every subscribed instance of the selected topics, by name then
    /// `multi_id`, including instances that never logged a sample.
    pub topics: Vec<Topic>,
}

/// The value of an info message.
#[derive(Debug, Clone, PartialEq)]
pub enum InfoValue {
    /// A `char[len]` value, trailing NUL bytes removed.
    Text(String),
    /// An integer or `bool` value.
    Integer(i64),
    /// A `float` or `double` value (and a `uint64_t` beyond `i64`).
    Float(f64),
}

/// The samples of one instance of one topic, one column per numeric field.
#[derive(Debug, Clone, PartialEq)]
pub struct Topic {
    /// The uORB topic, e.g. `actuator_outputs`.
    pub name: String,
    /// The instance.
    pub multi_id: u8,
    /// Each sample's `timestamp` field, µs, in file order (not sorted).
    pub timestamp: Vec<u64>,
    /// Every numeric field flattened as pyulog names it: `control[0]`,
    /// `xyz[2]`, nested `previous.lat`; `bool` as 0 or 1. `char` fields,
    /// padding and the top-level `timestamp` are not here.
    pub fields: BTreeMap<String, Vec<f64>>,
}

impl Ulog {
    /// Reads the ULog file at `path`; `topics` selects the topics to decode
    /// (`None`: all of them; the others are skipped without decoding, which
    /// is much faster).
    ///
    /// # Errors
    /// [`Px4Error::Io`] when the file cannot be read, [`Px4Error::NotUlog`]
    /// when it does not start with a ULog header or sets incompatible flags.
    /// A log that ends inside a message keeps everything before it.
    pub fn read(path: &Path, topics: Option<&[&str]>) -> Result<Ulog, Px4Error> {
        let bytes = std::fs::read(path).map_err(|source| Px4Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        parse(&bytes, path, topics)
    }

    /// [`Ulog::read`] for a log already in memory; errors show the path as
    /// `<memory>`.
    ///
    /// # Errors
    /// As [`Ulog::read`].
    pub fn from_bytes(bytes: &[u8], topics: Option<&[&str]>) -> Result<Ulog, Px4Error> {
        parse(bytes, Path::new("<memory>"), topics)
    }

    /// The instance `multi_id` of topic `name`; `None` when the log has no
    /// such instance or it has no samples.
    #[must_use]
    pub fn topic(&self, name: &str, multi_id: u8) -> Option<&Topic> {
        self.topics
            .iter()
            .find(|t| t.name == name && t.multi_id == multi_id && !t.is_empty())
    }

    /// Every instance of topic `name` that has samples, by `multi_id`
    /// ascending.
    pub fn instances<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Topic> + 'a {
        self.topics
            .iter()
            .filter(move |t| t.name == name && !t.is_empty())
    }

    /// The value of parameter `name` as logging started.
    #[must_use]
    pub fn parameter(&self, name: &str) -> Option<f64> {
        self.parameters.get(name).copied()
    }

    /// The text info value `key`; `None` when absent or not text.
    #[must_use]
    pub fn info_text(&self, key: &str) -> Option<&str> {
        match self.info.get(key) {
            Some(InfoValue::Text(text)) => Some(text),
            _ => None,
        }
    }

    /// The integer info value `key`; `None` when absent or not an integer.
    #[must_use]
    pub fn info_integer(&self, key: &str) -> Option<i64> {
        match self.info.get(key) {
            Some(InfoValue::Integer(value)) => Some(*value),
            _ => None,
        }
    }

    /// The PX4 release that wrote the log, e.g. `1.15.0-dev`, from info
    /// `ver_sw_release` (`0xAABBCCTT`: major, minor, patch, type; type below
    /// 64 is `-dev`, below 128 `-alpha`, below 192 `-beta`, below 255 `-rc`,
    /// 255 a release). `None` when absent or zero.
    #[must_use]
    pub fn px4_version(&self) -> Option<String> {
        let release = u32::try_from(self.info_integer("ver_sw_release")?).ok()?;
        if release == 0 {
            return None;
        }
        let [major, minor, patch, kind] = release.to_be_bytes();
        let suffix = match kind {
            0..=63 => "-dev",
            64..=127 => "-alpha",
            128..=191 => "-beta",
            192..=254 => "-rc",
            255 => "",
        };
        Some(format!("{major}.{minor}.{patch}{suffix}"))
    }
}

impl Topic {
    /// The number of samples.
    #[must_use]
    pub fn len(&self) -> usize {
        self.timestamp.len()
    }

    /// Whether the topic has no samples.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.timestamp.is_empty()
    }

    /// The column of field `name` (flattened, e.g. `control[0]`).
    #[must_use]
    pub fn field(&self, name: &str) -> Option<&[f64]> {
        self.fields.get(name).map(Vec::as_slice)
    }

    /// The column of element `index` of array field `base`, i.e.
    /// `field("base[index]")`.
    #[must_use]
    pub fn array(&self, base: &str, index: usize) -> Option<&[f64]> {
        self.field(&format!("{base}[{index}]"))
    }

    /// How many elements of array field `base` there are: `base[0]`,
    /// `base[1]`, ... up to the first missing one.
    #[must_use]
    pub fn array_len(&self, base: &str) -> usize {
        (0..)
            .take_while(|index| self.fields.contains_key(&format!("{base}[{index}]")))
            .count()
    }
}

/// Decodes a whole ULog held in `bytes`.
fn parse(bytes: &[u8], path: &Path, topics: Option<&[&str]>) -> Result<Ulog, Px4Error> {
    let not_ulog = |reason: &str| Px4Error::NotUlog {
        path: path.to_path_buf(),
        reason: reason.to_owned(),
    };
    if bytes.len() < HEADER_LEN {
        return Err(not_ulog(&format!(
            "it ends inside the {HEADER_LEN}-byte ULog header ({} bytes)",
            bytes.len()
        )));
    }
    let sound = frames::sound_part(bytes);
    let mut builder = ULogParserBuilder::new(sound.as_ref()).include_header(true);
    if let Some(names) = topics {
        builder = builder.set_subscription_allow_list(names.iter().copied());
    }
    let mut parser = builder
        .build()
        .map_err(|error| not_ulog(&error.to_string()))?;
    let mut log = Collector::new(topics);

    while let Some(item) = parser.next() {
        match item {
            Ok(message) => log.take(message, &parser.formats),
            Err(ULogError::InvalidHeader) => {
                return Err(not_ulog("it does not start with the ULog magic bytes"));
            }
            Err(ULogError::UnknownIncompatBits) => {
                return Err(not_ulog(
                    "it sets incompatible flag bits that this reader does not know",
                ));
            }
            // The message is whole (`frames` saw to that) but could not be
            // decoded, e.g. data of an unknown subscription: skip it, as
            // pyulog does.
            Err(_) => {}
        }
    }
    Ok(log.finish())
}

/// The framing of a ULog, checked before `yule_log` reads it.
///
/// `yule_log` 0.4 cannot be handed a damaged log as it is:
/// - input that ends inside a message becomes a zero-filled message (its
///   `DataStream` swallows the end of input), which it decodes as if whole;
/// - a number in a format or key that does not fit `usize` panics its
///   tokenizer, and an absurd array length (`double[100000000000000]`)
///   aborts the process on allocation;
/// - formats that nest each other in a cycle recurse without end.
///
/// So this walks the frames (`u16` size, `u8` type, body) once, as pyulog
/// does, stops where a frame is cut, where an unknown type comes with an
/// implausible size (pyulog's corruption test) and at appended data, and
/// leaves out the definitions `yule_log` could not survive. What it hands
/// on is what `yule_log` decodes. Everything else, message contents
/// included, is `yule_log`'s to parse.
mod frames {
    use std::borrow::Cow;
    use std::collections::HashMap;
    use std::ops::Range;

    use super::{HEADER_LEN, MAX_NESTING};

    /// No message holds more values than it has bytes: `u16::MAX`.
    const MAX_VALUES: u64 = u16::MAX as u64;

    /// pyulog's limit on the size of a message of unknown type.
    const MAX_UNKNOWN_SIZE: usize = 10_000;

    /// The ULog base types; any other type names a format.
    const BASE_TYPES: [&str; 12] = [
        "int8_t", "uint8_t", "int16_t", "uint16_t", "int32_t", "uint32_t", "int64_t", "uint64_t",
        "float", "double", "bool", "char",
    ];

    /// The part of `bytes` that is safe to decode: complete frames up to
    /// the first damage, without the definitions that would crash the
    /// decoder. Borrowed unless a definition had to be left out.
    pub(super) fn sound_part(bytes: &[u8]) -> Cow<'_, [u8]> {
        let mut formats: HashMap<String, Vec<(String, u64)>> = HashMap::new();
        let mut left_out: Vec<Range<usize>> = Vec::new();
        let mut appended_at: Option<usize> = None;
        let mut pos = HEADER_LEN;
        loop {
            if appended_at.is_some_and(|limit| pos >= limit) {
                break;
            }
            let Some(&[low, high, kind]) = bytes.get(pos..pos + 3) else {
                break;
            };
            let size = usize::from(u16::from_le_bytes([low, high]));
            let frame = pos..pos + 3 + size;
            let Some(body) = bytes.get(pos + 3..frame.end) else {
                // Cut inside this message (power lost while logging).
                break;
            };
            let safe = match kind {
                b'F' => add_format(body, &mut formats),
                // Info and parameter keys: `len` then `type name`.
                b'I' | b'P' => key(body, 0).is_some_and(numbers_fit),
                b'M' | b'Q' => key(body, 1).is_some_and(numbers_fit),
                b'B' => {
                    appended_at = appended_data_offset(body);
                    true
                }
                b'D' | b'A' | b'R' | b'S' | b'O' | b'L' | b'C' => true,
                // A type added to ULog later is skipped by yule_log; this
                // is what pyulog takes for corruption.
                _ if kind == 0 || size == 0 || size > MAX_UNKNOWN_SIZE => break,
                _ => true,
            };
            if !safe {
                left_out.push(frame.clone());
            }
            pos = frame.end;
        }
        let end = appended_at.map_or(pos, |limit| pos.min(limit));
        let Some(sound) = bytes.get(..end) else {
            return Cow::Borrowed(bytes);
        };
        if left_out.is_empty() {
            return Cow::Borrowed(sound);
        }
        let mut kept = Vec::with_capacity(end);
        let mut from = 0;
        for frame in left_out {
            kept.extend_from_slice(sound.get(from..frame.start).unwrap_or_default());
            from = frame.end;
        }
        kept.extend_from_slice(sound.get(from..).unwrap_or_default());
        Cow::Owned(kept)
    }

    /// The key text of an info or parameter body whose length byte is at
    /// `at`.
    fn key(body: &[u8], at: usize) -> Option<&[u8]> {
        let len = usize::from(*body.get(at)?);
        body.get(at + 1..at + 1 + len)
    }

    /// Where appended data starts, when the flag bits say there is some.
    fn appended_data_offset(body: &[u8]) -> Option<usize> {
        let data_appended = body.get(8).is_some_and(|incompat| incompat & 1 != 0);
        if !data_appended {
            return None;
        }
        (0..3)
            .filter_map(|i| {
                let bytes = body.get(16 + 8 * i..24 + 8 * i)?;
                Some(u64::from_le_bytes(bytes.try_into().ok()?))
            })
            .find(|&offset| offset > 0)
            .map(|offset| usize::try_from(offset).unwrap_or(usize::MAX))
    }

    /// Whether every number `yule_log`'s tokenizer would read in `text`
    /// (a run of digits not inside an identifier) is a plausible array
    /// length.
    fn numbers_fit(text: &[u8]) -> bool {
        let mut rest = text;
        while let Some((&first, tail)) = rest.split_first() {
            let run = if first.is_ascii_alphabetic() || first == b'_' {
                tail.iter()
                    .take_while(|c| c.is_ascii_alphanumeric() || **c == b'_')
                    .count()
            } else if first.is_ascii_digit() {
                let digits = 1 + tail.iter().take_while(|c| c.is_ascii_digit()).count();
                let number = rest.get(..digits).unwrap_or_default();
                if parse_number(number).is_none_or(|n| n > MAX_VALUES) {
                    return false;
                }
                digits - 1
            } else {
                0
            };
            rest = tail.get(run..).unwrap_or_default();
        }
        true
    }

    fn parse_number(digits: &[u8]) -> Option<u64> {
        if digits.len() > 6 {
            return None;
        }
        std::str::from_utf8(digits).ok()?.parse().ok()
    }

    /// Records format definition `body`; `false` when it would make a
    /// format that nests without end, deeper than [`MAX_NESTING`], or has
    /// more values than a message can hold. A definition that does not
    /// parse is left to `yule_log` to refuse.
    fn add_format(body: &[u8], formats: &mut HashMap<String, Vec<(String, u64)>>) -> bool {
        if !numbers_fit(body) {
            return false;
        }
        let Some((name, fields)) = parse_format(body) else {
            return true;
        };
        let previous = formats.insert(name.clone(), fields);
        let mut sizes = HashMap::new();
        let sound = formats
            .keys()
            .all(|format| values(format, formats, &mut sizes, &mut Vec::new()).is_some());
        if !sound {
            match previous {
                Some(fields) => formats.insert(name, fields),
                None => formats.remove(&name),
            };
        }
        sound
    }

    /// `name:type[len] field;type field;...` as (name, [(type, len)]).
    fn parse_format(body: &[u8]) -> Option<(String, Vec<(String, u64)>)> {
        let text = std::str::from_utf8(body).ok()?;
        let (name, rest) = text.split_once(':')?;
        let fields = rest
            .split(';')
            .filter(|field| !field.trim().is_empty())
            .map(|field| {
                let type_expr = field.split_whitespace().next()?;
                Some(match type_expr.split_once('[') {
                    Some((base, len)) => (base.to_owned(), len.strip_suffix(']')?.parse().ok()?),
                    None => (type_expr.to_owned(), 1),
                })
            })
            .collect::<Option<Vec<_>>>()?;
        Some((name.trim().to_owned(), fields))
    }

    /// How many values format `name` holds (an empty nested format counts
    /// one); `None` when it nests in a cycle or too deep, or holds more
    /// than a message can. Formats not (yet) defined count none.
    fn values(
        name: &str,
        formats: &HashMap<String, Vec<(String, u64)>>,
        sizes: &mut HashMap<String, u64>,
        stack: &mut Vec<String>,
    ) -> Option<u64> {
        if let Some(&size) = sizes.get(name) {
            return Some(size);
        }
        if stack.len() > MAX_NESTING || stack.iter().any(|open| open == name) {
            return None;
        }
        let Some(fields) = formats.get(name) else {
            return Some(0);
        };
        stack.push(name.to_owned());
        let mut total: u64 = 0;
        for (type_name, len) in fields {
            let each = if BASE_TYPES.contains(&type_name.as_str()) {
                1
            } else {
                values(type_name, formats, sizes, stack)?.max(1)
            };
            total = total.saturating_add(len.saturating_mul(each));
            if total > MAX_VALUES {
                return None;
            }
        }
        stack.pop();
        sizes.insert(name.to_owned(), total);
        Some(total)
    }
}

/// A topic instance being filled.
struct Columns {
    name: String,
    multi_id: u8,
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
    timestamp: Vec<u64>,
}

/// What [`parse`] has gathered so far.
struct Collector {
    in_data_section: bool,
    start_timestamp_us: u64,
    last_timestamp_us: u64,
    info: BTreeMap<String, InfoValue>,
    parameters: BTreeMap<String, f64>,
    changed_parameters: Vec<(u64, String, f64)>,
    wanted: Option<HashSet<String>>,
    instances: Vec<Columns>,
    instance_of: HashMap<(String, u8), usize>,
    by_msg_id: HashMap<u16, usize>,
    scratch: Vec<f64>,
}

impl Collector {
    fn new(topics: Option<&[&str]>) -> Self {
        Self {
            in_data_section: false,
            start_timestamp_us: 0,
            last_timestamp_us: 0,
            info: BTreeMap::new(),
            parameters: BTreeMap::new(),
            changed_parameters: Vec::new(),
            wanted: topics.map(|names| names.iter().map(|&name| name.to_owned()).collect()),
            instances: Vec::new(),
            instance_of: HashMap::new(),
            by_msg_id: HashMap::new(),
            scratch: Vec::new(),
        }
    }

    /// Takes one message.
    fn take(&mut self, message: UlogMessage, formats: &HashMap<Shared<str>, Shared<def::Format>>) {
        match message {
            UlogMessage::Header(header) => {
                self.start_timestamp_us = header.timestamp;
                self.last_timestamp_us = header.timestamp;
            }
            UlogMessage::Info(info) => {
                if let Some(value) = info_value(&info.value) {
                    self.info.insert(info.key, value);
                }
            }
            UlogMessage::MultiInfo(info) => {
                if let Some(value) = info_value(&info.value) {
                    self.add_multi_info(info.key, info.is_continued, value);
                }
            }
            UlogMessage::Parameter(parameter) => {
                let value = match parameter.value {
                    inst::ParameterValue::INT32(value) => f64::from(value),
                    inst::ParameterValue::FLOAT(value) => f64::from(value),
                };
                if self.in_data_section {
                    self.changed_parameters
                        .push((self.last_timestamp_us, parameter.key, value));
                } else {
                    self.parameters.insert(parameter.key, value);
                }
            }
            UlogMessage::AddSubscription(subscription) => {
                self.in_data_section = true;
                self.subscribe(
                    subscription.message_name,
                    subscription.multi_id,
                    subscription.msg_id,
                    formats,
                );
            }
            UlogMessage::LoggedData(data) => self.add_sample(&data),
            UlogMessage::LoggedString(_) | UlogMessage::TaggedLoggedString(_) => {
                self.in_data_section = true;
            }
            // Logged strings end the definitions section (as in pyulog);
            // yule_log passes them on unparsed there.
            UlogMessage::Unhandled {
                msg_type: b'L' | b'C',
                ..
            } => self.in_data_section = true,
            // Sync, removed subscriptions, types added to ULog later, ...
            UlogMessage::Unhandled { .. }
            | UlogMessage::FlagBits(_)
            | UlogMessage::FormatDefinition(_)
            | UlogMessage::DefaultParameter(_)
            | UlogMessage::DropoutMark(_)
            | UlogMessage::Ignored { .. } => {}
        }
    }

    fn add_multi_info(&mut self, key: String, is_continued: bool, value: InfoValue) {
        match (self.info.get_mut(&key), value) {
            (Some(InfoValue::Text(text)), InfoValue::Text(more)) => {
                if !is_continued {
                    text.push('\n');
                }
                text.push_str(&more);
            }
            (_, value) => {
                self.info.insert(key, value);
            }
        }
    }

    fn subscribe(
        &mut self,
        name: String,
        multi_id: u8,
        msg_id: u16,
        formats: &HashMap<Shared<str>, Shared<def::Format>>,
    ) {
        // A msg_id may be reused after a removed subscription.
        self.by_msg_id.remove(&msg_id);
        if self
            .wanted
            .as_ref()
            .is_some_and(|wanted| !wanted.contains(&name))
        {
            return;
        }
        let key = (name, multi_id);
        if let Some(&index) = self.instance_of.get(&key) {
            self.by_msg_id.insert(msg_id, index);
            return;
        }
        let Some(format) = formats.get(key.0.as_str()) else {
            // yule_log refuses a subscription without a format before it
            // gets here; nothing to decode either way.
            return;
        };
        let mut names = Vec::new();
        if !column_names(format, formats, "", true, 0, &mut names) {
            return;
        }
        let index = self.instances.len();
        self.instances.push(Columns {
            name: key.0.clone(),
            multi_id,
            columns: vec![Vec::new(); names.len()],
            names,
            timestamp: Vec::new(),
        });
        self.instance_of.insert(key, index);
        self.by_msg_id.insert(msg_id, index);
    }

    fn add_sample(&mut self, data: &yule_log::model::msg::LoggedData) {
        if data.timestamp > self.last_timestamp_us {
            self.last_timestamp_us = data.timestamp;
        }
        let Some(&index) = self.by_msg_id.get(&data.msg_id) else {
            return;
        };
        let Some(instance) = self.instances.get_mut(index) else {
            return;
        };
        self.scratch.clear();
        push_fields(&data.data.fields, &mut self.scratch);
        // The columns follow the format; a sample that does not fill them
        // exactly is damaged.
        if self.scratch.len() != instance.columns.len() {
            return;
        }
        for (column, &value) in instance.columns.iter_mut().zip(&self.scratch) {
            column.push(value);
        }
        instance.timestamp.push(data.timestamp);
    }

    fn finish(self) -> Ulog {
        let mut topics: Vec<Topic> = self
            .instances
            .into_iter()
            .map(|instance| Topic {
                name: instance.name,
                multi_id: instance.multi_id,
                timestamp: instance.timestamp,
                fields: instance.names.into_iter().zip(instance.columns).collect(),
            })
            .collect();
        topics.sort_by(|a, b| (&a.name, a.multi_id).cmp(&(&b.name, b.multi_id)));
        Ulog {
            start_timestamp_us: self.start_timestamp_us,
            info: self.info,
            parameters: self.parameters,
            changed_parameters: self.changed_parameters,
            topics,
        }
    }
}

/// An info message's value as an [`InfoValue`]; `None` for values it
/// cannot hold.
fn info_value(value: &inst::FieldValue) -> Option<InfoValue> {
    use inst::FieldValue as V;
    Some(match value {
        V::ArrayChar(chars) => InfoValue::Text(chars.to_string_lossy_trimmed()),
        V::ScalarChar(c) => InfoValue::Text(c.as_char().to_string()),
        V::ScalarU8(v) => InfoValue::Integer(i64::from(*v)),
        V::ScalarU16(v) => InfoValue::Integer(i64::from(*v)),
        V::ScalarU32(v) => InfoValue::Integer(i64::from(*v)),
        V::ScalarU64(v) => match i64::try_from(*v) {
            Ok(v) => InfoValue::Integer(v),
            Err(_) => InfoValue::Float(*v as f64),
        },
        V::ScalarI8(v) => InfoValue::Integer(i64::from(*v)),
        V::ScalarI16(v) => InfoValue::Integer(i64::from(*v)),
        V::ScalarI32(v) => InfoValue::Integer(i64::from(*v)),
        V::ScalarI64(v) => InfoValue::Integer(*v),
        V::ScalarBool(v) => InfoValue::Integer(i64::from(*v)),
        V::ScalarF32(v) => InfoValue::Float(f64::from(*v)),
        V::ScalarF64(v) => InfoValue::Float(*v),
        _ => return None,
    })
}

/// Appends the column names of `format` in the order [`push_fields`]
/// appends values; `false` when a nested format is missing or nesting runs
/// too deep.
fn column_names(
    format: &def::Format,
    formats: &HashMap<Shared<str>, Shared<def::Format>>,
    prefix: &str,
    top_level: bool,
    depth: usize,
    names: &mut Vec<String>,
) -> bool {
    if depth > MAX_NESTING {
        return false;
    }
    for field in &format.fields {
        let name = &field.name;
        // yule_log drops padding at every level and the top-level timestamp.
        if name.starts_with("_padding") || (top_level && name.as_ref() == "timestamp") {
            continue;
        }
        match (&field.r#type.base_type, field.r#type.array_size) {
            (def::BaseType::CHAR, _) => {}
            (def::BaseType::OTHER(type_name), size) => {
                let Some(child) = formats.get(type_name.as_str()) else {
                    return false;
                };
                let prefixes: Vec<String> = match size {
                    None => vec![format!("{prefix}{name}.")],
                    Some(size) => (0..size).map(|i| format!("{prefix}{name}[{i}].")).collect(),
                };
                for child_prefix in prefixes {
                    if !column_names(child, formats, &child_prefix, false, depth + 1, names) {
                        return false;
                    }
                }
            }
            (_, None) => names.push(format!("{prefix}{name}")),
            (_, Some(size)) => names.extend((0..size).map(|i| format!("{prefix}{name}[{i}]"))),
        }
    }
    true
}

/// Appends the numeric values of a decoded message, flattened in field
/// order (`char` values skipped, `bool` as 0 or 1).
fn push_fields(fields: &[inst::Field], out: &mut Vec<f64>) {
    for field in fields {
        push_value(&field.value, out);
    }
}

fn push_value(value: &inst::FieldValue, out: &mut Vec<f64>) {
    use inst::FieldValue as V;
    match value {
        V::ScalarU8(v) => out.push(f64::from(*v)),
        V::ScalarU16(v) => out.push(f64::from(*v)),
        V::ScalarU32(v) => out.push(f64::from(*v)),
        V::ScalarU64(v) => out.push(*v as f64),
        V::ScalarI8(v) => out.push(f64::from(*v)),
        V::ScalarI16(v) => out.push(f64::from(*v)),
        V::ScalarI32(v) => out.push(f64::from(*v)),
        V::ScalarI64(v) => out.push(*v as f64),
        V::ScalarF32(v) => out.push(f64::from(*v)),
        V::ScalarF64(v) => out.push(*v),
        V::ScalarBool(v) => out.push(f64::from(u8::from(*v))),
        V::ScalarChar(_) | V::ArrayChar(_) => {}
        V::ScalarOther(nested) => push_fields(&nested.fields, out),
        V::ArrayU8(v) => out.extend(v.iter().map(|&x| f64::from(x))),
        V::ArrayU16(v) => out.extend(v.iter().map(|&x| f64::from(x))),
        V::ArrayU32(v) => out.extend(v.iter().map(|&x| f64::from(x))),
        V::ArrayU64(v) => out.extend(v.iter().map(|&x| x as f64)),
        V::ArrayI8(v) => out.extend(v.iter().map(|&x| f64::from(x))),
        V::ArrayI16(v) => out.extend(v.iter().map(|&x| f64::from(x))),
        V::ArrayI32(v) => out.extend(v.iter().map(|&x| f64::from(x))),
        V::ArrayI64(v) => out.extend(v.iter().map(|&x| x as f64)),
        V::ArrayF32(v) => out.extend(v.iter().map(|&x| f64::from(x))),
        V::ArrayF64(v) => out.extend_from_slice(v),
        V::ArrayBool(v) => out.extend(v.iter().map(|&x| f64::from(u8::from(x)))),
        V::ArrayOther(nested) => {
            for element in nested {
                push_fields(&element.fields, out);
            }
        }
    }
}
