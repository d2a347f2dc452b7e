//! Writing a flight log: [`FlightLog`], and the thread that writes for it.
//!
//! Encoding and compressing a flight costs more than simulating it, so
//! neither happens on the caller's thread. The caller checks each message
//! (its schema, its time), decides the flushes and queues the message, in
//! batches; a writer thread that owns the MCAP writer encodes what was
//! queued unencoded ([`FlightLog::send`]), compresses and writes, in the
//! order queued. The file is therefore the one a single thread making the
//! same calls would write, byte for byte, however the two threads run.
//!
//! A flush waits for the writer thread to reach it: when
//! [`FlightLog::flush`] (or the automatic flush at a whole simulated
//! second) returns, everything queued before it is with the operating
//! system, as if written on one thread. Between flushes the writer thread
//! works while the caller simulates. An error of the writer thread (a full
//! disk) comes back from the next call that hands it work or waits for it,
//! at the latest the next flush; the chunks flushed before it stay in the
//! file.

use std::collections::BTreeMap;
use std::collections::btree_map::Entry;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, Sender, SyncSender, channel, sync_channel};
use std::thread::JoinHandle;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, McapError, WriteOptions, Writer};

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

/// A batch goes to the writer thread once it holds this many messages…
const BATCH_MESSAGES: usize = 64;

/// …or this many bytes of messages encoded by the caller.
const BATCH_BYTES: usize = 64 * 1024;

/// Batches queued for the writer thread at most; past them the caller
/// waits, so a writer slower than the simulation holds it back rather than
/// piling up memory.
const BATCHES_IN_FLIGHT: usize = 16;

/// A message serialisable on the writer thread.
trait Encode: Send {
    /// Appends the message's JSON to `out`.
    fn encode(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error>;
}

impl<M: MessageSchema + Send> Encode for M {
    fn encode(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        self.write_json(out)
    }
}

/// A message's body as queued.
enum Body {
    /// Encoded by the caller ([`FlightLog::write`]).
    Json(Vec<u8>),
    /// To encode on the writer thread ([`FlightLog::send`]).
    Deferred(Box<dyn Encode>),
}

/// A message waiting for the writer thread.
struct Queued {
    topic: Topic,
    time_ns: u64,
    body: Body,
}

/// Work for the writer thread, done in the order sent.
enum Job {
    /// Write these messages.
    Messages(Vec<Queued>),
    /// Write a metadata record (closing the open chunk).
    Metadata(Metadata),
    /// Close the open chunk, flush the file, then say so.
    Flush,
}

/// The caller's end of the writer thread.
struct Worker {
    jobs: SyncSender<Job>,
    flushed: Receiver<()>,
    thread: JoinHandle<Result<LogStats, LogError>>,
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
/// topic's schema and channel are written before its first message. A
/// writer thread encodes, compresses and writes (see the module docs), so
/// [`send`](Self::send) and [`write`](Self::write) only queue.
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
    /// `None` once the writer thread has failed.
    worker: Option<Worker>,
    next_flush_ns: u64,
    batch: Vec<Queued>,
    batch_bytes: usize,
}

impl std::fmt::Debug for FlightLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FlightLog")
            .field("path", &self.path)
            .field("next_flush_ns", &self.next_flush_ns)
            .field("queued", &self.batch.len())
            .finish_non_exhaustive()
    }
}

impl FlightLog {
    /// Creates (or truncates) the file at `path` and writes the MCAP header,
    /// flushed, so even a run killed at once leaves a readable, empty log;
    /// then starts the writer thread.
    ///
    /// # Errors
    /// [`LogError::Io`] if the file cannot be created or the thread cannot
    /// be started, [`LogError::Mcap`] if the header cannot be written.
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
        let mcap_error = |source| LogError::Mcap {
            path: path.clone(),
            source,
        };
        let mut writer = options.create(BufWriter::new(file)).map_err(mcap_error)?;
        writer.flush().map_err(mcap_error)?;
        let (jobs, queue) = sync_channel(BATCHES_IN_FLIGHT);
        let (done, flushed) = channel();
        let sink = Sink {
            path: path.clone(),
            writer,
            channels: BTreeMap::new(),
            buffer: Vec::new(),
        };
        let thread = std::thread::Builder::new()
            .name("quadcart-log".to_owned())
            .spawn(move || sink.run(&queue, &done))
            .map_err(|source| LogError::Io {
                path: path.clone(),
                action: "start writing",
                source,
            })?;
        Ok(Self {
            path,
            worker: Some(Worker {
                jobs,
                flushed,
                thread,
            }),
            next_flush_ns: FLUSH_PERIOD_NS,
            batch: Vec::with_capacity(BATCH_MESSAGES),
            batch_bytes: 0,
        })
    }

    /// The file being written.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes `message` on `topic` at simulated time `time_s` (s), the log
    /// and publish time ([`log_time_ns`]), encoding it here and queueing it
    /// for the writer thread. First closes the open chunk and flushes the
    /// file if `time_s` reached the next whole second since the last
    /// automatic flush.
    ///
    /// # Errors
    /// [`LogError::WrongMessage`] if `M` is not the topic's schema,
    /// [`LogError::BadTime`] for a negative or non-finite time,
    /// [`LogError::Encode`] if the message cannot be JSON,
    /// [`LogError::Mcap`] or [`LogError::Io`] if writing what was queued
    /// before failed.
    pub fn write<M: MessageSchema>(
        &mut self,
        topic: Topic,
        time_s: f64,
        message: &M,
    ) -> Result<(), LogError> {
        let time_ns = self.check::<M>(topic, time_s)?;
        let mut json = Vec::new();
        message
            .write_json(&mut json)
            .map_err(|source| LogError::Encode {
                path: self.path.clone(),
                topic: topic.name(),
                source,
            })?;
        self.batch_bytes += json.len();
        self.queue(topic, time_ns, Body::Json(json))
    }

    /// As [`write`](Self::write), taking the message: it is encoded on the
    /// writer thread, which leaves the caller only the checks and the
    /// queueing.
    ///
    /// # Errors
    /// [`LogError::WrongMessage`] if `M` is not the topic's schema,
    /// [`LogError::BadTime`] for a negative or non-finite time;
    /// [`LogError::Encode`], [`LogError::Mcap`] or [`LogError::Io`] if
    /// encoding or writing a message queued before (this one, at a later
    /// call) failed.
    pub fn send<M: MessageSchema + Send + 'static>(
        &mut self,
        topic: Topic,
        time_s: f64,
        message: M,
    ) -> Result<(), LogError> {
        let time_ns = self.check::<M>(topic, time_s)?;
        self.queue(topic, time_ns, Body::Deferred(Box::new(message)))
    }

    /// Writes a metadata record `name` holding `entries` (key, value), e.g.
    /// the scenario as [`METADATA_SCENARIO`](super::METADATA_SCENARIO) with
    /// its TOML under `"toml"`. Closes the open chunk first.
    ///
    /// # Errors
    /// [`LogError::Mcap`] or [`LogError::Io`] if writing what was queued
    /// before failed.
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
        self.send_batch()?;
        self.send_job(Job::Metadata(metadata))
    }

    /// Closes the open chunk (if any) and flushes the file to the operating
    /// system, waiting for the writer thread to do so: everything written so
    /// far survives the process being killed (not a power cut: there is no
    /// `fsync`).
    ///
    /// # Errors
    /// [`LogError::Mcap`], [`LogError::Io`] or [`LogError::Encode`] if
    /// writing failed.
    pub fn flush(&mut self) -> Result<(), LogError> {
        self.send_batch()?;
        self.send_job(Job::Flush)?;
        let waited = self
            .worker
            .as_ref()
            .map(|worker| worker.flushed.recv().is_ok());
        match waited {
            Some(true) => Ok(()),
            Some(false) => Err(self.failure()),
            None => Err(self.after_failure()),
        }
    }

    /// Closes the last chunk, writes the summary section (schemas, channels,
    /// statistics, chunk and metadata indexes) and the footer, and flushes
    /// the file, once the writer thread has written everything queued.
    ///
    /// # Errors
    /// [`LogError::Mcap`] if writing fails, [`LogError::Io`] if the file
    /// cannot be flushed or measured, [`LogError::Encode`] if a message
    /// could not be encoded.
    pub fn finish(mut self) -> Result<LogStats, LogError> {
        self.send_batch()?;
        match self.worker.take() {
            Some(worker) => join(worker),
            None => Err(self.after_failure()),
        }
    }

    /// The log time of a message of type `M` on `topic` at `time_s`, if
    /// the two go together.
    fn check<M: MessageSchema>(&self, topic: Topic, time_s: f64) -> Result<u64, LogError> {
        if M::SCHEMA_NAME != topic.schema_name() {
            return Err(LogError::WrongMessage {
                path: self.path.clone(),
                topic: topic.name(),
                expected: topic.schema_name(),
                got: M::SCHEMA_NAME,
            });
        }
        log_time_ns(time_s).ok_or_else(|| LogError::BadTime {
            path: self.path.clone(),
            topic: topic.name(),
            time_s,
        })
    }

    /// Queues a message, flushing first when it starts a new simulated
    /// second and handing the batch over once it is full.
    fn queue(&mut self, topic: Topic, time_ns: u64, body: Body) -> Result<(), LogError> {
        if time_ns >= self.next_flush_ns {
            self.flush()?;
            self.next_flush_ns = (time_ns / FLUSH_PERIOD_NS + 1).saturating_mul(FLUSH_PERIOD_NS);
        }
        self.batch.push(Queued {
            topic,
            time_ns,
            body,
        });
        if self.batch.len() >= BATCH_MESSAGES || self.batch_bytes >= BATCH_BYTES {
            self.send_batch()?;
        }
        Ok(())
    }

    /// Hands the batch (if any) to the writer thread.
    fn send_batch(&mut self) -> Result<(), LogError> {
        if self.batch.is_empty() {
            return Ok(());
        }
        let batch = std::mem::replace(&mut self.batch, Vec::with_capacity(BATCH_MESSAGES));
        self.batch_bytes = 0;
        self.send_job(Job::Messages(batch))
    }

    fn send_job(&mut self, job: Job) -> Result<(), LogError> {
        let sent = self
            .worker
            .as_ref()
            .map(|worker| worker.jobs.send(job).is_ok());
        match sent {
            Some(true) => Ok(()),
            Some(false) => Err(self.failure()),
            None => Err(self.after_failure()),
        }
    }

    /// The error the writer thread stopped with (it stops only on one).
    fn failure(&mut self) -> LogError {
        match self.worker.take() {
            Some(worker) => join(worker).err().unwrap_or_else(|| self.after_failure()),
            None => self.after_failure(),
        }
    }

    /// The error of a call after the writer thread has failed.
    fn after_failure(&self) -> LogError {
        LogError::Mcap {
            path: self.path.clone(),
            source: McapError::AttemptedWriteAfterFailure,
        }
    }
}

impl Drop for FlightLog {
    /// Finishes the file as [`FlightLog::finish`] does, ignoring errors.
    fn drop(&mut self) {
        if self.send_batch().is_ok()
            && let Some(worker) = self.worker.take()
        {
            let _ = join(worker);
        }
    }
}

/// Lets the writer thread finish the file (no more jobs) and waits for it;
/// a panic there goes on here.
fn join(worker: Worker) -> Result<LogStats, LogError> {
    let Worker { jobs, thread, .. } = worker;
    drop(jobs);
    thread
        .join()
        .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
}

/// A channel written so far: its id and the sequence number of its next
/// message.
#[derive(Debug, Clone, Copy)]
struct Channel {
    id: u16,
    sequence: u32,
}

/// The writer thread's end: the MCAP writer and the channels written.
struct Sink {
    path: PathBuf,
    writer: Writer<BufWriter<File>>,
    channels: BTreeMap<Topic, Channel>,
    buffer: Vec<u8>,
}

impl Sink {
    /// Does the jobs in order until the caller hangs up, then finishes the
    /// file; stops at the first error.
    fn run(mut self, jobs: &Receiver<Job>, flushed: &Sender<()>) -> Result<LogStats, LogError> {
        for job in jobs {
            match job {
                Job::Messages(batch) => {
                    for message in batch {
                        self.message(message)?;
                    }
                }
                Job::Metadata(metadata) => {
                    self.writer
                        .write_metadata(&metadata)
                        .map_err(|source| self.mcap_error(source))?;
                }
                Job::Flush => {
                    self.writer
                        .flush()
                        .map_err(|source| self.mcap_error(source))?;
                    // Nobody waiting is no reason to stop writing.
                    let _ = flushed.send(());
                }
            }
        }
        self.finish()
    }

    fn mcap_error(&self, source: McapError) -> LogError {
        LogError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    fn message(&mut self, message: Queued) -> Result<(), LogError> {
        let Queued {
            topic,
            time_ns,
            body,
        } = message;
        let data = match &body {
            Body::Json(json) => json,
            Body::Deferred(value) => {
                self.buffer.clear();
                value
                    .encode(&mut self.buffer)
                    .map_err(|source| LogError::Encode {
                        path: self.path.clone(),
                        topic: topic.name(),
                        source,
                    })?;
                &self.buffer
            }
        };
        let channel =
            channel_of(&mut self.writer, &mut self.channels, topic).map_err(|source| {
                LogError::Mcap {
                    path: self.path.clone(),
                    source,
                }
            })?;
        let header = MessageHeader {
            channel_id: channel.id,
            sequence: channel.sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|source| LogError::Mcap {
                path: self.path.clone(),
                source,
            })?;
        channel.sequence = channel.sequence.wrapping_add(1);
        Ok(())
    }

    /// Writes the summary section and the footer; the file's statistics.
    fn finish(self) -> Result<LogStats, LogError> {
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
}

/// The channel of `topic`, writing its schema and channel records the
/// first time.
fn channel_of<'a>(
    writer: &mut Writer<BufWriter<File>>,
    channels: &'a mut BTreeMap<Topic, Channel>,
    topic: Topic,
) -> Result<&'a mut Channel, McapError> {
    match channels.entry(topic) {
        Entry::Occupied(known) => Ok(known.into_mut()),
        Entry::Vacant(new) => {
            let schema_id = writer.add_schema(
                topic.schema_name(),
                SCHEMA_ENCODING,
                topic.schema().as_bytes(),
            )?;
            let id =
                writer.add_channel(schema_id, topic.name(), MESSAGE_ENCODING, &BTreeMap::new())?;
            Ok(new.insert(Channel { id, sequence: 0 }))
        }
    }
}
