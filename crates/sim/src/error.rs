//! The error type of quadcart-sim, [`SimError`].

use std::path::PathBuf;

use quadcart_core::CoreError;

/// Everything that can go wrong setting up or running a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scenario text is not valid TOML for the schema (one line: the
    /// origin, line and column, the field where known, what is wrong).
    #[error("{origin}: {message}")]
    Parse {
        /// The file name or `<default>`.
        origin: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A scenario field has an invalid value.
    #[error("`{field}`: {reason}")]
    Scenario {
        /// Dotted path, e.g. `controller.gains.position.damping`.
        field: String,
        /// What is wrong, with the value.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The planner could not plan the mission.
    #[error("planning the trajectory: {0}")]
    Plan(#[from] quadcart_planner::PlanError),
    /// The physics failed (a non-finite state).
    #[error("physics at t = {time:.3} s: {error}")]
    Physics {
        /// Simulated time, s.
        time: f64,
        /// The cause.
        error: CoreError,
    },
    /// The controller failed.
    #[error("controller at t = {time:.3} s: {error}")]
    Control {
        /// Simulated time, s.
        time: f64,
        /// The cause.
        error: quadcart_control::ControlError,
    },
    /// The estimator failed.
    #[error("estimator at t = {time:.3} s: {error}")]
    Estimator {
        /// Simulated time, s.
        time: f64,
        /// The cause.
        error: quadcart_estimator::EstimatorError,
    },
    /// The flight log could not be written; the run stops, and what was
    /// written before stays readable.
    #[error("{0}")]
    Log(#[from] quadcart_log::LogError),
    /// An observer of the caller's (a progress display, an interrupt check)
    /// failed, or a recorder was used after it finished; the run stops.
    #[error("{0}")]
    Observer(String),
}

impl SimError {
    /// A [`SimError::Scenario`] for `field`.
    pub fn scenario(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Scenario {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// A [`SimError::Scenario`] from a core validation error inside section
    /// `section`: core's field (`body.mass`) is prefixed (`vehicle.body.mass`);
    /// an empty `section` keeps core's field as it is (core names the IMU's
    /// fields `imu.*` itself).
    #[must_use]
    pub fn scenario_core(section: &str, error: &CoreError) -> Self {
        match error.field() {
            Some(field) if section.is_empty() => {
                Self::scenario(field.to_string(), error.reason().to_string())
            }
            Some(field) => Self::scenario(format!("{section}.{field}"), error.reason().to_string()),
            None => Self::scenario(section, error.to_string()),
        }
    }

    /// A [`SimError::Scenario`] from the controller's check of the scenario's
    /// `controller` section and model: the gains are the section's
    /// `controller.gains` as they are (`gains.position.damping` becomes
    /// `controller.gains.position.damping`); any other error names
    /// `controller`, with the controller's whole message.
    #[must_use]
    pub fn scenario_control(error: &quadcart_control::ControlError) -> Self {
        match error.field() {
            Some(field) if field.starts_with("gains.") => {
                Self::scenario(format!("controller.{field}"), error.reason().to_string())
            }
            _ => Self::scenario("controller", error.to_string()),
        }
    }

    /// The scenario field this error is about, if any.
    #[must_use]
    pub fn field(&self) -> Option<&str> {
        match self {
            Self::Scenario { field, .. } => Some(field),
            _ => None,
        }
    }
}
