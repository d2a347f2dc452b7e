//! # quadcart-log
//!
//! MCAP flight logs that open in Foxglove.
//!
//! A run is written as one [MCAP](https://mcap.dev/spec) file: chunked,
//! zstd-compressed, every message JSON-encoded (`message_encoding = "json"`)
//! with a JSON Schema (`schema encoding = "jsonschema"`) on its channel. The
//! topics that Foxglove draws use its well-known schema names
//! (`foxglove.FrameTransforms`, `foxglove.PoseInFrame`, …), so the 3D panel
//! shows the vehicle, its cart, the reference and the plan without any
//! set-up; quadcart's own topics (`quadcart.State`, …) plot by field path.
//! [`Topic`] is the one table of every topic, its schema name and its schema.
//! Each JSON Schema is derived from its message type with
//! [`schemars`] (see [`MessageSchema`]): every field required, no other key
//! allowed, everything inline, as Foxglove's schema reader needs.
//!
//! ## Time
//! Log time and publish time are the **simulated** time in nanoseconds
//! ([`log_time_ns`]: seconds × 10⁹, rounded), and nothing in the file comes
//! from the wall clock, the machine or the thread count (zstd runs
//! single-threaded), so the same run writes the same bytes. Message bodies
//! carry the same instant as a Foxglove [`Timestamp`](foxglove::Timestamp)
//! `{"sec", "nsec"}`.
//!
//! ## Threads
//! [`FlightLog`] encodes, compresses and writes on a thread of its own, in
//! the order the messages were handed over, so the simulation pays little
//! more than building its messages ([`FlightLog::send`] hands one over by
//! value, to be encoded there) and the bytes are those one thread would
//! write.
//!
//! ## Durability
//! Messages collect in an open chunk; [`FlightLog::flush`] closes it and hands
//! everything to the operating system, waiting for the writer thread to get
//! there. [`FlightLog::write`] also does so by
//! itself whenever a message's log time crosses the next whole simulated
//! second, so at most one simulated second is lost if the process is killed.
//! [`FlightLog::finish`] writes the summary section (indexes, statistics)
//! that a complete file ends with; call it on normal exit and after Ctrl-C.
//! [`read_messages`] reads a killed run's file front to back and returns
//! every message of its complete chunks, with a warning saying where it
//! stopped; [`inspect`] uses the summary section when it is intact and falls
//! back to that scan when it is not.
//!
//! ## Frames and conventions
//! Frames are [`WORLD_FRAME`] (z up), [`BASE_LINK_FRAME`] (the body frame:
//! x forward, y left, z up, origin at the frame's geometric centre) and
//! [`CART_FRAME`] (the cart on its ring). quadcart's quaternions are scalar
//! first `[w, x, y, z]`; Foxglove's are `{x, y, z, w}` objects, and the
//! conversion happens once, in `From<quadcart_core::Quaternion>` for
//! [`foxglove::Quaternion`]. Units are SI, angles radians. JSON has no NaN
//! or infinity: serde_json writes a non-finite number as `null`, which the
//! schemas allow only where `null` is meant (an `Option`, such as the
//! estimator's `nis` before its first update).
//!
//! ## Example
//! ```
//! use quadcart_log::{self as log, FlightLog, Topic, foxglove, topics::ImuMsg};
//!
//! let path = std::env::temp_dir().join(format!("quadcart-log-doc-{}.mcap", std::process::id()));
//! let mut flight_log = FlightLog::create(&path)?;
//! flight_log.metadata(log::METADATA_SCENARIO, [("toml", "duration = 1.0")])?;
//! for step in 0..10 {
//!     let t = 0.1 * f64::from(step);
//!     let imu = ImuMsg {
//!         timestamp: foxglove::Timestamp::from_seconds(t),
//!         gyro: foxglove::Vector3::new(0.0, 0.0, 0.1),
//!         accel: foxglove::Vector3::new(0.0, 0.0, 9.81),
//!     };
//!     flight_log.write(Topic::Imu, t, &imu)?;
//! }
//! flight_log.finish()?;
//!
//! let info = log::inspect(&path)?;
//! assert_eq!(info.topic("/imu").map(|t| t.message_count), Some(10));
//! assert!(info.damage.is_none());
//! let (messages, damage) = log::read_messages(&path)?;
//! let first: ImuMsg = messages[0].parse()?;
//! assert_eq!(first.accel.z, 9.81);
//! assert!(damage.is_none());
//! # std::fs::remove_file(&path).ok();
//! # Ok::<(), log::LogError>(())
//! ```

mod error;
pub mod foxglove;
mod json;
mod reader;
mod schema;
pub mod topics;
mod writer;

pub use error::LogError;
pub use reader::{LogInfo, LogMessage, MetadataRecord, TopicInfo, inspect, read_messages};
pub use topics::{BASE_LINK_FRAME, CART_FRAME, MessageSchema, Topic, WORLD_FRAME};
pub use writer::{FlightLog, LogStats};

/// The message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";

/// The schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// Name of the metadata record that holds the scenario.
pub const METADATA_SCENARIO: &str = "scenario";

/// Name of the metadata record that holds the run's final summary.
pub const METADATA_SUMMARY: &str = "summary";

/// The log time of simulated time `time_s` (s): nanoseconds, rounded to the
/// nearest, or `None` when `time_s` is negative, not finite, or past what a
/// Foxglove timestamp holds (`u32::MAX` seconds).
///
/// Every log time and every [`Timestamp`](foxglove::Timestamp) in a log is
/// made with this rule, so a message's header and body agree to the
/// nanosecond.
#[must_use]
pub fn log_time_ns(time_s: f64) -> Option<u64> {
    const MAX_SECONDS: f64 = u32::MAX as f64;
    // Also false for NaN.
    if !(0.0..=MAX_SECONDS).contains(&time_s) {
        return None;
    }
    // In range [0, 4.3e18], below u64::MAX: the cast is exact after rounding.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    Some((time_s * 1e9).round() as u64)
}
