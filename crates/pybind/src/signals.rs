//! Ctrl-C during long calls that run without the GIL.
//!
//! Python runs its signal handlers only when the interpreter gets a chance, so
//! a call that releases the GIL (`simulate`, `plan`) asks for them now and
//! then with [`Python::check_signals`], which takes the GIL for a moment. The
//! first exception a handler raises (`KeyboardInterrupt` for Ctrl-C) is kept
//! and raised once the call has wound down: the flight so far recorded and its
//! log finished, or the plan abandoned.

use std::sync::{Arc, Mutex, PoisonError};

use pyo3::prelude::*;
use quadcart_planner::Stop;

/// The exception a signal handler raised during a call, if any.
#[derive(Clone, Default)]
pub(crate) struct SignalWatch {
    pending: Arc<Mutex<Option<PyErr>>>,
}

impl SignalWatch {
    /// Runs Python's signal handlers; whether one raised (now or before).
    pub(crate) fn interrupted(&self) -> bool {
        let mut pending = self.pending.lock().unwrap_or_else(PoisonError::into_inner);
        if pending.is_none()
            && let Err(err) = Python::attach(|py| py.check_signals())
        {
            *pending = Some(err);
        }
        pending.is_some()
    }

    /// Whether a handler has raised, without running them.
    pub(crate) fn raised(&self) -> bool {
        self.pending
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .is_some()
    }

    /// A planner [`Stop`] that runs the handlers each time it is asked.
    pub(crate) fn stop(&self) -> Stop {
        let watch = self.clone();
        Stop::new(move || watch.interrupted())
    }

    /// The exception a handler raised, to raise in its place.
    pub(crate) fn take(&self) -> Option<PyErr> {
        self.pending
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
    }
}
