//! Stopping a long plan from outside.
//!
//! A plan through many corridor samples can take seconds. A caller that must
//! stay responsive (a Python user pressing Ctrl-C, a replanning loop with a
//! deadline) passes a [`Stop`] to [`crate::plan_until`]: the QP solver asks it
//! between its interior-point iterations, and the plan asks it before each
//! solve, so that a `true` ends the plan promptly with
//! [`PlanError::Interrupted`](crate::PlanError::Interrupted).

use std::fmt;
use std::sync::Arc;

/// A check, asked between solver iterations, of whether to stop planning.
///
/// ```
/// use std::time::{Duration, Instant};
/// use quadcart_planner::Stop;
///
/// let deadline = Instant::now() + Duration::from_millis(50);
/// let stop = Stop::new(move || Instant::now() >= deadline);
/// assert!(!stop.requested());
/// ```
#[derive(Clone)]
pub struct Stop(Arc<dyn Fn() -> bool + Send + Sync>);

impl Stop {
    /// A stop that is requested whenever `check` returns `true`.
    pub fn new(check: impl Fn() -> bool + Send + Sync + 'static) -> Self {
        Self(Arc::new(check))
    }

    /// Whether the caller asks to stop now.
    #[must_use]
    pub fn requested(&self) -> bool {
        (self.0)()
    }
}

impl fmt::Debug for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Stop(..)")
    }
}
