//! Reading a flight log back: [`inspect`] and [`read_messages`].
//!
//! Both read any MCAP file, not only quadcart's. [`read_messages`] reads the
//! file front to back with mcap's linear reader and stops at the first
//! damage (a killed run's file ends in the middle of a chunk and has no
//! summary section): it returns every message before that point with a
//! warning. A chunk's messages are returned only once the whole chunk has
//! been read and its CRC checked, so a cut chunk gives none of its messages
//! rather than some.

use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::{self, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use mcap::McapError;
use mcap::records::{Record, op};
use mcap::sans_io::{
    LinearReadEvent, LinearReader, LinearReaderOptions, SummaryReadEvent, SummaryReader,
    SummaryReaderOptions,
};
use serde::de::DeserializeOwned;

use super::error::LogError;

/// No record or chunk of a flight log comes near this; a corrupt length
/// field past it is reported instead of allocated.
const MAX_RECORD_BYTES: usize = 256 * 1024 * 1024;

/// One topic of a log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name, e.g. `/tf`.
    pub topic: String,
    /// Schema name, e.g. `foxglove.FrameTransforms` (empty without schema).
    pub schema_name: String,
    /// Schema encoding, e.g. `jsonschema`.
    pub schema_encoding: String,
    /// The schema itself (the schema record's data, as text).
    pub schema: String,
    /// Message encoding, e.g. `json`.
    pub message_encoding: String,
    /// Messages on the topic (in the intact part of a damaged file).
    pub message_count: u64,
}

/// A metadata record: a name and key-value pairs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataRecord {
    /// Record name, e.g. [`METADATA_SCENARIO`](super::METADATA_SCENARIO).
    pub name: String,
    /// Its entries.
    pub entries: BTreeMap<String, String>,
}

/// What a log holds, from [`inspect`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogInfo {
    /// The file.
    pub path: PathBuf,
    /// The `library` of the file's header (who wrote it).
    pub library: String,
    /// The `profile` of the file's header.
    pub profile: String,
    /// Every topic, by name.
    pub topics: Vec<TopicInfo>,
    /// Messages on all topics.
    pub message_count: u64,
    /// Log time of the earliest message, ns (`None` without messages).
    pub start_ns: Option<u64>,
    /// Log time of the latest message, ns (`None` without messages).
    pub end_ns: Option<u64>,
    /// The metadata records, in file order.
    pub metadata: Vec<MetadataRecord>,
    /// `None` when the file was read through its intact summary section;
    /// otherwise why not, and where the front-to-back scan that counted the
    /// rest stopped (the counts then cover the intact part only).
    pub damage: Option<String>,
}

impl LogInfo {
    /// Time from the first message to the last, s (0 without messages).
    #[must_use]
    pub fn duration_s(&self) -> f64 {
        match (self.start_ns, self.end_ns) {
            #[allow(clippy::cast_precision_loss)]
            (Some(start), Some(end)) => end.saturating_sub(start) as f64 * 1e-9,
            _ => 0.0,
        }
    }

    /// The topic called `name`.
    #[must_use]
    pub fn topic(&self, name: &str) -> Option<&TopicInfo> {
        self.topics.iter().find(|topic| topic.topic == name)
    }

    /// The first metadata record called `name`.
    #[must_use]
    pub fn metadata(&self, name: &str) -> Option<&MetadataRecord> {
        self.metadata.iter().find(|record| record.name == name)
    }
}

impl fmt::Display for LogInfo {
    /// A few lines in the manner of `mcap info`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "file:     {}", self.path.display())?;
        writeln!(f, "library:  {}", self.library)?;
        writeln!(f, "messages: {}", self.message_count)?;
        #[allow(clippy::cast_precision_loss)]
        let seconds = |ns: Option<u64>| ns.map_or(0.0, |ns| ns as f64 * 1e-9);
        writeln!(
            f,
            "time:     {:.3} s to {:.3} s ({:.3} s)",
            seconds(self.start_ns),
            seconds(self.end_ns),
            self.duration_s()
        )?;
        writeln!(f, "topics:")?;
        let width = self.topics.iter().map(|t| t.topic.len()).max().unwrap_or(0);
        for topic in &self.topics {
            writeln!(
                f,
                "  {:width$}  {:>8} msgs  {} ({})",
                topic.topic, topic.message_count, topic.schema_name, topic.message_encoding
            )?;
        }
        let names: Vec<&str> = self.metadata.iter().map(|m| m.name.as_str()).collect();
        writeln!(f, "metadata: {}", names.join(", "))?;
        match &self.damage {
            None => write!(f, "intact:   yes"),
            Some(damage) => write!(f, "intact:   no: {damage}"),
        }
    }
}

/// One message read back.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogMessage {
    /// Its topic.
    pub topic: String,
    /// Log time, ns (simulated time in a quadcart log).
    pub log_time_ns: u64,
    /// Publish time, ns.
    pub publish_time_ns: u64,
    /// Sequence number on its channel.
    pub sequence: u32,
    /// The encoded message (JSON in a quadcart log).
    pub data: Vec<u8>,
}

impl LogMessage {
    /// Log time, s.
    #[must_use]
    pub fn time_s(&self) -> f64 {
        #[allow(clippy::cast_precision_loss)]
        let ns = self.log_time_ns as f64;
        ns * 1e-9
    }

    /// The message as a JSON value.
    ///
    /// # Errors
    /// [`LogError::Decode`] if the data is not JSON.
    pub fn json(&self) -> Result<serde_json::Value, LogError> {
        self.parse()
    }

    /// The message decoded as `T` (e.g. [`StateMsg`](super::topics::StateMsg)).
    ///
    /// # Errors
    /// [`LogError::Decode`] if the data is not JSON of `T`'s shape.
    pub fn parse<T: DeserializeOwned>(&self) -> Result<T, LogError> {
        serde_json::from_slice(&self.data).map_err(|source| LogError::Decode {
            topic: self.topic.clone(),
            log_time_ns: self.log_time_ns,
            source,
        })
    }
}

/// What a log holds: topics with their schemas and message counts, the time
/// span, the metadata records.
///
/// Reads the summary section when the file has an intact one (a log that
/// was finished); otherwise reads the whole file front to back as
/// [`read_messages`] does and says why in [`LogInfo::damage`].
///
/// # Errors
/// [`LogError::Io`] if the file cannot be opened or read,
/// [`LogError::NotMcap`] if it is not an MCAP file.
pub fn inspect(path: impl AsRef<Path>) -> Result<LogInfo, LogError> {
    let path = path.as_ref();
    match read_summary(path) {
        Ok(info) => Ok(info),
        Err(SummaryFailure::Io(source)) => Err(io_error(path, "read", source)),
        Err(SummaryFailure::Missing(why)) => {
            let mut scan = scan(path, false)?;
            let damage = match scan.damage.take() {
                Some(damage) => format!("{why}; {damage}"),
                None => why,
            };
            Ok(scan.info(path, Some(damage)))
        }
    }
}

/// Every message of the log in file order (log-time order for a quadcart
/// log), read front to back, and a warning if the file is damaged or cut
/// short (a killed run): then the messages are those of the chunks before
/// the damage, and the warning says where it stopped and why.
///
/// # Errors
/// [`LogError::Io`] if the file cannot be opened or read,
/// [`LogError::NotMcap`] if it is not an MCAP file.
pub fn read_messages(
    path: impl AsRef<Path>,
) -> Result<(Vec<LogMessage>, Option<String>), LogError> {
    let path = path.as_ref();
    let scan = scan(path, true)?;
    Ok((scan.messages, scan.damage))
}

fn io_error(path: &Path, action: &'static str, source: io::Error) -> LogError {
    LogError::Io {
        path: path.to_path_buf(),
        action,
        source,
    }
}

/// A channel seen while scanning.
struct ScanChannel {
    topic: String,
    schema_id: u16,
    message_encoding: String,
}

/// A schema seen while scanning.
struct ScanSchema {
    name: String,
    encoding: String,
    data: String,
}

/// What a front-to-back read found.
#[derive(Default)]
struct Scan {
    library: String,
    profile: String,
    schemas: BTreeMap<u16, ScanSchema>,
    channels: BTreeMap<u16, ScanChannel>,
    counts: BTreeMap<u16, u64>,
    start_ns: Option<u64>,
    end_ns: Option<u64>,
    metadata: Vec<MetadataRecord>,
    messages: Vec<LogMessage>,
    message_count: u64,
    damage: Option<String>,
}

impl Scan {
    /// Takes in one record; `Err` says why the file cannot be trusted past it.
    fn record(&mut self, record: Record<'_>, keep_messages: bool) -> Result<(), String> {
        match record {
            Record::Header(header) => {
                self.library = header.library;
                self.profile = header.profile;
            }
            Record::Schema { header, data } => {
                self.schemas.insert(
                    header.id,
                    ScanSchema {
                        name: header.name,
                        encoding: header.encoding,
                        data: String::from_utf8_lossy(&data).into_owned(),
                    },
                );
            }
            Record::Channel(channel) => {
                if channel.schema_id != 0 && !self.schemas.contains_key(&channel.schema_id) {
                    return Err(format!(
                        "channel {} ({}) names schema {}, which no schema record defined",
                        channel.id, channel.topic, channel.schema_id
                    ));
                }
                self.channels.insert(
                    channel.id,
                    ScanChannel {
                        topic: channel.topic,
                        schema_id: channel.schema_id,
                        message_encoding: channel.message_encoding,
                    },
                );
            }
            Record::Message { header, data } => {
                let Some(channel) = self.channels.get(&header.channel_id) else {
                    return Err(format!(
                        "a message on channel {}, which no channel record defined",
                        header.channel_id
                    ));
                };
                if keep_messages {
                    self.messages.push(LogMessage {
                        topic: channel.topic.clone(),
                        log_time_ns: header.log_time,
                        publish_time_ns: header.publish_time,
                        sequence: header.sequence,
                        data: data.into_owned(),
                    });
                }
                *self.counts.entry(header.channel_id).or_insert(0) += 1;
                self.message_count += 1;
                let t = header.log_time;
                self.start_ns = Some(self.start_ns.map_or(t, |s| s.min(t)));
                self.end_ns = Some(self.end_ns.map_or(t, |e| e.max(t)));
            }
            Record::Metadata(metadata) => self.metadata.push(MetadataRecord {
                name: metadata.name,
                entries: metadata.metadata,
            }),
            _ => {}
        }
        Ok(())
    }

    fn info(self, path: &Path, damage: Option<String>) -> LogInfo {
        let mut topics: Vec<TopicInfo> = self
            .channels
            .iter()
            .map(|(id, channel)| {
                let schema = self.schemas.get(&channel.schema_id);
                TopicInfo {
                    topic: channel.topic.clone(),
                    schema_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
                    schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                    schema: schema.map(|s| s.data.clone()).unwrap_or_default(),
                    message_encoding: channel.message_encoding.clone(),
                    message_count: self.counts.get(id).copied().unwrap_or(0),
                }
            })
            .collect();
        topics.sort_by(|a, b| a.topic.cmp(&b.topic));
        LogInfo {
            path: path.to_path_buf(),
            library: self.library,
            profile: self.profile,
            topics,
            message_count: self.message_count,
            start_ns: self.start_ns,
            end_ns: self.end_ns,
            metadata: self.metadata,
            damage,
        }
    }
}

/// Reads the file front to back, stopping at the first damage (recorded in
/// [`Scan::damage`]).
fn scan(path: &Path, keep_messages: bool) -> Result<Scan, LogError> {
    let file = File::open(path).map_err(|source| io_error(path, "open", source))?;
    let mut source = BufReader::new(file);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(MAX_RECORD_BYTES),
    );
    let mut scan = Scan::default();
    let mut records = 0_u64;
    while let Some(event) = reader.next_event() {
        let problem = match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let read = loop {
                    match source.read(reader.insert(need)) {
                        Ok(n) => break n,
                        Err(error) if error.kind() == io::ErrorKind::Interrupted => {}
                        Err(error) => return Err(io_error(path, "read", error)),
                    }
                };
                reader.notify_read(read);
                continue;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                records += 1;
                match mcap::parse_record(opcode, data) {
                    Ok(record) => match scan.record(record, keep_messages) {
                        Ok(()) => continue,
                        Err(problem) => problem,
                    },
                    Err(error) => error.to_string(),
                }
            }
            Err(McapError::BadMagic) if records == 0 => {
                return Err(LogError::NotMcap {
                    path: path.to_path_buf(),
                });
            }
            Err(error) => error.to_string(),
        };
        scan.damage = Some(damage_report(path, &scan, &problem));
        break;
    }
    Ok(scan)
}

fn damage_report(path: &Path, scan: &Scan, problem: &str) -> String {
    #[allow(clippy::cast_precision_loss)]
    let last = scan.end_ns.map_or_else(String::new, |ns| {
        format!(", the last at {:.3} s", ns as f64 * 1e-9)
    });
    format!(
        "{}: damaged or cut short (no intact end): read {} messages{last}, then: {problem}",
        path.display(),
        scan.message_count
    )
}

/// Why the summary section could not be used.
enum SummaryFailure {
    /// The file could not be read at all.
    Io(io::Error),
    /// No intact summary section (or header): why.
    Missing(String),
}

/// The log described by its header and its summary section, without reading
/// the messages.
fn read_summary(path: &Path) -> Result<LogInfo, SummaryFailure> {
    let mut file = File::open(path).map_err(SummaryFailure::Io)?;
    let size = file.metadata().map_err(SummaryFailure::Io)?.len();
    let missing =
        |what: &str| SummaryFailure::Missing(format!("no intact summary section ({what})"));

    let mut reader = SummaryReader::new_with_options(
        SummaryReaderOptions::default()
            .with_file_size(size)
            .with_record_length_limit(MAX_RECORD_BYTES),
    );
    while let Some(event) = reader.next_event() {
        match event {
            Ok(SummaryReadEvent::ReadRequest(need)) => {
                let read = file.read(reader.insert(need)).map_err(SummaryFailure::Io)?;
                reader.notify_read(read);
            }
            Ok(SummaryReadEvent::SeekRequest(to)) => {
                let at = file.seek(to).map_err(SummaryFailure::Io)?;
                reader.notify_seeked(at);
            }
            Err(error) => return Err(missing(&error.to_string())),
        }
    }
    let Some(summary) = reader.finish() else {
        return Err(missing("the file has none"));
    };
    let Some(stats) = summary.stats.as_ref() else {
        return Err(missing("it has no statistics record"));
    };

    let (library, profile) = match read_record(&mut file, 8)? {
        Some(Record::Header(header)) => (header.library, header.profile),
        _ => return Err(missing("no header record after the magic")),
    };

    let mut metadata = Vec::with_capacity(summary.metadata_indexes.len());
    for index in &summary.metadata_indexes {
        match read_record(&mut file, index.offset)? {
            Some(Record::Metadata(record)) => metadata.push(MetadataRecord {
                name: record.name,
                entries: record.metadata,
            }),
            _ => return Err(missing("a metadata index points at no metadata record")),
        }
    }

    let mut topics: Vec<TopicInfo> = summary
        .channels
        .values()
        .map(|channel| {
            let schema = channel.schema.as_deref();
            TopicInfo {
                topic: channel.topic.clone(),
                schema_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
                schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                schema: schema
                    .map(|s| String::from_utf8_lossy(&s.data).into_owned())
                    .unwrap_or_default(),
                message_encoding: channel.message_encoding.clone(),
                message_count: stats
                    .channel_message_counts
                    .get(&channel.id)
                    .copied()
                    .unwrap_or(0),
            }
        })
        .collect();
    topics.sort_by(|a, b| a.topic.cmp(&b.topic));
    let span =
        (stats.message_count > 0).then_some((stats.message_start_time, stats.message_end_time));
    Ok(LogInfo {
        path: path.to_path_buf(),
        library,
        profile,
        topics,
        message_count: stats.message_count,
        start_ns: span.map(|(start, _)| start),
        end_ns: span.map(|(_, end)| end),
        metadata,
        damage: None,
    })
}

/// The record at byte `offset`, or `None` if there is none to parse there.
fn read_record(file: &mut File, offset: u64) -> Result<Option<Record<'static>>, SummaryFailure> {
    file.seek(SeekFrom::Start(offset))
        .map_err(SummaryFailure::Io)?;
    let mut opcode_and_length = [0_u8; 9];
    if file.read_exact(&mut opcode_and_length).is_err() {
        return Ok(None);
    }
    let opcode = opcode_and_length[0];
    let mut length = [0_u8; 8];
    length.copy_from_slice(&opcode_and_length[1..]);
    let length = u64::from_le_bytes(length);
    if opcode != op::HEADER && opcode != op::METADATA {
        return Ok(None);
    }
    let Ok(length) = usize::try_from(length) else {
        return Ok(None);
    };
    if length > MAX_RECORD_BYTES {
        return Ok(None);
    }
    let mut body = vec![0_u8; length];
    if file.read_exact(&mut body).is_err() {
        return Ok(None);
    }
    Ok(mcap::parse_record(opcode, &body)
        .ok()
        .map(Record::into_owned))
}
