//! The numbers a run is judged by: tracking, attitude, corridor, saturation,
//! the identified parameters against the truth, and speed.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// One identified parameter at the end of the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParameterSummary {
    /// The final estimate.
    pub estimate: f64,
    /// Its standard deviation.
    pub std: f64,
    /// The true value (from the simulated vehicle; the cart at angle 0 in
    /// cart-aware mode, else at its final angle).
    pub truth: f64,
    /// `100 (estimate − truth) / |truth|`; for the offsets (truth near 0) the
    /// error relative to the rotor arm length.
    pub error_pct: f64,
}

/// The summary of a run; field names are the keys of the Python dict and of
/// the JSON the command prints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Root-mean-square distance of the centre of mass from the reference, m.
    pub tracking_rmse_m: f64,
    /// Largest such distance, m.
    pub tracking_max_m: f64,
    /// Largest angle between the controller's desired attitude and the
    /// vehicle's, deg.
    pub attitude_error_max_deg: f64,
    /// Largest distance of the flown centre of mass outside a corridor, m.
    pub corridor_violation_max_m: f64,
    /// Total time with the allocation saturated, s.
    pub saturation_s: f64,
    /// Final estimates against the truth, by name (empty without an estimator).
    pub parameters: BTreeMap<String, ParameterSummary>,
    /// Wall-clock time of the run (planning and the closed loop), s.
    pub wall_s: f64,
    /// Simulated time, s.
    pub sim_s: f64,
    /// `sim_s / wall_s`.
    pub real_time_factor: f64,
}
