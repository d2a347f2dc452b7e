//! What can go wrong writing or reading a log.

use std::path::PathBuf;

/// An error writing or reading a flight log; each names the file (or, for a
/// message already read, the topic and time).
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The file could not be created, written, opened or read.
    #[error("{}: cannot {action}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done (`create`, `write`, `open`, `read`).
        action: &'static str,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer failed (usually an I/O error underneath, shown as
    /// the operating system's error).
    #[error("{}: MCAP writer: {}", path.display(), mcap_cause(source))]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The writer's error.
        #[source]
        source: mcap::McapError,
    },
    /// The file does not start with the MCAP magic bytes.
    #[error("{}: not an MCAP file", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// A message could not be encoded as JSON.
    #[error("{}: cannot encode a {topic} message as JSON: {source}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: &'static str,
        /// serde_json's error.
        #[source]
        source: serde_json::Error,
    },
    /// A message of one schema was written to a topic of another.
    #[error("{}: {topic} carries {expected} messages, not {got}", path.display())]
    WrongMessage {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: &'static str,
        /// The topic's schema name.
        expected: &'static str,
        /// The message's schema name.
        got: &'static str,
    },
    /// A message's time is negative, not finite, or past `u32::MAX` seconds.
    #[error("{}: {topic}: {time_s} s is not a simulated time a log can hold", path.display())]
    BadTime {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: &'static str,
        /// The time, s.
        time_s: f64,
    },
    /// A message read back is not valid JSON of the type asked for.
    #[error("the {topic} message at {log_time_ns} ns does not decode: {source}")]
    Decode {
        /// The message's topic.
        topic: String,
        /// The message's log time, ns.
        log_time_ns: u64,
        /// serde_json's error.
        #[source]
        source: serde_json::Error,
    },
}

/// The cause of an MCAP writer error: the operating system's error when it is
/// one (the writer's own text, "I/O error from writing", hides it).
fn mcap_cause(error: &mcap::McapError) -> String {
    match error {
        mcap::McapError::Io(io) => io.to_string(),
        other => other.to_string(),
    }
}
