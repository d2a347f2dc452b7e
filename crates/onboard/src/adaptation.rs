//! When and with what the controller's model takes the estimator's
//! estimates (the adaptive mode of `docs/control.md`).
//!
//! At `rate` the controller adopts every estimate whose standard deviation is
//! below `threshold` relative to its value (for the centre-of-mass offsets:
//! relative to the rotor arm length, since their value may be zero), and keeps
//! its own model's value for the others. A combination the estimator has not
//! settled yet may describe no physical vehicle; the controller then refuses
//! it and keeps its last model (counted, not an error).

use quadcart_core::parameters::PARAMETER_NAMES;
use quadcart_core::{Parameters, Real};
use quadcart_estimator::ParameterEkf;

use crate::error::{OnboardError, positive};

/// The adaptive mode's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adaptation<S = f64> {
    /// How often the model takes the estimates, Hz.
    rate: S,
    /// The relative standard deviation below which an estimate is adopted.
    threshold: S,
}

impl<S: Real> Adaptation<S> {
    /// Adapting `rate` times a second (Hz) with estimates whose relative
    /// standard deviation is below `threshold`.
    ///
    /// # Errors
    /// [`OnboardError::Setting`] naming `adaptation.rate` or
    /// `adaptation.threshold` unless both are finite and positive.
    pub fn new(rate: S, threshold: S) -> Result<Self, OnboardError> {
        Ok(Self {
            rate: positive("adaptation.rate", rate)?,
            threshold: positive("adaptation.threshold", threshold)?,
        })
    }

    /// The adaptation rate, Hz.
    #[must_use]
    pub fn rate(&self) -> S {
        self.rate
    }

    /// The relative standard deviation below which an estimate is adopted.
    #[must_use]
    pub fn threshold(&self) -> S {
        self.threshold
    }

    /// The time between adaptations, s.
    #[must_use]
    pub fn period(&self) -> S {
        S::one() / self.rate
    }

    /// The parameters to adopt: `ekf`'s estimate where it is certain enough,
    /// else `model`'s value.
    #[must_use]
    pub fn adopted(&self, model: &Parameters<S>, ekf: &ParameterEkf<S>) -> Parameters<S> {
        let estimates = ekf.estimate();
        let arm = ekf.model().arm_length();
        let values = model.to_array();
        Parameters::from_array(core::array::from_fn(|k| {
            let name = PARAMETER_NAMES[k];
            let offset = matches!(name, "cog_offset_x" | "cog_offset_y");
            estimates.get(name).map_or(values[k], |e| {
                let scale = if offset { arm } else { e.value.abs() };
                if e.std < self.threshold * scale {
                    e.value
                } else {
                    values[k]
                }
            })
        }))
    }
}
