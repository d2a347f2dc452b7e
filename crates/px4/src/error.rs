//! The one error type of `quadcart-px4`.
//!
//! Every variant says what was wrong in words a user acts on: the file, the
//! topic or parameter that was missing or unusable, or the argument as the
//! public API spells it. From Python it becomes `quadcart.Px4Error` (a
//! `QuadcartError`); a missing file is an `OSError`.

use std::path::PathBuf;

use quadcart_estimator::IdentifyError;

/// Everything that can go wrong reading or identifying a PX4 log.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Px4Error {
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The file is not a readable ULog file.
    #[error("`path`: {path} is not a readable ULog file ({reason})")]
    NotUlog {
        /// The file.
        path: PathBuf,
        /// What the parser found.
        reason: String,
    },
    /// The log lacks something the request needs.
    #[error("{what}")]
    Missing {
        /// What is missing, in words (names the topic or parameter).
        what: String,
    },
    /// A parameter of the log holds a value that cannot be used.
    #[error("parameter {name}: {reason}")]
    Parameter {
        /// The PX4 parameter, e.g. `PWM_MAIN_MIN3`.
        name: String,
        /// Why it cannot be used.
        reason: String,
    },
    /// An argument of the call is invalid.
    #[error("`{argument}`: {reason}")]
    Argument {
        /// The argument as the public API spells it.
        argument: &'static str,
        /// What was wrong with it.
        reason: String,
    },
    /// A synthetic log could not be written as asked.
    #[error("writing a ULog: {reason}")]
    Write {
        /// What was wrong.
        reason: String,
    },
    /// The identification failed.
    #[error("identification: {0}")]
    Identify(#[from] IdentifyError),
}

impl Px4Error {
    /// This error naming the log `path`: the parts that read a parsed log
    /// (geometry, commands) do not know its file.
    #[must_use]
    pub(crate) fn in_log(self, path: &str) -> Self {
        match self {
            Self::Missing { what } if !what.contains(path) => Self::Missing {
                what: format!("{path}: {what}"),
            },
            Self::Parameter { name, reason } if !reason.contains(path) => Self::Parameter {
                name,
                reason: format!("{reason} (in {path})"),
            },
            other => other,
        }
    }
}
