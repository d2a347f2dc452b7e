//! Watching a run without touching it: the runner calls an [`Observer`] at
//! the start, after every IMU sample and controller step and at the end, so logs and
//! progress bars plug in from outside.

use quadcart_core::cart::CartKinematics;
use quadcart_core::sensors::ImuSample;
use quadcart_planner::Trajectory;

use crate::error::SimError;
use crate::flight::Sample;
use crate::scenario::Scenario;
use crate::summary::Summary;

/// What the runner tells the world. Every method has an empty default.
pub trait Observer {
    /// Before the first step: the scenario, the planned trajectory and the
    /// simulated duration (s).
    ///
    /// # Errors
    /// Stops the run with this error.
    fn start(
        &mut self,
        scenario: &Scenario,
        trajectory: &Trajectory,
        duration: f64,
    ) -> Result<(), SimError> {
        let _ = (scenario, trajectory, duration);
        Ok(())
    }

    /// After every IMU sample, with the cart's kinematics the onboard loop
    /// was given with it (what [`quadcart_onboard::Onboard::sense`] saw).
    ///
    /// # Errors
    /// Stops the run with this error.
    fn imu(&mut self, sample: &ImuSample, cart: &CartKinematics) -> Result<(), SimError> {
        let _ = (sample, cart);
        Ok(())
    }

    /// After every controller step.
    ///
    /// # Errors
    /// Stops the run with this error (what was observed before stays).
    fn sample(&mut self, sample: &Sample) -> Result<(), SimError> {
        let _ = sample;
        Ok(())
    }

    /// After the last step, with the summary.
    ///
    /// # Errors
    /// Reported as the run's error.
    fn finish(&mut self, summary: &Summary) -> Result<(), SimError> {
        let _ = summary;
        Ok(())
    }

    /// Polled every controller step: `true` stops the run early (Ctrl-C);
    /// the flight so far is summarised and returned as usual.
    fn interrupted(&self) -> bool {
        false
    }
}

/// Observes nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl Observer for NoObserver {}
