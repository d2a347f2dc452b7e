//! Writing a flight log: [`FlightLog`].

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};

use super::error::LogError;
use super::topics::{MessageSchema, Topic};
use super::{MESSAGE_ENCODING, SCHEMA_ENCODING, log_time_ns};

/// The `library` field of the file's header: the crate and its version, and
/// nothing that changes from machine to machine.
const LIBRARY: &str = concat!("quadcart-log/", env!("CARGO_PKG_VERSION"));

/// A chunk is closed once its uncompressed size passes this, flush or not.
const CHUNK_SIZE: u64 = 1024 * 1024;

/// The zstd level of every chunk. Level 1 (zstd's "fast" strategy) compresses
/// a flight's JSON about three times faster than the default level 3, and
/// no worse: numbers written out in full leave level 3's longer matches
/// little to find (`zstd -b1 -e3` on the default mission's messages: ratio
/// 4.05 at level 1, 3.48 at level 3).
const ZSTD_LEVEL: u32 = 1;

/// Simulated time between automatic flushes, ns.
const FLUSH_PERIOD_NS: u64 = 1_000_000_000;

/// A channel written so far: its id and the sequence number of its next
/// message.
#[derive(Debug, Clone, Copy)]
struct Channel {
    id: u16,
    sequence: u32,
}

/// What a finished log holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogStats {
    /// Messages written.
    pub messages: u64,
    /// Chunks written.
    pub chunks: u32,
    /// Size of the file, bytes.
    pub bytes: u64,
}

/// An MCAP flight log being written.
///
/// Chunked and zstd-compressed, JSON messages with JSON Schemas, log and
/// publish time = simulated time; the same calls write the same bytes. A
/// topic's schema and channel are written before its first message.
///
/// [`write`](Self::write) closes the open chunk and flushes the file
/// whenever a message's log time reaches the next whole simulated second,
/// so a killed process loses at most about a second;
/// [`flush`](Self::flush) does it on demand. Call
/// [`finish`](Self::finish) at the end (also after Ctrl-C): it writes the
/// summary section that indexes the file. Dropped without `finish`, the log
/// is still finished, but errors go unreported.
pub struct FlightLog {
    path: PathBuf,
    writer: Writer<BufWriter<File>>,
    channels: BTreeMap<Topic, Channel>,
    next_flush_ns: u64,
    buffer: Vec<u8>,
}

impl std::fmt::Debug for FlightLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FlightLog")
            .field("path", &self.path)
            .field("channels", &self.channels)
            .field("next_flush_ns", &self.next_flush_ns)
            .finish_non_exhaustive()
    }
}

impl FlightLog {
    /// Creates (or truncates) the file at `path` and writes the MCAP header,
    /// flushed, so even a run killed at once leaves a readable, empty log.
    ///
    /// # Errors
    /// [`LogError::Io`] if the file cannot be created, [`LogError::Mcap`] if
    /// the header cannot be written.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, LogError> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|source| LogError::Io {
            path: path.clone(),
            action: "create",
            source,
        })?;
        let options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            .chunk_size(Some(CHUNK_SIZE))
            .library(LIBRARY)
            .profile("")
            // Multithreaded zstd frames differ from single-threaded ones, and
            // the default thread count is the machine's: one thread keeps
            // the bytes the same everywhere.
            .compression_threads(0);
        let writer = options
            .create(BufWriter::new(file))
            .map_err(|source| LogError::Mcap {
                path: path.clone(),
                source,
            })?;
        let mut log = Self {
            path,
            writer,
            channels: BTreeMap::new(),
            next_flush_ns: FLUSH_PERIOD_NS,
            buffer: Vec::new(),
        };
        log.flush()?;
        Ok(log)
    }

    /// The file being written.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes `message` on `topic` at simulated time `time_s` (s), the log
    /// and publish time ([`log_time_ns`]). First closes the open chunk and
    /// flushes the file if `time_s` reached the next whole second since the
    /// last automatic flush.
    ///
    /// # Errors
    /// [`LogError::WrongMessage`] if `M` is not the topic's schema,
    /// [`LogError::BadTime`] for a negative or non-finite time,
    /// [`LogError::Encode`] if the message cannot be JSON,
    /// [`LogError::Mcap`] if writing fails.
    pub fn write<M: MessageSchema>(
        &mut self,
        topic: Topic,
        time_s: f64,
        message: &M,
    ) -> Result<(), LogError> {
        if M::SCHEMA_NAME != topic.schema_name() {
            return Err(LogError::WrongMessage {
                path: self.path.clone(),
                topic: topic.name(),
                expected: topic.schema_name(),
                got: M::SCHEMA_NAME,
            });
        }
        let Some(time_ns) = log_time_ns(time_s) else {
            return Err(LogError::BadTime {
                path: self.path.clone(),
                topic: topic.name(),
                time_s,
            });
        };
        self.buffer.clear();
        serde_json::to_writer(&mut self.buffer, message).map_err(|source| LogError::Encode {
            path: self.path.clone(),
            topic: topic.name(),
            source,
        })?;
        if time_ns >= self.next_flush_ns {
            self.flush()?;
            self.next_flush_ns = (time_ns / FLUSH_PERIOD_NS + 1).saturating_mul(FLUSH_PERIOD_NS);
        }
        let channel = self.channel(topic)?;
        let header = MessageHeader {
            channel_id: channel.id,
            sequence: channel.sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        self.writer
            .write_to_known_channel(&header, &self.buffer)
            .map_err(|source| LogError::Mcap {
                path: self.path.clone(),
                source,
            })?;
        if let Some(channel) = self.channels.get_mut(&topic) {
            channel.sequence = channel.sequence.wrapping_add(1);
        }
        Ok(())
    }

    /// Writes a metadata record `name` holding `entries` (key, value), e.g.
    /// the scenario as [`METADATA_SCENARIO`](super::METADATA_SCENARIO) with
    /// its TOML under `"toml"`. Closes the open chunk first.
    ///
    /// # Errors
    /// [`LogError::Mcap`] if writing fails.
    pub fn metadata<K, V>(
        &mut self,
        name: &str,
        entries: impl IntoIterator<Item = (K, V)>,
    ) -> Result<(), LogError>
    where
        K: Into<String>,
        V: Into<String>,
    {
        let metadata = Metadata {
            name: name.to_owned(),
            metadata: entries
                .into_iter()
                .map(|(key, value)| (key.into(), value.into()))
                .collect(),
        };
        self.writer
            .write_metadata(&metadata)
            .map_err(|source| LogError::Mcap {
                path: self.path.clone(),
                source,
            })
    }

    /// Closes the open chunk (if any) and flushes the file to the operating
    /// system: everything written so far survives the process being killed
    /// (not a power cut: there is no `fsync`).
    ///
    /// # Errors
    /// [`LogError::Mcap`] if writing fails.
    pub fn flush(&mut self) -> Result<(), LogError> {
        self.writer.flush().map_err(|source| LogError::Mcap {
            path: self.path.clone(),
            source,
        })
    }

    /// Closes the last chunk, writes the summary section (schemas, channels,
    /// statistics, chunk and metadata indexes) and the footer, and flushes
    /// the file.
    ///
    /// # Errors
    /// [`LogError::Mcap`] if writing fails, [`LogError::Io`] if the file
    /// cannot be flushed or measured.
    pub fn finish(self) -> Result<LogStats, LogError> {
        let Self {
            path, mut writer, ..
        } = self;
        let summary = writer.finish().map_err(|source| LogError::Mcap {
            path: path.clone(),
            source,
        })?;
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|error| LogError::Io {
                path: path.clone(),
                action: "write",
                source: error.into_error(),
            })?;
        let bytes = file
            .metadata()
            .map_err(|source| LogError::Io {
                path: path.clone(),
                action: "measure",
                source,
            })?
            .len();
        let stats = summary.stats.unwrap_or_default();
        Ok(LogStats {
            messages: stats.message_count,
            chunks: stats.chunk_count,
            bytes,
        })
    }

    /// The channel of `topic`, writing its schema and channel records the
    /// first time.
    fn channel(&mut self, topic: Topic) -> Result<Channel, LogError> {
        if let Some(channel) = self.channels.get(&topic) {
            return Ok(*channel);
        }
        let mcap_error = |source| LogError::Mcap {
            path: self.path.clone(),
            source,
        };
        let schema_id = self
            .writer
            .add_schema(
                topic.schema_name(),
                SCHEMA_ENCODING,
                topic.schema().as_bytes(),
            )
            .map_err(mcap_error)?;
        let id = self
            .writer
            .add_channel(schema_id, topic.name(), MESSAGE_ENCODING, &BTreeMap::new())
            .map_err(mcap_error)?;
        let channel = Channel { id, sequence: 0 };
        self.channels.insert(topic, channel);
        Ok(channel)
    }
}
